"""Placement sheets: the printed coordinates and yaw come from the scene file."""
from __future__ import annotations

import numpy as np

from sr_mjx.scenes.placement import placements, save_sheet

from .helpers import valid_scene

YAWS = {"003_cracker_box": 0.3, "007_tuna_fish_can": 1.0}  # as valid_scene places them


def test_printed_position_is_measured_from_the_front_left_corner():
    sc = valid_scene()
    t = sc.table
    for p, o in zip(placements(sc), sc.objects):
        assert np.isclose(p.right, t.centre_y + t.size_y / 2 - o.pose[1]) and np.isclose(p.away, o.pose[0] - (t.centre_x - t.size_x / 2))


def test_printed_yaw_is_the_turn_from_the_stable_pose():
    for p in placements(valid_scene()):
        assert np.isclose(p.yaw_deg, np.degrees(YAWS[p.object_id]), atol=0.01)


def test_outline_contains_the_centre_and_lies_on_the_table():
    sc = valid_scene()
    for p in placements(sc):
        lo, hi = p.outline.min(axis=0), p.outline.max(axis=0)
        assert np.all(lo <= [p.right, p.away]) and np.all(hi >= [p.right, p.away])
        assert np.all(lo >= 0) and hi[0] <= sc.table.size_y and hi[1] <= sc.table.size_x


def test_sheet_is_written_as_png_and_pdf(tmp_path):
    paths = save_sheet(valid_scene(), tmp_path)
    assert [p[-3:] for p in paths] == ["png", "pdf"]
    assert open(paths[0], "rb").read(4) == b"\x89PNG" and open(paths[1], "rb").read(4) == b"%PDF"

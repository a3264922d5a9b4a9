"""Symmetry axes found from the geometry, and the rotation error that ignores turns about them."""
from __future__ import annotations

import numpy as np
import pytest

from sr_mjx.assets.objects import load_object
from sr_mjx.perception.metrics import estimate_metrics, model_points
from sr_mjx.perception.symmetry import _rotation, symmetric_rotation_error, symmetry_axis


@pytest.mark.parametrize("oid", ["005_tomato_soup_can", "007_tuna_fish_can"])
def test_cans_have_a_symmetry_axis(oid):
    assert symmetry_axis(load_object(oid, "proxy")) is not None


@pytest.mark.parametrize("oid", ["003_cracker_box", "035_power_drill", "025_mug"])
def test_boxes_and_tools_have_none(oid):
    assert symmetry_axis(load_object(oid, "proxy")) is None


def test_scanned_soup_can_has_its_axis(ycb_root):
    axis = symmetry_axis(load_object("005_tomato_soup_can", "ycb", ycb_root))
    assert axis is not None and abs(axis[2]) > 0.99  # the scan stands along z


def test_turn_about_the_axis_is_no_rotation_error_but_a_tilt_is():
    model = load_object("005_tomato_soup_can", "proxy")
    axis = symmetry_axis(model)
    T = np.eye(4)
    turned, tilted = np.eye(4), np.eye(4)
    turned[:3, :3] = _rotation(axis, np.radians(70.0))
    perp = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    tilted[:3, :3] = _rotation(perp, np.radians(20.0))
    assert symmetric_rotation_error(T, turned, axis) == pytest.approx(0.0, abs=1e-6)
    assert np.degrees(symmetric_rotation_error(T, tilted, axis)) == pytest.approx(20.0, abs=1e-6)
    assert np.degrees(symmetric_rotation_error(T, turned, None)) == pytest.approx(70.0, abs=1e-6)


def test_estimate_metrics_reports_the_symmetric_rotation_error():
    model = load_object("005_tomato_soup_can", "proxy")
    axis = symmetry_axis(model)
    q = np.r_[np.sin(np.radians(35.0)) * axis, np.cos(np.radians(35.0))]  # 70 deg about the axis
    m = estimate_metrics(model_points(model), [0, 0, 0, 0, 0, 0, 1], [0, 0, 0, *q], axis)
    assert m["rotation_deg"] == pytest.approx(0.0, abs=0.01) and m["add_m"] > 0.005

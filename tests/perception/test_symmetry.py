"""Symmetry axes found from the geometry, and the rotation error that ignores turns about them."""
from __future__ import annotations

import numpy as np
import pytest

from sr_mjx.assets.objects import load_object
from sr_mjx.perception.metrics import estimate_metrics, model_points
from sr_mjx.perception.symmetry import _rotation, symmetric_rotation_error, symmetry_axis


@pytest.mark.parametrize("oid,frame_axis", [("005_tomato_soup_can", 2), ("007_tuna_fish_can", 2), ("024_bowl", 2), ("040_large_marker", 1)])
def test_round_proxies_have_their_exact_axis(oid, frame_axis):
    """The proxies are built about a frame axis: found to within 0.1 deg (the surface's exact
    second moment; a PCA of samples put the soup can's 2.7 deg off)."""
    axis = symmetry_axis(load_object(oid, "proxy"))
    assert axis is not None and np.degrees(np.arccos(min(1.0, abs(axis[frame_axis])))) < 0.1


def test_surface_moments_of_a_box_are_exact():
    """A 2 x 4 x 6 box: centroid at its centre, second moment per unit area from the faces."""
    import trimesh

    from sr_mjx.perception.symmetry import surface_moments

    box = trimesh.creation.box((2.0, 4.0, 6.0))
    centre, second = surface_moments(box)
    sizes, area = np.array([2.0, 4.0, 6.0]), box.area
    expected = []
    for i in range(3):  # faces normal to j (at +-size_j/2) and the four faces along i
        others = [j for j in range(3) if j != i]
        m = 0.0
        for j in others:
            k = [x for x in others if x != j][0]
            m += 2 * sizes[k] * sizes[i] * sizes[i] ** 2 / 12  # the two faces normal to j span i
        m += 2 * sizes[others[0]] * sizes[others[1]] * (sizes[i] / 2) ** 2  # the two faces normal to i
        expected.append(m / area)
    assert np.allclose(centre, 0.0, atol=1e-12) and np.allclose(second, np.diag(expected))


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

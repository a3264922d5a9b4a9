"""ADD, ADD-S, rotation and translation error against hand computations."""
from __future__ import annotations

import numpy as np

from sr_mjx.perception.metrics import add, add_s, rotation_error, translation_error

CUBE = np.array([[x, y, z] for x in (-0.05, 0.05) for y in (-0.05, 0.05) for z in (-0.05, 0.05)])


def pose(t=(0, 0, 0), yaw=0.0):
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = t
    return T


def test_add_of_a_pure_translation_is_its_length():
    assert np.isclose(add(CUBE, pose(), pose((0.03, 0.04, 0))), 0.05)


def test_add_s_ignores_a_symmetry_of_the_model():
    quarter = pose(yaw=np.pi / 2)
    assert add(CUBE, pose(), quarter) > 0.05 and np.isclose(add_s(CUBE, pose(), quarter), 0.0, atol=1e-9)


def test_rotation_and_translation_errors():
    assert np.isclose(rotation_error(pose(), pose(yaw=0.3)), 0.3)
    assert np.isclose(translation_error(pose((1, 2, 3)), pose((1, 2, 3.5))), 0.5)


def test_add_of_the_identity_is_zero():
    assert add(CUBE, pose((0.1, 0.2, 0.3), 0.4), pose((0.1, 0.2, 0.3), 0.4)) == 0.0


def test_rotation_about_a_cans_axis_is_no_add_s_error():
    theta = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    can = np.array([[0.03 * np.cos(a), 0.03 * np.sin(a), z] for a in theta for z in (-0.05, 0.0, 0.05)])
    turned = pose(yaw=0.7)
    assert add(can, pose(), turned) > 0.01 and add_s(can, pose(), turned) < 2e-4


def test_estimate_metrics_of_a_miss_and_of_a_shift():
    from sr_mjx.perception.metrics import estimate_metrics

    assert estimate_metrics(CUBE, [0, 0, 0, 0, 0, 0, 1], None)["missed"]
    m = estimate_metrics(CUBE, [0, 0, 0, 0, 0, 0, 1], [0.03, 0.04, 0, 0, 0, 0, 1])
    assert np.isclose(m["add_m"], 0.05) and np.isclose(m["translation_m"], 0.05) and m["rotation_deg"] == 0.0


def test_model_points_cover_the_surface_of_a_box_proxy():
    """The cracker-box proxy (an 8-vertex box): 1,000 points spread over its faces, so a 1 cm slide
    along its longest edge is an ADD-S error of a few mm (its end faces' share of the surface
    times the slide, plus the points' spacing), where its 8 corners would count the whole slide."""
    from sr_mjx.assets.objects import load_object
    from sr_mjx.perception.metrics import model_points

    model = load_object("003_cracker_box", "proxy")
    points = model_points(model)
    assert len(model.visual.vertices) == 8 and points.shape == (1000, 3)
    assert np.array_equal(points, model_points(model))  # fixed seed
    assert np.abs(model.visual.nearest.signed_distance(points)).max() < 1e-6  # on the surface
    slide = pose(0.01 * np.eye(3)[np.argmax(np.ptp(points, axis=0))])  # along the box's longest edge
    corners = np.asarray(model.visual.vertices, float)
    assert add(points, pose(), slide) > 0.0099 and np.isclose(add_s(corners, pose(), slide), 0.01)
    assert add_s(points, pose(), slide) < 0.007

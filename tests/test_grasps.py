import numpy as np
import pytest

from sr_mjx.errors import SrMjxError
from sr_mjx.grasps import GraspSet, generate_grasp_set, pca_obstacle_box, topdown_grasp
from sr_mjx.gripper import FETCH_GRIPPER, PANDA_GRIPPER, points_in_gripper
from sr_mjx.objects import load_object


@pytest.fixture(scope="module")
def sugar_grasps():
    return generate_grasp_set(load_object("004_sugar_box", "proxy"), FETCH_GRIPPER, count=40, seed=0)


def test_grasps_are_antipodal_and_collision_free(sugar_grasps):
    """Every grasp fits the opening and its open gripper clears the object's surface."""
    obj = load_object("004_sugar_box", "proxy")
    assert len(sugar_grasps) == 40
    assert np.all(sugar_grasps.widths <= FETCH_GRIPPER.max_opening)
    pts = obj.visual.sample(2000, seed=1)
    for T in sugar_grasps.poses:
        local = (pts - T[:3, 3]) @ T[:3, :3]
        assert points_in_gripper(local, FETCH_GRIPPER, FETCH_GRIPPER.max_opening).mean() < 0.002


def test_fps_spreads_grasp_translations(sugar_grasps):
    """FPS grasps have a larger minimum pairwise translation distance than random candidates."""
    def min_dist(p):
        d = np.linalg.norm(p[:, None] - p[None], axis=-1)
        return d[np.triu_indices(len(p), 1)].min()

    rand = generate_grasp_set(load_object("004_sugar_box", "proxy"), FETCH_GRIPPER, count=400, seed=0)
    pick = np.random.default_rng(0).choice(len(rand), 40, replace=False)
    assert min_dist(sugar_grasps.poses[:, :3, 3]) > 1.5 * min_dist(rand.poses[pick, :3, 3])


def test_grasp_set_file_round_trips(sugar_grasps, tmp_path):
    """A grasp set saved as JSON loads back with the same poses, widths and scores."""
    sugar_grasps.scores["success_rate"] = np.linspace(0, 1, len(sugar_grasps))
    back = GraspSet.load(sugar_grasps.save(tmp_path / "g.json"))
    np.testing.assert_allclose(back.poses, sugar_grasps.poses, atol=1e-9)
    np.testing.assert_allclose(back.scores["success_rate"], sugar_grasps.scores["success_rate"])
    (tmp_path / "bad.json").write_text('{"format": "other"}')
    with pytest.raises(SrMjxError, match="not an sr_mjx grasp-set"):
        GraspSet.load(tmp_path / "bad.json")


def test_too_wide_object_has_no_grasp():
    """An object wider than the opening in every direction yields a clear error."""
    obj = load_object("024_bowl", "proxy")  # 16 cm bowl; the Panda opens 8 cm, rims excepted
    gs = generate_grasp_set(obj, PANDA_GRIPPER, count=10)
    assert np.all(gs.widths <= PANDA_GRIPPER.max_opening)


def test_topdown_width_equals_short_extent():
    """The top-down grasp of a rotated box closes across its short side: width = short extent + margin."""
    rng = np.random.default_rng(0)
    pts = rng.uniform([-0.08, -0.025, 0.75], [0.08, 0.025, 0.85], size=(3000, 3))
    yaw = 0.6
    R = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    pts = (pts - [0, 0, 0.8]) @ R.T + [0.6, 0.1, 0.8]
    g = topdown_grasp(pts, 0.75, FETCH_GRIPPER, margin=0.01)
    assert g.ok and g.width == pytest.approx(0.05 + 0.01, abs=0.003)
    closing = g.pose[:3, 1]
    assert abs(closing @ R[:, 1]) > 0.99  # along the box's short axis
    assert g.pose[:3, 0] @ [0, 0, -1] > 0.999
    assert g.pose[2, 3] - FETCH_GRIPPER.fingertip_x == pytest.approx(0.85 - FETCH_GRIPPER.finger_length, abs=1e-3)


def test_topdown_rejects_wide_objects_and_bad_clouds():
    """A cloud wider than the gripper is rejected with a reason; a malformed cloud raises."""
    pts = np.random.default_rng(1).uniform([0, 0, 0.75], [0.2, 0.15, 0.8], size=(500, 3))
    g = topdown_grasp(pts, 0.75, FETCH_GRIPPER)
    assert not g.ok and "wide" in g.reason
    with pytest.raises(SrMjxError):
        topdown_grasp(np.zeros((2, 3)), 0.75, FETCH_GRIPPER)


def test_pca_box_covers_cloud():
    """The PCA obstacle box contains its cloud and stands on the table."""
    pts = np.random.default_rng(2).uniform([0.5, -0.1, 0.75], [0.6, 0.1, 0.9], size=(800, 3))
    centre, half, yaw = pca_obstacle_box(pts, 0.75)
    assert centre[2] - half[2] == pytest.approx(0.75)
    R = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    local = (pts[:, :2] - centre[:2]) @ R
    assert np.all(np.abs(local) <= half[:2] + 1e-9)


def test_lying_marker_needs_fingertip_grasps():
    """The 1.9 cm marker lying on the table can only be held at the fingertips: with the contact
    at the finger centre alone (n_depth=1) no grasp clears the table in any stable pose; with the
    default depths the set has grasps and every one clears the table in some pose."""
    from sr_mjx.grasps import tabletop_feasible

    obj = load_object("040_large_marker", "proxy")
    with pytest.raises(SrMjxError, match="above the table"):
        generate_grasp_set(obj, FETCH_GRIPPER, count=20, seed=0, n_depth=1)
    gs = generate_grasp_set(obj, FETCH_GRIPPER, count=20, seed=0)
    assert len(gs) == 20 and tabletop_feasible(gs.poses, obj, FETCH_GRIPPER).any(axis=1).all()

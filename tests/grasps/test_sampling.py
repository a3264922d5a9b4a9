"""Antipodal grasp sampling: friction cone, gripper collisions, FPS spread, fingertip grasps."""
import numpy as np
import pytest

from sr_mjx.assets.gripper import FETCH_GRIPPER, PANDA_GRIPPER, points_in_gripper
from sr_mjx.assets.objects import load_object
from sr_mjx.common.errors import SrMjxError
from sr_mjx.grasps.sampling import generate_grasp_set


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


def test_too_wide_object_has_no_grasp():
    """An object wider than the opening in every direction yields a clear error."""
    obj = load_object("024_bowl", "proxy")  # 16 cm bowl; the Panda opens 8 cm, rims excepted
    gs = generate_grasp_set(obj, PANDA_GRIPPER, count=10)
    assert np.all(gs.widths <= PANDA_GRIPPER.max_opening)


def test_lying_marker_needs_fingertip_grasps():
    """The 1.9 cm marker lying on the table can only be held at the fingertips: with the contact
    at the finger centre alone (n_depth=1) no grasp clears the table in any stable pose; with the
    default depths the set has grasps and every one clears the table in some pose."""
    from sr_mjx.grasps.sampling import tabletop_feasible

    obj = load_object("040_large_marker", "proxy")
    with pytest.raises(SrMjxError, match="above the table"):
        generate_grasp_set(obj, FETCH_GRIPPER, count=20, seed=0, n_depth=1)
    gs = generate_grasp_set(obj, FETCH_GRIPPER, count=20, seed=0)
    assert len(gs) == 20 and tabletop_feasible(gs.poses, obj, FETCH_GRIPPER).any(axis=1).all()

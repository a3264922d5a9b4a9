"""Antipodal grasp sampling: friction cone, gripper collisions, FPS spread, fingertip grasps."""
import numpy as np
import pytest

from sr_mjx.assets.gripper import FETCH_GRIPPER, PANDA_GRIPPER, points_in_gripper
from sr_mjx.assets.objects import load_object
from sr_mjx.common.errors import SrMjxError
from sr_mjx.grasps.sampling import generate_grasp_set


def test_grasps_are_antipodal_and_collision_free(sugar_grasps):
    """Every grasp's open gripper clears the object's surface (points sampled on it, not the
    sampler's own box test); antipodality is checked on a curved object below."""
    obj = load_object("004_sugar_box", "proxy")
    assert len(sugar_grasps) == 40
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
    """An object wider than the opening in every direction (a 30 cm cube for the Panda's 8 cm)
    yields a clear error naming the gripper, not an empty or wrong set."""
    from sr_mjx.assets.objects import box_model

    with pytest.raises(SrMjxError, match="fits the panda gripper"):
        generate_grasp_set(box_model("003_cracker_box", [0.15, 0.15, 0.15]), PANDA_GRIPPER, count=10)


def test_curved_object_grasps_are_antipodal_on_the_surface():
    """Checked apart from the sampler's own ray casts: each grasp's two contacts (its stored
    contact midpoint +- width / 2 along the closing axis) lie on the banana's surface, and the
    surface normal there (the nearest face's) is within the friction cone (mu 0.5, 26.6 deg) of
    the closing axis."""
    import trimesh

    obj = load_object("011_banana", "proxy")
    gs = generate_grasp_set(obj, FETCH_GRIPPER, count=40, seed=0)
    cone = np.degrees(np.arctan(0.5))
    for T, c, w in zip(gs.poses, gs.contacts, gs.widths):
        y = T[:3, 1]
        _, dist, tri = trimesh.proximity.closest_point(obj.visual, np.array([c + y * w / 2, c - y * w / 2]))
        assert dist.max() < 1e-4
        assert np.degrees(np.arccos(np.clip(np.abs(obj.visual.face_normals[tri] @ y), 0, 1))).max() <= cone + 1e-6


def test_lying_marker_needs_fingertip_grasps():
    """The 1.9 cm marker lying on the table can only be held at the fingertips: with the contact
    at the finger centre alone (n_depth=1) no grasp clears the table in any stable pose; with the
    default depths the set has grasps and every one clears the table in some pose (checked apart
    from the sampler's filter: the open gripper's fingers and palm as meshes, placed by the
    stable pose and the grasp, stay above the table plane)."""
    import trimesh

    obj = load_object("040_large_marker", "proxy")
    with pytest.raises(SrMjxError, match="above the table"):
        generate_grasp_set(obj, FETCH_GRIPPER, count=20, seed=0, n_depth=1)
    gs = generate_grasp_set(obj, FETCH_GRIPPER, count=20, seed=0)
    assert len(gs) == 20
    hand = trimesh.util.concatenate([trimesh.creation.box(2 * half, trimesh.transformations.translation_matrix(centre))
                                     for centre, half in FETCH_GRIPPER.boxes(FETCH_GRIPPER.max_opening)])
    for G in gs.poses:
        lowest = [hand.copy().apply_transform(T @ G).vertices[:, 2].min() for T in obj.stable_poses.transforms]
        assert max(lowest) >= -0.001  # table at z = 0 of the stable poses' support frame

import mujoco
import numpy as np
import pytest

from sr_mjx.assets.objects import load_object
from sr_mjx.world.compose import PlacedObject, compose_world, resting_pose


def _tilt_after_drop(model, pose_index, table):
    """Drop the object from 5 mm onto the table in native MuJoCo; tilt of its up axis (deg)."""
    placed = PlacedObject(model, resting_pose(model, pose_index, 0.8, 0.0, 0.7, table, lift=0.005))
    world = compose_world(None, [placed], table)
    data = world.initial_data()
    rot0 = data.xmat[world.model.body(world.object_bodies[0]).id].reshape(3, 3).copy()
    mujoco.mj_step(world.model, data, nstep=750)
    rot1 = data.xmat[world.model.body(world.object_bodies[0]).id].reshape(3, 3)
    up0, up1 = rot0.T @ [0, 0, 1], rot1.T @ [0, 0, 1]
    return np.degrees(np.arccos(np.clip(up0 @ up1, -1, 1)))


@pytest.mark.parametrize("object_id", ["003_cracker_box", "005_tomato_soup_can", "024_bowl", "011_banana", "035_power_drill"])
def test_top_proxy_poses_rest_on_table(object_id, table):
    """An object dropped on the table in its two most likely poses stays within 3 degrees."""
    m = load_object(object_id, "proxy")
    for k in range(min(2, len(m.stable_poses))):
        assert _tilt_after_drop(m, k, table) < 3.0


@pytest.mark.parametrize("object_id", ["003_cracker_box", "007_tuna_fish_can"])
def test_top_ycb_poses_rest_on_table(object_id, table, ycb_root):
    """The same holds for the real scans' hulls."""
    m = load_object(object_id, "ycb", ycb_root)
    for k in range(min(2, len(m.stable_poses))):
        assert _tilt_after_drop(m, k, table) < 3.0


def test_probabilities_descend_and_rest_on_plane():
    """Poses come most likely first, each with the object's lowest point on z = 0."""
    m = load_object("004_sugar_box", "proxy")
    p = m.stable_poses.probabilities
    assert np.all(np.diff(p) <= 1e-12)
    for T in m.stable_poses.transforms:
        z = (m.hull().vertices @ T[:3, :3].T + T[:3, 3])[:, 2]
        assert abs(z.min()) < 1e-6


def test_poses_that_differ_by_a_turn_about_the_vertical_are_one_pose():
    """The marker's rolled lying poses, the can's two lying and two standing ones: one pose each
    (their probabilities summed), so no stable-pose id repeats a physically identical pose."""
    from sr_mjx.assets.objects import load_object

    assert len(load_object("040_large_marker", "proxy").stable_poses) == 1
    can = load_object("005_tomato_soup_can", "proxy").stable_poses
    assert len(can) == 2 and abs(can.probabilities.sum() - 1) < 1e-9


def test_mirror_images_stay_apart():
    """Comparing by rotations only: an L-shaped piece lying on one face and on the other (mirror
    images of each other) are two poses."""
    import trimesh

    from sr_mjx.assets.stable_poses import same_up_to_yaw, surface_samples

    arm_a = trimesh.creation.box([0.10, 0.02, 0.02])
    arm_b = trimesh.creation.box([0.02, 0.06, 0.02])
    arm_b.apply_translation([0.04, 0.04, 0.0])
    parts = [arm_a, arm_b]
    pts = surface_samples(parts, 1500, 0)
    up, flipped = np.eye(4), np.diag([1.0, -1.0, -1.0, 1.0])  # flipped over about x: the mirror image in the plane
    turned = np.eye(4)
    turned[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    assert same_up_to_yaw(pts @ up[:3, :3].T, pts @ turned[:3, :3].T, 0.002)
    assert not same_up_to_yaw(pts @ up[:3, :3].T, pts @ flipped[:3, :3].T, 0.002)


@pytest.mark.parametrize("object_id", ["003_cracker_box", "007_tuna_fish_can"])
def test_recomputed_proxy_poses_are_the_shipped_ones_up_to_symmetry(object_id):
    """Recomputing a symmetric proxy's stable poses may pick another member of a group of
    equivalent poses (here a box or can turned 180 deg: trimesh gives them probabilities equal to
    the last bits), but each recomputed pose is the shipped one up to a turn about the vertical or
    the object's own symmetry, with the same probability: why the shipped entry is kept."""
    from sr_mjx.assets.stable_poses import compute_stable_poses, equivalence_tolerance, same_up_to_yaw, surface_samples

    m = load_object(object_id, "proxy")
    fresh = compute_stable_poses(list(m.collision_parts), m.mass)
    np.testing.assert_allclose(fresh.probabilities, m.stable_poses.probabilities, atol=1e-9)
    pts = surface_samples(list(m.collision_parts), 1500, 0)
    tol = equivalence_tolerance(list(m.collision_parts))
    for a, b in zip(fresh.transforms, m.stable_poses.transforms):
        assert same_up_to_yaw(pts @ a[:3, :3].T + a[:3, 3], pts @ b[:3, :3].T + b[:3, 3], tol)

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

import mujoco
import numpy as np

from sr_mjx.assets.gripper import FETCH_GRIPPER
from sr_mjx.assets.objects import load_object
from sr_mjx.grasps.trial_world import TRIAL_TABLE, build_trial_world, object_world_pose
from sr_mjx.world.compose import resting_pose


def test_grasps_are_referenced_to_the_object_at_rest_not_its_drop_height():
    """The pose the trials reference grasps to is where the object rests on the table (its stable
    pose in contact, computed here from the stable-pose transform alone), not the initial state
    2 mm above it; and the object, left alone, is still there after a second of physics."""
    obj = load_object("006_mustard_bottle", "proxy")
    tw = build_trial_world(FETCH_GRIPPER, obj, 0)
    contact = resting_pose(obj, 0, 0.0, 0.0, 0.0, TRIAL_TABLE)
    T = object_world_pose(tw)
    np.testing.assert_allclose(T[:3, 3], contact[:3], atol=2e-4)
    m = tw.model
    a = tw.object_qadr
    assert m.qpos0[a + 2] - T[2, 3] > 0.0015  # it starts above its rest
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    d.qpos[tw.hand_qadr[2]] = TRIAL_TABLE.top_z + 1.0
    d.qpos[tw.finger_qadr] = FETCH_GRIPPER.max_opening / 2
    d.ctrl[:6] = d.qpos[tw.hand_qadr]
    d.ctrl[6:8] = FETCH_GRIPPER.max_opening / 2
    mujoco.mj_step(m, d, nstep=500)
    np.testing.assert_allclose(d.qpos[a:a + 3], T[:3, 3], atol=2e-4)

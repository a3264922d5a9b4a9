import mujoco
import numpy as np
import pytest

from sr_mjx.assets.robots import (
    EE_SITE,
    FETCH,
    PANDA,
    ROBOTS,
    default_ctrl,
    default_qpos,
    get_robot,
    robot_model,
)
from sr_mjx.common.errors import UnknownRobotError


@pytest.mark.parametrize("name", list(ROBOTS))
def test_robot_compiles_with_fixed_base_and_actuators(name):
    """Each robot compiles with no mocap, no free base joint and a position actuator per joint; its
    only equality constraint couples the two fingers."""
    spec = get_robot(name)
    m = robot_model(name)
    assert m.nmocap == 0 and m.neq == 1 and m.eq_type[0] == mujoco.mjtEq.mjEQ_JOINT
    assert mujoco.mjtJoint.mjJNT_FREE not in set(m.jnt_type)
    assert m.nu == 2 * len(spec.arm_joints) + len(spec.fixed_joints) + 2  # arm joints: position servo + velocity feed-forward
    assert spec.joint_limits(m).shape == (7, 2)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_home_is_held_above_the_table_pointing_down(name):
    """At home the actuators hold the arm still (< 5 mm over 2 s) with the gripper above the table
    top, approach axis pointing down."""
    spec = get_robot(name)
    m = robot_model(name)
    d = mujoco.MjData(m)
    d.qpos[:] = default_qpos(spec, m)
    d.ctrl[:] = default_ctrl(spec, m)
    mujoco.mj_forward(m, d)
    x0 = d.site(EE_SITE).xpos.copy()
    mujoco.mj_step(m, d, nstep=1000)
    assert np.linalg.norm(d.site(EE_SITE).xpos - x0) < 0.005
    assert x0[2] > 0.75 + 0.15
    approach = d.site(EE_SITE).xmat.reshape(3, 3)[:, 0]
    assert approach[2] < -0.99


def test_fetch_stands_at_origin_facing_x():
    """Fetch's base is at the world origin and its arm reaches forward along +x."""
    m = robot_model("fetch")
    d = mujoco.MjData(m)
    d.qpos[:] = default_qpos(FETCH, m, arm_q=np.zeros(7))
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.body("robot0:base_link").xpos, 0.0, atol=1e-9)
    assert d.site(EE_SITE).xpos[0] > 0.8 and abs(d.site(EE_SITE).xpos[1]) < 0.05


def test_gripper_opening_matches_spec():
    """Open fingers leave the specified maximum opening between the Panda's finger pads (+-1 cm)."""
    assert PANDA.gripper_max_opening == pytest.approx(2 * PANDA.gripper_open_q)
    assert FETCH.gripper_max_opening == pytest.approx(2 * FETCH.gripper_open_q)


def test_unknown_robot_error_lists_robots():
    """An unknown robot name raises UnknownRobotError naming the choices."""
    with pytest.raises(UnknownRobotError, match="fetch.*panda"):
        get_robot("ur5")


@pytest.mark.parametrize("name", list(ROBOTS))
def test_closed_fingers_squeeze_with_the_grip_force_and_move_together(name):
    """Commanded closed on nothing, both fingers reach the closed stop together; the drive's force
    limit is GRIP_FORCE_SHARE of the gripper's rated force."""
    from sr_mjx.assets.gripper import GRIP_FORCE_SHARE, SQUEEZE_TARGET, get_gripper
    from sr_mjx.assets.robots import default_ctrl, default_qpos

    spec, m = get_robot(name), robot_model(name)
    d = mujoco.MjData(m)
    d.qpos[:] = default_qpos(spec, m)
    d.ctrl[:] = default_ctrl(spec, m, gripper_q=SQUEEZE_TARGET)
    for _ in range(500):
        mujoco.mj_step(m, d)
    q = [d.qpos[m.jnt_qposadr[m.joint(j).id]] for j in spec.gripper_joints]
    assert abs(q[0] - q[1]) < 1e-3 and max(q) < 0.003
    a = m.actuator(f"act:{spec.gripper_joints[0]}").id
    assert np.isclose(m.actuator_forcerange[a, 1], GRIP_FORCE_SHARE * get_gripper(name).finger_force)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_arm_servos_hold_home_with_no_joint_spring_pulling(name):
    """At rest every arm joint sits within 0.1 mrad of its servo target: no model spring pulls it
    off (the gym Fetch's forearm roll spring held it 4.6 mrad off at home, ~2 mm at the gripper)."""
    spec = get_robot(name)
    m = robot_model(name)
    assert all(m.jnt_stiffness[m.joint(j).id] == 0.0 for j in spec.arm_joints)
    d = mujoco.MjData(m)
    d.qpos[:] = default_qpos(spec, m)
    d.ctrl[:] = default_ctrl(spec, m)
    mujoco.mj_step(m, d, nstep=1000)
    adr = [m.jnt_qposadr[m.joint(j).id] for j in spec.arm_joints]
    np.testing.assert_allclose(d.qpos[adr], spec.home, atol=1e-4)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_pads_and_palm_contact_as_in_the_trial_world(name):
    """The robot's finger pads and the hand body carrying them have the grasp-trial world's contact
    impedance, margin and time constant, friction and contact dimension (one contact model)."""
    from sr_mjx.assets.gripper import get_gripper
    from sr_mjx.assets.objects import load_object
    from sr_mjx.grasps.trial_world import trial_world

    tw = trial_world(get_gripper(name), load_object("004_sugar_box", "proxy"), 0)
    t = tw.model
    pad, palm = t.geom("gripper:left_pad").id, t.geom("gripper:palm").id
    m = robot_model(name)
    spec = get_robot(name)
    fingers = {m.joint(j).bodyid[0] for j in spec.gripper_joints}
    hand = {int(m.body_parentid[b]) for b in fingers}
    collides = lambda g: m.geom_contype[g] or m.geom_conaffinity[g]  # noqa: E731
    pads = [g for g in range(m.ngeom) if m.geom_bodyid[g] in fingers and collides(g)]
    palms = [g for g in range(m.ngeom) if m.geom_bodyid[g] in hand and collides(g)]
    assert pads and palms
    for g in pads:
        for field in ("geom_solimp", "geom_margin", "geom_solref", "geom_friction", "geom_condim"):
            np.testing.assert_allclose(getattr(m, field)[g], getattr(t, field)[pad], err_msg=field)
    for g in palms:
        for field in ("geom_solimp", "geom_margin", "geom_solref"):
            np.testing.assert_allclose(getattr(m, field)[g], getattr(t, field)[palm], err_msg=field)


@pytest.mark.parametrize("name", list(ROBOTS))
@pytest.mark.parametrize("q", [0.04, 0.02])
def test_each_finger_carries_the_trial_worlds_flat_pad(name, q):
    """Each finger has a box of the trial gripper's pad size at the trial pad's place relative to
    the ee site, opened to ``2 q`` (``GripperSpec.boxes``; the Fetch's own finger boxes are that
    pad, 0.9 mm further out along the closing axis than its joint value says; the Panda's capsules
    were replaced by it), and nothing of the finger reaches further in: on a flat side the robot's
    fingers touch where the trials' do."""
    from sr_mjx.assets.gripper import get_gripper

    spec, m = get_robot(name), robot_model(name)
    d = mujoco.MjData(m)
    for j in spec.gripper_joints:
        d.qpos[m.jnt_qposadr[m.joint(j).id]] = q
    mujoco.mj_kinematics(m, d)
    site = m.site(EE_SITE).id
    R, p = d.site_xmat[site].reshape(3, 3), d.site_xpos[site]
    width = 2 * q * spec.gripper_max_opening / (2 * spec.gripper_open_q)
    trial = get_gripper(name).boxes(width)[:2]
    for j in spec.gripper_joints:
        b = m.joint(j).bodyid[0]
        boxes = [g for g in range(m.ngeom) if m.geom_bodyid[g] == b and (m.geom_contype[g] or m.geom_conaffinity[g])]
        centres = {g: R.T @ (d.geom_xpos[g] - p) for g in boxes}
        side = 1.0 if np.mean([c[1] for c in centres.values()]) > 0 else -1.0
        centre, half = trial[0 if side > 0 else 1]
        pads = [g for g in boxes if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX and np.allclose(centres[g], centre, atol=1e-3)
                and np.allclose(np.sort(m.geom_size[g]), np.sort(half), atol=5e-4)]
        assert len(pads) == 1, (m.body(b).name, {m.geom(g).name: np.round(centres[g], 4) for g in boxes})
        for g in boxes:  # inner extent along the closing axis: no geom reaches past the pad's inner face
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * m.geom_size[g]
            inner = (R.T @ d.geom_xmat[g].reshape(3, 3) @ corners.T).T + centres[g]
            radius = m.geom_size[g][0] if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX else 0.0
            assert side * inner[:, 1].min() - radius >= width / 2 - 1e-4, m.geom(g).name

"""The robots' hands as the grasp-trial world has them (``gripper``): the finger drive, the
coupling of the two fingers and, where a robot's own model differs, the trial gripper's flat pads.
Applied to a robot's MjSpec by its builder (``robots``)."""
from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from ..common.poses import quat_wxyz_from_matrix
from . import mjcf
from .gripper import (
    FINGER_ARMATURE,
    FINGER_DAMPING,
    FINGER_KP,
    FINGER_KV,
    GRIP_FORCE_SHARE,
    HAND_MARGIN,
    HAND_SOLIMP,
    HAND_SOLREF,
    PAD_CONDIM,
    PAD_FRICTION,
    SQUEEZE_TARGET,
    get_gripper,
)

if TYPE_CHECKING:
    from .robots import RobotSpec


def set_finger_joint(joint, timestep: float) -> None:
    """A finger's slide joint as both worlds drive it: reflected drive inertia (armature), damping
    and a stiff limit (a 2-step time constant, ``timestep`` s). MuJoCo's soft constraints are
    mass-scaled: without these a light finger pushed by 60 N sinks centimetres into its stop."""
    joint.armature = FINGER_ARMATURE
    joint.damping = np.array([FINGER_DAMPING, 0.0, 0.0])
    joint.solref_limit = np.array([2 * timestep, 1.0])


def set_pad_contact(geom, timeconst: float, condim: int = PAD_CONDIM) -> None:
    """A finger pad's contact in both worlds: torsional and rolling friction (``condim``), a stiff
    time constant ``timeconst`` (s) and the trial world's impedance and margin."""
    geom.condim = condim
    geom.friction = np.array(PAD_FRICTION)
    geom.solref = np.array([timeconst, 1.0])
    geom.solimp, geom.margin = np.array(HAND_SOLIMP), HAND_MARGIN


def set_palm_contact(geom) -> None:
    """The palm's contact in both worlds (``HAND_SOLREF``, ``HAND_SOLIMP``, ``HAND_MARGIN``)."""
    geom.solref, geom.solimp, geom.margin = np.array(HAND_SOLREF), np.array(HAND_SOLIMP), HAND_MARGIN


def finger_drive(spec: mujoco.MjSpec, robot: RobotSpec, timestep: float) -> None:
    """The fingers as the grasp-trial world has them (``gripper``): drive armature and damping,
    stiff joint limits, pads with torsional and rolling friction and the trial world's contact
    impedance (``HAND_SOLIMP``, ``HAND_MARGIN``; the hand body carrying the fingers too, as the
    trial world's palm), and a position servo whose target may go past the closed stop
    (``SQUEEZE_TARGET``) so a closed finger squeezes with ``GRIP_FORCE_SHARE`` of the rated force."""
    force = GRIP_FORCE_SHARE * get_gripper(robot.name).finger_force
    for name in robot.gripper_joints:
        j = spec.joint(name)
        set_finger_joint(j, timestep)
        for g in j.parent.geoms:
            if g.contype or g.conaffinity:
                set_pad_contact(g, 2 * timestep)
        mjcf.add_position_actuator(spec, name, kp=FINGER_KP, kv=FINGER_KV, ctrlrange=(SQUEEZE_TARGET, robot.gripper_open_q),
                                   forcerange=(-force, force))
    for g in spec.joint(robot.gripper_joints[0]).parent.parent.geoms:  # the hand (palm) carrying the fingers
        if g.contype or g.conaffinity:
            set_palm_contact(g)
    # Both grippers move their fingers together (one motor on the Fetch; the Panda's fingers mimic
    # each other): a held object cannot drift along the closing axis with a floating finger pair.
    eq = spec.add_equality()
    eq.name = "sr_mjx:finger_coupling"
    eq.type = mujoco.mjtEq.mjEQ_JOINT
    eq.objtype = mujoco.mjtObj.mjOBJ_JOINT
    eq.name1, eq.name2 = robot.gripper_joints
    eq.data[:5] = [0.0, 1.0, 0.0, 0.0, 0.0]
    eq.solref = np.array([2 * timestep, 1.0])


def flat_finger_pads(spec: mujoco.MjSpec, robot: RobotSpec) -> None:
    """Replace the capsules that stand in for each finger's collision shape by the grasp-trial
    world's flat pad (``GripperSpec.boxes``: the same box at the same place relative to the ee
    site), so the robot's fingers meet an object as the trials' do. The gym Panda's fingers are
    a V of capsules per finger along a tapered inner face: on a flat side only the fingertip
    capsule touched, one point per finger, and a box held at its end pivoted out of the hand
    during the lift where the trials' pads held it (README, "one lift rule and the Panda's pads"). The Fetch's
    fingers are already boxes of the trial pad's size. The finger's base box, behind the pad, is
    kept. Finger masses are explicit, so the dynamics are unchanged."""
    boxes = get_gripper(robot.name).boxes(robot.gripper_max_opening)
    for j in robot.gripper_joints:  # delete before compiling: a delete after a compile costs ~5 ms each
        for g in list(spec.joint(j).parent.geoms):
            if (g.contype or g.conaffinity) and g.type == mujoco.mjtGeom.mjGEOM_CAPSULE:
                spec.delete(g)
    model = spec.compile()
    data = mujoco.MjData(model)
    for j in robot.gripper_joints:
        data.qpos[model.jnt_qposadr[model.joint(j).id]] = robot.gripper_open_q
    mujoco.mj_kinematics(model, data)
    site = model.site(robot.ee_site).id
    R_ee, p_ee = data.site_xmat[site].reshape(3, 3), data.site_xpos[site]
    for j in robot.gripper_joints:
        body = spec.joint(j).parent
        b = model.body(body.name).id
        R_b, p_b = data.xmat[b].reshape(3, 3), data.xpos[b]
        centre, half = boxes[0 if (R_ee.T @ (p_b - p_ee))[1] > 0 else 1]  # the +y finger first
        pad = body.add_geom()
        pad.name = f"sr_mjx:pad:{body.name}"
        pad.type = mujoco.mjtGeom.mjGEOM_BOX
        pad.size = np.asarray(half, dtype=np.float64)
        pad.pos = R_b.T @ (p_ee + R_ee @ centre - p_b)
        pad.quat = quat_wxyz_from_matrix(R_b.T @ R_ee)
        pad.rgba = np.array([0.3, 0.3, 0.3, 1.0])
        mjcf.set_robot_collision(pad)

"""Robot specifications for Fetch and Franka Panda, built from the MJCF shipped by the
``gymnasium-robotics`` package (loaded from the installed package, never copied).

Adaptations made in code (MjSpec): fixed base at ``base_pos`` (Fetch's mocap weld and base slide
joints removed), position actuators for every joint, gravity compensation on the arm, and an
end-effector site ``sr_mjx:ee`` midway between the fingers' inner faces (for the Fetch at
the middle of its pads along the approach, for the Panda 12 mm ahead of the finger roots, 42 mm
behind the fingertips: ``gripper.GripperSpec.finger_offset``), with

    x = approach direction (out of the palm), y = closing direction of the fingers,
    z = x cross y.

World frame = robot base frame on the floor, x forward, z up (Fetch stands at the origin facing
+x, as in SceneReplica). All lengths in metres, angles in radians.
"""
from __future__ import annotations

import importlib.util
import os
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Callable

import mujoco
import numpy as np

from ..common.errors import UnknownRobotError
from ..common.poses import quat_wxyz_from_matrix
from . import hand, mjcf

EE_SITE = "sr_mjx:ee"
TIMESTEP = 0.002  # s: the worlds' physics step (``world.compose``)


@lru_cache(maxsize=1)
def gym_assets_dir() -> str:
    """``gymnasium_robotics/envs/assets`` of the installed package (found without importing it)."""
    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or spec.origin is None:
        raise UnknownRobotError("gymnasium-robotics is not installed; `pip install gymnasium-robotics==1.4.2`")
    return os.path.join(os.path.dirname(spec.origin), "envs", "assets")


@dataclass(frozen=True)
class DropoffBin:
    """An open box on the floor beside the robot where picked objects are dropped (world frame,
    metres): its centre, outer size along x and y, wall height; the gripper opens ``release_height``
    above the table top over its centre."""

    centre_x: float
    centre_y: float
    size_x: float = 0.30
    size_y: float = 0.30
    wall_height: float = 0.35
    release_height: float = 0.20

    def contains(self, xyz) -> bool:
        """Whether a point (an object's centre, at rest) lies inside the bin."""
        x, y, z = (float(v) for v in xyz)
        return abs(x - self.centre_x) <= self.size_x / 2 and abs(y - self.centre_y) <= self.size_y / 2 and z <= self.wall_height


@dataclass(frozen=True)
class RobotSpec:
    """Everything sr_mjx needs to know about one robot arm.

    ``fixed_joints`` are held at their value by stiff position actuators and treated as constants
    by kinematics and planning (Fetch's torso and head). ``gripper_joints`` are the two finger
    slide joints; the opening between the fingers is ``gripper_opening_per_q * (q1 + q2)``.
    """

    name: str
    arm_joints: tuple[str, ...]
    fixed_joints: dict[str, float]
    gripper_joints: tuple[str, str]
    gripper_open_q: float  # per finger joint, metres
    gripper_closed_q: float
    gripper_max_opening: float  # metres between the fingers
    home: tuple[float, ...]  # arm joint values, ready above the table
    stow: tuple[float, ...]  # arm joint values, tucked away from the table
    base_pos: tuple[float, float, float]
    arm_kp: float
    hand_bodies: tuple[str, ...]  # bodies of the hand: they touch objects in MJX worlds too
    build: Callable[["RobotSpec"], mujoco.MjSpec] = field(repr=False, compare=False)
    head_camera: str | None = None
    unlimited_range: float = np.pi  # range used for joints without limits in the MJCF
    dropoff: DropoffBin | None = None
    # (eye, target) of a fixed camera for robots without a head camera: world frame, m
    external_camera: tuple | None = None

    @property
    def ee_site(self) -> str:
        return EE_SITE

    def spec(self) -> mujoco.MjSpec:
        """A fresh MjSpec of the robot alone, mounted at ``base_pos``, with actuators."""
        return self.build(self)

    def joint_limits(self, model: mujoco.MjModel | None = None) -> np.ndarray:
        """(n_arm, 2) lower/upper limits of the arm joints (radians)."""
        model = model if model is not None else robot_model(self.name)
        out = np.empty((len(self.arm_joints), 2))
        for i, name in enumerate(self.arm_joints):
            j = model.joint(name)
            out[i] = j.range if model.jnt_limited[j.id] else (-self.unlimited_range, self.unlimited_range)
        return out


def _servos_only(spec: mujoco.MjSpec, robot: RobotSpec) -> None:
    """Remove joint springs from the arm: the position servos alone hold it. The gym Fetch's
    ``forearm_roll_joint`` carries a 10 Nm/rad spring to 0 rad, which held that joint 10 q / kp
    off its servo target (4.6 mrad at home, 6.8 mrad at a grasp with q = 1.36 rad) and put the
    gripper ~2 mm off every planned grasp (``tests/assets/test_robots.py`` holds a posture to 0.1 mrad)."""
    for name in robot.arm_joints:
        j = spec.joint(name)
        j.stiffness = np.zeros(3)
        j.springref = 0.0


_VELOCITY_GAINS: dict[tuple, np.ndarray] = {}  # (robot name, kp, home) -> kv per arm joint


def _arm_velocity_feedforward(spec: mujoco.MjSpec, robot: RobotSpec) -> None:
    """A velocity actuator per arm joint, ``kv (v_ref - qdot)``, beside its position servo: with the
    reference velocity as its control the pair is a PD servo with velocity feed-forward (no lag
    on a timed trajectory); with 0 it is plain damping. ``kv`` damps each joint critically for
    its own inertia at home (``2 sqrt(kp M_ii)``), computed once per robot (every world built
    with the robot calls this)."""
    key = (robot.name, robot.arm_kp, robot.home)
    if key not in _VELOCITY_GAINS:
        model = spec.compile()
        data = mujoco.MjData(model)
        for name, value in zip(robot.arm_joints, robot.home):
            data.qpos[model.jnt_qposadr[model.joint(name).id]] = value
        mujoco.mj_forward(model, data)
        M = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, M)
        dofs = [model.jnt_dofadr[model.joint(name).id] for name in robot.arm_joints]
        _VELOCITY_GAINS[key] = 2.0 * np.sqrt(robot.arm_kp * M[dofs, dofs])
    for name, kv in zip(robot.arm_joints, _VELOCITY_GAINS[key]):
        act = spec.add_actuator()
        act.name = f"act:{name}:velocity"
        act.target = name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_velocity(kv=float(kv))
        act.ctrlrange = np.array([-5.0, 5.0])
        act.ctrllimited = 1


def _add_ee_site(body, pos, rot_columns) -> None:
    site = body.add_site()
    site.name = EE_SITE
    site.pos = np.asarray(pos, dtype=np.float64)
    site.quat = quat_wxyz_from_matrix(np.asarray(rot_columns, dtype=np.float64).T.T)
    site.size = np.array([0.01, 0.01, 0.01])
    site.rgba = np.array([1.0, 0.0, 0.0, 0.0])


def _mark_robot_geoms(spec: mujoco.MjSpec) -> None:
    for g in spec.geoms:
        if g.contype or g.conaffinity:
            mjcf.set_robot_collision(g)
        else:
            mjcf.set_visual_only(g)


def _joint_range(spec: mujoco.MjSpec, name: str, fallback: float) -> tuple[float, float]:
    j = spec.joint(name)
    if j.limited == mujoco.mjtLimited.mjLIMITED_FALSE:
        return (-fallback, fallback)
    return tuple(j.range)


def _build_fetch(robot: RobotSpec) -> mujoco.MjSpec:
    root = gym_assets_dir()
    fetch = os.path.join(root, "fetch")
    xml = f"""<mujoco><compiler angle="radian" meshdir="{root}/stls/fetch" texturedir="{root}/textures"/>
    <include file="{fetch}/shared.xml"/><worldbody><include file="{fetch}/robot.xml"/></worldbody></mujoco>"""
    spec = mujoco.MjSpec.from_string(xml)
    spec.modelname = "fetch"
    spec.delete(spec.body("robot0:mocap"))
    for eq in list(spec.equalities):
        spec.delete(eq)
    for name in ("robot0:slide0", "robot0:slide1", "robot0:slide2"):
        spec.delete(spec.joint(name))
    spec.delete(spec.body("robot0:external_camera_body_0"))
    base = spec.body("robot0:base_link")
    base.pos = np.asarray(robot.base_pos, dtype=np.float64)
    # Fingers: the gym model's 4 kg fingers with armature 100 and damping 1000 are tuned for its
    # mocap tasks; a real Fetch finger weighs ~0.1 kg (the drive: ``hand.finger_drive``).
    for side in ("r", "l"):
        finger = spec.body(f"robot0:{side}_gripper_finger_link")
        finger.mass = 0.1
        finger.inertia = np.array([1e-4, 1e-4, 1e-4])
    for b in spec.bodies:
        if b.name and b.name != "world":
            b.gravcomp = 1.0
    _mark_robot_geoms(spec)
    _servos_only(spec, robot)
    _add_ee_site(spec.body("robot0:gripper_link"), [0.0, 0.0, 0.0], np.eye(3))
    for name, value in robot.fixed_joints.items():
        mjcf.add_position_actuator(spec, name, kp=1e5 if "torso" in name else 500.0, ctrlrange=_joint_range(spec, name, np.pi), kv=0.0)
    for name in robot.arm_joints:
        mjcf.add_position_actuator(spec, name, kp=robot.arm_kp, ctrlrange=_joint_range(spec, name, robot.unlimited_range))
    hand.finger_drive(spec, robot, TIMESTEP)
    _arm_velocity_feedforward(spec, robot)
    return spec


def _build_panda(robot: RobotSpec) -> mujoco.MjSpec:
    fr = os.path.join(gym_assets_dir(), "kitchen_franka")
    xml = f"""<mujoco><include file="{fr}/franka_assets/assets.xml"/>
    <worldbody><include file="{fr}/franka_assets/chain.xml"/></worldbody></mujoco>"""
    spec = mujoco.MjSpec.from_string(xml)
    spec.modelname = "panda"
    # Mesh files in the include are resolved against its folder, not its meshdir: point them there.
    assets = os.path.join(fr, "franka_assets")
    for mesh in spec.meshes:
        mesh.file = os.path.join(assets, "meshes", os.path.relpath(mesh.file, assets))
    spec.meshdir = ""
    base = spec.body("panda0_link0")
    base.pos = np.asarray(robot.base_pos, dtype=np.float64)
    for b in spec.bodies:
        if b.name and b.name != "world":
            b.gravcomp = 1.0
    _mark_robot_geoms(spec)
    _servos_only(spec, robot)
    # TCP 0.1034 m beyond the flange (flange at link7 z = 0.107): approach = link7 z; the fingers
    # slide along their body y, which is link7's y turned by -45 degrees about z.
    c, s = np.cos(-np.pi / 4), np.sin(-np.pi / 4)
    closing = np.array([-s, c, 0.0])
    approach = np.array([0.0, 0.0, 1.0])
    rot = np.stack([approach, closing, np.cross(approach, closing)], axis=1)
    _add_ee_site(spec.body("panda0_link7"), [0.0, 0.0, 0.2104], rot)
    hand.flat_finger_pads(spec, robot)
    for name in robot.arm_joints:
        mjcf.add_position_actuator(spec, name, kp=robot.arm_kp, ctrlrange=_joint_range(spec, name, robot.unlimited_range))
    hand.finger_drive(spec, robot, TIMESTEP)
    _arm_velocity_feedforward(spec, robot)
    return spec


FETCH = RobotSpec(
    name="fetch",
    arm_joints=tuple(
        f"robot0:{j}_joint"
        for j in ("shoulder_pan", "shoulder_lift", "upperarm_roll", "elbow_flex", "forearm_roll", "wrist_flex", "wrist_roll")
    ),
    # SceneReplica's real runs raise the torso to 0.4 m, past this joint's upper limit of 0.386 m (the
    # real Fetch's too): it stands at the limit. The head looks at (0.45, 0, table top 0.75) as there.
    fixed_joints={"robot0:torso_lift_joint": 0.3861, "robot0:head_pan_joint": -0.0414, "robot0:head_tilt_joint": 1.1925},
    gripper_joints=("robot0:r_gripper_finger_joint", "robot0:l_gripper_finger_joint"),
    gripper_open_q=0.05,
    gripper_closed_q=0.0,
    gripper_max_opening=0.10,
    # Both clear of the robot itself and the table by >= 31 mm (15-19 mm for shoulder_lift / torso,
    # as close in every posture): home has the gripper 0.35 m above the top over its near edge at
    # (0.45, -0.1), pointing down, above the tallest object; stow hangs the arm beside the torso,
    # out of the head camera's view. (Fetch's usual tuck puts shoulder_lift 25 mm into the raised
    # torso of this model; with the head tilted to the table, no upright-roll home clears it.)
    home=(0.549, -0.608, -1.842, 1.777, 0.918, 1.669, 0.225),
    stow=(-0.018, 1.469, -0.989, 1.612, 0.281, 1.294, -0.058),
    base_pos=(0.0, 0.0, 0.0),
    arm_kp=2000.0,
    hand_bodies=("robot0:wrist_roll_link", "robot0:gripper_link", "robot0:r_gripper_finger_link", "robot0:l_gripper_finger_link"),
    build=_build_fetch,
    head_camera="head_camera_rgb",
    dropoff=DropoffBin(0.20, -0.55),  # beside the robot, on its right, off the table (its near edge is at x = 0.4)
)


PANDA = RobotSpec(
    name="panda",
    arm_joints=tuple(f"robot:panda0_joint{i}" for i in range(1, 8)),
    fixed_joints={},
    gripper_joints=("robot:panda0_finger_joint1", "robot:panda0_finger_joint2"),
    gripper_open_q=0.04,
    gripper_closed_q=0.0,
    gripper_max_opening=0.08,
    home=(0.572, -0.735, -0.497, -2.604, -0.346, 0.343, -2.831),  # gripper 0.35 m above the top, pointing down
    stow=(0.0, -1.2, 0.0, -2.8, 0.0, 1.6, 0.785),
    # On a pedestal behind the table's near edge, its base at table-top height (supplement D.1).
    base_pos=(0.25, 0.0, 0.75),
    arm_kp=1000.0,
    hand_bodies=("panda0_link7", "panda0_leftfinger", "panda0_rightfinger"),
    build=_build_panda,
    dropoff=DropoffBin(0.25, -0.45),  # beside the pedestal, on its right, off the table
    # A fixed RGB-D camera across the table from the arm, 1.01 m above its top, looking at its
    # centre: the reference images of a lab with a table-mounted Panda (SceneReplica D.2). At
    # 640x480 and 60 deg horizontal field of view it holds the whole top and 25 cm above it with
    # a 40 px margin (measured), as it must: the Panda reaches cells across the table's full width (the
    # earlier pose, 1.55 m / 1.40 m, cut objects near the side edges in 2 of 20 scenes).
    external_camera=((2.12, 0.0, 1.76), (0.8, 0.0, 0.75)),
)


ROBOTS: dict[str, RobotSpec] = {r.name: r for r in (FETCH, PANDA)}


def get_robot(name: str) -> RobotSpec:
    try:
        return ROBOTS[str(name).lower()]
    except KeyError:
        raise UnknownRobotError(f"unknown robot {name!r}; expected one of: {', '.join(ROBOTS)}") from None


@lru_cache(maxsize=4)
def robot_model(name: str) -> mujoco.MjModel:
    """The compiled robot alone (cached): for limits, kinematics and link geometry."""
    return get_robot(name).spec().compile()


def default_qpos(robot: RobotSpec, model: mujoco.MjModel, arm_q=None) -> np.ndarray:
    """qpos of a model containing ``robot``: arm at ``arm_q`` (default home), fixed joints at
    their values, gripper open; other joints (objects) keep ``model.qpos0``."""
    q = model.qpos0.copy()
    arm_q = robot.home if arm_q is None else arm_q
    for name, value in zip(robot.arm_joints, arm_q):
        q[model.jnt_qposadr[model.joint(name).id]] = value
    for name, value in robot.fixed_joints.items():
        q[model.jnt_qposadr[model.joint(name).id]] = value
    for name in robot.gripper_joints:
        q[model.jnt_qposadr[model.joint(name).id]] = robot.gripper_open_q
    return q


def default_ctrl(robot: RobotSpec, model: mujoco.MjModel, arm_q=None, gripper_q=None) -> np.ndarray:
    """Actuator targets holding the arm at ``arm_q`` (default home) and the gripper at ``gripper_q``."""
    ctrl = np.zeros(model.nu)
    arm_q = robot.home if arm_q is None else arm_q
    gripper_q = robot.gripper_open_q if gripper_q is None else gripper_q
    targets = dict(zip(robot.arm_joints, arm_q))
    targets.update(robot.fixed_joints)
    targets.update({j: gripper_q for j in robot.gripper_joints})
    for name, value in targets.items():
        ctrl[model.actuator(f"act:{name}").id] = value
    return ctrl

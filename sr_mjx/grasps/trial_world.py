"""The grasp-trial world: a floating gripper, one object resting in a stable pose and the table top,
compiled once per (gripper, object, stable pose, geometry) and shared by every grasp.

The gripper hangs on three world-axis slides and a z-y-x hinge chain; every hand joint is servoed
by a PD with velocity feed-forward (a position actuator plus a velocity actuator on the reference
velocity, critically damped for the mass it carries), so the hand tracks the commanded path within
millimetres. Each finger is a force-limited position actuator whose reference (the trials'
control, ``assets.gripper.finger_reference``) closes at the gripper's finger speed and runs past
the closed stop, so it squeezes with ``TrialPhysics.force_scale`` of the gripper's rated force
(Fetch: half of 60 N). Fingers carry a drive armature and stiff
contact and limit time constants: MuJoCo's soft constraints are mass-scaled, and a bare 50 g finger
pushed by 60 N sinks centimetres into its stop or the object. Metres, kilograms, seconds.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..assets import mjcf
from ..assets.gripper import FINGER_KP, FINGER_KV, GRIP_FORCE_SHARE, PAD_CONDIM, GripperSpec
from ..assets.hand import set_finger_joint, set_pad_contact, set_palm_contact
from ..assets.objects import ObjectModel
from ..common.errors import SrMjxError
from ..world.compose import resting_pose
from ..world.table import TableSpec

OBJECT_XY = (0.0, 0.0)


TIMESTEP = 0.002


CHAIN_MASS, HAND_MASS = 0.1, 0.5  # kg: the five massless-in-spirit joint bodies, the hand


KP_LIN, KP_ROT = 2000.0, 300.0  # N/m, Nm/rad


TRIAL_TABLE = TableSpec(centre_x=0.0, centre_y=0.0, size_x=0.8, size_y=0.8)


@dataclass(frozen=True)
class TrialPhysics:
    """Contact and actuation settings of the trial world (chosen by the study in the README):
    the friction cone, MuJoCo's ``impratio``, the finger pads' contact dimension and time constant
    (s) and the share of the gripper's force the fingers squeeze with."""

    cone: str = "pyramidal"  # or "elliptic"
    impratio: float = 10.0  # frictional constraints 10x stiffer than normal ones: less creep and slip
    pad_condim: int = PAD_CONDIM  # torsional and rolling friction at the pads: a held cylinder does not spin out
    pad_timeconst: float = 2 * TIMESTEP
    force_scale: float = GRIP_FORCE_SHARE  # half the rated force: 60 N ejected 8-10 % of light objects (study in the README)

    def key(self) -> tuple:
        return (self.cone, self.impratio, self.pad_condim, self.pad_timeconst, self.force_scale)


@dataclass
class TrialWorld:
    model: mujoco.MjModel
    gripper: GripperSpec
    object_model: ObjectModel
    stable_pose: int
    object_pose: tuple  # [x y z qx qy qz qw] of the object at rest (settled; the grasps' reference)
    hand_qadr: np.ndarray  # qpos addresses of x, y, z, yaw, pitch, roll
    finger_qadr: np.ndarray
    object_qadr: int  # start of the object's free joint (7)
    finger_geoms: np.ndarray
    gripper_geoms: np.ndarray
    object_geoms: np.ndarray
    table_geom: int

    @property
    def table_z(self) -> float:
        """Height of the table top (m, world z)."""
        return float(self.model.geom_pos[self.table_geom][2] + self.model.geom_size[self.table_geom][2])


def build_trial_world(gripper: GripperSpec, obj: ObjectModel, stable_pose: int = 0, geometry: str = "parts", table: TableSpec = TRIAL_TABLE,
                      physics: TrialPhysics = TrialPhysics()) -> TrialWorld:
    """Compile the gripper + object + table model. ``geometry="parts"`` keeps the object's convex
    decomposition (native default); ``"hull"`` uses one 32-vertex hull (a cheap form for quick MJX
    experiments). Both backends run on whichever model is given, so outcomes compare on the same
    model; the scores use ``"parts"`` on both."""
    if geometry not in ("parts", "hull"):
        raise SrMjxError(f"trial geometry must be 'parts' or 'hull', got {geometry!r}")
    spec = mujoco.MjSpec()
    spec.modelname = f"trial_{gripper.name}_{obj.object_id}"
    spec.option.timestep = TIMESTEP
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC if physics.cone == "elliptic" else mujoco.mjtCone.mjCONE_PYRAMIDAL
    spec.option.impratio = physics.impratio
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST  # stiff, damped actuators
    top = spec.worldbody.add_geom()
    top.name = "table:top"
    top.type = mujoco.mjtGeom.mjGEOM_BOX
    top.size = np.array([table.size_x / 2, table.size_y / 2, table.thickness / 2])
    top.pos = np.array([table.centre_x, table.centre_y, table.height - table.thickness / 2])
    top.friction = np.array(mjcf.OBJECT_FRICTION)
    mjcf.set_static_collision(top)
    # 2 mm above contact: MJX (float32) kicks a convex mesh that starts exactly touching the box
    pose = resting_pose(obj, stable_pose, OBJECT_XY[0], OBJECT_XY[1], 0.0, table, lift=0.002)
    parts = [obj.hull(32)] if geometry == "hull" else list(obj.collision_parts)
    q = pose[3:]
    mjcf.add_object_body(spec, "object", parts, obj.mass, pose[:3], [q[3], q[0], q[1], q[2]])
    # floating gripper: slides x y z (world axes), then hinges z, y, x
    body = spec.worldbody
    for name, kind, axis in (("x", "slide", (1, 0, 0)), ("y", "slide", (0, 1, 0)), ("z", "slide", (0, 0, 1)),
                             ("yaw", "hinge", (0, 0, 1)), ("pitch", "hinge", (0, 1, 0)), ("roll", "hinge", (1, 0, 0))):
        body = body.add_body()
        body.name = f"gripper:{name}"
        body.mass = HAND_MASS if name == "roll" else CHAIN_MASS  # the hand carries the gripper's mass
        body.inertia = np.array([2e-3, 2e-3, 2e-3]) if name == "roll" else np.array([2e-4, 2e-4, 2e-4])
        body.gravcomp = 1.0
        j = body.add_joint()
        j.name = f"gripper:{name}"
        j.type = mujoco.mjtJoint.mjJNT_SLIDE if kind == "slide" else mujoco.mjtJoint.mjJNT_HINGE
        j.axis = np.array(axis, dtype=float)
        j.armature = 0.01
        j.damping = np.array([0.0, 0.0, 0.0])
    hand = body
    for i, (centre, half) in enumerate(gripper.boxes(0.0)[2:]):  # palm
        g = hand.add_geom()
        g.name = "gripper:palm"
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.pos, g.size = centre, half
        set_palm_contact(g)
        g.mass = 0.0
        mjcf.set_robot_collision(g)
    for side, sgn in (("left", 1.0), ("right", -1.0)):
        f = hand.add_body()
        f.name = f"gripper:{side}"
        f.mass = gripper.finger_mass
        f.inertia = np.array([1e-5, 1e-5, 1e-5])
        f.gravcomp = 1.0
        j = f.add_joint()
        j.name = f"gripper:{side}"
        j.type = mujoco.mjtJoint.mjJNT_SLIDE
        j.axis = np.array([0.0, sgn, 0.0])
        j.range = np.array([0.0, gripper.max_opening / 2])
        j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        set_finger_joint(j, TIMESTEP)  # armature and stiff limit: a light finger would sink into its stop
        g = f.add_geom()
        g.name = f"gripper:{side}_pad"
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.pos = np.array([gripper.finger_offset, sgn * gripper.finger_thickness / 2, 0.0])
        g.size = np.array([gripper.finger_length / 2, gripper.finger_thickness / 2, gripper.finger_height / 2])
        set_pad_contact(g, physics.pad_timeconst, physics.pad_condim)
        g.mass = 0.0
        mjcf.set_robot_collision(g)
    # hand servo: PD with velocity feed-forward (position actuator kp, velocity actuator kv on the
    # reference velocity), critically damped for the mass (inertia) each joint carries
    carried = {"x": 5, "y": 4, "z": 3, "yaw": 2, "pitch": 1, "roll": 0}  # chain bodies below the joint
    kv = {}
    for name in ("x", "y", "z", "yaw", "pitch", "roll"):
        a = spec.add_actuator()
        a.name = f"act:{name}"
        a.target = f"gripper:{name}"
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        kp = KP_LIN if name in "xyz" else KP_ROT
        inertia = (carried[name] * CHAIN_MASS + HAND_MASS + 2 * gripper.finger_mass) if name in "xyz" else (carried[name] * 2e-4 + 0.01)
        kv[name] = 2 * np.sqrt(kp * inertia)
        a.set_to_position(kp=kp, kv=0.0)
    for side in ("left", "right"):
        a = spec.add_actuator()
        a.name = f"act:{side}"
        a.target = f"gripper:{side}"
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_position(kp=FINGER_KP, kv=FINGER_KV)
        a.forcerange = physics.force_scale * np.array([-gripper.finger_force, gripper.finger_force])
        a.forcelimited = 1
    for name in ("x", "y", "z", "yaw", "pitch", "roll"):
        a = spec.add_actuator()
        a.name = f"act:{name}_velocity"
        a.target = f"gripper:{name}"
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_velocity(kv=kv[name])
    model = spec.compile()
    jadr = lambda n: int(model.jnt_qposadr[model.joint(n).id])  # noqa: E731
    gb = {model.body(f"gripper:{s}").id for s in ("left", "right", "roll")}
    finger_bodies = {model.body("gripper:left").id, model.body("gripper:right").id}
    obj_body = model.body("object").id
    hand_qadr = np.array([jadr(f"gripper:{n}") for n in ("x", "y", "z", "yaw", "pitch", "roll")])
    finger_qadr = np.array([jadr("gripper:left"), jadr("gripper:right")])
    rest = settled_object_pose(model, hand_qadr, finger_qadr, jadr("object:free"), gripper.max_opening / 2, table.top_z)
    return TrialWorld(
        model, gripper, obj, stable_pose, rest,
        hand_qadr,
        finger_qadr,
        jadr("object:free"),
        np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] in finger_bodies]),
        np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] in gb]),
        np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] == obj_body]),
        model.geom("table:top").id,
    )


SETTLE_S = 0.3  # s: the object, dropped from 2 mm above contact, at rest well within this


def settled_object_pose(model: mujoco.MjModel, hand_qadr, finger_qadr, object_qadr: int, opened: float, top_z: float) -> tuple:
    """``[x y z qx qy qz qw]`` (world) of the object after ``SETTLE_S`` of native physics from the
    model's initial state (2 mm above contact) with the open gripper held 1 m above the table: the
    pose the object truly rests in, to which every trial's grasp is referenced, as the benchmark's
    scenes reference grasps to their settled poses. (Grasp protocols 1-5 referenced the pose 2 mm
    above contact, so every trial grasped 2 mm higher on the object than its grasp said.)"""
    d = mujoco.MjData(model)
    d.qpos[:] = model.qpos0
    d.qpos[hand_qadr[2]] = top_z + 1.0
    d.qpos[finger_qadr] = opened
    d.ctrl[:] = 0.0
    for name, adr in zip(("x", "y", "z", "yaw", "pitch", "roll"), hand_qadr):
        d.ctrl[model.actuator(f"act:{name}").id] = d.qpos[adr]
    for side in ("left", "right"):
        d.ctrl[model.actuator(f"act:{side}").id] = opened
    mujoco.mj_step(model, d, nstep=int(round(SETTLE_S / TIMESTEP)))
    q = d.qpos[object_qadr:object_qadr + 7]
    if not np.all(np.isfinite(q)):
        raise SrMjxError("the object did not settle in its trial world (non-finite state)")
    return (*q[:3].tolist(), float(q[4]), float(q[5]), float(q[6]), float(q[3]))


def zyx_euler(R: np.ndarray) -> np.ndarray:
    """Angles (yaw, pitch, roll) with R = Rz(yaw) Ry(pitch) Rx(roll), for (..., 3, 3)."""
    pitch = np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    lock = np.abs(np.cos(pitch)) < 1e-6
    yaw = np.where(lock, np.arctan2(-R[..., 0, 1], R[..., 1, 1]), yaw)
    roll = np.where(lock, 0.0, roll)
    return np.stack([yaw, pitch, roll], axis=-1)


def object_world_pose(tw: TrialWorld) -> np.ndarray:
    from ..common.poses import xyzquat_to_pose

    return xyzquat_to_pose(tw.object_pose)


_TRIAL_WORLDS: dict = {}


def trial_world(gripper: GripperSpec, obj: ObjectModel, stable_pose: int, geometry: str = "parts",
                physics: TrialPhysics = TrialPhysics()) -> TrialWorld:
    """``build_trial_world`` memoised per (gripper, object file, stable pose, geometry, physics)."""
    key = (gripper, obj.object_id, obj.source, obj.mesh_path, int(stable_pose), geometry, physics.key())
    if key not in _TRIAL_WORLDS:
        if len(_TRIAL_WORLDS) > 64:
            _TRIAL_WORLDS.clear()
        _TRIAL_WORLDS[key] = build_trial_world(gripper, obj, stable_pose, geometry, physics=physics)
    return _TRIAL_WORLDS[key]

"""Executing planned picks in physics with the whole robot, many at once.

Each scene gets one native world holding the robot, the table, the drop-off bin and *all* the
scene's objects (``ExecutionWorld``): an object already removed from the table is parked on the
floor behind the robot, so every pick of every episode of a scene runs on the same compiled model.
A pick's controls come from its planned stages (``pick_controls``): every arm joint's position
servo tracks the timed trajectory sampled at the physics step and its velocity actuator gets the
reference velocity, scaled to cover the joint's own damping (a PD servo with feed-forward); the fingers are commanded open, or past the
closed stop while the plan holds them closed, so they squeeze with the robot's grip force
(``assets.gripper``). No teleporting and no welds: the object rises only if friction holds it.

``execute`` runs a batch of picks with ``mujoco.rollout`` (``"native"``, the CPU default; one call
per scene model, scenes spread over threads) or with ``jit(vmap(mjx.step))`` (``"mjx"``, the path
for a GPU: each scene's *MJX twin*, the same scene composed with capsule links and one convex
hull per object, ``ExecutionWorld.mjx_twin``; same joints, actuators and controls) and returns,
per pick, the state at the end of every stage plus the contact facts the judge needs and the
pick's measured diagnostics (tracking at the grasp, the grip at the close, slip in the lift:
``diagnostics``). Both backends are judged on the native world's geometry (the twin's states have
the native world's layout). World frame, metres, seconds.
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from ..assets.gripper import SQUEEZE_TARGET, finger_reference, get_gripper
from ..assets.robots import default_ctrl, default_qpos
from ..common.errors import SrMjxError
from ..common.mjx_settings import EXECUTION as MJX_SOLVER
from ..world.compose import World, resting_pose
from ..world.table import TableSpec
from .diagnostics import ExecutionDiagnostics, finger_target_contacts, measure

if TYPE_CHECKING:
    from ..plan.description import WorldDescription

BACKENDS = ("native", "mjx")
TIMESTEP = 0.002  # s
IMPRATIO = 10.0  # as the grasp-trial world (``grasps.trial_world.TrialPhysics``)
SETTLE = 0.5  # s held at home after the last stage, so a released object comes to rest
PARK_X, PARK_SPACING = -1.2, 0.45  # m: where removed objects wait on the floor, behind the robot
FLOOR = TableSpec(height=0.001, thickness=0.0005)  # the floor as a "table" for resting poses (a top thinner than its height)


def _compose(desc, variant: str, grip_force_scale: float) -> World:
    """The execution world of ``desc`` (a ``WorldDescription``) in ``variant``: the grasp-trial
    world's impratio and integrator, the fingers' force limit scaled by ``grip_force_scale``. The
    MJX twin keeps each object's convex parts and gives the hand its links' bounding boxes
    (``compose_world``'s ``mjx_object_geometry`` and ``mjx_hand``): with one hull per object and a
    capsule palm, native MuJoCo on the twin matched 3 of 5 lifts of protocol 5's first default scene;
    with parts and boxes 25 of 25 picks of protocol 6's first five, to the same rise (README, "MJX
    execution")."""
    extra = {"mjx_hand": "boxes", "mjx_object_geometry": "parts"} if variant == "mjx" else {}
    world = desc.build(variant, impratio=IMPRATIO, integrator="implicitfast", **extra)
    for j in world.robot.gripper_joints:
        world.model.actuator_forcerange[world.model.actuator(f"act:{j}").id] *= float(grip_force_scale)
    return world


@dataclass
class ExecutionWorld:
    """A scene's execution world: ``world`` and the qpos slice of each object by id."""

    world: World
    slices: dict[str, slice]
    models: dict  # object id -> ObjectModel
    description: "WorldDescription | None" = None  # what it was built from (for the MJX twin)
    grip_force_scale: float = 1.0
    _twin: World | None = field(default=None, repr=False)

    @classmethod
    def build(cls, robot: str, table: dict, objects: list[tuple[str, str, tuple]], ycb_root=None,
              grip_force_scale: float = 1.0) -> "ExecutionWorld":
        """``objects``: (object id, source, pose) of every object of the scene; ``grip_force_scale``
        scales the fingers' force limit (tests and sensitivity studies)."""
        from ..assets.objects import load_object
        from ..plan.description import WorldDescription

        desc = WorldDescription(robot, table, list(objects), ycb_root)
        world = _compose(desc, "native", grip_force_scale)
        models = {oid: load_object(oid, source, ycb_root) for oid, source, _ in objects}  # the geometry cache's
        return cls(world, dict(zip(world.object_bodies, world.object_qpos_slices())), models, desc, float(grip_force_scale))

    def mjx_twin(self) -> World:
        """The scene composed for MJX (capsule arm links, the hand's bounding boxes, the objects'
        convex parts, no visuals), built
        once: the same joints, actuators, physics options and finger force, so this world's
        states and controls run on it unchanged (checked)."""
        if self._twin is None:
            if self.description is None:
                raise SrMjxError("this execution world was not built by ExecutionWorld.build; it has no MJX twin")
            twin = _compose(self.description, "mjx", self.grip_force_scale)
            a, b = self.world.model, twin.model
            same = (a.nq, a.nv, a.nu, a.na) == (b.nq, b.nv, b.nu, b.na) and all(
                a.joint(i).name == b.joint(i).name for i in range(a.njnt)) and all(a.actuator(i).name == b.actuator(i).name for i in range(a.nu))
            if not same or mujoco.mj_stateSize(a, _FULL) != mujoco.mj_stateSize(b, _FULL):
                raise SrMjxError("the MJX twin's joints or actuators differ from the native execution world's")
            self._twin = twin
        return self._twin

    def park_pose(self, object_id: str) -> tuple[float, ...]:
        """Where ``object_id`` rests while off the table: on the floor behind the robot."""
        k = list(self.slices).index(object_id)
        return resting_pose(self.models[object_id], 0, PARK_X, (k - 2) * PARK_SPACING, 0.0, FLOOR, lift=0.002)

    def initial_qpos(self, poses: dict, removed=()) -> np.ndarray:
        """qpos: robot at home, gripper open, objects at ``poses`` (id -> [x y z qx qy qz qw]),
        the ``removed`` ones parked."""
        q = default_qpos(self.world.robot, self.world.model)
        for oid, sl in self.slices.items():
            p = np.asarray(self.park_pose(oid) if oid in removed else poses[oid], float)
            q[sl] = [p[0], p[1], p[2], p[6], p[3], p[4], p[5]]
        return q

    def table_qpos(self, on_table: dict) -> np.ndarray:
        """``initial_qpos`` with the ``on_table`` objects (id -> pose) where they are and every
        other object of the scene parked."""
        return self.initial_qpos(on_table, removed=set(self.slices) - set(on_table))

    def object_pose(self, qpos: np.ndarray, object_id: str) -> np.ndarray:
        """``[x y z qx qy qz qw]`` of an object in a qpos vector."""
        v = np.asarray(qpos)[self.slices[object_id]]
        q = v[3:] / np.linalg.norm(v[3:])
        return np.array([v[0], v[1], v[2], q[1], q[2], q[3], q[0]])


def pick_controls(world: World, stages: dict, dt: float = TIMESTEP, settle: float = SETTLE) -> tuple[np.ndarray, dict]:
    """Open-loop actuator controls (T, nu) executing the planned ``stages`` (name -> Trajectory,
    in order), and ``marks``: stage name -> the step count at its end. Arm: position target and
    reference velocity of the trajectory linearly interpolated at every step; fingers: open, or,
    while the stage holds them closed, a reference that runs to ``SQUEEZE_TARGET`` at the
    gripper's finger speed (``assets.gripper.finger_reference``); fixed joints at their values; ``settle``
    s at the end holding the last configuration."""
    robot, model = world.robot, world.model
    base = default_ctrl(robot, model)
    pos_ids = np.array([model.actuator(f"act:{j}").id for j in robot.arm_joints])
    vel_ids = np.array([model.actuator(f"act:{j}:velocity").id for j in robot.arm_joints])
    finger_ids = np.array([model.actuator(f"act:{j}").id for j in robot.gripper_joints])
    speed = get_gripper(robot.name).finger_speed
    # the velocity command also carries the joint's own viscous damping b: kv (v' - qd) = kv (v - qd) + b v
    dofs = np.array([model.jnt_dofadr[model.joint(j).id] for j in robot.arm_joints])
    ff = 1.0 + model.dof_damping[dofs] / model.actuator_gainprm[vel_ids, 0]
    blocks, marks, steps = [], {}, 0
    last_q, last_g = np.asarray(robot.home, float), robot.gripper_open_q
    for name, traj in stages.items():
        n = max(1, int(round(traj.duration / dt)))
        t = np.arange(1, n + 1) * dt
        q = np.stack([np.interp(t, traj.times, traj.q[:, j]) for j in range(traj.q.shape[1])], axis=1)
        v = np.gradient(q, dt, axis=0) if n > 1 else np.zeros_like(q)
        closed = traj.gripper_q is not None and traj.gripper_q <= robot.gripper_closed_q + 1e-6
        # closing: the reference runs from where it is to past the stop at the finger speed
        g = finger_reference(last_g, SQUEEZE_TARGET, n, dt, speed) if closed else np.full(n, robot.gripper_open_q)
        u = np.repeat(base[None], n, axis=0)
        u[:, pos_ids], u[:, vel_ids], u[:, finger_ids] = q, v * ff, g[:, None]
        blocks.append(u)
        steps += n
        marks[name] = steps
        last_q, last_g = q[-1], float(g[-1])
    n = int(round(settle / dt))
    if n:
        u = np.repeat(base[None], n, axis=0)
        u[:, pos_ids], u[:, vel_ids], u[:, finger_ids] = last_q, 0.0, last_g
        blocks.append(u)
        steps += n
    marks["end"] = steps
    return np.concatenate(blocks) if blocks else base[None], marks


@dataclass
class PickRun:
    """One pick to execute: its scene's world, the initial qpos and the controls."""

    world: ExecutionWorld
    qpos0: np.ndarray
    ctrl: np.ndarray  # (T, nu)
    marks: dict
    target: str


@dataclass
class PickTrace:
    """What physics did: qpos at the end of each stage (``at``: mark name -> (nq,)), the final
    qpos, and at the end of the lift whether the target touches each finger and the finger
    opening (m); ``diagnostics`` as ``diagnostics.measure`` found them. ``error`` names a blow-up
    (non-finite state) instead."""

    at: dict = field(default_factory=dict)
    ee_at: dict = field(default_factory=dict)  # mark name -> (3,) ee site position
    touching_fingers: int = 0
    opening_after_lift: float | None = None
    diagnostics: ExecutionDiagnostics | None = None
    error: str | None = None

    @property
    def final(self) -> np.ndarray | None:
        """qpos at the end of the pick (after the settle)."""
        return self.at.get("end")


_FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS


def _group_inputs(runs: list[PickRun], model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """(B, nstate) initial states and (B, T, nu) controls of picks of one scene (controls padded
    with each pick's last to the longest)."""
    from ..world.sim import full_physics_states

    T = max(len(r.ctrl) for r in runs)
    ctrl = np.stack([np.concatenate([r.ctrl, np.repeat(r.ctrl[-1:], T - len(r.ctrl), axis=0)]) for r in runs])
    return full_physics_states(model, np.stack([r.qpos0 for r in runs])), ctrl


def _rollout_group(runs: list[PickRun], model: mujoco.MjModel | None = None) -> list[PickTrace]:
    """One single-threaded ``mujoco.rollout`` over picks of the same scene, on ``model`` (default:
    the scene's own world; the MJX twin's model for a native run of the twin, which has the same
    state layout)."""
    from ..world.sim import clocked_rollout

    model = runs[0].world.world.model if model is None else model
    state0, ctrl = _group_inputs(runs, model)
    states = clocked_rollout(model, mujoco.MjData(model), state0, ctrl)  # MuJoCo resets a blown-up row: made NaN
    return [_trace(r, states[i]) for i, r in enumerate(runs)]


def _rollout_group_mjx(runs: list[PickRun]) -> list[PickTrace]:
    """``_rollout_group`` on the scene's MJX twin (``world.sim.mjx_rollout_states``); the traces
    are judged on the native world, as native ones are."""
    from ..world.sim import mjx_rollout_states

    twin = runs[0].world.mjx_twin().model
    state0, ctrl = _group_inputs(runs, twin)
    states = mjx_rollout_states(twin, state0, ctrl, MJX_SOLVER)
    rows = np.stack([states[k] for k in range(ctrl.shape[1])], axis=1)  # (B, T, nstate)
    return [_trace(r, rows[i]) for i, r in enumerate(runs)]


def first_nonfinite_step(states: np.ndarray, n_steps: int) -> int | None:
    """The first of a pick's own ``n_steps`` rows of ``states`` (T, nstate) holding a NaN or an
    infinity, or None; rows after them (a group's padding to its longest pick) are not the pick's."""
    bad = ~np.all(np.isfinite(states[:n_steps]), axis=1)
    return int(np.argmax(bad)) if bad.any() else None


def _trace(run: PickRun, states: np.ndarray) -> PickTrace:
    model = run.world.world.model
    qpos = states[:, 1:1 + model.nq]
    step = first_nonfinite_step(states, len(run.ctrl))
    if step is not None:
        stage = next((k for k, v in run.marks.items() if step < v), "end")
        return PickTrace(error=f"non-finite state at step {step} (stage {stage})")
    out = PickTrace(at={k: qpos[v - 1].copy() for k, v in run.marks.items()})
    data = mujoco.MjData(model)
    site = model.site(run.world.world.robot.ee_site).id
    for k, q in out.at.items():
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        out.ee_at[k] = data.site_xpos[site].copy()
    after_lift = run.marks.get("lift")
    if after_lift is not None:
        out.touching_fingers, out.opening_after_lift = finger_contact(run.world, states[after_lift - 1], run.target, data)
    out.diagnostics = measure(run, states, data)
    return out


def finger_contact(ew: ExecutionWorld, state: np.ndarray, target: str, data: mujoco.MjData | None = None) -> tuple[int, float]:
    """(number of fingers, 0-2, in contact with ``target``; the finger opening in m) in a state
    (``data``: scratch MjData of the world's model, overwritten)."""
    world, model = ew.world, ew.world.model
    data = mujoco.MjData(model) if data is None else data
    mujoco.mj_setState(model, data, state, _FULL)
    mujoco.mj_forward(model, data)
    robot = world.robot
    touching, _ = finger_target_contacts(model, data, [model.joint(j).bodyid[0] for j in robot.gripper_joints], model.body(target).id)
    opening = sum(float(data.qpos[model.jnt_qposadr[model.joint(j).id]]) for j in robot.gripper_joints)
    return sum(touching), opening


def check_backend(backend: str) -> None:
    """Refuse an unknown execution backend (``BACKENDS``)."""
    if backend not in BACKENDS:
        raise SrMjxError(f"unknown execution backend {backend!r}; expected one of {', '.join(BACKENDS)}")


def execute(runs: list[PickRun], backend: str = "native", threads: int | None = None) -> list[PickTrace]:
    """Execute ``runs`` and return one ``PickTrace`` each, in order, one batched rollout per scene
    model. ``"native"``: ``mujoco.rollout``, calls spread over ``threads`` threads (default: all
    cores). ``"mjx"``: each scene's picks as one ``jit(vmap(mjx.step))`` batch on its MJX twin,
    scene after scene (one compile per scene model and batch size class)."""
    check_backend(backend)
    groups: dict[int, list[int]] = {}
    for i, r in enumerate(runs):
        groups.setdefault(id(r.world), []).append(i)
    out: list[PickTrace | None] = [None] * len(runs)
    jobs = list(groups.values())
    if backend == "mjx":
        results = [_rollout_group_mjx([runs[i] for i in ix]) for ix in jobs]
    else:
        with ThreadPoolExecutor(max_workers=max(1, threads or os.cpu_count() or 1)) as pool:
            results = list(pool.map(lambda ix: _rollout_group([runs[i] for i in ix]), jobs))
    for idx, traces in zip(jobs, results):
        for i, t in zip(idx, traces):
            out[i] = t
    return out

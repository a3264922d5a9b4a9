"""Batched grasp trials: a free gripper grasps an object resting on the table, lifts it 25 cm and
holds it; two backends (native MuJoCo rollout threads, MJX jit(vmap)) on the same model, control
and steps.

Trial world (one per object and stable pose, shared by all grasps): table top box, the object in
its stable pose at the world origin's XY (``OBJECT_XY``), and a floating gripper
(``gripper.GripperSpec`` boxes) on three world-axis slides and a z-y-x hinge chain. Every hand
joint is servoed by a PD with velocity feed-forward (a position actuator plus a velocity actuator
on the reference velocity, critically damped for the mass it carries), so the hand tracks the
commanded path within millimetres; each finger is a force-limited position servo whose reference
closes at the gripper's finger speed (``GripperSpec.finger_speed``, 0.05 m/s) and runs on past the
closed stop, so a finger meets the object gently and then squeezes with a set share of the
gripper's rated force (``TrialPhysics``: half, 30 N per Fetch finger; pyramidal cone, impratio 10,
condim-6 pads). Fingers carry a drive armature and stiff contact and limit time constants:
MuJoCo's soft constraints are mass-scaled, and a bare 50 g finger pushed by 60 N sinks
centimetres into its stop or the object. Grasp pose, pre-grasp and lift are all joint targets, so
one compiled model serves every grasp.

Timeline (2 ms steps; Fetch 1,180 in all, Panda 1,080): open at the pre-grasp pose ``PREGRASP_BACK``
m back along the approach -> approach in ``APPROACH_S`` (minimum-jerk) -> dwell ``DWELL_S`` ->
close (the gripper's full stroke at its finger speed, ``GripperSpec.stroke_time``, plus
``CLOSE_SETTLE_S`` for the squeeze to build; ``CLOSE_S`` overrides it) -> lift ``LIFT_M`` m in
``LIFT_S`` (minimum-jerk), judged there; ``make_trials(shake=True)`` adds ``SHAKE_S`` of shaking
+-2 cm along y at 2 Hz before the judge.

Protocol 8 (this one) judges a trial at the end of the lift, the moment the benchmark judges its
robot's lift (``bench.taxonomy.lifted``): protocols 1-7 judged 0.2 s later, after a hold, so a
grasp that loses the object within a few tenths of a second of the lift failed the trials while
the robot lifted it and lost it on the way to the drop-off (the YCB drill's grasp 18: the same
slide and turn in both worlds through the lift, lost 0.1 s after it in the trials, 0.4 s after
it on the robot; README, "one moment for the judge").
Protocol 7 judges a trial by the benchmark's lift rule (``common.lift_rule``):
protocols 1-6 asked for 80 % of the lift from the object's start, so a box that slid 5-6 cm down
between the fingers and stayed held failed the trials and passed the benchmark (README, "one
lift rule"). Protocol 6 references every grasp to the object at rest (``trial_world.settled_object_pose``):
protocols 1-5 referenced the pose the object starts in, 2 mm above contact, so every trial grasped
2 mm higher on the object than its grasp said, while the benchmark's robot grasps settled scenes
(README, "one contact model and the object at rest"). Protocol 5 lifts in 1.0 s, as the benchmark's robot does (its toppra-timed 25 cm lift
took a median 1.06 s over the calibration study's triples, peaking near 0.15 g): protocol 4's
0.35 s minimum-jerk lift peaked at 1.2 g on top of gravity, so an object held off its centre of
mass felt up to twice its weight and the trials dropped heavy objects that the robot lifts
(README, "finger speed"). Protocol 4 closes at the real gripper's speed. Protocol 3 stepped the
finger target and closed in 0.15 s: the fingers struck at 1-2 m/s, sank ~6 mm into the object
within two steps, MuJoCo pushed the hand out of the overlap and shallow grasps were lost, unless
the hand was still overshooting its approach when the fingers struck.

Outcomes (``OUTCOMES``): success (held through the lift by the benchmark's own rule,
``common.lift_rule.held_through_lift``: risen from rest >= half the lift, slid <= 5 cm in the hand
since the close, a finger touching at the end of the lift), slipped (touched when closed, not
held at the end of the lift), missed (no finger-object contact when
closed), table_collision (the open gripper at the commanded grasp pose reaches more than 1 mm
below the table top, a geometric test independent of the backend),
unstable (non-finite state or object speed > 5 m/s). Table-collision trials are decided
geometrically and not simulated.

Scores (``score_grasp_set``): every grasp in every stable pose of the object, ``n_perturb``
perception-perturbed trials each; the per-pose success rates, their stable-pose-probability
weighted mean (the chance the grasp works on the object dropped in a random stable pose) and
their maximum; plus one unperturbed trial per grasp and pose (``score_exact``), the prediction
for a perfect pose estimate. ``score_topdown``: the same for SceneReplica's PCA top-down grasp.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..assets.gripper import SQUEEZE_TARGET, GripperSpec, finger_reference, gripper_below_table
from ..assets.objects import ObjectModel
from ..common.errors import SrMjxError
from ..common.lift_rule import held_through_lift
from ..world.sim import full_physics_states, mjx_rollout_states, native_rollout_states, split_state
from .trial_world import TIMESTEP, TrialWorld, object_world_pose, trial_world, zyx_euler

OUTCOMES = ("success", "slipped", "missed", "table_collision", "unstable")


PROTOCOL = 8  # trial protocol version stored with scores; bump when the model, control or timeline changes


PREGRASP_BACK = 0.06


APPROACH_S, DWELL_S, LIFT_S = 0.12, 0.04, 1.0  # s; LIFT_S as the robot's lift (protocol 5; 0.35 s before)


SHAKE_S = 0.5  # s of shaking after the lift with make_trials(shake=True), one 2 Hz cycle per 0.5 s (protocols 1-7: a 0.2 s hold before every judge)


CLOSE_SETTLE_S = 0.2  # s after a full stroke: the squeeze builds up (0.12 s at kp * speed) and settles


CLOSE_S = None  # None: the gripper's stroke time + CLOSE_SETTLE_S; a number overrides it (studies)


LIFT_M = 0.25


FINGER_CLOSE_TARGET = SQUEEZE_TARGET  # m: kp * 6 cm > the force limit, so each finger squeezes with its full force


BACKENDS = ("native", "mjx")


DEFAULT_BACKEND = "native"


@dataclass
class TrialBatch:
    qpos0: np.ndarray  # (B, nq)
    ctrl: np.ndarray  # (B, T, nu)
    marks: dict  # step index of "approached", "closed", "end"
    grasp_world: np.ndarray  # (B, 4, 4) nominal grasp pose (world)
    table_hit: np.ndarray  # (B,) the open gripper at the commanded grasp pose reaches below the top


def close_duration(gripper: GripperSpec) -> float:
    """Seconds the trial's close lasts: ``CLOSE_S`` when set, else the gripper's full finger
    stroke at its finger speed plus ``CLOSE_SETTLE_S`` (Fetch 1.2 s, Panda 1.0 s)."""
    return float(CLOSE_S) if CLOSE_S is not None else gripper.stroke_time() + CLOSE_SETTLE_S


def min_jerk(n: int) -> np.ndarray:
    """(n,) minimum-jerk profile from 0 to 1 (zero velocity and acceleration at both ends)."""
    t = np.linspace(0.0, 1.0, n)
    return t**3 * (10 - 15 * t + 6 * t**2)


def make_trials(tw: TrialWorld, grasps_obj: np.ndarray, pos_noise: float = 0.0, yaw_noise: float = 0.0, n_perturb: int = 1,
                seed: int = 0, shake: bool = False) -> TrialBatch:
    """Trials for grasps (N, 4, 4, object frame) x ``n_perturb`` object-pose errors (perception:
    the object is displaced by N(0, pos_noise) m in x/y and N(0, yaw_noise) rad in yaw while the
    gripper executes the nominal grasp)."""
    m = tw.model
    grasps_obj = np.asarray(grasps_obj, float).reshape(-1, 4, 4)
    T_obj = object_world_pose(tw)
    G = np.einsum("ij,njk->nik", T_obj, grasps_obj)
    G = np.repeat(G, n_perturb, axis=0)
    B = len(G)
    rng = np.random.default_rng(seed)
    approach = G[:, :3, 0]
    pre = G[:, :3, 3] - PREGRASP_BACK * approach
    ang = zyx_euler(G[:, :3, :3])
    qpos0 = np.repeat(m.qpos0[None], B, 0)
    qpos0[:, tw.hand_qadr[:3]] = pre
    qpos0[:, tw.hand_qadr[3:]] = ang
    qpos0[:, tw.finger_qadr] = tw.gripper.max_opening / 2
    if n_perturb > 1 or pos_noise or yaw_noise:
        dxy = rng.normal(0, pos_noise, size=(B, 2)) if pos_noise else np.zeros((B, 2))
        dyaw = rng.normal(0, yaw_noise, size=B) if yaw_noise else np.zeros(B)
        a = tw.object_qadr
        qpos0[:, a : a + 2] += dxy
        w, v = qpos0[:, a + 3].copy(), qpos0[:, a + 4 : a + 7].copy()  # (w, xyz): rotate by dyaw about world z
        c, sz = np.cos(dyaw / 2), np.sin(dyaw / 2)
        qpos0[:, a + 3] = c * w - sz * v[:, 2]
        qpos0[:, a + 4] = c * v[:, 0] - sz * v[:, 1]
        qpos0[:, a + 5] = c * v[:, 1] + sz * v[:, 0]
        qpos0[:, a + 6] = c * v[:, 2] + sz * w
    close_s = close_duration(tw.gripper)
    n_app, n_dwell, n_close, n_lift, n_shake = (int(round(s / TIMESTEP)) for s in (APPROACH_S, DWELL_S, close_s, LIFT_S, SHAKE_S if shake else 0.0))
    n_rest = n_dwell + n_close + n_lift + n_shake
    T = n_app + n_rest
    ctrl = np.zeros((B, T, m.nu))
    t = np.concatenate([min_jerk(n_app), np.ones(n_rest)])
    lift = np.concatenate([np.zeros(n_app + n_dwell + n_close), min_jerk(n_lift), np.ones(n_shake)])
    pos = pre[:, None] + t[None, :, None] * (G[:, None, :3, 3] - pre[:, None])
    pos[:, :, 2] += LIFT_M * lift[None]
    if shake:
        tt = np.arange(n_shake) * TIMESTEP
        pos[:, -n_shake:, 1] += 0.02 * np.sin(2 * np.pi * 2.0 * tt)[None]
    ctrl[:, :, 0:3] = pos
    ctrl[:, :, 3:6] = ang[:, None]
    ctrl[:, :, 8:11] = np.gradient(pos, TIMESTEP, axis=1)  # reference velocity of the hand slides
    # closing target past the closed stop: the force limit, not the target, sets the grip force
    opened = tw.gripper.max_opening / 2
    fingers = np.concatenate([np.full(n_app + n_dwell, opened),
                              finger_reference(opened, FINGER_CLOSE_TARGET, n_close + n_lift + n_shake, TIMESTEP, tw.gripper.finger_speed)])
    ctrl[:, :, 6:8] = fingers[None, :, None]
    n_app += n_dwell  # "approached": the end of the dwell, when the fingers start to close
    marks = {"approached": n_app - 1, "closed": n_app + n_close - 1, "end": T - 1}
    return TrialBatch(qpos0, ctrl, marks, G, gripper_below_table(G, tw.gripper, tw.table_z))


def _contacts(m, d, geoms_a, geoms_b, min_depth: float = 0.0) -> bool:
    a, b = set(geoms_a.tolist()), set(geoms_b.tolist())
    for c in d.contact[: d.ncon]:
        if ((c.geom1 in a and c.geom2 in b) or (c.geom1 in b and c.geom2 in a)) and c.dist < -min_depth:
            return True
    return False


def classify(tw: TrialWorld, batch: TrialBatch, states: dict[str, tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """Outcome index (into OUTCOMES) per trial from qpos/qvel at the marks."""
    m = tw.model
    d = mujoco.MjData(m)
    a = tw.object_qadr
    va = int(m.jnt_dofadr[m.joint("object:free").id])  # object's linear velocity: qvel[va:va+3]
    out = np.zeros(len(batch.qpos0), np.int32)
    for i in range(len(out)):
        q_end, v_end = states["end"][0][i], states["end"][1][i]
        if not (np.all(np.isfinite(q_end)) and np.all(np.isfinite(v_end))) or np.linalg.norm(v_end[va : va + 3]) > 5.0:
            out[i] = OUTCOMES.index("unstable")
            continue
        if batch.table_hit[i]:
            out[i] = OUTCOMES.index("table_collision")
            continue
        d.qpos[:] = states["closed"][0][i]
        mujoco.mj_forward(m, d)
        if not _contacts(m, d, tw.finger_geoms, tw.object_geoms):
            out[i] = OUTCOMES.index("missed")
            continue
        q_closed = states["closed"][0][i]
        d.qpos[:] = q_end
        mujoco.mj_forward(m, d)
        rise = q_end[a + 2] - states["approached"][0][i][a + 2]  # from rest: the object settled before the close
        slip = abs(_to_hand(tw, q_end) - _to_hand(tw, q_closed))
        touching = int(_contacts(m, d, tw.finger_geoms, tw.object_geoms))
        out[i] = OUTCOMES.index("success") if held_through_lift(rise, LIFT_M, slip, touching) else OUTCOMES.index("slipped")
    return out


def _to_hand(tw: TrialWorld, qpos: np.ndarray) -> float:
    """m from the object's frame origin to the hand's grasp point (its slides' position: the
    commanded grasp frame's origin, where the robot's ee site goes), world frame."""
    a = tw.object_qadr
    return float(np.linalg.norm(qpos[a : a + 3] - qpos[tw.hand_qadr[:3]]))


def run_native(tw: TrialWorld, batch: TrialBatch, threads: int | None = None) -> dict:
    """mujoco.rollout over the batch; returns qpos/qvel at the marks."""
    m = tw.model
    states = native_rollout_states(m, full_physics_states(m, batch.qpos0), batch.ctrl, threads)
    return {k: split_state(m, states[:, s]) for k, s in batch.marks.items()}


def run_mjx(tw: TrialWorld, batch: TrialBatch, settings=None) -> dict:
    """jit(vmap(mjx.step)) over the batch (``world.sim.mjx_rollout_states``: padded to a power of
    two, one compiled step per 2 ms), at ``settings`` (a ``common.mjx_settings.MjxSettings``;
    default the grasp trials' measured ``GRASP_TRIALS``); qpos/qvel at the marks."""
    from ..common.mjx_settings import GRASP_TRIALS

    m = tw.model
    states = mjx_rollout_states(m, full_physics_states(m, batch.qpos0), batch.ctrl, settings or GRASP_TRIALS, keep=set(batch.marks.values()))
    return {name: split_state(m, states[step]) for name, step in batch.marks.items()}


def subset(batch: TrialBatch, rows: np.ndarray) -> TrialBatch:
    """The trials of ``batch`` at ``rows`` (indices or a boolean mask)."""
    return TrialBatch(batch.qpos0[rows], batch.ctrl[rows], batch.marks, batch.grasp_world[rows], batch.table_hit[rows])


def run_trials(tw: TrialWorld, batch: TrialBatch, backend: str = DEFAULT_BACKEND, threads: int | None = None,
               mjx_settings=None) -> np.ndarray:
    """Outcome indices (into ``OUTCOMES``) of every trial in ``batch`` on ``backend`` (MJX at
    ``mjx_settings``, default ``GRASP_TRIALS``).

    Trials whose commanded grasp drives the open gripper into the table (``batch.table_hit``) are
    ``table_collision`` without being simulated; the others are simulated and classified."""
    if backend not in BACKENDS:
        raise SrMjxError(f"unknown trial backend {backend!r}; expected one of {BACKENDS}")
    out = np.full(len(batch.qpos0), OUTCOMES.index("table_collision"), np.int32)
    free = np.flatnonzero(~batch.table_hit)
    if len(free):
        sub = subset(batch, free)
        states = run_native(tw, sub, threads) if backend == "native" else run_mjx(tw, sub, mjx_settings)
        out[free] = classify(tw, sub, states)
    return out


def score_grasp_set(grasp_set, obj: ObjectModel, gripper: GripperSpec, n_perturb: int = 10, pos_noise: float = 0.005,
                    yaw_noise: float = np.radians(3.0), stable_poses=None, backend: str = DEFAULT_BACKEND, seed: int = 0,
                    threads: int | None = None) -> np.ndarray:
    """Score every grasp of ``grasp_set`` by batched trials in each of ``stable_poses`` (default:
    all the object's kept stable poses), ``n_perturb`` perception-perturbed trials per grasp and pose
    (object shifted by N(0, ``pos_noise``) m in x/y, turned by N(0, ``yaw_noise``) rad).

    Stored in ``grasp_set.scores`` (one value per grasp): ``success_rate_pose<k>`` per stable pose
    k, ``success_rate`` = their mean weighted by the stable-pose probabilities (renormalised over
    the scored poses), ``success_rate_best_pose`` = their maximum (how good the grasp is where it
    applies), ``n_<outcome>`` counts over all trials, and ``exact_success_pose<k>`` from one
    unperturbed trial per grasp and pose (``score_exact``). Scoring settings go to
    ``grasp_set.meta["scoring"]``. Returns the outcome array (n_poses, N, n_perturb)."""
    if grasp_set.object_id != obj.object_id:
        raise SrMjxError(f"grasp set is for {grasp_set.object_id}, the object is {obj.object_id}")
    if grasp_set.gripper != gripper.name:
        raise SrMjxError(f"grasp set of {grasp_set.object_id} is for the {grasp_set.gripper} gripper, scored with the {gripper.name}'s")
    poses = _pose_indices(obj, stable_poses)
    geometry = "parts"  # the simulated geometry on both backends
    outcomes = np.zeros((len(poses), len(grasp_set), n_perturb), np.int32)
    for j, k in enumerate(poses):
        tw = trial_world(gripper, obj, k, geometry)
        batch = make_trials(tw, grasp_set.poses, pos_noise, yaw_noise, n_perturb, seed + k)
        outcomes[j] = run_trials(tw, batch, backend, threads).reshape(len(grasp_set), n_perturb)
    prob = np.asarray(obj.stable_poses.probabilities, float)[poses]
    prob = prob / prob.sum() if prob.sum() > 0 else np.full(len(poses), 1.0 / len(poses))
    rates = (outcomes == 0).mean(axis=2)  # (n_poses, N)
    for j, k in enumerate(poses):
        grasp_set.scores[f"success_rate_pose{k}"] = rates[j]
    grasp_set.scores["success_rate"] = prob @ rates
    grasp_set.scores["success_rate_best_pose"] = rates.max(axis=0)
    for i, name in enumerate(OUTCOMES[1:], start=1):
        grasp_set.scores[f"n_{name}"] = (outcomes == i).sum(axis=(0, 2)).astype(float)
    grasp_set.meta["scoring"] = {"protocol": PROTOCOL, "backend": backend, "n_perturb": n_perturb, "pos_noise_m": pos_noise, "yaw_noise_rad": float(yaw_noise),
                                 "stable_poses": poses, "stable_pose_weights": [round(float(p), 4) for p in prob], "seed": seed,
                                 "lift_m": LIFT_M, "trials": int(outcomes.size),
                                 "trials_simulated": int(outcomes.size - (outcomes == OUTCOMES.index("table_collision")).sum())}
    score_exact(grasp_set, obj, gripper, poses, backend, threads)
    return outcomes


def _pose_indices(obj: ObjectModel, stable_poses) -> list[int]:
    """The stable-pose indices to score (default: all), each once and each the object's."""
    n_poses = len(obj.stable_poses)
    poses = list(range(n_poses)) if stable_poses is None else [int(k) for k in np.atleast_1d(stable_poses)]
    bad = [k for k in poses if not 0 <= k < n_poses]
    if bad:
        raise SrMjxError(f"{obj.object_id} has {n_poses} stable poses; cannot score in pose(s) {bad}")
    if len(set(poses)) != len(poses):
        raise SrMjxError(f"stable poses to score repeat an index: {poses}")
    return poses


def score_exact(grasp_set, obj: ObjectModel, gripper: GripperSpec, stable_poses=None, backend: str = DEFAULT_BACKEND,
                threads: int | None = None) -> np.ndarray:
    """One unperturbed trial of every grasp in each of ``stable_poses`` (default: all): the
    outcome with a perfect pose estimate, the prediction an oracle pipeline is judged against.
    Stored as ``exact_success_pose<k>`` (1.0 held, 0.0 not; the physics is deterministic) and
    counted in ``grasp_set.meta["scoring"]["exact_trials"]``. Returns the (n_poses, N) outcomes."""
    poses = _pose_indices(obj, stable_poses)
    out = np.zeros((len(poses), len(grasp_set)), np.int32)
    for j, k in enumerate(poses):
        tw = trial_world(gripper, obj, k, "parts")
        out[j] = run_trials(tw, make_trials(tw, grasp_set.poses), backend, threads)
        grasp_set.scores[f"exact_success_pose{k}"] = (out[j] == 0).astype(float)
    grasp_set.meta.setdefault("scoring", {})["exact_trials"] = int(out.size)
    return out


def score_topdown(obj: ObjectModel, gripper: GripperSpec, n_perturb: int = 10, pos_noise: float = 0.005, yaw_noise: float = np.radians(3.0),
                  backend: str = DEFAULT_BACKEND, seed: int = 0, threads: int | None = None) -> np.ndarray:
    """(n_stable,) success rate of SceneReplica's model-based top-down grasp (PCA of the full mesh,
    ``grasps.topdown_grasp``) in each stable pose, ``n_perturb`` perturbed trials each; 0 where the
    object is too wide for the gripper."""
    from .topdown import topdown_grasp

    rates = np.zeros(len(obj.stable_poses))
    for k in range(len(obj.stable_poses)):
        tw = trial_world(gripper, obj, k, "parts")
        T = object_world_pose(tw)
        g = topdown_grasp(obj.visual.vertices @ T[:3, :3].T + T[:3, 3], tw.table_z, gripper)
        if g.ok:
            batch = make_trials(tw, (np.linalg.inv(T) @ g.pose)[None], pos_noise, yaw_noise, n_perturb, seed + k)
            rates[k] = float((run_trials(tw, batch, backend, threads) == 0).mean())
    return rates

#!/usr/bin/env python
"""Study (issue 18): why the whole robot lifts objects far more often than the grasp database
predicts, measured with controlled, one-at-a-time changes on both sides.

Measured on grasp protocol 3 (``results/execution_calibration.json``, commit dda859a): run it from
that commit to reproduce. Its conditions override the trial timeline but not the finger drive,
which protocol 4 changed (the finger reference closes at the gripper's speed); the follow-up,
``study_finger_speed.py``, measures the same triples after that fix. The triple selection, draws,
planning and whole-robot rollout below are shared with it.

Triples (object, stable pose, offline grasp index) are taken from the offline grasps actually
executed in the ``model_based_trial_noise`` benchmark report (known to plan), spread over the
database's predicted-score bins. For each triple, with the same ``--draws`` perception draws
(the database's noise: N(0, 5 mm) per table axis, N(0, 3 deg) yaw about the vertical; common
random numbers: the same draws in every condition of a triple):

- trial world (``grasps.trial_world`` / ``grasps.trials``):
  ``A_db`` the database's exact protocol (the whole grasp set of the pose, its seed) -- must
  reproduce the stored score; ``A`` the protocol with fresh draws; ``B`` no noise; then one change
  at a time: a slower lift (``LIFT_S``), the robot's slower 10 cm approach, the robot's 2 s close
  and hold, coupled fingers, the robot's 0.1 kg fingers, and the robot's whole timeline (the
  triple's own planned approach / close / lift durations) with and without coupling;
- whole robot (``bench.execution``: the object alone on the table at its scene pose, exactly that
  grasp planned by ``plan_pick`` on a planner built as ``plan_request`` builds it):
  ``C`` oracle; ``D`` the trial noise applied to the object relative to the plan (what
  ``model_based_trial_noise`` does: the plan is made at the estimate, the object is elsewhere);
  ``D_pipeline`` (a subset) re-plans at each noisy estimate exactly as the pipeline does, to check
  that shortcut; then one change at a time towards the trials: the lift retimed to 0.35 s, the
  close cut to 0.19 s, the approach retimed to 0.12 s, uncoupled fingers, and all three timeline
  changes together.

Added after the first pass (same draws): ``T_dwell_0`` / ``T_dwell_0.5s`` / ``T_close_2s_keep_dwell``
separate the 2 s close from the 40 ms dwell before it (the fast approach's overshoot is still
under way at the close when there is no dwell); ``S_*`` apply the robot-like changes with the hand
at rest when the fingers close (the triple's robot timeline): the robot's contact settings, 0.1 kg
fingers, coupling, the box around Fetch's palm mesh, and the robot's hand (its operational-space
mass / inertia and servo stiffness at the grasp, ``robot_hand_at_grasp``).

Every condition is judged two ways, both by ``common.lift_rule.held_through_lift`` (risen >= 12.5
cm from rest, its distance to the hand changed <= 5 cm since the close, touching a finger):
``trial`` (as ``trials.classify``: at the end of the 0.2 s hold; a miss at the close fails) and
``bench`` (as ``bench.taxonomy.lifted``: at the end of the lift). The results of protocols 3-6 in
``results/`` were judged ``trial`` by those protocols' rule: risen >= 80 % of the lift from the
start (2 mm above rest) and touching.

Resumable: per-triple results go to ``--partial`` (JSON lines); a call stops starting triples after
``--budget-s`` and the next call goes on; the summary is rewritten after every call.

    python benchmarks/study_execution_calibration.py [--per-bin 8] [--draws 20] [--budget-s 480]
"""
from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import contextlib
import dataclasses
import json
import platform
import time
from collections import defaultdict
from pathlib import Path

import mujoco
import numpy as np

from sr_mjx.common.lift_rule import held_through_lift

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
REPORT = HERE / "results" / "reports" / "selected_model_based_trial_noise"
GRASPS = str(ROOT / "assets" / "grasps" / "proxy")
POS_NOISE, YAW_NOISE = 0.005, np.radians(3.0)  # the database's trial noise (= pipeline model_based_trial_noise)
BINS = [(0.0, 0.2), (0.2, 0.4), (0.4, 0.6), (0.6, 0.8), (0.8, 1.0001)]
TRIAL_TIMELINE = {"PREGRASP_BACK": 0.06, "APPROACH_S": 0.12, "DWELL_S": 0.04, "CLOSE_S": 0.15, "LIFT_S": 0.35, "HOLD_S": 0.2}
FAST_ROBOT = {"approach": 0.12, "close": 0.19, "lift": 0.35}  # the trial's approach, dwell + close, lift durations


def bin_of(p: float) -> str:
    for lo, hi in BINS:
        if lo <= p < hi:
            return f"{lo:.1f}-{min(hi, 1.0):.1f}"
    return "?"


# ----------------------------------------------------------------------------- triples


def select_triples(per_bin: int, report: Path = REPORT) -> list[dict]:
    """Unique (object, stable pose, grasp) of the ``report``'s executed offline grasps, round-robin
    over objects within each stored-score bin, at most ``per_bin`` per bin (order of appearance)."""
    from sr_mjx.scenes.grasp_pool import grasp_set_poses

    scenes = {s["scene_id"]: s for s in json.loads((report / "scenes.json").read_text())["scenes"]}
    rows = [json.loads(line) for line in (report / "picks.jsonl").read_text().splitlines() if line.strip()]
    cands: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    seen = set()
    for r in rows:
        if not (r.get("grasp") or "").startswith("offline:") or r.get("predicted_success") is None:
            continue
        sc = scenes[r["scene_id"]]
        o = next(x for x in sc["objects"] if x["object_id"] == r["object"])
        gi = int(r["grasp"].split(":")[1])
        key = (r["object"], int(o["stable_pose"]), gi)
        if key in seen:
            continue
        seen.add(key)
        stored = float(grasp_set_poses(GRASPS, "fetch", r["object"], int(o["stable_pose"]))[1][gi])
        cands[bin_of(stored)][r["object"]].append({"object": r["object"], "stable_pose": int(o["stable_pose"]), "grasp": gi, "stored": stored,
                                                   "report_predicted": float(r["predicted_success"]), "report_lifted": bool(r["grasp_success"]),
                                                   "scene_id": int(r["scene_id"]), "pose": [float(v) for v in o["pose"]], "table": sc["table"]})
    out = []
    for lo, hi in BINS:
        by_obj = cands[bin_of(lo)]
        picked, k = [], 0
        while len(picked) < per_bin and any(len(v) > k for v in by_obj.values()):
            for oid in by_obj:
                if len(by_obj[oid]) > k and len(picked) < per_bin:
                    picked.append(by_obj[oid][k])
            k += 1
        out += picked
    for i, t in enumerate(out):
        t["id"] = f"{t['object']}/pose{t['stable_pose']}/g{t['grasp']}"
        t["seed"] = 1000 + 17 * i
    return out


def draws(seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The perturbations ``trials.make_trials`` draws for one grasp with ``n_perturb = n`` and ``seed``."""
    rng = np.random.default_rng(seed)
    return rng.normal(0, POS_NOISE, size=(n, 2)), rng.normal(0, YAW_NOISE, size=n)


def yaw_quat_wxyz(q: np.ndarray, dyaw: float) -> np.ndarray:
    """Rotate the (w, x, y, z) quaternion ``q`` by ``dyaw`` about world z (as ``make_trials``)."""
    w, x, y, z = q
    c, s = np.cos(dyaw / 2), np.sin(dyaw / 2)
    return np.array([c * w - s * z, c * x - s * y, c * y + s * x, c * z + s * w])


# ----------------------------------------------------------------------------- trial world


@contextlib.contextmanager
def timeline(**kw):
    """Temporarily set ``grasps.trials`` timeline constants (the package is not edited)."""
    from sr_mjx.grasps import trials as T

    old = {k: getattr(T, k) for k in kw}
    try:
        for k, v in kw.items():
            setattr(T, k, v)
        yield
    finally:
        for k, v in old.items():
            setattr(T, k, v)


def coupled_trial_world(gripper, obj, k: int):
    """The trial world with the whole robot's finger coupling (``assets.hand.finger_drive``:
    joint equality q_left = q_right, solref 2 steps); the spec is captured while the package builds it."""
    from sr_mjx.grasps import trial_world as TW

    captured = []

    class _Shim:
        def __getattr__(self, name):
            return getattr(mujoco, name)

        def MjSpec(self):
            s = mujoco.MjSpec()
            captured.append(s)
            return s

    TW.mujoco = _Shim()
    try:
        tw = TW.build_trial_world(gripper, obj, k, "parts")
    finally:
        TW.mujoco = mujoco
    spec = captured[-1]
    eq = spec.add_equality()
    eq.name = "finger_coupling"
    eq.type = mujoco.mjtEq.mjEQ_JOINT
    eq.objtype = mujoco.mjtObj.mjOBJ_JOINT
    eq.name1, eq.name2 = "gripper:left", "gripper:right"
    eq.data[:5] = [0.0, 1.0, 0.0, 0.0, 0.0]
    eq.solref = np.array([2 * TW.TIMESTEP, 1.0])
    return dataclasses.replace(tw, model=spec.compile())


def hand_variant(tw, mass: float | None = None, inertia: float | None = None, kp_lin: float | None = None, kp_rot: float | None = None,
                 robot_contact: bool = False):
    """A copy of trial world ``tw`` with another hand: ``mass`` (kg, the hand body), ``inertia``
    (kg m^2, the hand body's, isotropic), servo stiffness ``kp_lin`` (N/m) / ``kp_rot`` (Nm/rad),
    each joint's velocity gain recomputed for critical damping as ``trial_world`` does;
    ``robot_contact``: the whole robot's gripper contact settings (solimp 0.99 0.99 0.01, margin 1 mm)."""
    import copy

    from sr_mjx.grasps import trial_world as TW

    m = copy.copy(tw.model)
    hb = m.body("gripper:roll").id
    if mass is not None:
        m.body_mass[hb] = mass
    if inertia is not None:
        m.body_inertia[hb] = [inertia] * 3
    M, I_hand = float(m.body_mass[hb]), float(m.body_inertia[hb][0])
    carried = {"x": 5, "y": 4, "z": 3, "yaw": 2, "pitch": 1, "roll": 0}  # as trial_world
    for name, c in carried.items():
        lin = name in "xyz"
        kp = (kp_lin or TW.KP_LIN) if lin else (kp_rot or TW.KP_ROT)
        inert = (c * TW.CHAIN_MASS + M + 2 * tw.gripper.finger_mass) if lin else (c * 2e-4 + I_hand)
        a = m.actuator(f"act:{name}").id
        m.actuator_gainprm[a, 0], m.actuator_biasprm[a, 1] = kp, -kp
        v = m.actuator(f"act:{name}_velocity").id
        kv = 2 * np.sqrt(kp * inert)
        m.actuator_gainprm[v, 0], m.actuator_biasprm[v, 2] = kv, -kv
    if robot_contact:
        for g in tw.gripper_geoms:
            m.geom_solimp[g] = [0.99, 0.99, 0.01, 0.5, 2.0]
            m.geom_margin[g] = 0.001
    return dataclasses.replace(tw, model=m)


def robot_hand_at_grasp(ew, stages) -> dict:
    """The whole robot's hand at the planned grasp: effective (operational-space) mass (kg) and
    rotational inertia (kg m^2), and Cartesian stiffness of the arm's position servos (N/m, Nm/rad),
    along the world axes / the ee axes, from the joint-space inertia and servo gains."""
    from sr_mjx.bench.execution import pick_controls

    world = ew.world
    m, robot = world.model, world.robot
    ctrl, marks = pick_controls(world, stages, settle=0.0)
    d = mujoco.MjData(m)
    adr = [m.jnt_qposadr[m.joint(j).id] for j in robot.arm_joints]
    act = [m.actuator(f"act:{j}").id for j in robot.arm_joints]
    dofs = [m.jnt_dofadr[m.joint(j).id] for j in robot.arm_joints]
    d.qpos[:] = ew.initial_qpos({oid: tuple(ew.object_pose(m.qpos0, oid)) for oid in ew.slices})
    d.qpos[adr] = ctrl[marks["approach"] - 1, act]
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jp, jr, m.site(robot.ee_site).id)
    Ma, Kq = M[np.ix_(dofs, dofs)], np.diag([m.actuator_gainprm[a, 0] for a in act])
    # a force at the ee site (no torque) meets the translational block, a torque the rotational one
    blk = lambda A, Jx: np.linalg.inv(Jx @ np.linalg.inv(A) @ Jx.T)
    Lam_l, Lam_r, K_l, K_r = blk(Ma, jp[:, dofs]), blk(Ma, jr[:, dofs]), blk(Kq, jp[:, dofs]), blk(Kq, jr[:, dofs])
    return {"mass_kg_world_xyz": np.diag(Lam_l).round(2).tolist(), "rot_inertia_kgm2_world_xyz": np.diag(Lam_r).round(3).tolist(),
            "stiffness_N_per_m_world_xyz": np.diag(K_l).round(0).tolist(), "rot_stiffness_Nm_per_rad_world_xyz": np.diag(K_r).round(0).tolist(),
            "mass_kg": float(np.mean(np.diag(Lam_l))), "inertia_kgm2": float(np.mean(np.diag(Lam_r))),
            "kp_lin": float(np.mean(np.diag(K_l))), "kp_rot": float(np.mean(np.diag(K_r)))}


def _touch(m, d, a: set, b: set) -> bool:
    for c in d.contact[: d.ncon]:
        if ((c.geom1 in a and c.geom2 in b) or (c.geom1 in b and c.geom2 in a)) and c.dist < c.includemargin:  # margin 0: dist < 0 (classify)
            return True
    return False


def trial_condition(tw, grasp_obj: np.ndarray, n: int, seed: int, noise: bool = True, check_classify: bool = False, **tl) -> dict:
    """``n`` trials of one grasp in trial world ``tw`` under timeline ``tl`` (``TRIAL_TIMELINE``
    keys), judged the trials' way and the benchmark's way; outcome booleans per draw."""
    from sr_mjx.grasps import trials as T

    cfg = {**TRIAL_TIMELINE, **tl}
    with timeline(**cfg):
        batch = T.make_trials(tw, grasp_obj[None], POS_NOISE if noise else 0.0, YAW_NOISE if noise else 0.0, n, seed)
        steps = [round(cfg[k] / T.TIMESTEP) for k in ("APPROACH_S", "DWELL_S", "CLOSE_S", "LIFT_S", "HOLD_S")]
        batch.marks["lift"] = sum(steps[:4]) - 1
        trial_ok = np.zeros(n, bool)
        bench_ok = np.zeros(n, bool)
        free = np.flatnonzero(~batch.table_hit)
        if len(free):
            sub = T.subset(batch, free)
            st = T.run_native(tw, sub, threads=1)
            m = tw.model
            d = mujoco.MjData(m)
            a = tw.object_qadr
            fg, og = set(tw.finger_geoms.tolist()), set(tw.object_geoms.tolist())
            for j, i in enumerate(free):
                qe, ve = st["end"][0][j], st["end"][1][j]
                if not (np.all(np.isfinite(qe)) and np.all(np.isfinite(ve))):
                    continue
                d.qpos[:] = st["closed"][0][j]
                mujoco.mj_forward(m, d)
                if not _touch(m, d, fg, og):
                    continue  # missed
                d.qpos[:] = qe
                mujoco.mj_forward(m, d)
                ql, qc = st["lift"][0][j], st["closed"][0][j]
                hand = tw.hand_qadr[:3]
                to_hand = lambda q: np.linalg.norm(q[a:a + 3] - q[hand])  # noqa: E731
                rest_z = st["approached"][0][j][a + 2]
                # the trials' judge (protocol 7: the benchmark's lift rule at the end of the hold)
                trial_ok[i] = (np.linalg.norm(ve[tw.model.jnt_dofadr[tw.model.joint("object:free").id]:][:3]) <= 5.0
                               and held_through_lift(qe[a + 2] - rest_z, T.LIFT_M, abs(to_hand(qe) - to_hand(qc)), int(_touch(m, d, fg, og))))
                # benchmark's judge at the end of the lift: rise, distance to the hand kept, touching
                slip = abs(to_hand(ql) - to_hand(qc))
                d.qpos[:] = ql
                mujoco.mj_forward(m, d)
                bench_ok[i] = held_through_lift(ql[a + 2] - rest_z, T.LIFT_M, slip, int(_touch(m, d, fg, og)))
            if check_classify:  # our trial judge is the package's
                ref = T.classify(tw, sub, st) == 0
                assert np.array_equal(ref, trial_ok[free]), (ref, trial_ok[free])
    return {"trial": trial_ok.tolist(), "bench": bench_ok.tolist(), "table_hit": int(batch.table_hit.sum())}


# ----------------------------------------------------------------------------- whole robot


def plan_triple(t: dict, pose, seed: int = 5):
    """``plan_pick`` of exactly the triple's grasp, the object alone at ``pose``, on a planner
    built as ``bench.planning.plan_request`` builds it (its OMPL options, seeding, the pipeline's standoff)."""
    from sr_mjx.bench.pipelines import get_pipeline
    from sr_mjx.bench.planning import PLANNER_OPTIONS
    from sr_mjx.common.poses import xyzquat_to_pose
    from sr_mjx.plan.description import WorldDescription
    from sr_mjx.plan.pick import PickConfig, plan_pick
    from sr_mjx.plan.planner import WorldPlanner
    from sr_mjx.scenes.grasp_pool import grasp_set_poses

    poses, _ = grasp_set_poses(GRASPS, "fetch", t["object"], t["stable_pose"])
    desc = WorldDescription("fetch", t["table"], [(t["object"], "proxy", tuple(pose))])
    planner = WorldPlanner.from_description(desc, **PLANNER_OPTIONS)
    planner.reseed(seed)
    gw = xyzquat_to_pose(np.asarray(pose, float)) @ poses[t["grasp"]]
    return plan_pick(planner, t["object"], gw[None], config=PickConfig(standoff=get_pipeline("model_based_trial_noise").standoff))


def retime(stages: dict, durations: dict) -> dict:
    """The stages up to the lift, those named in ``durations`` retimed (scaled) to that many seconds."""
    from sr_mjx.plan.trajectory import Trajectory, hold

    out = {}
    for name in ("standoff", "approach", "close", "lift"):
        tr = stages[name]
        if name in durations:
            if name == "close":
                tr = hold(tr.q[0], durations[name], tr.joint_names, tr.gripper_q)
            else:
                tr = Trajectory(tr.times * (durations[name] / tr.duration), tr.q, tr.joint_names, tr.gripper_q)
        out[name] = tr
    return out


def robot_condition(ew, t: dict, stages: dict, qpos_list: list, coupled: bool = True) -> dict:
    """Execute the pick's stages up to the lift (+ the trials' 0.2 s hold) from each initial qpos
    in one ``mujoco.rollout`` (one thread); judged the benchmark's and the trials' way."""
    from mujoco import rollout

    from sr_mjx.bench.execution import finger_contact, pick_controls
    from sr_mjx.grasps import trials as T

    world = ew.world
    model = world.model
    ctrl, marks = pick_controls(world, stages, settle=TRIAL_TIMELINE["HOLD_S"])
    eq = model.eq("sr_mjx:finger_coupling").id
    old = int(model.eq_active0[eq])
    model.eq_active0[eq] = 1 if coupled else 0
    try:
        data = mujoco.MjData(model)
        full = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state0 = np.zeros((len(qpos_list), mujoco.mj_stateSize(model, full)))
        for i, q in enumerate(qpos_list):
            mujoco.mj_resetData(model, data)
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            mujoco.mj_getState(model, data, state0[i], full)
        states, _ = rollout.rollout(model, data, state0, np.repeat(ctrl[None], len(qpos_list), axis=0))
    finally:
        model.eq_active0[eq] = old
    sl = ew.slices[t["object"]]
    site = model.site(world.robot.ee_site).id
    d = mujoco.MjData(model)

    def ee(q):
        d.qpos[:] = q
        mujoco.mj_kinematics(model, d)
        return d.site_xpos[site].copy()

    res = {"trial": [], "bench": [], "rise_lift_m": [], "error": 0}
    for i, q0 in enumerate(qpos_list):
        S = states[i]
        if not np.all(np.isfinite(S)):
            res["error"] += 1
            for k in ("trial", "bench"):
                res[k].append(False)
            res["rise_lift_m"].append(None)
            continue
        qc, ql, qe = (S[marks[k] - 1, 1:1 + model.nq] for k in ("close", "lift", "end"))
        z0 = q0[sl][2]
        rise_l, rise_e = ql[sl][2] - z0, qe[sl][2] - z0
        slip = abs(np.linalg.norm(ql[sl][:3] - ee(ql)) - np.linalg.norm(qc[sl][:3] - ee(qc)))
        slip_end = abs(np.linalg.norm(qe[sl][:3] - ee(qe)) - np.linalg.norm(qc[sl][:3] - ee(qc)))
        touch_close = finger_contact(ew, S[marks["close"] - 1], t["object"], d)[0]
        touch_lift = finger_contact(ew, S[marks["lift"] - 1], t["object"], d)[0]
        touch_end = finger_contact(ew, S[marks["end"] - 1], t["object"], d)[0]
        res["bench"].append(held_through_lift(rise_l, 0.25, slip, touch_lift))
        # the trials' way: protocol 8 judges at the end of the lift, as the benchmark (a miss at the
        # close fails); protocols 3-7 judged the same rule 0.2 s later, after a hold
        if T.PROTOCOL >= 8:
            res["trial"].append(bool(touch_close >= 1 and held_through_lift(rise_l, 0.25, slip, touch_lift)))
        else:
            res["trial"].append(bool(touch_close >= 1 and held_through_lift(rise_e, 0.25, slip_end, touch_end)))
        res["rise_lift_m"].append(round(float(rise_l), 4))
    return res


def perturbed_qpos(ew, oid: str, pose, dxy, dyaw) -> list:
    q0 = ew.initial_qpos({oid: tuple(pose)})
    sl = ew.slices[oid]
    out = []
    for (dx, dy), a in zip(dxy, dyaw):
        q = q0.copy()
        q[sl.start] += dx
        q[sl.start + 1] += dy
        q[sl.start + 3:sl.start + 7] = yaw_quat_wxyz(q0[sl.start + 3:sl.start + 7], a)
        out.append(q)
    return out


def perturbed_pose(pose, dx, dy, dyaw) -> list:
    """``[x y z qx qy qz qw]`` turned by ``dyaw`` about world z and shifted by (dx, dy)."""
    x, y, z, qx, qy, qz, qw = pose
    w, vx, vy, vz = yaw_quat_wxyz(np.array([qw, qx, qy, qz]), dyaw)
    return [x + dx, y + dy, z, vx, vy, vz, w]


# ----------------------------------------------------------------------------- one triple


def run_triple(t: dict, n: int, pipeline_draws: int) -> dict:
    from sr_mjx.assets.gripper import FETCH_GRIPPER
    from sr_mjx.assets.objects import load_object
    from sr_mjx.bench.execution import ExecutionWorld
    from sr_mjx.grasps.trial_world import TrialPhysics, trial_world
    from sr_mjx.scenes.grasp_pool import grasp_set_poses

    t0 = time.perf_counter()
    out = {k: t[k] for k in ("id", "object", "stable_pose", "grasp", "stored", "report_predicted", "report_lifted", "scene_id", "seed")}
    obj = load_object(t["object"], "proxy")
    g = grasp_set_poses(GRASPS, "fetch", t["object"], t["stable_pose"])[0][t["grasp"]]
    tw = trial_world(FETCH_GRIPPER, obj, t["stable_pose"])
    tc = {}
    s = t["seed"]
    tc["A"] = trial_condition(tw, g, n, s, check_classify=True)
    tc["B_no_noise"] = trial_condition(tw, g, 1, s, noise=False, check_classify=True)
    for L in (0.6, 1.0, 1.5):
        tc[f"T_lift_{L}s"] = trial_condition(tw, g, n, s, LIFT_S=L)
    tc["T_approach_10cm_0.65s"] = trial_condition(tw, g, n, s, PREGRASP_BACK=0.10, APPROACH_S=0.65)
    tc["T_close_2s"] = trial_condition(tw, g, n, s, DWELL_S=0.0, CLOSE_S=2.0)
    tc["T_hold_1s"] = trial_condition(tw, g, n, s, HOLD_S=1.0)
    tw_c = coupled_trial_world(FETCH_GRIPPER, obj, t["stable_pose"])
    tc["T_coupled_fingers"] = trial_condition(tw_c, g, n, s)
    tw_m = trial_world(dataclasses.replace(FETCH_GRIPPER, finger_mass=0.1), obj, t["stable_pose"])
    tc["T_finger_mass_0.1kg"] = trial_condition(tw_m, g, n, s)
    tc["T_half_force_15N"] = trial_condition(trial_world(FETCH_GRIPPER, obj, t["stable_pose"], physics=TrialPhysics(force_scale=0.25)), g, n, s)
    tc["T_robot_contact_params"] = trial_condition(hand_variant(tw, robot_contact=True), g, n, s)
    tc["T_hand_mass_5kg"] = trial_condition(hand_variant(tw, mass=5.0), g, n, s)
    tc["T_hand_mass_5kg_same_bandwidth"] = trial_condition(hand_variant(tw, mass=5.0, kp_lin=2000.0 * 5.7 / 1.2), g, n, s)
    tc["T_hand_kp_9.5kNm_light"] = trial_condition(hand_variant(tw, kp_lin=2000.0 * 5.7 / 1.2), g, n, s)
    out["t_trial_s"] = round(time.perf_counter() - t0, 2)

    # whole robot
    t1 = time.perf_counter()
    plan = plan_triple(t, t["pose"])
    out["planned"] = bool(plan.success)
    out["plan_reason"] = plan.reason
    rc = {}
    if plan.success:
        dur = {k: round(plan.stages[k].duration, 3) for k in ("standoff", "approach", "close", "lift")}
        out["robot_durations_s"] = dur
        out["lift_height_m"] = round(float(plan.lift_height), 4)
        matched = {"PREGRASP_BACK": 0.10, "APPROACH_S": dur["approach"], "DWELL_S": 0.0, "CLOSE_S": dur["close"], "LIFT_S": dur["lift"]}
        tc["T_robot_timeline"] = trial_condition(tw, g, n, s, **matched)
        tc["T_robot_timeline_coupled"] = trial_condition(tw_c, g, n, s, **matched)
        tc["T_lift_robot_s"] = trial_condition(tw, g, n, s, LIFT_S=dur["lift"])
        tc["T_hand_mass_5kg_robot_timeline"] = trial_condition(hand_variant(tw, mass=5.0), g, n, s, **matched)
        ew = ExecutionWorld.build("fetch", t["table"], [(t["object"], "proxy", tuple(t["pose"]))])
        rh = robot_hand_at_grasp(ew, plan.stages)
        out["robot_hand"] = {k: (round(v, 3) if isinstance(v, float) else v) for k, v in rh.items()}
        robot_hand = {"mass": rh["mass_kg"], "inertia": rh["inertia_kgm2"], "kp_lin": rh["kp_lin"], "kp_rot": rh["kp_rot"]}
        tc["T_robot_hand"] = trial_condition(hand_variant(tw, **robot_hand), g, n, s)
        tc["T_robot_hand_robot_timeline"] = trial_condition(hand_variant(tw, **robot_hand), g, n, s, **matched)
        tw_all = hand_variant(coupled_trial_world(dataclasses.replace(FETCH_GRIPPER, finger_mass=0.1), obj, t["stable_pose"]), robot_contact=True,
                              **robot_hand)
        tc["T_all_robot_like"] = trial_condition(tw_all, g, n, s, **matched)
        base = retime(plan.stages, {})
        dxy, dyaw = draws(s, n)
        qs = perturbed_qpos(ew, t["object"], t["pose"], dxy, dyaw)
        rc["C_oracle"] = robot_condition(ew, t, base, [ew.initial_qpos({t["object"]: tuple(t["pose"])})])
        rc["D"] = robot_condition(ew, t, base, qs)
        rc["R_fast_lift_0.35s"] = robot_condition(ew, t, retime(plan.stages, {"lift": FAST_ROBOT["lift"]}), qs)
        rc["R_short_close_0.19s"] = robot_condition(ew, t, retime(plan.stages, {"close": FAST_ROBOT["close"]}), qs)
        rc["R_fast_approach_0.12s"] = robot_condition(ew, t, retime(plan.stages, {"approach": FAST_ROBOT["approach"]}), qs)
        rc["R_trial_timeline"] = robot_condition(ew, t, retime(plan.stages, FAST_ROBOT), qs)
        rc["R_uncoupled_fingers"] = robot_condition(ew, t, base, qs, coupled=False)
        if pipeline_draws:  # as the pipeline: plan at each noisy estimate, the object stays at the truth
            res = {"trial": [], "bench": [], "planned": 0}
            q_true = ew.initial_qpos({t["object"]: tuple(t["pose"])})
            for (dx, dy), a in list(zip(dxy, dyaw))[:pipeline_draws]:
                p = plan_triple(t, perturbed_pose(t["pose"], dx, dy, a))
                if not p.success:
                    continue
                res["planned"] += 1
                r = robot_condition(ew, t, retime(p.stages, {}), [q_true])
                res["trial"] += r["trial"]
                res["bench"] += r["bench"]
            rc["D_pipeline"] = res
    out["trial_conditions"] = tc
    out["robot_conditions"] = rc
    out["t_robot_s"] = round(time.perf_counter() - t1, 2)
    return out


EXTRA = ("T_dwell_0", "T_dwell_0.5s", "T_close_2s_keep_dwell", "S_contact", "S_finger_mass_0.1kg", "S_coupled_contact_finger_mass",
         "S_robot_palm", "S_coupled_contact_finger_mass_palm", "S_all_robot_like_palm")
# added after the first pass: the 2 s close's effect is the dwell's (T_*); the robot-like changes with
# the hand at rest when the fingers close, i.e. on the triple's robot timeline (S_*)

ROBOT_PALM = ((-0.093, 0.0, 0.0), (0.061, 0.063, 0.040))  # centre, half size (ee frame): the box around Fetch's gripper_link mesh


def with_robot_palm(tw):
    """A copy of ``tw`` whose palm box is the box around the Fetch gripper_link mesh (ee frame x
    -0.154..-0.032, y +-0.063, z +-0.040; the trial palm: x -0.0785..-0.0385, y +-0.065, z +-0.03)."""
    import copy

    m = copy.copy(tw.model)
    for g in range(m.ngeom):
        if m.geom(g).name == "gripper:palm":
            m.geom_pos[g], m.geom_size[g] = ROBOT_PALM
            m.geom_rbound[g] = float(np.linalg.norm(ROBOT_PALM[1]))
            m.geom_aabb[g] = [0.0, 0.0, 0.0, *ROBOT_PALM[1]]
    return dataclasses.replace(tw, model=m)


def extra_trial_conditions(t: dict, r: dict, n: int) -> dict:
    """Trial-world conditions that separate the close duration from the 40 ms dwell before it, and
    the robot-like changes with the hand at rest at the close (the triple's robot timeline)."""
    from sr_mjx.assets.gripper import FETCH_GRIPPER
    from sr_mjx.assets.objects import load_object
    from sr_mjx.grasps.trial_world import trial_world
    from sr_mjx.scenes.grasp_pool import grasp_set_poses

    obj = load_object(t["object"], "proxy")
    tw = trial_world(FETCH_GRIPPER, obj, t["stable_pose"])
    g = grasp_set_poses(GRASPS, "fetch", t["object"], t["stable_pose"])[0][t["grasp"]]
    s = t["seed"]
    out = {"T_dwell_0": trial_condition(tw, g, n, s, DWELL_S=0.0), "T_dwell_0.5s": trial_condition(tw, g, n, s, DWELL_S=0.5),
           "T_close_2s_keep_dwell": trial_condition(tw, g, n, s, CLOSE_S=2.0)}
    dur = r.get("robot_durations_s")
    if dur:
        tl = {"PREGRASP_BACK": 0.10, "APPROACH_S": dur["approach"], "DWELL_S": 0.0, "CLOSE_S": dur["close"], "LIFT_S": dur["lift"]}
        heavy = dataclasses.replace(FETCH_GRIPPER, finger_mass=0.1)
        rh = r["robot_hand"]
        robot_hand = {"mass": rh["mass_kg"], "inertia": rh["inertia_kgm2"], "kp_lin": rh["kp_lin"], "kp_rot": rh["kp_rot"]}
        ccm = hand_variant(coupled_trial_world(heavy, obj, t["stable_pose"]), robot_contact=True)
        out["S_contact"] = trial_condition(hand_variant(tw, robot_contact=True), g, n, s, **tl)
        out["S_finger_mass_0.1kg"] = trial_condition(trial_world(heavy, obj, t["stable_pose"]), g, n, s, **tl)
        out["S_coupled_contact_finger_mass"] = trial_condition(ccm, g, n, s, **tl)
        out["S_robot_palm"] = trial_condition(with_robot_palm(tw), g, n, s, **tl)
        out["S_coupled_contact_finger_mass_palm"] = trial_condition(with_robot_palm(ccm), g, n, s, **tl)
        out["S_all_robot_like_palm"] = trial_condition(with_robot_palm(hand_variant(coupled_trial_world(heavy, obj, t["stable_pose"]),
                                                                                    robot_contact=True, **robot_hand)), g, n, s, **tl)
    return out


def db_reproduction(triples: list[dict]) -> dict:
    """The database's exact scoring of every (object, pose) the triples use (whole set, 10 draws,
    seed = pose index): the recomputed per-pose success of each triple's grasp against the stored one."""
    from sr_mjx.assets.gripper import FETCH_GRIPPER
    from sr_mjx.assets.objects import load_object
    from sr_mjx.grasps import trials as T
    from sr_mjx.grasps.trial_world import trial_world
    from sr_mjx.scenes.grasp_pool import grasp_set_poses

    out = {}
    t0 = time.perf_counter()
    for oid, k in sorted({(t["object"], t["stable_pose"]) for t in triples}):
        poses, stored = grasp_set_poses(GRASPS, "fetch", oid, k)
        tw = trial_world(FETCH_GRIPPER, load_object(oid, "proxy"), k)
        rates = (T.run_trials(tw, T.make_trials(tw, poses, POS_NOISE, YAW_NOISE, 10, k), threads=1).reshape(len(poses), 10) == 0).mean(1)
        out[f"{oid}/pose{k}"] = {"grasps": len(poses), "max_abs_diff_whole_set": float(np.abs(rates - stored).max()),
                                 "triples": {str(t["grasp"]): [float(stored[t["grasp"]]), float(rates[t["grasp"]])]
                                             for t in triples if t["object"] == oid and t["stable_pose"] == k}}
    return {"sets": out, "wall_s": round(time.perf_counter() - t0, 1),
            "all_exact": all(v["max_abs_diff_whole_set"] == 0.0 for v in out.values())}


# ----------------------------------------------------------------------------- summary


def rate(v: list) -> float | None:
    return round(float(np.mean(v)), 3) if len(v) else None


def summarise(results: list[dict], triples: list[dict], args, walls: dict, repro: dict | None) -> dict:
    done = [r for r in results if r.get("planned")]
    conds = {}
    names = [("trial", k) for k in done[0]["trial_conditions"]] + [("robot", k) for k in done[0]["robot_conditions"]] if done else []
    per_triple = {}
    for side, k in names:
        for judge in ("trial", "bench"):
            vals, rates, per_bin, per_obj = [], [], defaultdict(list), defaultdict(list)
            for r in done:
                c = r[f"{side}_conditions"].get(k)
                if c is None or not len(c[judge]):
                    continue
                vals += c[judge]
                pr = float(np.mean(c[judge]))
                rates.append(pr)
                per_bin[bin_of(r["stored"])].append((r["stored"], pr))
                per_obj[r["object"]].append((r["stored"], pr))
            name = f"{side}:{k}"
            conds.setdefault(name, {})[judge] = {
                "triples": len(rates), "n": len(vals), "success": rate(vals), "mean_of_triple_rates": rate(rates),
                "per_bin": {b: {"triples": len(v), "predicted": rate([p for p, _ in v]), "observed": rate([o for _, o in v])} for b, v in sorted(per_bin.items())},
                "per_object": {o: {"triples": len(v), "predicted": rate([p for p, _ in v]), "observed": rate([x for _, x in v])} for o, v in sorted(per_obj.items())}}
    predicted = rate([r["stored"] for r in done])
    # the reference: the whole robot under the trial noise, judged the benchmark's way (what the report measured)
    ref = {r["id"]: float(np.mean(r["robot_conditions"]["D"]["bench"])) for r in done}
    ref_t = {r["id"]: float(np.mean(r["robot_conditions"]["D"]["trial"])) for r in done}
    for r in done:
        row = {"object": r["object"], "stable_pose": r["stable_pose"], "grasp": r["grasp"], "stored": r["stored"],
               "report_lifted": r["report_lifted"], "durations_s": r.get("robot_durations_s")}
        for side in ("trial", "robot"):
            for k, c in r[f"{side}_conditions"].items():
                if len(c["trial"]):
                    row[f"{side}:{k}"] = {"trial": rate(c["trial"]), "bench": rate(c["bench"])}
        row["disagreement_A_vs_D_bench"] = round(rate(r["trial_conditions"]["A"]["trial"]) - ref[r["id"]], 3)
        per_triple[r["id"]] = row
    moves = {}
    a_rate = conds["trial:A"]["trial"]["mean_of_triple_rates"] if done else None
    for name, c in conds.items():
        if not name.startswith("trial:"):
            continue
        rates_t = [float(np.mean(r["trial_conditions"][name[6:]]["trial"])) for r in done if len(r["trial_conditions"][name[6:]]["trial"])]
        ids = [r["id"] for r in done if len(r["trial_conditions"][name[6:]]["trial"])]
        mad_b = np.mean([abs(x - ref[i]) for x, i in zip(rates_t, ids)])
        mad_t = np.mean([abs(x - ref_t[i]) for x, i in zip(rates_t, ids)])
        moves[name] = {"success_trial_judge": c["trial"]["mean_of_triple_rates"], "change_vs_A": round(c["trial"]["mean_of_triple_rates"] - a_rate, 3),
                       "success_bench_judge": c["bench"]["mean_of_triple_rates"],
                       "mean_abs_per_triple_gap_to_robot_D_bench": round(float(mad_b), 3),
                       "mean_abs_per_triple_gap_to_robot_D_trialjudge": round(float(mad_t), 3)}
    key = {}
    if done:
        g = lambda name, judge="trial": conds[name][judge]["mean_of_triple_rates"]
        key = {"predicted_stored": predicted, "trial_A": g("trial:A"), "trial_B_no_noise": g("trial:B_no_noise"),
               "robot_C_oracle": g("robot:C_oracle", "bench"), "robot_D_trial_noise": g("robot:D", "bench"),
               "noise_loss_trial_world": round(g("trial:B_no_noise") - g("trial:A"), 3),
               "noise_loss_robot": round(g("robot:C_oracle", "bench") - g("robot:D", "bench"), 3),
               "gap_D_minus_A": round(g("robot:D", "bench") - g("trial:A"), 3)}
    hands = [r["robot_hand"] for r in done if r.get("robot_hand")]
    med = lambda xs: round(float(np.median(xs)), 3) if xs else None
    robot_side = {"hand_at_grasp_median": {k: med([h[k] for h in hands]) for k in ("mass_kg", "inertia_kgm2", "kp_lin", "kp_rot")},
                  "hand_at_grasp_range": {k: [round(min(h[k] for h in hands), 3), round(max(h[k] for h in hands), 3)] for k in ("mass_kg", "kp_lin")} if hands else None,
                  "trial_hand": {"mass_kg": "0.5 hand + 0.1 per chain body + 2 x 0.05 fingers (1.1 on the x slide)", "kp_lin": 2000.0, "kp_rot": 300.0,
                                 "inertia_kgm2": 0.002},
                  "stage_durations_median_s": {k: med([r["robot_durations_s"][k] for r in done]) for k in ("standoff", "approach", "close", "lift")} if done else None,
                  "not_planned": [(r["id"], r["plan_reason"]) for r in results if not r.get("planned")]}
    return {"study": "execution calibration (issue 18): trial world vs whole robot, controlled changes",
            "key_numbers": key, "robot_side": robot_side,
            "command": "python benchmarks/study_execution_calibration.py " + " ".join(f"--{k.replace('_', '-')} {v}" for k, v in vars(args).items()),
            "complete": len(results) == len(triples), "triples_selected": len(triples), "triples_done": len(results), "triples_planned": len(done),
            "draws_per_triple": args.draws, "noise": {"pos_sigma_m_per_axis": POS_NOISE, "yaw_sigma_deg": 3.0},
            "judges": {"trial": "rose >= 0.2 m at the end of the 0.2 s hold after the lift, touches a finger; touching a finger at the close",
                       "bench": "rose >= 0.125 m at the end of the lift, distance object-hand changed <= 0.05 m since the close, touches a finger"},
            "predicted_mean_stored": predicted,
            "database_reproduction": repro,
            "conditions": conds, "trial_changes_vs_robot": moves, "per_triple": per_triple,
            "machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(), "note": "2-core CPU shared with two other sessions; one thread",
                        "mujoco": mujoco.__version__},
            "walls_s": walls}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--per-bin", type=int, default=8)
    ap.add_argument("--draws", type=int, default=20)
    ap.add_argument("--pipeline-draws", type=int, default=3, help="D_pipeline re-plans per triple (0: skip)")
    ap.add_argument("--budget-s", type=float, default=480.0)
    ap.add_argument("--partial", default="/tmp/sr_mjx_execution_calibration.jsonl")
    ap.add_argument("--out", default=str(HERE / "results" / "execution_calibration.json"))
    args = ap.parse_args()
    t_start = time.perf_counter()
    triples = select_triples(args.per_bin)
    part = Path(args.partial)
    results = [json.loads(x) for x in part.read_text().splitlines()] if part.is_file() else []
    results = [r for r in results if r.get("draws") == args.draws]
    done = {r["id"] for r in results}
    walls = json.loads(Path(args.partial + ".walls").read_text()) if Path(args.partial + ".walls").is_file() else {"calls": []}
    repro_path = Path(args.partial + ".repro")
    repro = json.loads(repro_path.read_text()) if repro_path.is_file() else None
    for t in triples:
        if t["id"] in done:
            continue
        if time.perf_counter() - t_start > args.budget_s:
            print("budget spent: run again to go on", flush=True)
            break
        r = run_triple(t, args.draws, args.pipeline_draws)
        r["trial_conditions"].update(extra_trial_conditions(t, r, args.draws))
        r["draws"] = args.draws
        results.append(r)
        with part.open("a") as f:
            f.write(json.dumps(r) + "\n")
        rc = r["robot_conditions"]
        print(f"{len(results)}/{len(triples)} {r['id']} stored {r['stored']:.2f} A {rate(r['trial_conditions']['A']['trial'])} "
              f"D {rate(rc['D']['bench']) if rc else None} ({r['t_trial_s']} + {r['t_robot_s']} s)", flush=True)
    by_id = {t["id"]: t for t in triples}
    stale = [r for r in results if r.get("planned") and not all(k in r["trial_conditions"] for k in EXTRA)]
    for r in stale:  # results of the first pass: add the later trial conditions (same draws)
        r["trial_conditions"].update(extra_trial_conditions(by_id[r["id"]], r, args.draws))
    if stale:
        part.write_text("".join(json.dumps(r) + "\n" for r in results))
    if repro is None and len(results) == len(triples) and time.perf_counter() - t_start < args.budget_s:
        repro = db_reproduction(triples)
        repro_path.write_text(json.dumps(repro))
    walls["calls"].append(round(time.perf_counter() - t_start, 1))
    walls["total_s"] = round(sum(walls["calls"]), 1)
    walls["per_triple_trial_s"] = rate([r["t_trial_s"] for r in results])
    walls["per_triple_robot_s"] = rate([r["t_robot_s"] for r in results])
    Path(args.partial + ".walls").write_text(json.dumps(walls))
    summary = summarise(results, triples, args, walls, repro)
    from sr_mjx.common.files import atomic_write_json

    atomic_write_json(args.out, summary)
    for name, c in summary["conditions"].items():
        print(f"{name:40s} trial-judge {c['trial']['mean_of_triple_rates']}  bench-judge {c['bench']['mean_of_triple_rates']}  (triples {c['trial']['triples']}, n {c['trial']['n']})")


if __name__ == "__main__":
    main()

#!/usr/bin/env python
"""MJX on this CPU for the grasp trials (issue 17): where one ``jit(vmap(mjx.step))`` spends its
time, and which solver / contact / loop settings buy throughput at what cost in outcome agreement
with native MuJoCo on the same trials.

World: the trial world of ``grasps.trial_world`` (floating Fetch gripper, sugar-box proxy with the
collision parts the scores use, table), in the stable pose with the most table-free grasps of a
100-grasp set; trials: the real timeline of ``grasps.trials.make_trials`` (430 steps of 2 ms),
8 perception-perturbed trials per grasp, the table-collision ones dropped (they are never
simulated), the first ``--trials`` kept (16+ grasps).

Parts (``--parts``, default all but ``shard``; ``shard`` needs a fresh process and is normally
started by hand, as below, so that only one Python process runs at a time):

- ``profile``: every pipeline stage of ``mjx.step`` (kinematics, com_pos, crb, factor_m,
  collision, make_constraint, transmission, fwd_velocity, fwd_actuation, fwd_acceleration,
  solve, the implicitfast integrator) jitted alone under ``vmap`` and timed on its own input, on
  the batch state at the trials' "closed" mark (fingers squeezing the object, object on the
  table), beside the whole step at the same state, plus XLA's flop estimate per stage.
- ``settings``: for each setting, compile time (trace + XLA compile, no persistent cache) apart
  from run time, env-steps/s and trials/s over the full timeline, and outcome agreement with
  native (``classify`` on both; overall, per native outcome class, confusion) on the same
  trials; native ``mujoco.rollout`` on 2 threads timed on the same batch.
- ``shard``: the chosen setting with the batch sharded over 2 forced host devices
  (``XLA_FLAGS=--xla_force_host_platform_device_count=2``, set before jax is imported).

    python benchmarks/study_mjx_settings.py                       # profile + settings
    XLA_FLAGS=--xla_force_host_platform_device_count=2 \\
        python benchmarks/study_mjx_settings.py --parts shard     # merged into the same file
    python benchmarks/study_mjx_settings.py --table               # print the Markdown tables

Writes benchmarks/results/mjx_settings.json (parts merge into it), or ``--out``. The amendments
a run stepped with are recorded in ``mjx_amendments``. Results: ``mjx_settings.json`` (2026-12-16,
before the amendments of 2026-12-17/18), ``mjx_settings_clamped_fix[_faces|_segments].json``
(2026-12-18, after the clamped-actuator fix; the suffix: ``SR_MJX_MJX_SAT`` forcing that edge
rule), ``mjx_settings_manifold_<rule>.json`` (the same with each manifold point once, Newton
10 / 10 only).
"""
from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import time
from pathlib import Path

import mujoco
import numpy as np

from sr_mjx.common.files import atomic_write_json
from sr_mjx.world.sim import mjx_float

RESULTS = Path(__file__).resolve().parent / "results"
DEFAULT_OUT = RESULTS / "mjx_settings.json"

# name -> setting; "pairs": "all" (the model's own contype/conaffinity pairs) or "gripper_object"
# (gripper-table pairs switched off: only gripper-object and object-table contacts are generated)
SETTINGS = {
    "defaults (Newton 100/50)": dict(solver="newton", iterations=100, ls_iterations=50),
    "Newton 10/10": dict(solver="newton", iterations=10, ls_iterations=10),
    "Newton 6/6": dict(solver="newton", iterations=6, ls_iterations=6),
    "Newton 10/4": dict(solver="newton", iterations=10, ls_iterations=4),
    "Newton 4/6": dict(solver="newton", iterations=4, ls_iterations=6),
    "Newton 2/4": dict(solver="newton", iterations=2, ls_iterations=4),
    "Newton 1/4": dict(solver="newton", iterations=1, ls_iterations=4),
    "CG 10/10": dict(solver="cg", iterations=10, ls_iterations=10),
    "Newton 10/10, elliptic cone": dict(solver="newton", iterations=10, ls_iterations=10, cone="elliptic"),
    "Newton 10/10, gripper-object pairs only": dict(solver="newton", iterations=10, ls_iterations=10, pairs="gripper_object"),
    "Newton 10/10, lax.scan 10 steps/call": dict(solver="newton", iterations=10, ls_iterations=10, scan=10),
}


def mjx_model_copy(m: mujoco.MjModel, s: dict) -> mujoco.MjModel:
    """A copy of ``m`` with the setting applied (the native model is never changed)."""
    m2 = copy.copy(m)
    m2.opt.solver = mujoco.mjtSolver.mjSOL_CG if s.get("solver") == "cg" else mujoco.mjtSolver.mjSOL_NEWTON
    m2.opt.iterations = int(s.get("iterations", 100))
    m2.opt.ls_iterations = int(s.get("ls_iterations", 50))
    if s.get("cone") == "elliptic":
        m2.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    if s.get("pairs", "all") == "gripper_object":
        return drop_gripper_table_pairs(m2)
    return m2


def drop_gripper_table_pairs(m: mujoco.MjModel, table_geom: int | None = None) -> mujoco.MjModel:
    """Clear the affinity bits by which table and gripper geoms collide (in place on ``m``)."""
    table = [table_geom] if table_geom is not None else [g for g in range(m.ngeom) if m.geom(g).name == "table:top"]
    grip = [g for g in range(m.ngeom) if m.geom(g).name.startswith("gripper:")]
    gt = int(np.bitwise_or.reduce(m.geom_contype[grip]))
    tt = int(m.geom_contype[table[0]])
    for g in table:
        m.geom_conaffinity[g] &= ~gt
    for g in grip:
        m.geom_conaffinity[g] &= ~tt
    return m


def trial_setup(n_trials: int, object_id: str = "004_sugar_box", source: str = "proxy", ycb_root=None):
    """The grasp-trial world of ``object_id`` (collision parts) in the stable pose where most of
    100 sampled Fetch grasps clear the table, and its first ``n_trials`` table-free trials (8
    perturbations per grasp)."""
    from sr_mjx.assets.gripper import FETCH_GRIPPER
    from sr_mjx.assets.objects import load_object
    from sr_mjx.grasps.sampling import generate_grasp_set, tabletop_feasible
    from sr_mjx.grasps.trial_world import build_trial_world
    from sr_mjx.grasps.trials import make_trials, subset

    obj = load_object(object_id, source, ycb_root)
    gs = generate_grasp_set(obj, FETCH_GRIPPER, count=100, seed=0)
    pose = int(np.argmax(tabletop_feasible(gs.poses, obj, FETCH_GRIPPER).sum(axis=0)))
    tw = build_trial_world(FETCH_GRIPPER, obj, pose, geometry="parts")
    b = make_trials(tw, gs.poses, 0.005, np.radians(3.0), 8, seed=0)
    free = np.flatnonzero(~b.table_hit)
    if len(free) < n_trials:
        raise SystemExit(f"only {len(free)} table-free trials, need {n_trials}")
    rows = free[:n_trials]
    info = {"object": obj.object_id, "geometry": "parts (collision parts, as the scores use)", "collision_parts": len(obj.collision_parts),
            "stable_pose": pose, "grasps": len(np.unique(rows // 8)), "perturbations_per_grasp": 8, "trials": int(n_trials),
            "steps_per_trial": int(b.ctrl.shape[1]), "timestep_s": float(tw.model.opt.timestep)}
    return tw, subset(b, rows), info


def batched_data(mjx, m, qpos0):
    import jax
    import jax.numpy as jnp

    dx = mjx.make_data(m)
    B = len(qpos0)
    dx = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (B,) + x.shape), dx)
    return dx.replace(qpos=jnp.asarray(qpos0, mjx_float()))


def compile_stepper(mjx, mx, dx, ctrl_slice, scan_k: int = 1, sharding=None):
    """(compiled function, trace_s, compile_s). scan_k == 1: f(dx, u (B, nu)) -> dx; else
    f(dx, us (k, B, nu)) -> (dx, (qpos, qvel) per step (k, B, ...))."""
    import jax

    def step(d, u):
        return mjx.step(mx, d.replace(ctrl=u))

    vstep = jax.vmap(step)
    if scan_k == 1:
        fn, arg = vstep, ctrl_slice[:, 0]
    else:
        def chunk(d, us):
            def body(c, u):
                c = vstep(c, u)
                return c, (c.qpos, c.qvel)
            return jax.lax.scan(body, d, us)
        fn, arg = chunk, np.swapaxes(ctrl_slice[:, :scan_k], 0, 1)
    mapped = sharding is not None and sharding[0] == "shard_map"
    if mapped:  # each device runs its rows alone: no collectives
        from jax.experimental.shard_map import shard_map
        from jax.sharding import PartitionSpec as P

        assert scan_k == 1, "shard_map variant: one step per call"
        fn = shard_map(fn, mesh=sharding[1], in_specs=(P("b"), P("b")), out_specs=P("b"), check_rep=False)
        sharding = None
    jf = jax.jit(fn) if sharding is None else jax.jit(fn, in_shardings=sharding[0], out_shardings=sharding[1])
    if mapped:  # the AOT executable refuses its own outputs' (replicated, zero-size) shardings: call through jit
        t0 = time.perf_counter()
        jax.block_until_ready(jf(dx, jax.device_put(np.asarray(arg), dx.qpos.sharding)))  # the inputs' shardings of the timed calls
        return jf, 0.0, time.perf_counter() - t0
    t0 = time.perf_counter()
    lowered = jf.lower(dx, arg)
    t1 = time.perf_counter()
    compiled = lowered.compile()
    t2 = time.perf_counter()
    return compiled, t1 - t0, t2 - t1


def run_timeline(f, dx, ctrl, marks: dict, scan_k: int = 1, put=None):
    """Step the whole timeline; (states at the marks as numpy (qpos, qvel), run seconds)."""
    import jax
    import jax.numpy as jnp

    put = put or (lambda x: jnp.asarray(x, mjx_float()))
    T = ctrl.shape[1]
    at = {v: k for k, v in marks.items()}
    out = {}
    t0 = time.perf_counter()
    if scan_k == 1:
        for s in range(T):
            dx = f(dx, put(ctrl[:, s]))
            if s in at:
                out[at[s]] = (np.asarray(dx.qpos, np.float64), np.asarray(dx.qvel, np.float64))
    else:
        assert T % scan_k == 0, (T, scan_k)
        for c in range(T // scan_k):
            dx, (qs, vs) = f(dx, put(np.swapaxes(ctrl[:, c * scan_k:(c + 1) * scan_k], 0, 1)))
            for s in range(c * scan_k, (c + 1) * scan_k):
                if s in at:
                    out[at[s]] = (np.asarray(qs[s - c * scan_k], np.float64), np.asarray(vs[s - c * scan_k], np.float64))
    jax.block_until_ready(dx)
    return out, time.perf_counter() - t0


def agreement(ref: np.ndarray, got: np.ndarray) -> dict:
    from sr_mjx.grasps.trials import OUTCOMES

    per = {}
    for i, name in enumerate(OUTCOMES):
        n = int((ref == i).sum())
        if n:
            per[name] = {"native": n, "same": int(((ref == i) & (got == i)).sum()), "share": round(float(((ref == i) & (got == i)).sum() / n), 3)}
    conf = {f"{OUTCOMES[a]}->{OUTCOMES[b]}": int(((ref == a) & (got == b)).sum())
            for a in range(len(OUTCOMES)) for b in range(len(OUTCOMES)) if a != b and ((ref == a) & (got == b)).any()}
    return {"overall": round(float(np.mean(ref == got)), 4), "per_native_class": per, "disagreements": conf,
            "mjx_outcomes": dict(zip(OUTCOMES, np.bincount(got, minlength=len(OUTCOMES)).tolist()))}


def native_reference(tw, batch, m_native=None, reps: int = 3) -> tuple[np.ndarray, dict]:
    from sr_mjx.grasps.trial_world import TrialWorld
    from sr_mjx.grasps.trials import OUTCOMES, classify, run_native, subset

    tw_n = tw if m_native is None else TrialWorld(**{**tw.__dict__, "model": m_native})
    run_native(tw_n, subset(batch, np.arange(8)), 2)  # pool start-up
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        st = run_native(tw_n, batch, 2)
        times.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    out = classify(tw_n, batch, st)
    t_cls = time.perf_counter() - t0
    B, T = batch.ctrl.shape[:2]
    dt = float(np.median(times))
    return out, {"threads": 2, "batch": B, "sim_s": round(dt, 3), "env_steps_per_s": round(B * T / dt, 1), "trials_per_s_sim": round(B / dt, 1),
                 "classify_s": round(t_cls, 3), "trials_per_s_incl_classify": round(B / (dt + t_cls), 1),
                 "outcomes": dict(zip(OUTCOMES, np.bincount(out, minlength=len(OUTCOMES)).tolist()))}


def measure_setting(mjx, tw, batch, s: dict, chunk: int, ref: np.ndarray, sharding_fn=None) -> dict:
    """Compile once for batch ``chunk``, run the trials in chunks, classify, compare with ``ref``."""
    from sr_mjx.grasps.trials import classify, subset

    m2 = mjx_model_copy(tw.model, s)
    mx = mjx.put_model(m2)
    k = int(s.get("scan", 1))
    n = len(batch.qpos0)
    assert n % chunk == 0
    dx = batched_data(mjx, m2, batch.qpos0[:chunk])
    put = None
    sharding = None
    if sharding_fn is not None:
        dx, put, sharding = sharding_fn(dx, k)
    f, t_trace, t_comp = compile_stepper(mjx, mx, dx, batch.ctrl[:chunk].astype(mjx_float()), k, sharding)
    outs, runs = [], []
    for c in range(n // chunk):
        sub = subset(batch, np.arange(c * chunk, (c + 1) * chunk))
        d0 = batched_data(mjx, m2, sub.qpos0)
        if sharding_fn is not None:
            d0 = sharding_fn(d0, k)[0]
        states, dt = run_timeline(f, d0, sub.ctrl, sub.marks, k, put)
        runs.append(dt)
        outs.append(classify(tw, sub, states))
    got = np.concatenate(outs)
    T = batch.ctrl.shape[1]
    dt = float(np.median(runs))
    row = {"setting": s, "batch": chunk, "chunks": n // chunk, "trace_s": round(t_trace, 2), "compile_s": round(t_comp, 2),
           "run_s_per_chunk": [round(r, 2) for r in runs], "env_steps_per_s": round(chunk * T / dt, 1), "trials_per_s_sim": round(chunk / dt, 2),
           "ms_per_step_call": round(1e3 * dt / T, 3), "agreement": agreement(ref, got), "outcomes_per_trial": got.tolist()}
    return row


# --------------------------------------------------------------------------- profile

def profile_stages(mjx, tw, batch, s: dict, chunk: int, reps: int = 20) -> dict:
    """Each stage of mjx.step jitted alone under vmap, timed on its own input at the "closed" mark
    (``mjx_stage_profile.step_stages``)."""
    import jax
    import jax.numpy as jnp
    from mjx_stage_profile import step_stages  # this directory is on sys.path when run as a script

    m2 = mjx_model_copy(tw.model, s)
    mx = mjx.put_model(m2)
    d = batched_data(mjx, m2, batch.qpos0[:chunk])
    ctrl = batch.ctrl[:chunk].astype(np.float32)
    step = jax.jit(jax.vmap(lambda d, u: mjx.step(mx, d.replace(ctrl=u))))
    n_to = batch.marks["closed"] + 1
    for t in range(n_to):  # advance the real trials to the mark
        d = step(d, jnp.asarray(ctrl[:, t]))
    d = d.replace(ctrl=jnp.asarray(ctrl[:, n_to]))
    jax.block_until_ready(d)
    return {"setting": s, "batch": chunk, "state": f"step {n_to} of the trial timeline (after the 'closed' mark)",
            **step_stages(mx, d, reps)}


# --------------------------------------------------------------------------- shard

def shard_part(tw, batch, ref, chunk: int, best: dict) -> dict:
    import jax
    from jax.sharding import Mesh, NamedSharding
    from jax.sharding import PartitionSpec as P

    from sr_mjx.common.mjx import mjx

    devs = jax.devices()
    if len(devs) < 2:
        return {"note": f"not run: {len(devs)} device(s); start with XLA_FLAGS=--xla_force_host_platform_device_count=2"}
    mesh = Mesh(np.array(devs[:2]), ("b",))
    row_sh = NamedSharding(mesh, P("b"))

    def map_fn(dx, k):
        dx = jax.device_put(dx, jax.tree_util.tree_map(lambda _: row_sh, dx))
        return dx, (lambda x: jax.device_put(np.asarray(x, mjx_float()), row_sh)), ("shard_map", mesh)

    def sharding_fn(dx, k):
        dx = jax.device_put(dx, jax.tree_util.tree_map(lambda _: row_sh, dx))
        ctrl_sh = row_sh if k == 1 else NamedSharding(mesh, P(None, "b"))
        put = lambda x: jax.device_put(np.asarray(x, mjx_float()), ctrl_sh)
        d_sh = jax.tree_util.tree_map(lambda _: row_sh, dx)
        out_sh = d_sh if k == 1 else (d_sh, (NamedSharding(mesh, P(None, "b")),) * 2)
        return dx, put, ((d_sh, ctrl_sh), out_sh)

    out = {"devices": [str(d) for d in devs],
           "note": "jit with NamedSharding on the batch axis (GSPMD) puts an all-reduce in every solver while-loop iteration (the loop runs "
                   "until all rows converge); on this CPU that run died in XLA's rendezvous (10 s termination timeout, all-reduce) and is "
                   "not in the table; shard_map runs each device's rows with their own loop and no collective"}
    for name, s, fn in (("two host devices (shard_map), " + best["name"], best["setting"], map_fn),):
        out[name] = measure_setting(mjx, tw, batch, s, chunk, ref, fn)
        print(name, json.dumps({k: v for k, v in out[name].items() if k not in ("agreement", "outcomes_per_trial")}), out[name]["agreement"]["overall"], flush=True)
    # the same setting on one of the two devices, same process (the baseline for the sharded figure)
    row = measure_setting(mjx, tw, batch, best["setting"], chunk, ref)
    out["one device (same process), " + best["name"]] = row
    print("one device", row["env_steps_per_s"], flush=True)
    return out


# --------------------------------------------------------------------------- report

def markdown(res: dict) -> str:
    lines = []
    for key, prof in res.get("profile", {}).items():
        lines += [f"\nProfile, {key}: batch {prof['batch']}, {prof['state']}; whole step {prof['whole_step_ms']} ms "
                  f"(sum of stages {prof['sum_of_stages_ms']} ms); {prof['contact_slots']} contact slots, "
                  f"{prof['constraint_rows']} constraint rows", "", "| stage | ms per call | share of step | XLA GFLOP |", "|---|---|---|---|"]
        for r in prof["stages"]:
            gflop = "n/a" if r["xla_flops"] is None else f"{r['xla_flops'] / 1e9:.4f}"  # XLA gave no estimate
            lines.append(f"| {r['stage']} | {r['ms']:.3f} | {100 * r['share_of_step']:.1f} % | {gflop} |")
    nat = res.get("native")
    rows = dict(res.get("settings", {}))
    rows.update(res.get("x64", {}))
    for k, v in res.get("shard", {}).items():
        if isinstance(v, dict) and "env_steps_per_s" in v:
            rows[k] = v
    if rows:
        lines += ["", "| setting | batch | env-steps/s | trials/s (sim) | vs native 2 thr | compile s | agreement | success / slipped / missed agreement |",
                  "|---|---|---|---|---|---|---|---|"]
        if nat:
            lines.append(f"| native MuJoCo, mujoco.rollout, 2 threads | {nat['batch']} | {nat['env_steps_per_s']:.0f} | {nat['trials_per_s_sim']:.1f} | 1x | - | - | - |")
        for k, r in rows.items():
            a = r["agreement"]
            per = " / ".join(f"{a['per_native_class'][c]['share'] * 100:.0f} %" if c in a["per_native_class"] else "-" for c in ("success", "slipped", "missed"))
            slow = f"{nat['env_steps_per_s'] / r['env_steps_per_s']:.1f}x slower" if nat else "-"
            lines.append(f"| {k} | {r['batch']} | {r['env_steps_per_s']:.0f} | {r['trials_per_s_sim']:.1f} | {slow} | {r['trace_s'] + r['compile_s']:.1f} "
                         f"| {100 * a['overall']:.1f} % | {per} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", nargs="+", default=["profile", "settings"], choices=["profile", "settings", "shard", "large", "x64"])
    ap.add_argument("--settings", nargs="*", default=None, help="names from SETTINGS (default: all)")
    ap.add_argument("--trials", type=int, default=128)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--large-batch", type=int, default=256)
    ap.add_argument("--best", default="Newton 10/10", help="setting used by the shard and large parts")
    ap.add_argument("--table", action="store_true", help="only print the tables of the result file")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="result file (parts merge into it)")
    args = ap.parse_args()
    out_path = args.out
    res = json.loads(out_path.read_text()) if out_path.is_file() else {}
    if args.table:
        print(markdown(res))
        return
    from importlib import metadata

    import jax

    from sr_mjx.common.mjx import amendments, mjx
    from sr_mjx.common.mjx_sat_matmul import rules_for_trace
    from sr_mjx.common.mjx_settings import GRASP_TRIALS

    res.update({"study": "mjx_settings", "mjx_amendments": amendments(GRASP_TRIALS.edge_rules), "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
                "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "loadavg_at_start": [round(x, 2) for x in os.getloadavg()]},
                "versions": {p: metadata.version(p) for p in ("jax", "jaxlib", "mujoco", "mujoco-mjx")},
                "notes": ["MJX float32 (float64 in the x64 part), native float64", "compile_s: XLA compile of the jitted step (trace_s apart), persistent compilation cache off",
                          "run times: the full trial timeline in Python-looped calls (or lax.scan chunks), host transfers of the marks included",
                          "agreement: classify() outcomes of MJX vs native on the same trials; per_native_class: share of native's class MJX reproduces",
                          "the machine's 2 cores were shared with other work: loadavg recorded per part"]})
    tw, batch, info = trial_setup(args.trials)
    res["world"] = info
    ref, nat = native_reference(tw, batch)
    res["native"] = nat  # the latest; every run's native figure is kept in native_runs (the shared CPU's load varies)
    res.setdefault("native_runs", []).append({"parts": args.parts, "settings": args.settings, "loadavg": [round(x, 2) for x in os.getloadavg()], **nat})
    print("native", nat, flush=True)

    def save():
        atomic_write_json(out_path, res)

    save()
    with rules_for_trace(GRASP_TRIALS.edge_rules):  # every MJX step below is traced with the trials' rule
        if "profile" in args.parts:
            res.setdefault("profile", {})
            for key in ("defaults (Newton 100/50)", args.best):
                t0 = time.perf_counter()
                res["profile"][key] = prof = profile_stages(mjx, tw, batch, SETTINGS[key], args.batch)
                prof["loadavg"] = [round(x, 2) for x in os.getloadavg()]
                print("profile", key, f"{time.perf_counter() - t0:.0f} s", json.dumps(prof["stages"]), prof["whole_step_ms"], flush=True)
                save()
        if "settings" in args.parts:
            res.setdefault("settings", {})
            for key in args.settings or list(SETTINGS):
                t0 = time.perf_counter()
                row = measure_setting(mjx, tw, batch, SETTINGS[key], args.batch, ref)
                row["loadavg"] = [round(x, 2) for x in os.getloadavg()]
                if SETTINGS[key].get("cone") == "elliptic":  # also against native on the elliptic model
                    m_el = copy.copy(tw.model)
                    m_el.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
                    ref_el, nat_el = native_reference(tw, batch, m_el, reps=1)
                    row["native_elliptic"] = {"outcomes": nat_el["outcomes"], "agreement_with_native_pyramidal": agreement(ref, ref_el)["overall"]}
                    row["agreement_vs_native_elliptic"] = agreement(ref_el, np.array(row["outcomes_per_trial"]))
                res["settings"][key] = row
                print(key, f"{time.perf_counter() - t0:.0f} s", json.dumps({k: v for k, v in row.items() if k not in ("agreement", "setting", "outcomes_per_trial", "native_elliptic", "agreement_vs_native_elliptic")}),
                      row["agreement"]["overall"], row["agreement"]["disagreements"], flush=True)
                save()
        if "large" in args.parts:
            n = args.large_batch
            tw2, batch2, _ = trial_setup(n)
            ref2, nat2 = native_reference(tw2, batch2)
            row = measure_setting(mjx, tw2, batch2, SETTINGS[args.best], n, ref2)
            row["native_same_batch"] = nat2
            row["loadavg"] = [round(x, 2) for x in os.getloadavg()]
            res.setdefault("settings", {})[f"{args.best}, batch {n}"] = row
            print("large", json.dumps({k: v for k, v in row.items() if k not in ("agreement", "outcomes_per_trial")}), row["agreement"]["overall"], flush=True)
            save()
        if "shard" in args.parts:
            res["shard"] = shard_part(tw, batch, ref, args.batch, {"name": args.best, "setting": SETTINGS[args.best]})
            res["shard"]["xla_flags"] = os.environ.get("XLA_FLAGS", "")
            res["shard"]["loadavg"] = [round(x, 2) for x in os.getloadavg()]
            save()
        if "x64" in args.parts:
            if not jax.config.jax_enable_x64:
                raise SystemExit("the x64 part needs JAX_ENABLE_X64=1 in the environment")
            for key in (args.best, "defaults (Newton 100/50)"):
                row = measure_setting(mjx, tw, batch, SETTINGS[key], args.batch, ref)
                row["loadavg"] = [round(x, 2) for x in os.getloadavg()]
                res.setdefault("x64", {})[f"{key}, float64"] = row
                print("x64", key, json.dumps({k: v for k, v in row.items() if k not in ("agreement", "outcomes_per_trial")}), row["agreement"]["overall"], flush=True)
                save()
    print(markdown(res))


if __name__ == "__main__":
    main()

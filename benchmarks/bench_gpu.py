#!/usr/bin/env python
"""MJX at GPU batch sizes: grasp trials and scene settling with ``jit(vmap(mjx.step))`` at batch
1k-32k on whatever device JAX has (a GPU when the CUDA wheels are installed), env-steps/s and
trials (candidates)/s, beside the native CPU figures of the same worlds, plus the outcome
agreement of the MJX trials with native MuJoCo on a subsample.

On a GPU machine, in the project's virtual environment::

    python -m pip install "jax[cuda12]==0.7.0"     # CUDA wheels matching the pinned jax/jaxlib 0.7.0
    python benchmarks/bench_gpu.py                   # writes benchmarks/results/gpu.json

``--tiny`` runs every workload at batch 8 for a few steps on any machine (the CPU test of this
script, so it cannot rot); its figures mean nothing. The benchmark's whole-robot execution stage
runs the default set's first scene's first pick, replicated to each batch size, on the scene's MJX
twin (``bench_mjx_execution.execution_workload``; its agreement with native is
``bench_mjx_execution.py``'s job). The settle model holds ``--settle-objects`` proxies as their
convex parts (``--settle-geometry``; the 16 proxies' 42 parts world has not been compiled on MJX
on the 2-core CPU, where the 16 scans' hull world took over 19 minutes and did not finish:
``--settle-objects 5`` is the measured size, ``bench_mjx_settle_agreement.py``).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"


def device_description() -> dict:
    import jax

    devs = jax.devices()
    return {"backend": jax.default_backend(), "devices": [getattr(d, "device_kind", str(d)) for d in devs], "count": len(devs)}


def trial_workload(batches: list[int], steps: int | None, agreement_n: int) -> dict:
    from sr_mjx.assets.gripper import FETCH_GRIPPER
    from sr_mjx.assets.objects import load_object
    from sr_mjx.grasps.sampling import generate_grasp_set, tabletop_feasible
    from sr_mjx.grasps.trial_world import build_trial_world
    from sr_mjx.grasps.trials import OUTCOMES, TrialBatch, classify, make_trials, run_mjx, run_native, subset

    obj = load_object("004_sugar_box", "proxy")
    gs = generate_grasp_set(obj, FETCH_GRIPPER, count=100, seed=0)
    pose = int(np.argmax(tabletop_feasible(gs.poses, obj, FETCH_GRIPPER).sum(axis=0)))
    tw = build_trial_world(FETCH_GRIPPER, obj, pose, geometry="hull")
    base = make_trials(tw, gs.poses, 0.005, np.radians(3), 8, seed=0)
    base = subset(base, np.flatnonzero(~base.table_hit))
    n_steps = base.ctrl.shape[1] if steps is None else min(steps, base.ctrl.shape[1])
    if n_steps < base.ctrl.shape[1]:  # a shortened timeline: the marks past its end are dropped
        base = TrialBatch(base.qpos0, base.ctrl[:, :n_steps], {k: v for k, v in base.marks.items() if v < n_steps},
                          base.grasp_world, base.table_hit)
    out = {"object": obj.object_id, "geometry": "32-vertex hull, Fetch gripper", "steps_per_trial": int(n_steps), "mjx": {}, "native_cpu": {}}
    for b in batches:
        rows = np.arange(b) % len(base.qpos0)
        batch = subset(base, rows)
        t0 = time.perf_counter()
        run_mjx(tw, batch)  # first call: compile for this batch size
        t_first = time.perf_counter() - t0
        t0 = time.perf_counter()
        run_mjx(tw, batch)
        dt = time.perf_counter() - t0
        out["mjx"][str(b)] = {"first_call_s_incl_compile": round(t_first, 2), "sim_s": round(dt, 3),
                              "env_steps_per_s": round(b * n_steps / dt, 1), "trials_per_s": round(b / dt, 1)}
        print("trials mjx", b, out["mjx"][str(b)], flush=True)
    nb = min(512, max(batches))
    batch = subset(base, np.arange(nb) % len(base.qpos0))
    run_native(tw, subset(batch, np.arange(min(nb, 8))), 2)
    t0 = time.perf_counter()
    run_native(tw, batch, os.cpu_count())
    dt = time.perf_counter() - t0
    out["native_cpu"] = {"batch": nb, "threads": os.cpu_count(), "env_steps_per_s": round(nb * n_steps / dt, 1), "trials_per_s": round(nb / dt, 1)}
    if steps is None and agreement_n:
        sub = subset(base, np.arange(min(agreement_n, len(base.qpos0))))
        a = classify(tw, sub, run_mjx(tw, sub))
        r = classify(tw, sub, run_native(tw, sub))
        out["agreement_with_native"] = {"trials": len(a), "share": round(float(np.mean(a == r)), 4),
                                        "mjx_outcomes": dict(zip(OUTCOMES, np.bincount(a, minlength=len(OUTCOMES)).tolist())),
                                        "native_outcomes": dict(zip(OUTCOMES, np.bincount(r, minlength=len(OUTCOMES)).tolist()))}
    return out


def settle_workload(batches: list[int], steps: int, n_objects: int, geometry: str = "parts") -> dict:
    from sr_mjx.assets.catalogue import object_ids
    from sr_mjx.assets.objects import load_object
    from sr_mjx.common.mjx_settings import SETTLE
    from sr_mjx.scenes.settle import SettleWorld
    from sr_mjx.world.sim import rollout
    from sr_mjx.world.table import TableSpec

    models = [load_object(o, "proxy") for o in object_ids()[:n_objects]]
    table = TableSpec()
    sw = SettleWorld(models, table, variant="mjx", mjx_object_geometry=geometry)
    native = SettleWorld(models, table, variant="native")
    k = min(5, n_objects)
    rng = np.random.default_rng(0)

    def qpos_batch(world, b):
        rows = []
        for i in range(b):
            objs = rng.choice(n_objects, k, replace=False)
            xy = np.stack([np.full(k, 0.6), np.linspace(-0.4, 0.4, k)], axis=1) + rng.uniform(-0.01, 0.01, (k, 2))
            rows.append(world.candidate_qpos(objs, np.zeros(k, int), rng.uniform(0, 6.28, k), xy)[0])
        return np.array(rows)

    out = {"objects_in_model": n_objects, "mjx_object_geometry": geometry, "mjx_settings": repr(SETTLE), "placed_per_candidate": k, "steps": steps, "mjx": {}, "native_cpu": {}}
    m = sw.world.model
    for b in batches:
        q = qpos_batch(sw, b)
        zeros_v, zeros_u = np.zeros((b, m.nv)), np.zeros((b, m.nu))
        t0 = time.perf_counter()
        rollout(sw.world, q, zeros_v, zeros_u, 1, backend="mjx", mjx_settings=SETTLE)  # the scene settle's MJX settings
        t_first = time.perf_counter() - t0
        t0 = time.perf_counter()
        rollout(sw.world, q, zeros_v, zeros_u, steps, backend="mjx", mjx_settings=SETTLE)
        dt = time.perf_counter() - t0
        out["mjx"][str(b)] = {"first_call_s_incl_compile": round(t_first, 2), "sim_s": round(dt, 3),
                              "env_steps_per_s": round(b * steps / dt, 1), "candidates_per_s_full_0_5_s": round(b * steps / dt / 250, 1)}
        print("settle mjx", b, out["mjx"][str(b)], flush=True)
    nb = min(256, max(batches))
    q = qpos_batch(native, nb)
    nm = native.world.model
    t0 = time.perf_counter()
    rollout(native.world, q, np.zeros((nb, nm.nv)), np.zeros((nb, nm.nu)), steps, backend="native")
    dt = time.perf_counter() - t0
    out["native_cpu"] = {"batch": nb, "env_steps_per_s": round(nb * steps / dt, 1)}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiny", action="store_true", help="batch 8, a few steps, 3 settle objects: the CPU smoke run")
    ap.add_argument("--batches", type=int, nargs="+", default=[1024, 4096, 16384, 32768])
    ap.add_argument("--settle-objects", type=int, default=16, help="objects in the settle model (16: the job's model)")
    ap.add_argument("--settle-geometry", choices=("parts", "hull"), default="parts",
                    help="the MJX settle model's objects: their convex parts (SettleWorld's default, the native shapes) or one 32-vertex hull each")
    ap.add_argument("--workloads", default="trials,settle,execution", help="comma-separated subset of trials, settle, execution")
    ap.add_argument("--out", default=str(RESULTS / "gpu.json"))
    args = ap.parse_args()
    batches = [8] if args.tiny else args.batches
    from importlib import metadata

    from sr_mjx.common.mjx import amendments
    from sr_mjx.common.mjx_settings import EXECUTION, GRASP_TRIALS, SETTLE

    report = {"benchmark": "bench_gpu", "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "tiny": args.tiny, "device": device_description(),
              "machine": {"cpus": os.cpu_count(), "platform": platform.platform()},
              "versions": {p: metadata.version(p) for p in ("jax", "jaxlib", "mujoco", "mujoco-mjx")},
              "mjx_code": {"trials": amendments(GRASP_TRIALS.edge_rules), "settle": amendments(SETTLE.edge_rules),
                           "execution": amendments(EXECUTION.edge_rules)}}
    workloads = set(args.workloads.split(","))
    if "trials" in workloads:
        report["trials"] = trial_workload(batches, 5 if args.tiny else None, 0 if args.tiny else 256)
    if "settle" in workloads:
        report["settle"] = settle_workload(batches, 3 if args.tiny else 250, 3 if args.tiny else args.settle_objects, args.settle_geometry)
    if "execution" in workloads:
        from bench_mjx_execution import execution_workload  # this directory is on sys.path when run as a script

        report["execution"] = execution_workload(batches, 3 if args.tiny else None)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=1))
    print(json.dumps({k: report[k] for k in ("device", "tiny")}))


if __name__ == "__main__":
    main()

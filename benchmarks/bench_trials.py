#!/usr/bin/env python
"""Grasp-trial throughput: native MuJoCo rollout (1 and 2 threads) and MJX jit(vmap) (several
batch sizes, compile apart) on the same simulated trials (same model: object as a 32-vertex hull),
outcome agreement between them, and (``--database``) the time to score the grasp database of the
issue (16 objects x 100 grasps x 10 perturbations) on the default backend. Run by hand; writes
benchmarks/results/trials.json.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from sr_mjx.assets.catalogue import object_ids
from sr_mjx.assets.gripper import FETCH_GRIPPER
from sr_mjx.assets.objects import load_object
from sr_mjx.grasps.sampling import generate_grasp_set, tabletop_feasible
from sr_mjx.grasps.trial_world import build_trial_world
from sr_mjx.grasps.trials import (
    OUTCOMES,
    classify,
    make_trials,
    run_mjx,
    run_native,
    score_grasp_set,
    subset,
)

RESULTS = Path(__file__).resolve().parent / "results"


def table_free_batch(tw, poses, n: int, seed: int = 0):
    """``n`` simulated (table-free) trials: grasps x perturbations, the table-collision ones dropped."""
    b = make_trials(tw, poses, 0.005, np.radians(3), 8, seed=seed)
    free = np.flatnonzero(~b.table_hit)
    if len(free) < n:
        raise SystemExit(f"only {len(free)} table-free trials, need {n}")
    return subset(b, free[:n])


def sugar_box_trials(n: int):
    """The benchmark's workload: the sugar-box proxy as a 32-vertex hull in its stable pose with
    the most table-feasible grasps, the Fetch gripper, ``n`` table-free trials of its 100 grasps.
    Returns (object, stable pose index, trial world, trials)."""
    obj = load_object("004_sugar_box", "proxy")
    gs = generate_grasp_set(obj, FETCH_GRIPPER, count=100, seed=0)
    pose = int(np.argmax(tabletop_feasible(gs.poses, obj, FETCH_GRIPPER).sum(axis=0)))
    tw = build_trial_world(FETCH_GRIPPER, obj, pose, geometry="hull")
    return obj, pose, tw, table_free_batch(tw, gs.poses, n)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--mjx-batches", type=int, nargs="+", default=[64, 256])
    ap.add_argument("--database", action="store_true", help="also score 16 objects x 100 grasps x 10 perturbations natively")
    args = ap.parse_args()
    obj, pose, tw, batch = sugar_box_trials(512)
    out = {"benchmark": "trials", "machine": {"cpus": os.cpu_count()}, "object": obj.object_id, "stable_pose": pose,
           "geometry": "32-vertex hull (same model on both backends)", "steps_per_trial": int(batch.ctrl.shape[1]),
           "timestep_s": float(tw.model.opt.timestep), "note": "every trial here is simulated (table-collision trials are decided geometrically and never simulated)",
           "native": {}, "mjx": {}}
    for threads in (1, 2):
        run_native(tw, subset(batch, np.arange(8)), threads)  # pool start-up
        t0 = time.perf_counter()
        states = run_native(tw, batch, threads)
        t_sim = time.perf_counter() - t0
        t0 = time.perf_counter()
        native_out = classify(tw, batch, states)
        t_cls = time.perf_counter() - t0
        out["native"][str(threads)] = {"trials": len(native_out), "sim_s": round(t_sim, 3), "classify_s": round(t_cls, 3),
                                       "trials_per_s": round(len(native_out) / (t_sim + t_cls), 1),
                                       "outcomes": dict(zip(OUTCOMES, np.bincount(native_out, minlength=len(OUTCOMES)).tolist()))}
        print("native", threads, out["native"][str(threads)], flush=True)
    for b in args.mjx_batches:
        sub = subset(batch, np.arange(b))
        t0 = time.perf_counter()
        run_mjx(tw, sub)  # includes compile for this batch shape
        t_first = time.perf_counter() - t0
        t0 = time.perf_counter()
        st = run_mjx(tw, sub)
        t_sim = time.perf_counter() - t0
        mo = classify(tw, sub, st)
        ref = classify(tw, sub, run_native(tw, sub))
        out["mjx"][str(b)] = {"trials": len(mo), "first_call_s_incl_compile": round(t_first, 2), "sim_s": round(t_sim, 2),
                              "trials_per_s": round(len(mo) / t_sim, 2), "agreement_with_native": float(np.mean(mo == ref))}
        print("mjx", b, out["mjx"][str(b)], flush=True)
    best_mjx = max((v["trials_per_s"] for v in out["mjx"].values()), default=None)
    if best_mjx:
        out["native_2_threads_over_best_mjx"] = round(out["native"]["2"]["trials_per_s"] / best_mjx, 1)
    if args.database:
        # the database: 16 objects x 100 grasps x 10 perturbations, each object in its most
        # probable stable pose (the all-pose database is scripts/make_grasp_db.py)
        t_gen = t_score = 0.0
        total = simulated = 0
        for oid in object_ids():
            o = load_object(oid, "proxy")
            t0 = time.perf_counter()
            g = generate_grasp_set(o, FETCH_GRIPPER, count=100, seed=0)
            t_gen += time.perf_counter() - t0
            t0 = time.perf_counter()
            res = score_grasp_set(g, o, FETCH_GRIPPER, n_perturb=10, stable_poses=[0])
            t_score += time.perf_counter() - t0
            total += res.size
            simulated += g.meta["scoring"]["trials_simulated"]
        out["database"] = {"objects": 16, "grasps": 100, "perturbations": 10, "stable_pose": "most probable (index 0)", "trials": total,
                           "trials_simulated": simulated, "generate_s": round(t_gen, 1), "score_s": round(t_score, 1),
                           "total_s": round(t_gen + t_score, 1)}
        print("database", out["database"], flush=True)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "trials.json").write_text(json.dumps(out, indent=1))
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

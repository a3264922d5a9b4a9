#!/usr/bin/env python
"""Grasp-trial throughput: native MuJoCo rollout (1 and 2 threads) and MJX jit(vmap) (several
batch sizes, compile apart) on the same trials (same model: object as a 32-vertex hull), outcome
agreement between them, and the time to score the whole grasp database (16 objects x 100 grasps x
10 perturbations) on the default backend. Run by hand; writes benchmarks/results/trials.json.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from sr_mjx.catalogue import object_ids
from sr_mjx.grasps import generate_grasp_set
from sr_mjx.gripper import FETCH_GRIPPER
from sr_mjx.objects import load_object
from sr_mjx.trials import build_trial_world, classify, make_trials, run_mjx, run_native, score_grasp_set

RESULTS = Path(__file__).resolve().parent / "results"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--mjx-batches", type=int, nargs="+", default=[64, 256])
    ap.add_argument("--database", action="store_true", help="also score 16 x 100 x 10 trials natively")
    args = ap.parse_args()
    obj = load_object("004_sugar_box", "proxy")
    gs = generate_grasp_set(obj, FETCH_GRIPPER, count=64, seed=0)
    tw = build_trial_world(FETCH_GRIPPER, obj, 2, geometry="hull")
    out = {"benchmark": "trials", "machine": {"cpus": os.cpu_count()}, "object": obj.object_id, "steps_per_trial": None, "native": {}, "mjx": {}}
    batch = make_trials(tw, gs.poses, 0.005, 0.05, 4, seed=0)  # 256 trials
    out["steps_per_trial"] = int(batch.ctrl.shape[1])
    for threads in (1, 2):
        t0 = time.perf_counter()
        states = run_native(tw, batch, threads)
        t_sim = time.perf_counter() - t0
        t0 = time.perf_counter()
        native_out = classify(tw, batch, states)
        t_cls = time.perf_counter() - t0
        out["native"][str(threads)] = {"trials": len(native_out), "sim_s": round(t_sim, 3), "classify_s": round(t_cls, 3),
                                       "trials_per_s": round(len(native_out) / (t_sim + t_cls), 1)}
    for b in args.mjx_batches:
        sub = make_trials(tw, gs.poses[: max(1, b // 4)], 0.005, 0.05, 4, seed=0)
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
    if args.database:
        t0 = time.perf_counter()
        total = 0
        for oid in object_ids():
            o = load_object(oid, "proxy")
            g = generate_grasp_set(o, FETCH_GRIPPER, count=100, seed=0)
            res = score_grasp_set(g, o, FETCH_GRIPPER, n_perturb=10)
            total += res.size
            g.save(RESULTS / "graspsets" / f"fetch_gripper-{oid}-proxy.json")
        out["database"] = {"trials": total, "seconds_incl_generation": round(time.perf_counter() - t0, 1)}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "trials.json").write_text(json.dumps(out, indent=1))
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

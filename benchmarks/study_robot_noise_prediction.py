#!/usr/bin/env python
"""Study (issue 18): does a grasp's success under the whole robot's own small errors predict the
robot better than the database's single unperturbed trial?

The oracle runs' like-for-like prediction is ``exact_success_pose<k>``: one unperturbed trial, 0
or 1. The robot reaches each grasp with a measured error (``execution.grasp_position_error_m``:
RMS 1.7 mm over 1,552 executed picks of the pooled replicas, ~1 mm per axis; 0.1 deg), and a
grasp near its holding limit then holds some of the time, which no 0 or 1 can predict. For every
(object, stable pose, offline grasp) executed in the given oracle runs, ``--perturb`` trials of
the database's protocol run with the object shifted N(0, ``--sigma-mm``) per table axis and
turned N(0, ``--yaw-deg``) about the vertical (``grasps.trials.make_trials``, native MuJoCo, the
shipped grasp set's poses); each pick's prediction is then its grasp's success rate, compared
per object with the observed lift rate as ``bench.report.calibration_verdicts`` does, beside the
exact trial's. Writes ``results/robot_noise_prediction_<name>.json``.

    python benchmarks/study_robot_noise_prediction.py --name proxy --runs benchmarks/results/reports/replica_model_based_oracle ...
"""
from __future__ import annotations

import argparse
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from sr_mjx.assets.gripper import FETCH_GRIPPER
from sr_mjx.assets.objects import load_object
from sr_mjx.bench.report import calibration_verdicts, load_run
from sr_mjx.common.errors import SrMjxError
from sr_mjx.common.files import atomic_write_json
from sr_mjx.grasps.database import set_filename
from sr_mjx.grasps.grasp_set import GraspSet
from sr_mjx.grasps.trial_world import trial_world
from sr_mjx.grasps.trials import make_trials, run_trials

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", nargs="+", required=True)
    ap.add_argument("--name", required=True)
    ap.add_argument("--ycb-root", default=None)
    ap.add_argument("--sigma-mm", type=float, nargs="+", default=[1.0, 2.0])
    ap.add_argument("--yaw-deg", type=float, default=0.1)
    ap.add_argument("--perturb", type=int, default=20)
    args = ap.parse_args()
    rows = []
    for d in args.runs:
        settings, rs = load_run(d)
        if settings["pipeline"]["name"] != "model_based_oracle":
            raise SrMjxError(f"{d}: pipeline {settings['pipeline']['name']}; this study compares oracle runs")
        rows += [r for r in rs if r.get("predicted_success_exact") is not None and r["type"] != "SIM" and r["grasp"].startswith("offline:")]
    source = "ycb" if args.ycb_root else "proxy"
    triples = defaultdict(list)
    for r in rows:
        triples[(r["object"], int(r["believed_stable_pose"]))].append(int(r["grasp"].split(":")[1]))
    t0 = time.perf_counter()
    rates: dict[float, dict] = {s: {} for s in args.sigma_mm}
    n_trials = mismatches = 0
    objects = {oid: (load_object(oid, source, args.ycb_root),
                     GraspSet.load(ROOT / "assets" / "grasps" / source / set_filename(FETCH_GRIPPER.name, oid)))
               for oid in sorted({oid for oid, _ in triples})}
    for (oid, k), idx in sorted(triples.items()):
        idx = sorted(set(idx))
        model, gs = objects[oid]
        tw = trial_world(FETCH_GRIPPER, model, k, "parts")
        exact = run_trials(tw, make_trials(tw, gs.poses[idx]), "native") == 0
        stored = gs.scores[f"exact_success_pose{k}"][idx] > 0.5
        mismatches += int((exact != stored).sum())
        for s in args.sigma_mm:
            batch = make_trials(tw, gs.poses[idx], s * 1e-3, np.radians(args.yaw_deg), args.perturb, seed=k)
            ok = (run_trials(tw, batch, "native").reshape(len(idx), args.perturb) == 0).mean(axis=1)
            n_trials += ok.size * args.perturb
            rates[s].update({(oid, k, g): float(v) for g, v in zip(idx, ok)})
        print(oid, k, len(idx), "grasps", f"{time.perf_counter() - t0:.0f} s", flush=True)
    out = {"study": "study_robot_noise_prediction", "name": args.name, "date": time.strftime("%Y-%m-%d"), "runs": args.runs,
           "source": source, "yaw_deg": args.yaw_deg, "perturb": args.perturb, "trials": n_trials,
           "seconds": round(time.perf_counter() - t0, 1), "picks": len(rows),
           "exact_trials_not_reproduced": mismatches, "predictions": {}}
    exact = calibration_verdicts(rows, "predicted_success_exact")
    out["predictions"]["exact_trial"] = [dict(zip(exact[0], r)) for r in exact[1:]]
    for s in args.sigma_mm:
        # each pick's prediction becomes its grasp's rate at this noise; calibration_verdicts reads it from the
        # predicted_success field of these copies
        moved = [{**r, "predicted_success": rates[s][(r["object"], int(r["believed_stable_pose"]), int(r["grasp"].split(":")[1]))]}
                 for r in rows]
        table = calibration_verdicts(moved, "predicted_success")
        out["predictions"][f"sigma_{s:g}mm"] = [dict(zip(table[0], r)) for r in table[1:]]
    print("stored exact trials not reproduced:", mismatches)
    for name, table in out["predictions"].items():
        objs = table[:-1]
        print(name, "ALL gap", table[-1]["gap"], "within 10 (point):", sum(abs(r["gap"]) <= 0.10 for r in objs), "of", len(objs),
              "verdicts", {v: sum(r["verdict"] == v for r in objs) for v in ("within", "undecided", "outside")},
              "furthest", sorted(((round(r["gap"], 3), r["object"]) for r in objs), key=lambda t: -abs(t[0]))[:3])
    atomic_write_json(RESULTS / f"robot_noise_prediction_{args.name}.json", out)


if __name__ == "__main__":
    main()

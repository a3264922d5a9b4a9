#!/usr/bin/env python
"""Issue 18's per-object calibration with enough picks to decide it: the grasp database's
like-for-like prediction against the whole robot's observed lift rate, pooled over several
benchmark runs of the same kind (e.g. SceneReplica-20 replicas screened with different seeds:
the same object lists and pick orders, other poses), so each object has ~50 executed grasps
instead of ~12.

Per object the verdict comes from the observed rate's Wilson 95 % interval
(``bench.report.calibration_verdicts``): ``within`` 10 points of the prediction, ``outside``, or
``undecided``. Oracle runs are compared with each grasp's unperturbed trial
(``predicted_success_exact``), ``model_based_trial_noise`` runs with the score under the
database's noise. Writes ``results/calibration_pooled/<name>.json``, ``.csv`` and
``_reliability.png``.

    sr-mjx scenes replica --out out/rep_s1 --seed 1      # and seeds 2, 3
    sr-mjx bench run --scenes out/rep_s1/scenes_replica.json --out out/bench_rep_s1
    python benchmarks/bench_calibration_pooled.py --name replica_proxy_oracle --runs benchmarks/results/reports/replica_model_based_oracle out/bench_rep_s1 ...
"""
from __future__ import annotations

import argparse
import csv
import io
import time
from pathlib import Path

from sr_mjx.bench.report import calibration_bins, calibration_verdicts, load_run, reliability_png
from sr_mjx.common.errors import SrMjxError
from sr_mjx.common.files import atomic_write_json, atomic_write_text

RESULTS = Path(__file__).resolve().parent / "results" / "calibration_pooled"


def like_for_like_field(settings: dict) -> str:
    """The record field that predicts a run's lifts like for like (see the module docstring)."""
    pipe = settings["pipeline"]
    noise = pipe["perception"]
    if pipe["grasps"] != "model_based":
        raise SrMjxError(f"pipeline {pipe['name']} is model-free: its grasps have no database prediction")
    if all(noise[k] == 0 for k in ("sigma_xy_m", "sigma_z_m", "sigma_rot_rad", "miss_prob")):
        return "predicted_success_exact"
    if pipe["name"] == "model_based_trial_noise":
        return "predicted_success"
    raise SrMjxError(f"pipeline {pipe['name']}: its pose noise is not the database's, so no prediction is like for like")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", nargs="+", required=True, help="benchmark run directories (run.json + picks.jsonl)")
    ap.add_argument("--name", required=True)
    ap.add_argument("--band", type=float, default=0.10)
    args = ap.parse_args()
    rows, runs, fields = [], [], set()
    for d in args.runs:
        settings, rs = load_run(d)
        field = like_for_like_field(settings)
        fields.add(field)
        one = calibration_verdicts(rs, field, args.band)
        runs.append({"dir": str(d), "scenes_sha256": settings["scenes_sha256"], "pipeline": settings["pipeline"]["name"],
                     "picks": len(rs), "all": dict(zip(one[0], one[-1])),
                     "objects_within_point": sum(abs(r[6]) <= args.band for r in one[1:-1]), "objects": len(one) - 2})
        rows += rs
    if len(fields) != 1:
        raise SrMjxError(f"the runs mix predictions {sorted(fields)}; pool oracle runs or trial-noise runs, not both")
    if len({r["scenes_sha256"] for r in runs}) != len(runs):
        raise SrMjxError("two runs share a scene file: pooling them would count the same picks twice")
    field = fields.pop()
    table = calibration_verdicts(rows, field, args.band)
    head, body = table[0], table[1:]
    objects = body[:-1]
    bins = calibration_bins(rows)
    summary = {"benchmark": "bench_calibration_pooled", "name": args.name, "date": time.strftime("%Y-%m-%d"),
               "prediction": field, "band": args.band, "runs": runs, "picks": len(rows),
               "objects": [dict(zip(head, r)) for r in objects], "all": dict(zip(head, body[-1])),
               "verdicts": {v: sum(r[7] == v for r in objects) for v in ("within", "undecided", "outside")},
               "objects_within_point": sum(abs(r[6]) <= args.band for r in objects),
               "bins": [dict(zip(bins[0], b)) for b in bins[1:]]}
    RESULTS.mkdir(parents=True, exist_ok=True)
    atomic_write_json(RESULTS / f"{args.name}.json", summary)
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(table)
    atomic_write_text(RESULTS / f"{args.name}.csv", buf.getvalue())
    reliability_png(rows, RESULTS / f"{args.name}_reliability.png")
    for r in table:
        print(*r, sep="\t")
    print("verdicts", summary["verdicts"], "point estimates within the band:", summary["objects_within_point"], "of", len(objects))


if __name__ == "__main__":
    main()

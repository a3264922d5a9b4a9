"""The file-based estimator path at scale: an oracle run over a scene set, ``bench export`` of all
its steps (timed), the exported truth handed back through ``--poses`` as a perfect estimator
would (camera frame, from ``truth/truth.json``), and the two runs compared record by record.

    python benchmarks/bench_export_roundtrip.py --scenes out/main/scenes_selected.json \
        --out out/export_roundtrip [--reset-between-picks]

Writes ``benchmarks/results/export_roundtrip.json``: export seconds per step, the runs' walls,
and how many records agree (object, type, grasp, success; poses after within 0.1 mm).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np


def main() -> None:
    from sr_mjx.bench.export import export_run
    from sr_mjx.bench.run import BenchmarkRun, parse_row
    from sr_mjx.common.files import atomic_write_json
    from sr_mjx.common.jsonl import read_jsonl

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="out/main/scenes_selected.json")
    ap.add_argument("--out", default="out/export_roundtrip")
    ap.add_argument("--reset-between-picks", action="store_true")
    ap.add_argument("--result", default="benchmarks/results/export_roundtrip.json")
    args = ap.parse_args()
    out = Path(args.out)
    walls = {}
    t0 = time.perf_counter()
    base = BenchmarkRun(args.scenes, out / "oracle", "model_based_oracle", reset_between_picks=args.reset_between_picks)
    reused = (out / "oracle" / "run.json").is_file()
    base.run(resume=reused, progress=False)
    walls["oracle_run_s"] = time.perf_counter() - t0  # a reused (finished) run only reads its records
    t0 = time.perf_counter()
    exp = export_run(out / "oracle", out / "export", progress=False)
    walls["export_s"] = time.perf_counter() - t0
    template = json.loads((out / "export" / "poses_template.json").read_text())
    truth = {(s["scene_id"], s["order"], s["seed"], s["step"]): s for s in json.loads((out / "export" / "truth" / "truth.json").read_text())["steps"]}
    for s in template["steps"]:
        s["objects"] = truth[(s["scene_id"], s["order"], s["seed"], s["step"])]["poses_camera"]
    (out / "perfect_poses.json").write_text(json.dumps(template))
    t0 = time.perf_counter()
    files = BenchmarkRun(args.scenes, out / "poses", "model_based_oracle", reset_between_picks=args.reset_between_picks,
                         pose_file=out / "perfect_poses.json")
    files.run(resume=(out / "poses" / "run.json").is_file(), progress=False)
    walls["pose_file_run_s"] = time.perf_counter() - t0
    a = {(r["scene_id"], r["order"], r["order_index"]): r for r in read_jsonl(out / "oracle" / "picks.jsonl", parse_row)}
    b = {(r["scene_id"], r["order"], r["order_index"]): r for r in read_jsonl(out / "poses" / "picks.jsonl", parse_row)}
    same_verdict = sum((a[k]["object"], a[k]["type"], a[k]["grasp"], a[k]["pick_place_success"])
                       == (b[k]["object"], b[k]["type"], b[k]["grasp"], b[k]["pick_place_success"]) for k in a)
    same_poses = sum(all(np.allclose(b[k]["poses_after"].get(o, np.inf), p, atol=1e-4) for o, p in a[k]["poses_after"].items())
                     for k in a)
    diverged = sum(bool((b[k].get("estimate_file") or {}).get("diverged")) for k in b)
    result = {"scenes": args.scenes, "reset_between_picks": args.reset_between_picks, "oracle_run_reused": reused, "picks": len(a), "steps_exported": exp["steps"],
              "export_s_per_step": round(walls["export_s"] / max(1, exp["steps"]), 4), **{k: round(v, 2) for k, v in walls.items()},
              "same_verdict": same_verdict, "same_poses_after": same_poses, "pose_file_steps_marked_diverged": diverged,
              "placed": {"oracle": sum(r["pick_place_success"] for r in a.values()),
                         "pose_file": sum(r["pick_place_success"] for r in b.values())},
              "max_target_add_s_m_pose_file": max((r["target_add_s_m"] or 0.0) for r in b.values())}
    atomic_write_json(args.result, result)
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()

"""Benchmark throughput: one pipeline, both orders, every scene of a set (200 picks for 20 scenes),
batched (planning on a process pool, the executions of a round as one threaded rollout) against a
sequential baseline (one process, one thread), and the time per stage. Both runs must write the
same records (the same seed gives identical picks). Results: benchmarks/results/bench_episodes.json.

    python benchmarks/bench_episodes.py --scenes out/scenes/scenes_selected.json
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(scenes, out: Path, pipeline: str, workers: int, threads: int, grasps) -> dict:
    from sr_mjx.bench.run import BenchmarkRun

    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    r = BenchmarkRun(scenes, out, pipeline, orders="nearest_first,random", workers=workers, threads=threads, grasp_dir=grasps)
    summary = r.run(progress=False)
    wall = time.perf_counter() - t0
    rows = [json.loads(line) for line in (out / "picks.jsonl").read_text().splitlines()]
    return {"workers": workers, "threads": threads, "wall_s": round(wall, 2), "picks": summary["picks"],
            "picks_per_s": round(summary["picks"] / wall, 3), "stage_s": summary["timing"]["seconds"],
            "pick_place_success": summary["pick_place_success"], "grasp_success": summary["grasp_success"],
            "rows": [{k: v for k, v in row.items() if k != "plan_s"} for row in rows]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default=str(ROOT / "out" / "scenes" / "scenes_selected.json"))
    ap.add_argument("--pipeline", default="model_based_oracle")
    ap.add_argument("--grasps", default=None, help="grasp-set directory (default: the scene file's grasps/)")
    ap.add_argument("--work", default="/tmp/sr_mjx_bench_episodes")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "bench_episodes.json"))
    args = ap.parse_args()
    cores = os.cpu_count() or 1
    batched = run(args.scenes, Path(args.work) / "batched", args.pipeline, cores, cores, args.grasps)
    sequential = run(args.scenes, Path(args.work) / "sequential", args.pipeline, 1, 1, args.grasps)
    same = batched.pop("rows") == sequential.pop("rows")
    result = {"benchmark": "bench_episodes", "machine": {"cpus": cores}, "backend": "native", "scenes": args.scenes,
              "pipeline": args.pipeline, "batched": batched, "sequential": sequential,
              "speedup": round(sequential["wall_s"] / batched["wall_s"], 2), "identical_records": same,
              "target": {"batched_wall_s_max": 120, "speedup_min": 3.0}}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()

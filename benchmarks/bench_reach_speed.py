#!/usr/bin/env python
"""The reach map's time, this checkout side by side with an earlier revision, in one run.

Each revision runs in its own fresh process (one after the other, never sharing the cores),
imports ``sr_mjx`` from its own tree (the baseline from a temporary ``git worktree``), computes the
default-table map of each robot twice (the first call includes the JAX compile, read from the
persistent compilation cache when warm) and saves the reachable verdicts, which the parent then
compares target by target. Default settings of ``ReachConfig`` (1 cm grid, 3 heights, 8 yaws).
For scale, the current code is also run with another random seed: the map's own seed-to-seed
agreement is what a change of numerics or seed order can be expected to move.

    python benchmarks/bench_reach_speed.py [--baseline d689310] [--robots fetch,panda]

Writes ``benchmarks/results/reach_speed.json``.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"

CHILD = r"""
import json, sys, time
import numpy as np
from sr_mjx.reach.map import ReachConfig, compute_reach_map
robot, out, seed = sys.argv[1], sys.argv[2], int(sys.argv[3])
config = ReachConfig(seed=seed)
t0 = time.perf_counter(); compute_reach_map(robot, config=config); first = time.perf_counter() - t0
t0 = time.perf_counter(); m = compute_reach_map(robot, config=config); steady = time.perf_counter() - t0
np.save(out, m.reachable)
print(json.dumps({"first_call_s": round(first, 2), "steady_s": round(steady, 2), "targets_solved": m.meta["targets_solved"],
                  "repaired_targets": m.meta["repaired_targets"], "collision_check_s": m.meta["collision_check_s"],
                  "reachable_fraction": round(float(m.reachable.mean()), 4)}))
"""


def run_child(tree: Path, robot: str, out: Path, seed: int = 0) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    res = subprocess.run([sys.executable, "-c", CHILD, robot, str(out), str(seed)], cwd=tree, env=env, capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--baseline", default="d689310", help="git revision to compare with (default: the code before the reach-map speed work)")
    ap.add_argument("--robots", default="fetch,panda")
    args = ap.parse_args()
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()
    dirty = bool(subprocess.run(["git", "status", "--porcelain", "sr_mjx"], cwd=ROOT, capture_output=True, text=True).stdout.strip())
    result = {"benchmark": "reach_speed", "date": time.strftime("%Y-%m-%d"), "cpus": os.cpu_count(), "backend": "JAX on CPU (float32)",
              "baseline": args.baseline, "current": head + ("+uncommitted" if dirty else ""), "robots": {}}
    with tempfile.TemporaryDirectory() as tmp:
        base_tree = Path(tmp) / "baseline"
        subprocess.run(["git", "worktree", "add", "--detach", str(base_tree), args.baseline], cwd=ROOT, check=True, capture_output=True)
        try:
            for robot in args.robots.split(","):
                row = {}
                for name, tree, seed in (("before", base_tree, 0), ("after", ROOT, 0), ("after_seed_1", ROOT, 1)):
                    out = Path(tmp) / f"{robot}_{name}.npy"
                    row[name] = run_child(tree, robot, out, seed)
                    print(f"{robot} {name}: {row[name]}", flush=True)
                a, b, c = (np.load(Path(tmp) / f"{robot}_{name}.npy") for name in ("before", "after", "after_seed_1"))
                row["verdicts"] = {"targets": int(a.size), "agreement": round(float((a == b).mean()), 5),
                                   "reachable_only_before": int((a & ~b).sum()), "reachable_only_after": int((b & ~a).sum()),
                                   "after_seed_0_vs_seed_1_agreement": round(float((b == c).mean()), 5)}
                row["speedup_steady"] = round(row["before"]["steady_s"] / row["after"]["steady_s"], 2)
                result["robots"][robot] = row
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base_tree)], cwd=ROOT, capture_output=True)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "reach_speed.json").write_text(json.dumps(result, indent=1) + "\n")
    print(f"{'robot':8s} {'before s':>9s} {'after s':>8s} {'first call before/after s':>26s} {'agreement':>10s} {'seed 0 vs 1':>12s}")
    for robot, row in result["robots"].items():
        print(f"{robot:8s} {row['before']['steady_s']:9.2f} {row['after']['steady_s']:8.2f} "
              f"{row['before']['first_call_s']:12.2f} / {row['after']['first_call_s']:<10.2f} {row['verdicts']['agreement']:10.4f} "
              f"{row['verdicts']['after_seed_0_vs_seed_1_agreement']:12.4f}")


if __name__ == "__main__":
    main()

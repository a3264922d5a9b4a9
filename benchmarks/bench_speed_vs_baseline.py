#!/usr/bin/env python
"""Screening stages timed side by side with an earlier revision, in one run.

Each (stage, revision) runs in its own fresh process, one after the other (never sharing the
cores), importing ``sr_mjx`` from its own tree (the baseline from a temporary ``git worktree``);
the parent compares the two revisions' outputs. Stages:

- ``reach``: the default-table reach map of each robot (``ReachConfig`` defaults: 1 cm grid, 3
  heights, 8 yaws), computed twice (the first call includes the JAX compile, read from the
  persistent compilation cache when warm); the verdicts compared target by target, and for scale
  the current code's own seed-to-seed agreement (seed 0 against seed 1).
- ``sampler``: sampling + footprints + reach (``sample_candidates``, JAX) on the proxies with one
  Fetch reach map for both (the baseline's job map, saved by its child and read by the current
  one, so only the sampler differs), best of 3 timed calls after a compile, at batches 4,096 (a
  job's chunk) and 16,384; the candidates of both revisions compared field by field.

    python benchmarks/bench_speed_vs_baseline.py [--baseline d689310] [--stages reach,sampler] [--robots fetch,panda]

Writes ``benchmarks/results/speed_vs_baseline.json`` (``--out``: another file; the Panda's finger
pads were timed with ``--baseline 80e2a2c --stages reach --robots panda --out
benchmarks/results/reach_panda_pads.json``).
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

REACH_CHILD = r"""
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

SAMPLER_CHILD = r"""
import json, sys, tempfile, time
from pathlib import Path
import jax
import numpy as np
from sr_mjx.assets.catalogue import object_ids
from sr_mjx.assets.objects import load_object
from sr_mjx.reach.map import ReachMap
from sr_mjx.scenes.job import load_or_compute_reach
from sr_mjx.scenes.sampler import SamplerConfig, build_tables, sample_candidates
from sr_mjx.world.table import TableSpec
out, map_path, mode = sys.argv[1], sys.argv[2], sys.argv[3]
if mode == "save":
    with tempfile.TemporaryDirectory() as tmp:
        rmap = load_or_compute_reach(Path(tmp), "fetch", TableSpec(), 0.01)
    rmap.save(map_path)
else:
    rmap = ReachMap.load(map_path)
models = [load_object(o, "proxy") for o in object_ids()]
cfg = SamplerConfig()
tables = build_tables(models, rmap, cfg)
row = {}
for batch in (4096, 16384):
    t0 = time.perf_counter(); sample_candidates(tables, cfg, jax.random.PRNGKey(0), batch); first = time.perf_counter() - t0
    best = 0.0
    for _ in range(3):
        t0 = time.perf_counter(); c = sample_candidates(tables, cfg, jax.random.PRNGKey(1), batch); best = max(best, batch / (time.perf_counter() - t0))
    row[str(batch)] = {"candidates_per_s": round(best), "first_call_s": round(first, 2), "valid_fraction": round(float(c.valid.mean()), 4)}
np.savez(out, *[np.asarray(x) for x in c])
print(json.dumps(row))
"""


def run_child(tree: Path, code: str, *args: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    res = subprocess.run([sys.executable, "-c", code, *args], cwd=tree, env=env, capture_output=True, text=True)
    if res.returncode:
        raise SystemExit(f"child in {tree} failed:\n{res.stderr[-3000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def reach_stage(base_tree: Path, tmp: Path, robots: list[str]) -> dict:
    out = {}
    for robot in robots:
        row = {}
        for name, tree, seed in (("before", base_tree, 0), ("after", ROOT, 0), ("after_seed_1", ROOT, 1)):
            row[name] = run_child(tree, REACH_CHILD, robot, str(tmp / f"{robot}_{name}.npy"), str(seed))
            print(f"reach {robot} {name}: {row[name]}", flush=True)
        a, b, c = (np.load(tmp / f"{robot}_{name}.npy") for name in ("before", "after", "after_seed_1"))
        row["verdicts"] = {"targets": int(a.size), "agreement": round(float((a == b).mean()), 5),
                           "reachable_only_before": int((a & ~b).sum()), "reachable_only_after": int((b & ~a).sum()),
                           "after_seed_0_vs_seed_1_agreement": round(float((b == c).mean()), 5)}
        row["speedup_steady"] = round(row["before"]["steady_s"] / row["after"]["steady_s"], 2)
        out[robot] = row
    return out


def sampler_stage(base_tree: Path, tmp: Path) -> dict:
    row = {}
    for name, tree, mode in (("before", base_tree, "save"), ("after", ROOT, "load")):
        row[name] = run_child(tree, SAMPLER_CHILD, str(tmp / f"sampler_{name}.npz"), str(tmp / "reach_map"), mode)
        print(f"sampler {name}: {row[name]}", flush=True)
    a, b = np.load(tmp / "sampler_before.npz"), np.load(tmp / "sampler_after.npz")
    row["candidates_identical"] = bool(all(np.array_equal(a[k], b[k]) for k in a.files))
    row["speedup_16384"] = round(row["after"]["16384"]["candidates_per_s"] / row["before"]["16384"]["candidates_per_s"], 2)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--baseline", default="d689310", help="git revision to compare with (default: the code before this speed work)")
    ap.add_argument("--stages", default="reach,sampler")
    ap.add_argument("--robots", default="fetch,panda", help="robots of the reach stage")
    ap.add_argument("--out", default=str(RESULTS / "speed_vs_baseline.json"), help="result file (updated in place)")
    args = ap.parse_args()
    stages = args.stages.split(",")
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()
    dirty = bool(subprocess.run(["git", "status", "--porcelain", "sr_mjx"], cwd=ROOT, capture_output=True, text=True).stdout.strip())
    path = Path(args.out)
    result = json.loads(path.read_text()) if path.exists() else {}
    result.update({"benchmark": "speed_vs_baseline", "date": time.strftime("%Y-%m-%d"), "cpus": os.cpu_count(), "backend": "JAX on CPU (float32)",
                   "baseline": args.baseline, "current": head + ("+uncommitted" if dirty else "")})
    with tempfile.TemporaryDirectory() as tmp:
        base_tree = Path(tmp) / "baseline"
        subprocess.run(["git", "worktree", "add", "--detach", str(base_tree), args.baseline], cwd=ROOT, check=True, capture_output=True)
        try:
            if "reach" in stages:
                result["reach"] = reach_stage(base_tree, Path(tmp), args.robots.split(","))
            if "sampler" in stages:
                result["sampler"] = sampler_stage(base_tree, Path(tmp))
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base_tree)], cwd=ROOT, capture_output=True)
    RESULTS.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1) + "\n")
    for robot, row in result.get("reach", {}).items():
        print(f"reach map {robot:6s}: {row['before']['steady_s']:6.2f} s -> {row['after']['steady_s']:5.2f} s "
              f"(first call {row['before']['first_call_s']:.2f} -> {row['after']['first_call_s']:.2f} s), verdict agreement "
              f"{row['verdicts']['agreement']:.4f} (seed 0 vs 1: {row['verdicts']['after_seed_0_vs_seed_1_agreement']:.4f})")
    if "sampler" in result:
        s = result["sampler"]
        print(f"sampler: {s['before']['16384']['candidates_per_s']} -> {s['after']['16384']['candidates_per_s']} candidates/s at 16,384 "
              f"({s['before']['4096']['candidates_per_s']} -> {s['after']['4096']['candidates_per_s']} at 4,096); identical candidates: "
              f"{s['candidates_identical']}")


if __name__ == "__main__":
    main()

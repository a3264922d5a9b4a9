#!/usr/bin/env python
"""Do XLA's CPU compiler flags speed MJX grasp trials up? Each flag setting runs in its own
fresh process (``XLA_FLAGS`` is read once per process): the sugar-box trial world (proxy, 32-vertex
hull, the Fetch gripper, as ``bench_trials.py``), 64 table-free trials as one MJX batch, the first
call (compile included) and a second timed call, and the outcomes' agreement with native MuJoCo on
the same trials.

    python benchmarks/study_mjx_xla_flags.py [--flags "" "--xla_cpu_use_xnnpack=true" ...]

Writes ``benchmarks/results/mjx_xla_flags.json``.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
DEFAULT_FLAGS = ("", "--xla_cpu_use_xnnpack=true", "--xla_cpu_enable_fast_math=true", "--xla_cpu_use_fusion_emitters=false")

CHILD = r"""
import json, sys, time
import numpy as np
sys.path.insert(0, sys.argv[1])
from bench_trials import sugar_box_trials
from sr_mjx.grasps.trials import classify, run_mjx, run_native
_, _, tw, batch = sugar_box_trials(64)
t0 = time.perf_counter(); run_mjx(tw, batch); first = time.perf_counter() - t0
t0 = time.perf_counter(); states = run_mjx(tw, batch); dt = time.perf_counter() - t0
mjx_out, native_out = classify(tw, batch, states), classify(tw, batch, run_native(tw, batch))
print(json.dumps({"first_call_s": round(first, 1), "trials_per_s": round(64 / dt, 2), "agreement_with_native": float(np.mean(mjx_out == native_out))}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--flags", nargs="+", default=list(DEFAULT_FLAGS), help='XLA_FLAGS settings to compare ("" = none)')
    args = ap.parse_args()
    rows = []
    for flags in args.flags:
        env = dict(os.environ, XLA_FLAGS=flags)
        res = subprocess.run([sys.executable, "-c", CHILD, str(ROOT / "benchmarks")], cwd=ROOT, env=env, capture_output=True, text=True)
        row = {"xla_flags": flags}
        if res.returncode:
            row["error"] = (res.stderr or "")[-500:]
        else:
            row.update(json.loads(res.stdout.strip().splitlines()[-1]))
        rows.append(row)
        print(row, flush=True)
    out = {"benchmark": "mjx_xla_flags", "date": time.strftime("%Y-%m-%d"), "cpus": os.cpu_count(), "workload": "grasp trials, MJX batch 64",
           "rows": rows}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "mjx_xla_flags.json").write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()

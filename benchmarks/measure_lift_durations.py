#!/usr/bin/env python
"""How long the benchmark's planned lifts take (toppra-timed, 25 cm straight up), per robot: the
grasp trials lift in ``grasps.trials.LIFT_S`` (1.0 s) for both grippers, so the robots' own
lifts should take about that (issue 18). Plans each scene's near-to-far picks with the oracle
(``bench_mjx_execution.plan_scene_picks``) and reports the lift stage's duration.

    python benchmarks/measure_lift_durations.py --scenes 3
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

SETS = {"fetch": HERE / "results" / "reports" / "selected_model_based_oracle" / "scenes.json",
        "panda": HERE / "results" / "reports" / "panda_selected_model_based_oracle" / "scenes.json"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=3, help="the first N scenes of each robot's report set")
    ap.add_argument("--out", default=str(HERE / "results" / "lift_durations.json"))
    args = ap.parse_args()
    import bench_mjx_execution as B

    from sr_mjx.grasps.trials import LIFT_S
    from sr_mjx.scenes.files import load_scenes

    report = {"benchmark": "lift_durations", "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "trial_lift_s": LIFT_S, "robots": {}}
    for robot, path in SETS.items():
        scenes, _ = load_scenes(path)
        lifts = []
        for scene in scenes[: args.scenes]:
            _, _, plans = B.plan_scene_picks(scene, None, None)
            lifts += [float(p.stages["lift"].duration) for p in plans if p.stages and "lift" in p.stages]
        a = np.array(lifts)
        report["robots"][robot] = {"scene_file": str(path.relative_to(HERE.parent)), "scenes": args.scenes, "lifts": len(a), "median_s": round(float(np.median(a)), 3),
                                   "min_s": round(float(a.min()), 3), "max_s": round(float(a.max()), 3)}
        print(robot, report["robots"][robot], flush=True)
    Path(args.out).write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()

#!/usr/bin/env python
"""Study: which trial-world contact settings hold small, light objects without ejecting them.

For each setting (friction cone, impratio, finger-pad condim and time constant, grip force), the
grasp sets of light objects (YCB scans when ``--ycb-root`` is given, else the proxies), Fetch
gripper, are tried in every stable pose with the standard perception noise; reported per object
and setting: success, slipped, missed and unstable (object faster than 5 m/s) rates, and trials/s.
The chosen setting is the one in ``grasps.trial_world.TrialPhysics``'s defaults.

    python benchmarks/study_trial_physics.py [--ycb-root ../shared/ycb] [--grasps 40]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from sr_mjx.assets.gripper import FETCH_GRIPPER
from sr_mjx.assets.objects import load_object
from sr_mjx.common.files import atomic_write_json
from sr_mjx.grasps.sampling import generate_grasp_set
from sr_mjx.grasps.trial_world import TrialPhysics, trial_world
from sr_mjx.grasps.trials import OUTCOMES, make_trials, run_trials

RESULTS = Path(__file__).resolve().parent / "results"
OBJECTS = ("040_large_marker", "037_scissors", "011_banana", "009_gelatin_box", "025_mug", "004_sugar_box", "021_bleach_cleanser",
           "035_power_drill")
SETTINGS = {
    "pyramidal, impratio 1, condim 4, stiff pads (before)": TrialPhysics(),
    "elliptic, impratio 1, condim 4": TrialPhysics(cone="elliptic"),
    "elliptic, impratio 10, condim 4": TrialPhysics(cone="elliptic", impratio=10.0),
    "pyramidal, impratio 10, condim 6": TrialPhysics(impratio=10.0, pad_condim=6),
    "pyramidal, impratio 1, soft pads (10 ms)": TrialPhysics(pad_timeconst=0.01),
    "elliptic, impratio 10, condim 6, soft pads (10 ms)": TrialPhysics(cone="elliptic", impratio=10.0, pad_condim=6, pad_timeconst=0.01),
    "pyramidal, impratio 1, half force": TrialPhysics(force_scale=0.5),
    "pyramidal, impratio 10, condim 6, half force": TrialPhysics(impratio=10.0, pad_condim=6, force_scale=0.5),
    "pyramidal, impratio 10, condim 6, 2/3 force": TrialPhysics(impratio=10.0, pad_condim=6, force_scale=2 / 3),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ycb-root", default=None)
    ap.add_argument("--grasps", type=int, default=40)
    ap.add_argument("--perturb", type=int, default=5)
    ap.add_argument("--out", default=str(RESULTS / "trial_physics.json"))
    args = ap.parse_args()
    source = "ycb" if args.ycb_root else "proxy"
    sets = {}
    for oid in OBJECTS:
        m = load_object(oid, source, args.ycb_root)
        sets[oid] = (m, generate_grasp_set(m, FETCH_GRIPPER, count=args.grasps, seed=0))
    out = {"source": source, "grasps_per_object": args.grasps, "perturbations": args.perturb, "settings": {}}
    for name, physics in SETTINGS.items():
        row, t0, n = {}, time.perf_counter(), 0
        for oid, (m, gs) in sets.items():
            counts = np.zeros(len(OUTCOMES))
            for k in range(len(m.stable_poses)):
                tw = trial_world(FETCH_GRIPPER, m, k, physics=physics)
                res = run_trials(tw, make_trials(tw, gs.poses, 0.005, np.radians(3.0), args.perturb, seed=k))
                res = res[res != OUTCOMES.index("table_collision")]
                counts += np.bincount(res, minlength=len(OUTCOMES))
                n += len(res)
            total = max(1.0, counts.sum())
            row[oid] = {o: round(float(c / total), 3) for o, c in zip(OUTCOMES, counts) if o != "table_collision"} | {"trials": int(total)}
        dt = time.perf_counter() - t0
        out["settings"][name] = {"objects": row, "trials_per_s": round(n / dt, 1),
                                 "worst_unstable": max(r["unstable"] for r in row.values()),
                                 "mean_success": round(float(np.mean([r["success"] for r in row.values()])), 3)}
        print(f"{name}: worst unstable {out['settings'][name]['worst_unstable']:.3f}, mean success {out['settings'][name]['mean_success']:.3f}, "
              f"{n / dt:.0f} trials/s; " + ", ".join(f"{o[4:12]} s{r['success']:.2f}/u{r['unstable']:.2f}" for o, r in row.items()), flush=True)
    atomic_write_json(args.out, out)


if __name__ == "__main__":
    main()

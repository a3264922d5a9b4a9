#!/usr/bin/env python
"""MJX vs native MuJoCo on the same grasp trials: per object, the share of trials whose outcome
(success, slipped, missed, unstable) agrees, on the geometry the scores use (the collision parts)
and the physics of ``grasps.trial_world.TrialPhysics``.

For each object: ``--grasps`` grasps (Fetch gripper) are sampled, and up to ``--trials``
table-free perturbed trials spread over its stable poses are run on both backends. Objects with
more than ``--max-parts`` convex parts are recorded as not run with the reason (MJX's convex
collision cost grows with the part pairs: on this 2-core CPU 64 trials of the 48-part mug did not
finish in 13 minutes). Results are written after every object; a rerun resumes.

    python benchmarks/bench_mjx_agreement.py [--ycb-root ../shared/ycb] [--trials 48]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from sr_mjx.assets.catalogue import object_ids
from sr_mjx.assets.gripper import FETCH_GRIPPER
from sr_mjx.assets.objects import load_object
from sr_mjx.common.files import atomic_write_json, read_json
from sr_mjx.grasps.sampling import generate_grasp_set
from sr_mjx.grasps.trial_world import TrialPhysics, trial_world
from sr_mjx.grasps.trials import OUTCOMES, PROTOCOL, make_trials, run_trials, subset

RESULTS = Path(__file__).resolve().parent / "results"


def object_agreement(model, n_grasps: int, n_trials: int, seed: int = 0) -> dict:
    gs = generate_grasp_set(model, FETCH_GRIPPER, count=n_grasps, seed=seed)
    rows = {"native": [], "mjx": []}
    seconds = {"native": 0.0, "mjx": 0.0}
    per_pose = max(1, n_trials // len(model.stable_poses))
    for k in range(len(model.stable_poses)):
        tw = trial_world(FETCH_GRIPPER, model, k, "parts")
        batch = make_trials(tw, gs.poses, 0.005, np.radians(3.0), 2, seed=seed + k)
        free = np.flatnonzero(~batch.table_hit)[:per_pose]
        if not len(free):
            continue
        batch = subset(batch, free)
        for backend in ("native", "mjx"):
            t0 = time.perf_counter()
            rows[backend].append(run_trials(tw, batch, backend))
            seconds[backend] += time.perf_counter() - t0
    if not rows["native"]:
        return {"trials": 0, "note": "no table-free trial in any stable pose"}
    nat, mjx = np.concatenate(rows["native"]), np.concatenate(rows["mjx"])
    confusion = {f"{OUTCOMES[a]}->{OUTCOMES[b]}": int(((nat == a) & (mjx == b)).sum())
                 for a in range(len(OUTCOMES)) for b in range(len(OUTCOMES)) if a != b and ((nat == a) & (mjx == b)).any()}
    return {"trials": int(len(nat)), "agreement": round(float((nat == mjx).mean()), 3),
            "success_native": round(float((nat == 0).mean()), 3), "success_mjx": round(float((mjx == 0).mean()), 3),
            "disagreements": confusion, "seconds_native": round(seconds["native"], 2), "seconds_mjx_incl_compile": round(seconds["mjx"], 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ycb-root", default=None)
    ap.add_argument("--grasps", type=int, default=24)
    ap.add_argument("--trials", type=int, default=48)
    ap.add_argument("--max-parts", type=int, default=8)
    ap.add_argument("--objects", nargs="*", default=object_ids())
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    source = "ycb" if args.ycb_root else "proxy"
    out_path = Path(args.out or RESULTS / f"mjx_agreement_{source}.json")
    out = read_json(out_path) if out_path.is_file() else {}
    if out.get("physics") != repr(TrialPhysics()) or out.get("trials_requested") != args.trials or out.get("protocol") != PROTOCOL:
        out = {"source": source, "protocol": PROTOCOL, "physics": repr(TrialPhysics()), "trials_requested": args.trials, "objects": {}}
    for oid in args.objects:
        if oid in out["objects"]:
            continue
        model = load_object(oid, source, args.ycb_root)
        n_parts = len(model.collision_parts)
        if n_parts > args.max_parts:
            row = {"parts": n_parts, "trials": 0, "note": f"not run: {n_parts} convex parts exceed --max-parts {args.max_parts} (MJX CPU cost)"}
        else:
            row = {"parts": n_parts} | object_agreement(model, args.grasps, args.trials)
        out["objects"][oid] = row | {"date": time.strftime("%Y-%m-%d")}
        print(oid, row, flush=True)
        run = [r for r in out["objects"].values() if r.get("trials")]
        out["overall_agreement"] = round(sum(r["agreement"] * r["trials"] for r in run) / max(1, sum(r["trials"] for r in run)), 3)
        atomic_write_json(out_path, out)


if __name__ == "__main__":
    main()

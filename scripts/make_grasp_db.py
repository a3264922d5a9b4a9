#!/usr/bin/env python
"""Build the scored grasp database: for each object, ``count`` antipodal grasps (FPS-spread),
each scored by ``perturb`` perception-perturbed trials in every stable pose of the object, plus the
top-down grasp per pose, then the stage-2 graspability verdict per pose (``grasps.graspability``).
Writes ``assets/grasps/<source>/<gripper>_gripper-<object>.json`` (the built-in sets the scene job
reuses when the geometry matches) and, with ``--figures DIR``, one picture per object with one
panel per stable pose. Timings go to ``benchmarks/results/grasp_db_<source>_<gripper>.json``,
which keeps the previous protocol's totals as ``previous`` for a before/after comparison.

    python scripts/make_grasp_db.py --source proxy --gripper fetch
    python scripts/make_grasp_db.py --source ycb --ycb-root ../shared/ycb --gripper panda
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from sr_mjx.assets.catalogue import object_ids
from sr_mjx.assets.objects import load_object
from sr_mjx.common.files import atomic_write_json
from sr_mjx.grasps.database import (
    BUILTIN_DIR,
    build_scored_set,
    graspable_poses,
    set_filename,
)
from sr_mjx.grasps.trials import PROTOCOL

RESULTS = Path(__file__).resolve().parent.parent / "benchmarks" / "results"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--source", default="proxy", choices=["proxy", "ycb"])
    ap.add_argument("--ycb-root", default=None)
    ap.add_argument("--gripper", default="fetch", choices=["fetch", "panda"])
    ap.add_argument("--count", type=int, default=100)
    ap.add_argument("--perturb", type=int, default=10)
    ap.add_argument("--objects", default="all")
    ap.add_argument("--out", default=None, help=f"default {BUILTIN_DIR}/<source>")
    ap.add_argument("--figures", default=None, help="directory for one PNG per object")
    ap.add_argument("--figures-only", action="store_true", help="only draw the pictures of the sets already in the output directory")
    ap.add_argument("--add-exact", action="store_true",
                    help="only add the unperturbed trials (exact_success_pose<k>) to the sets already in the output directory")
    ap.add_argument("--confirm-only", action="store_true",
                    help="only re-decide the stage-2 graspability verdicts of the sets already in the output directory")
    args = ap.parse_args()
    out_dir = Path(args.out) if args.out else BUILTIN_DIR / args.source
    ids = object_ids() if args.objects == "all" else args.objects.split(",")
    if args.figures_only:
        from sr_mjx.grasps.figures import save_grasp_figure
        from sr_mjx.grasps.grasp_set import GraspSet

        for oid in ids:
            gs = GraspSet.load(out_dir / set_filename(args.gripper, oid))
            if len(gs) == 0:
                continue
            print(save_grasp_figure(load_object(oid, args.source, args.ycb_root), gs, Path(args.figures) / f"{args.gripper}_gripper-{oid}.png",
                                    per_pose=True, size=420))
        return
    if args.add_exact:
        add_exact(args, out_dir, ids)
        return
    if args.confirm_only:
        confirm_only(args, out_dir, ids)
        return
    summary = {"benchmark": "grasp_db", "machine": {"cpus": os.cpu_count()}, "source": args.source, "gripper": args.gripper,
               "count": args.count, "perturb": args.perturb, "backend": "native", "objects": {}}
    t_all = time.perf_counter()
    for oid in ids:
        t0 = time.perf_counter()
        model = load_object(oid, args.source, args.ycb_root)
        t_load = time.perf_counter() - t0
        t0 = time.perf_counter()
        gs = build_scored_set(model, args.gripper, args.count, args.perturb)
        t_build = time.perf_counter() - t0
        gs.save(out_dir / set_filename(args.gripper, oid))
        sc = gs.meta["scoring"]
        row = {"grasps": len(gs), "stable_poses": len(model.stable_poses), "trials": sc["trials"], "trials_simulated": sc["trials_simulated"],
               "load_s": round(t_load, 2), "generate_and_score_s": round(t_build, 2),
               "mean_success_rate": round(float(np.mean(gs.scores["success_rate"])), 3) if len(gs) else None,
               "grasps_with_best_pose_success_ge_0.5": int(np.sum(gs.scores["success_rate_best_pose"] >= 0.5)) if len(gs) else 0,
               "no_grasp": gs.meta.get("no_grasp"), "parts": len(model.collision_parts),
               "surface_p95_mm": model.fidelity.get("p95_mm") if model.fidelity else None,
               "contact_pairs_antipodal": gs.meta.get("contact_pairs_antipodal"),
               "contact_pairs_on_collision_geometry": gs.meta.get("contact_pairs_on_collision_geometry"),
               "unstable_rate": round(float(np.sum(gs.scores.get("n_unstable", 0)) / max(1, sc["trials_simulated"])), 4)} | _stage2_row(gs, model)
        summary["objects"][oid] = row
        print(oid, row, flush=True)
        if args.figures and len(gs):
            from sr_mjx.grasps.figures import save_grasp_figure

            save_grasp_figure(model, gs, Path(args.figures) / f"{args.gripper}_gripper-{oid}.png", per_pose=True, size=420)
    rows = summary["objects"].values()
    summary["total"] = {"seconds": round(time.perf_counter() - t_all, 1), "trials": sum(r["trials"] for r in rows),
                        "trials_simulated": sum(r["trials_simulated"] for r in rows),
                        "generate_and_score_s": round(sum(r["generate_and_score_s"] for r in rows), 1)}
    summary["protocol"] = PROTOCOL
    if args.objects == "all" and args.out is None:
        path = RESULTS / f"grasp_db_{args.source}_{args.gripper}.json"
        if path.is_file():
            old = json.loads(path.read_text())
            if old.get("protocol") != PROTOCOL:
                summary["previous"] = {"protocol": old.get("protocol", 2), "total": old["total"]}
            elif "previous" in old:
                summary["previous"] = old["previous"]
        atomic_write_json(path, summary)
    print(json.dumps(summary["total"]))


def _stage2_row(gs, model) -> dict:
    mask = graspable_poses(gs, len(model.stable_poses))
    return {"stage2": [{k: p[k] for k in ("graspable", "candidate", "successes", "trials", "lower_bound")} for p in gs.meta["graspability"]["poses"]],
            "graspable_poses": mask.astype(int).tolist(), "graspable_probability": round(float(model.stable_poses.probabilities[mask].sum()), 3)}


def confirm_only(args, out_dir: Path, ids: list[str]) -> None:
    """Re-run stage 2 (``graspability.confirm_graspable``, seed 0 as the build) on the saved sets and
    save them; the new verdicts replace the stage-2 fields of the results JSON's rows, and the
    pass's time goes there under ``confirm_pass``."""
    from sr_mjx.assets.gripper import get_gripper
    from sr_mjx.grasps.graspability import confirm_graspable
    from sr_mjx.grasps.grasp_set import GraspSet

    path = RESULTS / f"grasp_db_{args.source}_{args.gripper}.json"
    summary = json.loads(path.read_text()) if args.objects == "all" and args.out is None and path.is_file() else None
    t0, changed = time.perf_counter(), []
    for oid in ids:
        set_path = out_dir / set_filename(args.gripper, oid)
        gs = GraspSet.load(set_path)
        model = load_object(oid, args.source, args.ycb_root)
        before = graspable_poses(gs, len(model.stable_poses)).tolist() if "graspability" in gs.meta else None
        confirm_graspable(gs, model, get_gripper(args.gripper))
        gs.save(set_path)
        row = _stage2_row(gs, model)
        if before != [bool(v) for v in row["graspable_poses"]]:
            changed.append(oid)
        if summary is not None:
            summary["objects"][oid].update(row)
        print(oid, row, flush=True)
    seconds = round(time.perf_counter() - t0, 1)
    if summary is not None:
        summary["confirm_pass"] = {"seconds": seconds, "verdicts_changed": changed, "note": "stage 2 re-decided by --confirm-only"}
        atomic_write_json(path, summary)
    print(json.dumps({"seconds": seconds, "verdicts_changed": changed}))


def add_exact(args, out_dir: Path, ids: list[str]) -> None:
    """Score the unperturbed trial of every grasp in every stable pose of the saved sets (the
    builds since ``score_exact`` existed include it) and save them; the time goes to the results
    JSON under ``exact_pass``."""
    from sr_mjx.assets.gripper import get_gripper
    from sr_mjx.grasps.grasp_set import GraspSet
    from sr_mjx.grasps.trials import score_exact

    t0, trials = time.perf_counter(), 0
    for oid in ids:
        path = out_dir / set_filename(args.gripper, oid)
        gs = GraspSet.load(path)
        if len(gs) == 0:
            continue
        model = load_object(oid, args.source, args.ycb_root)
        score_exact(gs, model, get_gripper(args.gripper), gs.meta["scoring"]["stable_poses"])
        trials += gs.meta["scoring"]["exact_trials"]
        gs.save(path)
        print(oid, gs.meta["scoring"]["exact_trials"], "exact trials", flush=True)
    seconds = round(time.perf_counter() - t0, 1)
    path = RESULTS / f"grasp_db_{args.source}_{args.gripper}.json"
    if args.objects == "all" and args.out is None and path.is_file():
        summary = json.loads(path.read_text())
        summary["exact_pass"] = {"seconds": seconds, "trials": trials, "note": "added to the saved sets by --add-exact"}
        atomic_write_json(path, summary)
    print(json.dumps({"exact_trials": trials, "seconds": seconds}))


if __name__ == "__main__":
    main()

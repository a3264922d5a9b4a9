#!/usr/bin/env python
"""The whole scene chain from nothing to a selected, rendered set, with the time of each stage:

    reach map -> 10,000 candidates (footprints, reach, settle) -> OMPL filter -> selection of 20
    -> head-camera renders + contact sheet [-> SceneReplica-20 replica + renders]

    python scripts/make_scene_set.py --out out/scene_set
    python scripts/make_scene_set.py --out out/scene_set_ycb --ycb-root ../shared/ycb --replica

Every stage reads and writes files under --out, so an interrupted run continues with --resume.
Writes OUT/run_summary.json (stage times and the selection summary).
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from sr_mjx.scenes import images, job, plan_filter, replica
from sr_mjx.scenes.config import JobConfig

REFERENCE = Path(__file__).resolve().parent.parent.parent / "shared" / "reference" / "scenereplica_20_scenes.json"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="out/scene_set")
    ap.add_argument("--robot", default="fetch", choices=["fetch", "panda"])
    ap.add_argument("--ycb-root", default=None, help="real YCB scans (google_16k layout; or set SR_MJX_YCB_ROOT); default: the built-in proxies")
    ap.add_argument("--candidates", type=int, default=10000)
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--replica", action="store_true", help="also build the SceneReplica-20 replica")
    ap.add_argument("--reference", default=str(REFERENCE))
    args = ap.parse_args()
    ycb_root = args.ycb_root or os.environ.get("SR_MJX_YCB_ROOT") or None
    cfg = JobConfig(robot=args.robot, source="ycb" if ycb_root else "proxy", ycb_root=ycb_root,
                    n_candidates=args.candidates, seed=args.seed)
    out = Path(args.out)
    times, result = {}, {}

    def stage(name, fn):
        t0 = time.perf_counter()
        result[name] = fn()
        times[name] = round(time.perf_counter() - t0, 1)
        print(f"{name}: {times[name]} s", flush=True)

    stage("generate", lambda: job.generate(cfg, out, resume=args.resume))
    stage("plan", lambda: plan_filter.plan_stage(cfg, out))
    stage("select", lambda: job.select_stage(cfg, out, n=args.n))
    stage("render", lambda: len(images.render_stage(out / "scenes_selected.json", out / "images", source=cfg.source, ycb_root=cfg.ycb_root)))
    if args.replica:
        stage("replica", lambda: replica.replica_stage(cfg, out, args.reference))
        stage("render_replica", lambda: len(images.render_stage(out / "scenes_replica.json", out / "images_replica", source=cfg.source,
                                                                  ycb_root=cfg.ycb_root)))
    summary = {"job": cfg.__dict__, "stage_seconds": times, "total_seconds": round(sum(times.values()), 1), **result}
    (out / "run_summary.json").write_text(json.dumps(summary, indent=1, default=str))
    print(json.dumps({"stage_seconds": times, "total_seconds": summary["total_seconds"], "selected": args.n,
                      "score_nats": result["select"].get("score_nats"), "count_range_used": result["select"].get("count_range_used")}, indent=1))


if __name__ == "__main__":
    main()

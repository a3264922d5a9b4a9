"""``sr-mjx bench run|report|poses|export``: SceneReplica's pick-and-place benchmark over a scene
set (``sr_mjx.bench``), its tables, and the exported images for real estimators."""
from __future__ import annotations

import json
import os

from ..common.errors import SrMjxError
from .common import add_json, add_parser, integer, number


def register(sub) -> None:
    from ..bench.episodes import ORDERS
    from ..bench.pipelines import DEFAULT_PIPELINE, PIPELINES
    from ..bench.taxonomy import DEFAULT_THRESHOLD

    g = sub.add_parser("bench", help="the pick-and-place benchmark: run | report | poses | export").add_subparsers(dest="action", required=True,
                                                                                                   metavar="ACTION")
    p = add_parser(g, "run", "run pick-and-place episodes over a scene set in physics (streamed to OUT/picks.jsonl, resumable)")
    p.add_argument("--scenes", default="out/scenes/scenes_selected.json", metavar="FILE", help="scene-set file (validated)")
    p.add_argument("--pipeline", default=DEFAULT_PIPELINE, metavar="NAME", help=f"one of: {', '.join(PIPELINES)}")
    p.add_argument("--orders", default=",".join(ORDERS), metavar="LIST", help="pick orders, comma-separated")
    p.add_argument("--seeds", type=integer(1, 10_000), default=1, help="episodes per (scene, order): seeds 0..N-1")
    p.add_argument("--out", default="out/bench", metavar="DIR", help="run directory")
    p.add_argument("--resume", action="store_true", help="continue the run in --out (its settings must match)")
    p.add_argument("--backend", default="native", choices=["native", "mjx"], help="physics backend of the execution")
    p.add_argument("--reset-between-picks", action="store_true",
                   help="restore the remaining objects to their scene poses before each pick (GraspTrajOpt's simulated protocol)")
    p.add_argument("--threshold", type=number(0.0, 1.0, "m"), default=DEFAULT_THRESHOLD,
                   help="ADD-S (m) above which a pose estimate counts as a perception error")
    p.add_argument("--grasp-sets", default=None, metavar="DIR", help="scored grasp-set directory (unset: the scene file's grasps/ folder)")
    p.add_argument("--poses", default=None, metavar="FILE",
                   help="a pose estimator's output for the exported steps (sr_mjx.pose_estimates JSON): replaces the pipeline's "
                        "pose estimates (model-based pipelines)")
    p.add_argument("--grasps", default=None, metavar="FILE",
                   help="a grasp network's output for the exported steps (sr_mjx.grasp_estimates JSON): the target's grasps, "
                        "best 40 scores, instead of the pipeline's")
    p.add_argument("--ycb-root", default=None, metavar="DIR", help="YCB meshes for scenes of source ycb (or SR_MJX_YCB_ROOT)")
    p.add_argument("--workers", type=integer(0, 256), default=0, help="planning processes (0: one per core)")
    p.add_argument("--report", action="store_true", help="write the report when the run ends")
    add_json(p)
    p.set_defaults(func=cmd_run)
    p = add_parser(g, "poses", "ADD / ADD-S accuracy-threshold curves with their areas, per object and overall, and a rotation-error histogram")
    p.add_argument("out", metavar="DIR", help="run directory of `sr-mjx bench run`")
    add_json(p)
    p.set_defaults(func=cmd_poses)
    p = add_parser(g, "export", "write what the robot's camera sees at every pick of a run (RGB, depth, camera; the truth apart) "
                                "and estimate-file templates, for real estimators run elsewhere")
    p.add_argument("run", metavar="RUN_DIR", help="run directory of `sr-mjx bench run` (export under --reset-between-picks for "
                                                  "steps that do not depend on how earlier picks went)")
    p.add_argument("--out", required=True, metavar="DIR", help="export directory")
    p.add_argument("--ycb-root", default=None, metavar="DIR", help="YCB meshes for scenes of source ycb (or SR_MJX_YCB_ROOT)")
    add_json(p)
    p.set_defaults(func=cmd_export)
    p = add_parser(g, "report", "write Table 2, Tables 3-4 by object and phase (Markdown + CSV) and PNG bar charts of a run")
    p.add_argument("out", metavar="DIR", help="run directory of `sr-mjx bench run`")
    add_json(p)
    p.set_defaults(func=cmd_report)


def cmd_run(args) -> dict:
    from ..bench.report import write_report
    from ..bench.run import BenchmarkRun

    for flag, path in (("--poses", args.poses), ("--grasps", args.grasps)):
        if path is not None and not os.path.isfile(path):
            hint = "; a scored grasp-set directory goes to --grasp-sets" if flag == "--grasps" and os.path.isdir(path) else ""
            raise SrMjxError(f"{flag} {path!r}: no such estimate file{hint}")
    run = BenchmarkRun(args.scenes, args.out, args.pipeline, args.orders, args.seeds, args.backend, args.reset_between_picks,
                       args.threshold, args.grasp_sets, args.ycb_root, args.workers or None, pose_file=args.poses, grasp_file=args.grasps)
    result = run.run(resume=args.resume, progress=not args.json)
    if args.report:
        result["report"] = write_report(args.out)["files"]
    if not args.json:
        print(json.dumps(result, indent=1))
    return result


def cmd_export(args) -> dict:
    from ..bench.export import export_run

    result = export_run(args.run, args.out, args.ycb_root, progress=not args.json)
    if not args.json:
        print(json.dumps(result, indent=1))
    return result


def cmd_report(args) -> dict:
    from ..bench.report import write_report

    result = write_report(args.out)
    if not args.json:
        print(open(result["files"]["report.md"]).read())
    return result


def cmd_poses(args) -> dict:
    from ..bench.poses import write_pose_report

    result = write_pose_report(args.out)
    if not args.json:
        print(open(result["files"]["poses.md"]).read())
    return result

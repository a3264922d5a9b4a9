"""``sr-mjx scenes generate|plan|select|render|replica|run``: the scene job, stage by stage or all
at once. Stages after ``generate`` read the job's settings from ``OUT/job.json``."""
from __future__ import annotations

import json
import os
from dataclasses import replace
from pathlib import Path

from ..common.errors import SrMjxError
from .common import SEED, add_json, add_parser, add_robot, integer

REFERENCE = Path(__file__).resolve().parents[3] / "shared" / "reference" / "scenereplica_20_scenes.json"


def _out(p) -> None:
    p.add_argument("--out", default="out/scenes", metavar="DIR", help="the job's directory (every stage reads and writes here)")


def _screening(p) -> None:
    add_robot(p)
    p.add_argument("--ycb-root", default=None, metavar="DIR", help="real YCB meshes (or set SR_MJX_YCB_ROOT); unset: the built-in proxies")
    p.add_argument("--seed", type=SEED, default=0, help="job seed: candidate chunk c is drawn from fold_in(seed, c)")


def _generate_args(p) -> None:
    p.add_argument("--candidates", type=integer(1, 10**9), default=10000, help="scene candidates to sample and screen")
    p.add_argument("--chunk", type=integer(1, 65536), default=4096, help="candidates per compiled batch (and per resumable chunk)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted job in --out with the same settings")


def _plan_args(p) -> None:
    p.add_argument("--max-planned", type=integer(0, 10**9), default=800, help="settled survivors sent to the OMPL filter, in order")
    p.add_argument("--workers", type=integer(0, 256), default=0, help="OMPL worker processes (0: one per core)")


def _select_args(p) -> None:
    p.add_argument("--n", type=integer(1, 10_000), default=20, help="scenes to select")
    p.add_argument("--min-count", type=integer(0, 10_000), default=5, help="fewest scenes each object appears in")
    p.add_argument("--max-count", type=integer(1, 10_000), default=7, help="most scenes each object appears in")
    p.add_argument("--no-plan", action="store_true", help="select among settled survivors without the OMPL filter")


def register(sub) -> None:
    g = sub.add_parser("scenes", help="scene generation: generate | plan | select | render | replica | run").add_subparsers(
        dest="action", required=True, metavar="STAGE")
    p = add_parser(g, "generate", "sample candidates and screen them through footprints, reach and settle (streamed, resumable)")
    _out(p), _screening(p), _generate_args(p), add_json(p)
    p.set_defaults(func=cmd_generate)
    p = add_parser(g, "plan", "OMPL filter: every object of a settled survivor needs a feasible grasp (resumable)")
    _out(p), _plan_args(p), add_json(p)
    p.set_defaults(func=cmd_plan)
    p = add_parser(g, "select", "select the scene set: object counts in range, maximal stable-pose entropy")
    _out(p), _select_args(p), add_json(p)
    p.set_defaults(func=cmd_select)
    p = add_parser(g, "render", "reference images (RGB, depth, segmentation, camera JSON) of a scene set and a contact sheet")
    _out(p)
    p.add_argument("--scenes", default=None, metavar="FILE", help="scene-set file (unset: OUT/scenes_selected.json)")
    p.add_argument("--images", default=None, metavar="DIR", help="where the images go (unset: OUT/images)")
    p.add_argument("--ycb-root", default=None, metavar="DIR", help="YCB meshes for scenes of source ycb (unset: the job's, or SR_MJX_YCB_ROOT)")
    add_json(p)
    p.set_defaults(func=cmd_render)
    p = add_parser(g, "replica", "the SceneReplica-20 replica: the published object lists and pick orders, screened by the same filters")
    _out(p), _screening(p)
    p.add_argument("--reference", default=str(REFERENCE), metavar="FILE", help="the published scene list (object lists and both pick orders)")
    p.add_argument("--no-plan", action="store_true", help="skip the OMPL filter")
    add_json(p)
    p.set_defaults(func=cmd_replica)
    p = add_parser(g, "run", "the whole job: generate, plan, select and render")
    _out(p), _screening(p), _generate_args(p), _plan_args(p), _select_args(p), add_json(p)
    p.set_defaults(func=cmd_run)


def _new_job(args):
    from ..scenes.config import JobConfig

    ycb_root = args.ycb_root or os.environ.get("SR_MJX_YCB_ROOT") or None
    return JobConfig(robot=args.robot, source="ycb" if ycb_root else "proxy", ycb_root=ycb_root, seed=args.seed,
                     **({"n_candidates": args.candidates, "chunk": args.chunk} if hasattr(args, "candidates") else {}),
                     **({"max_planned": args.max_planned, "plan_workers": args.workers} if hasattr(args, "max_planned") else {}))


def _out_dir(args) -> Path:
    from ..common.files import check_writable_dir

    return check_writable_dir(args.out, "job directory (--out)")


def _done(args, result: dict) -> dict:
    if not args.json:
        print(json.dumps(result, indent=1))
    return result


def cmd_generate(args) -> dict:
    from ..scenes.job import generate

    return _done(args, {"generate": generate(_new_job(args), _out_dir(args), resume=args.resume, progress=not args.json)})


def cmd_plan(args) -> dict:
    from ..scenes.config import load_job_config
    from ..scenes.plan_filter import plan_stage

    cfg = replace(load_job_config(args.out), max_planned=args.max_planned, plan_workers=args.workers)
    return _done(args, {"plan": plan_stage(cfg, _out_dir(args), progress=not args.json)})


def _select(cfg, args) -> dict:
    from ..scenes.job import select_stage

    return select_stage(cfg, Path(args.out), n=args.n, count_range=(args.min_count, args.max_count), require_plan=not args.no_plan)


def cmd_select(args) -> dict:
    from ..scenes.config import load_job_config

    return _done(args, {"select": _select(load_job_config(args.out), args)})


def cmd_render(args) -> dict:
    from ..common.files import check_writable_dir
    from ..scenes.config import load_job_config
    from ..scenes.images import render_stage

    out = Path(args.out)
    cfg = load_job_config(out) if (out / "job.json").is_file() else None
    check_writable_dir(args.images or out / "images", "image directory")
    ycb_root = args.ycb_root or (cfg.ycb_root if cfg else None) or os.environ.get("SR_MJX_YCB_ROOT")
    files = render_stage(args.scenes or out / "scenes_selected.json", args.images or out / "images",
                         source=cfg.source if cfg else "proxy", ycb_root=ycb_root)
    return _done(args, {"render": len(files)})


def cmd_replica(args) -> dict:
    from ..scenes.images import render_stage
    from ..scenes.replica import load_reference, replica_stage

    load_reference(args.reference)  # a bad reference fails before any work
    cfg, out = _new_job(args), _out_dir(args)
    result = {"replica": replica_stage(cfg, out, args.reference, plan=not args.no_plan)}
    result["render"] = len(render_stage(out / "scenes_replica.json", out / "images_replica", source=cfg.source, ycb_root=cfg.ycb_root))
    return _done(args, result)


def cmd_run(args) -> dict:
    from ..scenes.images import render_stage
    from ..scenes.job import generate
    from ..scenes.plan_filter import plan_stage

    if args.min_count > args.max_count:
        raise SrMjxError(f"--min-count {args.min_count} is larger than --max-count {args.max_count}")
    cfg, out = _new_job(args), _out_dir(args)
    result = {"generate": generate(cfg, out, resume=args.resume, progress=not args.json)}
    result["plan"] = plan_stage(cfg, out, progress=not args.json)
    result["select"] = _select(cfg, args)
    result["render"] = len(render_stage(out / "scenes_selected.json", out / "images", source=cfg.source, ycb_root=cfg.ycb_root))
    return _done(args, result)

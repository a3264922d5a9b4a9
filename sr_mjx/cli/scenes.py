"""``sr-mjx scenes generate|plan|select|render|overlay|replica|run``: the scene job, stage by stage or all
at once. Stages after ``generate`` read the job's settings from ``OUT/job.json``."""
from __future__ import annotations

import json
import math
import os
from dataclasses import replace
from pathlib import Path

from ..common.errors import SrMjxError
from .common import SEED, add_json, add_parser, add_robot, integer, number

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
    p.add_argument("--select-seed", type=SEED, default=0,
                   help="seed of the selection's random starts and random-baseline draws (recorded in selection_summary.json)")


def _camera_args(p) -> None:
    c = p.add_argument_group("camera (unset: the Fetch's head camera framed on the objects, the Panda's fixed external camera)")
    c.add_argument("--camera", default=None, metavar="FILE", help="a camera JSON (intrinsics + camera_to_world), as the renders write")
    c.add_argument("--intrinsics", default=None, metavar="W,H,FX,FY,CX,CY", help="image size and pinhole intrinsics in pixels")
    c.add_argument("--camera-pose", default=None, metavar="X,Y,Z,QX,QY,QZ,QW",
                   help="camera-to-world pose, OpenCV axes (x right, y down, z forward), metres")
    c.add_argument("--look-at", default=None, metavar="EX,EY,EZ,TX,TY,TZ", help="camera at E looking at T (world frame, metres, z up)")


def _numbers(text: str, n: int, option: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise SrMjxError(f"{option} needs {n} comma-separated numbers, got {text!r}") from None
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise SrMjxError(f"{option} needs {n} finite comma-separated numbers, got {text!r}")
    return vals


def camera_choice(args):
    """(camera, intrinsics) from the camera options, checked before any work: a ``CameraSpec``
    or None (the robot's own camera), and intrinsics ``(w, h, fx, fy, cx, cy)`` or None."""
    import numpy as np

    from ..common.poses import xyzquat_to_pose
    from ..world.camera import CameraSpec, look_at_pose
    from ..world.camera_file import load_camera_file

    given = [o for o in ("camera", "camera_pose", "look_at") if getattr(args, o, None)]
    if len(given) > 1:
        raise SrMjxError(f"give one camera pose: --{given[0].replace('_', '-')} and --{given[1].replace('_', '-')} both set it")
    intrinsics = None
    if getattr(args, "intrinsics", None):
        w, h, fx, fy, cx, cy = _numbers(args.intrinsics, 6, "--intrinsics")
        if not (w.is_integer() and h.is_integer()):
            raise SrMjxError(f"--intrinsics width and height must be whole pixels, got {w:g}x{h:g}")
        intrinsics = (int(w), int(h), fx, fy, cx, cy)
        CameraSpec(*intrinsics, np.eye(4))  # the numbers make a camera (positive focal lengths, size)
    if not given:
        return None, intrinsics
    if given[0] == "camera":
        camera = load_camera_file(args.camera)
    elif given[0] == "camera_pose":
        camera = CameraSpec.from_fov(640, 480, 60.0, xyzquat_to_pose(_numbers(args.camera_pose, 7, "--camera-pose")))
    else:
        v = _numbers(args.look_at, 6, "--look-at")
        camera = CameraSpec.from_fov(640, 480, 60.0, look_at_pose(v[:3], v[3:]))
    if intrinsics is not None:
        camera = CameraSpec(*intrinsics, camera.pose)
    return camera, None


def register(sub) -> None:
    g = sub.add_parser("scenes", help="scene generation: generate | plan | select | render | overlay | replica | run").add_subparsers(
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
    _camera_args(p), add_json(p)
    p.set_defaults(func=cmd_render)
    p = add_parser(g, "overlay", "set-up aid: a photo from the real camera blended with a scene's reference render, object outlines on top")
    p.add_argument("--scene", required=True, metavar="FILE", help="scene-set file")
    p.add_argument("--scene-id", required=True, type=integer(0, 10**9), help="the scene to set up")
    p.add_argument("--live", required=True, metavar="IMAGE", help="photo from the real camera (same size and pose as the render's camera)")
    p.add_argument("--out-image", default=None, metavar="FILE", help="where the overlay PNG goes (unset: beside the photo, *_overlay.png)")
    p.add_argument("--alpha", type=number(0.0, 1.0), default=0.5, help="weight of the reference render in the blend, in (0, 1]")
    p.add_argument("--ycb-root", default=None, metavar="DIR", help="YCB meshes for scenes of source ycb (or SR_MJX_YCB_ROOT)")
    _camera_args(p), add_json(p)
    p.set_defaults(func=cmd_overlay)
    p = add_parser(g, "replica", "the SceneReplica-20 replica: the published object lists and pick orders, screened by the same filters")
    _out(p), _screening(p)
    p.add_argument("--reference", default=str(REFERENCE), metavar="FILE", help="the published scene list (object lists and both pick orders)")
    p.add_argument("--no-plan", action="store_true", help="skip the OMPL filter")
    _camera_args(p), add_json(p)
    p.set_defaults(func=cmd_replica)
    p = add_parser(g, "run", "the whole job: a screened, selected and rendered scene set")
    _out(p), _screening(p), _generate_args(p), _plan_args(p), _select_args(p), _camera_args(p)
    p.add_argument("--mode", choices=("set", "screening"), default="set",
                   help="set: cheap filters on every candidate, select, then settle and OMPL only the chosen scenes (swapping out "
                        "failures); screening: every candidate through every filter (generate, plan, select)")
    add_json(p)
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

    return select_stage(cfg, Path(args.out), n=args.n, count_range=(args.min_count, args.max_count), seed=args.select_seed,
                        require_plan=not args.no_plan)


def cmd_select(args) -> dict:
    from ..scenes.config import load_job_config

    return _done(args, {"select": _select(load_job_config(args.out), args)})


def cmd_render(args) -> dict:
    from ..common.files import check_writable_dir
    from ..scenes.config import load_job_config
    from ..scenes.images import render_stage

    out = Path(args.out)
    cfg = load_job_config(out) if (out / "job.json").is_file() else None
    camera, intrinsics = camera_choice(args)
    check_writable_dir(args.images or out / "images", "image directory")
    ycb_root = args.ycb_root or (cfg.ycb_root if cfg else None) or os.environ.get("SR_MJX_YCB_ROOT")
    files = render_stage(args.scenes or out / "scenes_selected.json", args.images or out / "images", camera=camera,
                         source=cfg.source if cfg else "proxy", ycb_root=ycb_root, intrinsics=intrinsics)
    return _done(args, {"render": len(files)})


def cmd_overlay(args) -> dict:
    from ..common.files import check_writable_file
    from ..scenes.overlay import overlay_stage

    camera, intrinsics = camera_choice(args)
    if intrinsics is not None:
        raise SrMjxError("--intrinsics needs a camera pose for an overlay: give --camera FILE (the render's camera JSON) or --camera-pose")
    live = Path(args.live)
    out = check_writable_file(args.out_image or live.with_name(f"{live.stem}_overlay.png"), "overlay image (--out-image)")
    ycb_root = args.ycb_root or os.environ.get("SR_MJX_YCB_ROOT")
    return _done(args, overlay_stage(args.scene, args.scene_id, live, out, camera=camera, alpha=args.alpha, ycb_root=ycb_root))


def cmd_replica(args) -> dict:
    from ..scenes.images import render_stage
    from ..scenes.replica import load_reference, replica_stage

    load_reference(args.reference)  # a bad reference fails before any work
    camera, intrinsics = camera_choice(args)
    cfg, out = _new_job(args), _out_dir(args)
    result = {"replica": replica_stage(cfg, out, args.reference, plan=not args.no_plan)}
    result["render"] = len(render_stage(out / "scenes_replica.json", out / "images_replica", camera=camera, source=cfg.source,
                                        ycb_root=cfg.ycb_root, intrinsics=intrinsics))
    return _done(args, result)


def cmd_run(args) -> dict:
    from ..scenes.images import render_stage
    from ..scenes.job import check_set_request, generate
    from ..scenes.plan_filter import plan_stage

    if args.min_count > args.max_count:
        raise SrMjxError(f"--min-count {args.min_count} is larger than --max-count {args.max_count}")
    camera, intrinsics = camera_choice(args)
    set_mode = args.mode == "set"
    if set_mode and args.no_plan:
        raise SrMjxError("--no-plan selects among settled survivors without OMPL: it needs --mode screening")
    check_set_request(args.n, args.candidates, None if set_mode else args.max_planned, require_plan=not args.no_plan)
    cfg, out = _new_job(args), _out_dir(args)
    if set_mode:
        from ..scenes.set_mode import set_mode as run_set_mode

        result = {"set": run_set_mode(cfg, out, args.n, (args.min_count, args.max_count), seed=args.select_seed, resume=args.resume,
                                      progress=not args.json)}
    else:
        result = {"generate": generate(cfg, out, resume=args.resume, progress=not args.json)}
        result["plan"] = plan_stage(cfg, out, progress=not args.json)
        result["select"] = _select(cfg, args)
    result["render"] = len(render_stage(out / "scenes_selected.json", out / "images", camera=camera, source=cfg.source,
                                        ycb_root=cfg.ycb_root, intrinsics=intrinsics))
    return _done(args, result)

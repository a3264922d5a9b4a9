"""``sr-mjx plan``: SceneReplica's whole pick of one object of a scene, planned exactly as the scene
job's planning filter plans it (same scene reader, same grasps), written as trajectories."""
from __future__ import annotations

from .common import SEED, add_json, add_parser, integer, number


def register(sub) -> None:
    p = add_parser(sub, "plan", "plan SceneReplica's pick of one object of a scene (OMPL + MuJoCo) as the scene job does; "
                                "write the trajectories as JSON")
    p.add_argument("--scene", required=True, metavar="FILE", help="scene-set file (e.g. OUT/scenes_selected.json of a scene job)")
    p.add_argument("--scene-id", type=integer(0, 10**9), required=True, help="the scene's scene_id in the file")
    p.add_argument("--object", required=True, help="the object to pick (id, number or name)")
    p.add_argument("--grasps", default=None, metavar="DIR",
                   help="grasp-set directory (unset: the scene file's grasps/ folder, filled from the built-in database)")
    p.add_argument("--ycb-root", default=None, metavar="DIR", help="YCB meshes, for scenes of source ycb (or set SR_MJX_YCB_ROOT)")
    p.add_argument("--planner", default="RRTConnect", help="OMPL geometric planner (RRTConnect, RRTstar, PRM, KPIECE1, BITstar, ...)")
    p.add_argument("--time-limit", type=number(0.0, 3600.0, "s"), default=0.5, help="time limit of each OMPL solve, s (the job's)")
    p.add_argument("--seed", type=SEED, default=0, help="moves the per-(scene, object) planning seed; 0 plans exactly as the scene job did")
    p.add_argument("--out", default=None, metavar="FILE", help="pick-plan JSON (unset: out/plan_<scene>_<object>.json)")
    add_json(p)
    p.set_defaults(func=cmd_plan)


def cmd_plan(args) -> dict:
    from ..common.files import check_writable_file
    from ..scenes.pick_plan import plan_scene_file

    out = check_writable_file(args.out or f"out/plan_{args.scene_id}_{args.object}.json", "pick-plan file (--out)")
    result = plan_scene_file(args.scene, args.scene_id, args.object, out, grasp_dir=args.grasps, ycb_root=args.ycb_root,
                             planner=args.planner, time_limit=args.time_limit, seed=args.seed)
    if not args.json:
        status = "planned" if result["success"] else f"FAILED at {result['failed_stage']}: {result['reason']}"
        print(f"{result['robot']} pick of {result['object']} in scene {result['scene_id']}: {status}; {result['grasps_tried']} grasps tried, "
              f"stages {', '.join(result['stages']) or 'none'} ({result['duration_s']} s of motion), "
              f"planned in {result['planning_s']} s; wrote {result['out']}")
    return result

"""``sr-mjx plan``: SceneReplica's pick of one object in a scene (OMPL + MuJoCo), written as trajectories."""
from __future__ import annotations

from .common import SEED, add_json, add_parser, add_robot, number


def register(sub) -> None:
    p = add_parser(sub, "plan", "plan SceneReplica's pick of one object in a scene (OMPL + MuJoCo) and write the trajectories as JSON")
    add_robot(p, default=None, help="must match the scene's robot (unset: the scene's)")
    p.add_argument("--scene", required=True, metavar="FILE",
                   help='scene JSON: {"robot", "table": {TableSpec fields}, "objects": [{"object_id", "source", "pose"}]}')
    p.add_argument("--object", required=True, help="id of the object to pick, as named in the scene")
    p.add_argument("--planner", default="RRTConnect", help="OMPL geometric planner (RRTConnect, RRTstar, PRM, KPIECE1, BITstar, ...)")
    p.add_argument("--time-limit", type=number(0.0, 3600.0, "s"), default=1.0, help="time limit of each OMPL solve, s")
    p.add_argument("--seed", type=SEED, default=0, help="seed of OMPL and of the IK restarts")
    p.add_argument("--out", default=None, metavar="FILE", help="pick-plan JSON (unset: out/plan_<object>.json)")
    add_json(p)
    p.set_defaults(func=cmd_plan)


def cmd_plan(args) -> dict:
    from ..common.files import check_writable_file
    from ..plan.pick import plan_scene_object

    out = check_writable_file(args.out or f"out/plan_{args.object}.json", "pick-plan file (--out)")
    result = plan_scene_object(args.scene, args.object, out, robot=args.robot, planner=args.planner, time_limit=args.time_limit, seed=args.seed)
    if not args.json:
        status = "planned" if result["success"] else f"FAILED at {result['failed_stage']}: {result['reason']}"
        print(f"{result['robot']} pick of {result['object']}: {status}; {result['grasps']} grasp candidates, "
              f"stages {', '.join(result['stages']) or 'none'} ({result['duration_s']} s of motion), "
              f"planned in {result['planning_s']} s; wrote {result['out']}")
    return result

"""``sr-mjx`` command line: a thin layer over the library (every command has ``--help``)."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from . import __version__
from .errors import SrMjxError


def _add_source_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--ycb-root", default=None, help="YCB directory in the official layout (or set SR_MJX_YCB_ROOT); default: built-in proxies")
    p.add_argument("--source", default="auto", choices=["auto", "ycb", "proxy"], help="object geometry source (default: ycb if a root is given, else proxy)")


def cmd_info(args) -> dict:
    import mujoco

    from .catalogue import object_ids
    from .objects import load_object
    from .robots import ROBOTS, robot_model
    from .world import TableSpec

    objects = [load_object(oid, args.source, args.ycb_root).describe() for oid in object_ids()]
    robots = []
    for spec in ROBOTS.values():
        m = robot_model(spec.name)
        robots.append(
            {
                "name": spec.name,
                "arm_joints": list(spec.arm_joints),
                "joint_limits": spec.joint_limits(m).round(4).tolist(),
                "fixed_joints": spec.fixed_joints,
                "gripper_max_opening_m": spec.gripper_max_opening,
                "base_pos": list(spec.base_pos),
                "nq": m.nq,
                "nu": m.nu,
            }
        )
    info = {"sr_mjx": __version__, "mujoco": mujoco.__version__, "table": TableSpec().to_dict(), "objects": objects, "robots": robots}
    if not args.json:
        print(f"sr_mjx {__version__}  mujoco {mujoco.__version__}")
        print(f"table: {info['table']}")
        print(f"{'object':24s} {'source':6s} {'mass kg':>7s} {'extents m (x y z)':>24s} {'poses':>5s}  hull vertices")
        for o in objects:
            ext = " ".join(f"{e:.3f}" for e in o["extents_m"])
            print(f"{o['object_id']:24s} {o['source']:6s} {o['mass_kg']:7.3f} {ext:>24s} {o['stable_poses']:5d}  {o['hull_vertices']}")
        for r in robots:
            print(f"robot {r['name']}: {len(r['arm_joints'])} arm joints, base at {r['base_pos']}, gripper opening {r['gripper_max_opening_m']} m, nq={r['nq']} nu={r['nu']}")
    return info


def cmd_world(args) -> dict:
    from .objects import load_object
    from .robots import get_robot
    from .sim import rollout
    from .world import PlacedObject, TableSpec, compose_world, resting_pose

    table = TableSpec()
    robot = None if args.robot == "none" else get_robot(args.robot)
    ids = [s for s in args.objects.split(",") if s]
    placed = []
    for i, oid in enumerate(ids):  # a row across the table, 22 cm apart, in each object's top pose
        model = load_object(oid, args.source, args.ycb_root)
        y = (i - (len(ids) - 1) / 2) * 0.22
        placed.append(PlacedObject(model, resting_pose(model, 0, 0.7, y, 0.0, table, lift=0.002)))
    variant = "mjx" if args.backend == "mjx" else "native"
    t0 = time.perf_counter()
    world = compose_world(robot, placed, table, variant)
    t_compose = time.perf_counter() - t0
    data = world.initial_data()
    qpos = np.repeat(data.qpos[None], args.batch, axis=0)
    qvel = np.zeros((args.batch, world.model.nv))
    ctrl = np.repeat(data.ctrl[None], args.batch, axis=0)
    t0 = time.perf_counter()
    out_qpos, _ = rollout(world, qpos, qvel, ctrl, args.steps, backend=args.backend)
    t_first = time.perf_counter() - t0
    t0 = time.perf_counter()
    out_qpos, _ = rollout(world, qpos, qvel, ctrl, args.steps, backend=args.backend)
    t_second = time.perf_counter() - t0
    moved = [float(np.linalg.norm(out_qpos[0, s][:3] - qpos[0, s][:3])) for s in world.object_qpos_slices()]
    result = {
        "robot": args.robot,
        "objects": ids,
        "sources": world.object_sources,
        "backend": args.backend,
        "batch": args.batch,
        "steps": args.steps,
        "compose_s": round(t_compose, 3),
        "first_call_s": round(t_first, 3),
        "second_call_s": round(t_second, 3),
        "env_steps_per_s": round(args.batch * args.steps / t_second, 1),
        "object_displacement_m": [round(m, 4) for m in moved],
        "finite": True,
    }
    if not args.json:
        print(f"world: robot={args.robot} objects={ids} ({', '.join(sorted(set(world.object_sources)))}), {world.model.ngeom} geoms, nq={world.model.nq}")
        print(f"{args.backend}: {args.batch} worlds x {args.steps} steps; first call {t_first:.2f} s, second {t_second:.3f} s "
              f"({result['env_steps_per_s']:.0f} env-steps/s); state finite; objects moved {result['object_displacement_m']} m")
    return result


def cmd_reach(args) -> dict:
    from .reach import ReachConfig, compute_reach_map

    cfg = ReachConfig(resolution=args.resolution, n_yaws=args.yaws, restarts=args.restarts, iterations=args.iterations, seed=args.seed)
    rmap = compute_reach_map(args.robot, config=cfg, progress=not args.json)
    out = {"robot": args.robot, **rmap.meta, "file": str(rmap.save(args.out))}
    if args.plot:
        out["plot"] = str(rmap.plot(args.plot))
    if not args.json:
        print(f"{args.robot}: {out['targets']} targets in {out['total_s']} s "
              f"(first chunk incl. compile {out['first_chunk_s_including_compile']} s); reachable {out['reachable']:.1%}; wrote {out['file']}")
    return out


def cmd_plan(args) -> dict:
    from .plan import plan_scene_object

    out = args.out or f"out/plan_{args.object}.json"
    result = plan_scene_object(args.scene, args.object, out, robot=args.robot, planner=args.planner, time_limit=args.time_limit, seed=args.seed)
    if not args.json:
        status = "planned" if result["success"] else f"FAILED at {result['failed_stage']}: {result['reason']}"
        print(f"{result['robot']} pick of {result['object']}: {status}; {result['grasps']} grasp candidates, "
              f"stages {', '.join(result['stages']) or 'none'} ({result['duration_s']} s of motion), planned in {result['planning_s']} s; wrote {result['out']}")
    return result


def cmd_grasps(args) -> dict:
    from .catalogue import object_ids, resolve_object_id
    from .grasp_db import geometry_digest, graspable_poses, score_set, set_filename
    from .grasps import GraspSet, generate_grasp_set, topdown_grasp
    from .gripper import get_gripper
    from .objects import load_object
    from .trials import build_trial_world, object_world_pose

    ids = object_ids() if args.objects == "all" else [resolve_object_id(o) for o in args.objects.split(",")]
    gripper = get_gripper(args.gripper)
    results = {}
    iterator = ids
    if not args.json:
        from tqdm import tqdm

        iterator = tqdm(ids, desc=f"grasps {args.action}", unit="object")
    for oid in iterator:
        obj = load_object(oid, args.source, args.ycb_root)
        path = Path(args.out) / obj.source / set_filename(gripper.name, oid)
        if args.action == "generate":
            gs = generate_grasp_set(obj, gripper, count=args.count, seed=args.seed)
            gs.meta["geometry_digest"] = geometry_digest(obj)
            gs.save(path)
            results[oid] = {"grasps": len(gs), "file": str(path)}
        elif args.action == "score":
            gs = GraspSet.load(path) if path.is_file() else generate_grasp_set(obj, gripper, count=args.count, seed=args.seed)
            score_set(gs, obj, gripper, n_perturb=args.perturb, seed=args.seed, backend=args.backend)
            gs.save(path)
            sc = gs.meta["scoring"]
            n_success = sum(float(np.sum(gs.scores[f"success_rate_pose{k}"])) * sc["n_perturb"] for k in sc.get("stable_poses", []))
            results[oid] = {"grasps": len(gs), "trials": sc["trials"], "trials_simulated": sc["trials_simulated"],
                            "success_of_simulated": round(n_success / max(1, sc["trials_simulated"]), 3),
                            "graspable_poses": graspable_poses(gs, len(obj.stable_poses)).astype(int).tolist(), "file": str(path)}
        elif args.action == "plot":
            from .grasp_figures import save_grasp_figure

            if not path.is_file():
                raise SrMjxError(f"no grasp set at {str(path)!r}; run `sr-mjx grasps generate` or `score` first")
            gs = GraspSet.load(path)
            score = "success_rate_best_pose" if "success_rate_best_pose" in gs.scores else None
            fig = save_grasp_figure(obj, gs, path.with_suffix(".png"), **({"score": score} if score else {}))
            results[oid] = {"figure": str(fig)}
        else:  # topdown
            tw = build_trial_world(gripper, obj, 0)
            T = object_world_pose(tw)
            g = topdown_grasp(obj.visual.vertices @ T[:3, :3].T + T[:3, 3], 0.75, gripper)
            results[oid] = {"ok": g.ok, "reason": g.reason, "width_m": round(g.width, 4), "yaw_rad": round(g.yaw, 4)}
    if not args.json:
        for oid, r in results.items():
            print(oid, r)
    return results


def _job(args):
    from .pipeline import JobConfig

    import os

    ycb_root = args.ycb_root or os.environ.get("SR_MJX_YCB_ROOT") or None
    return JobConfig(robot=args.robot, source="ycb" if ycb_root else "proxy", ycb_root=ycb_root, n_candidates=args.candidates,
                     chunk=args.chunk, seed=args.seed, max_planned=args.max_planned, plan_workers=args.workers)


def cmd_scenes(args) -> dict:
    from . import pipeline

    cfg = _job(args)
    out = Path(args.out)
    result: dict = {}
    if args.action in ("generate", "run"):
        result["generate"] = pipeline.generate(cfg, out, resume=args.resume, progress=not args.json)
    if args.action in ("plan", "run"):
        result["plan"] = pipeline.plan_stage(cfg, out, progress=not args.json)
    if args.action in ("select", "run"):
        result["select"] = pipeline.select_stage(cfg, out, n=args.n, count_range=(args.min_count, args.max_count), require_plan=not args.no_plan)
    if args.action in ("render", "run"):
        result["render"] = len(pipeline.render_stage(out / "scenes_selected.json", out / "images", source=cfg.source, ycb_root=cfg.ycb_root))
    if args.action == "replica":
        result["replica"] = pipeline.replica_stage(cfg, out, args.reference, plan=not args.no_plan)
        result["render"] = len(pipeline.render_stage(out / "scenes_replica.json", out / "images_replica", source=cfg.source, ycb_root=cfg.ycb_root))
    if not args.json:
        print(json.dumps(result, indent=1))
    return result


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sr-mjx", description="SceneReplica-style tabletop benchmarks in MuJoCo / MJX.")
    parser.add_argument("--version", action="version", version=f"sr_mjx {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("info", help="list the 16 objects (source, extents, mass, stable poses, hulls) and the robots")
    _add_source_args(p)
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("world", help="compose table + robot + objects and step a batch of copies")
    _add_source_args(p)
    p.add_argument("--robot", default="fetch", choices=["fetch", "panda", "none"])
    p.add_argument("--objects", default="003_cracker_box,005_tomato_soup_can,024_bowl,035_power_drill,011_banana", help="comma-separated object ids")
    p.add_argument("--backend", default="native", choices=["native", "mjx"], help="native MuJoCo threads (CPU default) or MJX")
    p.add_argument("--batch", type=int, default=16, help="number of world copies stepped together")
    p.add_argument("--steps", type=int, default=250, help="physics steps (2 ms each)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=cmd_world)

    p = sub.add_parser("reach", help="reachability map of the table top (batched IK + capsule collision in JAX)")
    p.add_argument("--robot", default="fetch", choices=["fetch", "panda"])
    p.add_argument("--resolution", type=float, default=0.01, help="cell size in metres")
    p.add_argument("--yaws", type=int, default=8, help="gripper yaws per cell and height")
    p.add_argument("--restarts", type=int, default=4, help="IK seeds per target (the first is the home posture)")
    p.add_argument("--iterations", type=int, default=40, help="damped-least-squares iterations")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="out/reach_fetch", help="output path stem (.npz + .json)")
    p.add_argument("--plot", default=None, help="PNG heat map path")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_reach)

    p = sub.add_parser("plan", help="plan SceneReplica's pick of one object in a scene (OMPL + MuJoCo) and write the trajectories")
    p.add_argument("--robot", default=None, choices=["fetch", "panda"], help="must match the scene's robot (default: the scene's)")
    p.add_argument("--scene", required=True, help='scene JSON: {"robot", "table": {TableSpec fields}, "objects": [{"object_id", "source", "pose"}]}')
    p.add_argument("--object", required=True, help="id of the object to pick (as named in the scene)")
    p.add_argument("--planner", default="RRTConnect", help="OMPL geometric planner (RRTConnect, RRTstar, PRM, KPIECE1, BITstar, ...)")
    p.add_argument("--time-limit", type=float, default=1.0, help="seconds per OMPL solve")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="pick-plan JSON (default out/plan_<object>.json)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("grasps", help="grasp sets: generate (antipodal + FPS), score (batched trials in every stable pose), plot (PNG per object), topdown (PCA)")
    p.add_argument("action", choices=["generate", "score", "plot", "topdown"])
    _add_source_args(p)
    p.add_argument("--objects", default="all", help="comma-separated ids or 'all'")
    p.add_argument("--gripper", default="fetch", choices=["fetch", "panda"])
    p.add_argument("--count", type=int, default=100, help="grasps per object after farthest point sampling")
    p.add_argument("--perturb", type=int, default=10, help="pose perturbations per grasp when scoring")
    p.add_argument("--backend", default="native", choices=["native", "mjx"])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="out/grasps", help="sets go to OUT/<source>/<gripper>_gripper-<object>.json (pictures next to them)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_grasps)

    p = sub.add_parser("scenes", help="scene generation: generate | plan | select | render | replica | run (all but replica)")
    p.add_argument("action", choices=["generate", "plan", "select", "render", "replica", "run"])
    p.add_argument("--ycb-root", default=None, help="real YCB meshes (default: built-in proxies)")
    p.add_argument("--robot", default="fetch", choices=["fetch", "panda"])
    p.add_argument("--candidates", type=int, default=10000)
    p.add_argument("--chunk", type=int, default=4096)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-planned", type=int, default=800, help="settled survivors sent to OMPL")
    p.add_argument("--workers", type=int, default=0, help="OMPL worker processes (0: one per core)")
    p.add_argument("--n", type=int, default=20, help="scenes to select")
    p.add_argument("--min-count", type=int, default=5)
    p.add_argument("--max-count", type=int, default=7)
    p.add_argument("--no-plan", action="store_true", help="select without the OMPL filter")
    p.add_argument("--reference", default=str(Path(__file__).resolve().parent.parent.parent / "shared" / "reference" / "scenereplica_20_scenes.json"))
    p.add_argument("--resume", action="store_true", help="continue an interrupted generate in --out")
    p.add_argument("--out", default="out/scenes")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_scenes)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        result = args.func(args)
    except SrMjxError as exc:
        print(f"sr-mjx: error: {exc}", file=sys.stderr)
        return 2
    if getattr(args, "json", False):
        json.dump(result, sys.stdout, indent=1)
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())

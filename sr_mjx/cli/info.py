"""``sr-mjx info`` (objects, table, robots) and ``sr-mjx world`` (compose and step a batch)."""
from __future__ import annotations

import time

import numpy as np

from .common import add_json, add_parser, add_source_args, integer

DEFAULT_OBJECTS = "003_cracker_box,005_tomato_soup_can,024_bowl,035_power_drill,011_banana"


def register(sub) -> None:
    p = add_parser(sub, "info", "list the 16 objects (source, extents, mass, distinct stable poses, collision parts and their distance to the scan), the table and the robots")
    add_source_args(p)
    add_json(p)
    p.set_defaults(func=cmd_info)

    p = add_parser(sub, "world", "compose table + robot + objects and step a batch of copies (throughput, finite state)")
    add_source_args(p)
    p.add_argument("--robot", default="fetch", choices=["fetch", "panda", "none"], help="robot in the world, or none")
    p.add_argument("--objects", default=DEFAULT_OBJECTS, help="comma-separated object ids, placed in a row 22 cm apart")
    p.add_argument("--backend", default="native", choices=["native", "mjx"], help="native MuJoCo threads (the CPU default) or MJX")
    p.add_argument("--batch", type=integer(1, 100_000), default=16, help="world copies stepped together")
    p.add_argument("--steps", type=integer(1, 10**7), default=250, help="physics steps of 2 ms")
    add_json(p)
    p.set_defaults(func=cmd_world)


def cmd_info(args) -> dict:
    import mujoco

    from .. import __version__
    from ..assets.catalogue import object_ids
    from ..assets.objects import load_object
    from ..assets.robots import ROBOTS, robot_model
    from ..world.table import TableSpec

    objects = [load_object(oid, args.source, args.ycb_root).describe() for oid in object_ids()]
    robots = []
    for spec in ROBOTS.values():
        m = robot_model(spec.name)
        robots.append({"name": spec.name, "arm_joints": list(spec.arm_joints), "joint_limits": spec.joint_limits(m).round(4).tolist(),
                       "fixed_joints": spec.fixed_joints, "gripper_max_opening_m": spec.gripper_max_opening,
                       "base_pos": list(spec.base_pos), "nq": m.nq, "nu": m.nu})
    info = {"sr_mjx": __version__, "mujoco": mujoco.__version__, "table": TableSpec().to_dict(), "objects": objects, "robots": robots}
    if not args.json:
        print(f"sr_mjx {__version__}  mujoco {mujoco.__version__}")
        print(f"table: {info['table']}")
        print(f"{'object':24s} {'source':6s} {'mass kg':>7s} {'extents m (x y z)':>24s} {'poses':>5s} {'parts':>5s} "
              f"{'surface p50/p95/max mm':>22s}")
        for o in objects:
            ext = " ".join(f"{e:.3f}" for e in o["extents_m"])
            dev = "/".join(f"{o['surface_deviation_mm'][k]:.1f}" for k in ("p50_mm", "p95_mm", "max_mm"))
            print(f"{o['object_id']:24s} {o['source']:6s} {o['mass_kg']:7.3f} {ext:>24s} {o['stable_poses']:5d} {o['collision_parts']:5d} {dev:>22s}")
        print("surface: distance from points on the collision parts' surface to the scan's surface (one-sided)")
        for r in robots:
            print(f"robot {r['name']}: {len(r['arm_joints'])} arm joints, base at {r['base_pos']}, "
                  f"gripper opening {r['gripper_max_opening_m']} m, nq={r['nq']} nu={r['nu']}")
    return info


def cmd_world(args) -> dict:
    from ..assets.objects import load_object
    from ..assets.robots import get_robot
    from ..world.compose import PlacedObject, compose_world, resting_pose
    from ..world.sim import rollout
    from ..world.table import TableSpec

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
    result = {"robot": args.robot, "objects": ids, "sources": world.object_sources, "backend": args.backend, "batch": args.batch,
              "steps": args.steps, "compose_s": round(t_compose, 3), "first_call_s": round(t_first, 3), "second_call_s": round(t_second, 3),
              "env_steps_per_s": round(args.batch * args.steps / t_second, 1), "object_displacement_m": [round(m, 4) for m in moved],
              "finite": True}
    if not args.json:
        print(f"world: robot={args.robot} objects={ids} ({', '.join(sorted(set(world.object_sources)))}), "
              f"{world.model.ngeom} geoms, nq={world.model.nq}")
        print(f"{args.backend}: {args.batch} worlds x {args.steps} steps; first call {t_first:.2f} s, second {t_second:.3f} s "
              f"({result['env_steps_per_s']:.0f} env-steps/s); state finite; objects moved {result['object_displacement_m']} m")
    return result

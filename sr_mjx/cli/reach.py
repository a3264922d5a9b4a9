"""``sr-mjx reach``: the reachability map of the table top (batched IK + capsule collision in JAX)."""
from __future__ import annotations

from pathlib import Path

from .common import SEED, add_json, add_parser, add_robot, integer, number


def register(sub) -> None:
    from ..reach.map import ReachConfig

    d = ReachConfig()
    p = add_parser(sub, "reach", "reachability map of the table top (batched IK + capsule collision in JAX): .npz + .json, optional PNG")
    add_robot(p)
    p.add_argument("--resolution", type=number(0.0, 0.2, "m"), default=d.resolution, help="cell size, m")
    p.add_argument("--yaws", type=integer(1, 360), default=d.n_yaws, help="gripper closing-direction yaws per cell and height, over [0, pi)")
    p.add_argument("--restarts", type=integer(1, 1000), default=d.restarts, help="IK seeds for the first yaw of a cell (the first seed is the home posture)")
    p.add_argument("--iterations", type=integer(1, 10_000), default=d.iterations, help="damped-least-squares iterations for the first yaw of a cell")
    p.add_argument("--backend", choices=("jax", "mjx"), default=d.backend,
                   help="IK forward kinematics and Jacobians: the pure-JAX chain (jax, faster) or MJX on the robot model (mjx); same collision verdicts")
    p.add_argument("--seed", type=SEED, default=d.seed, help="seed of the random IK restarts")
    p.add_argument("--out", default=None, help="output path stem (writes STEM.npz and STEM.json; default out/reach_<robot>)")
    p.add_argument("--plot", default=None, metavar="PNG", help="also draw the map as a PNG heat map at this path")
    add_json(p)
    p.set_defaults(func=cmd_reach)


def cmd_reach(args) -> dict:
    from ..common.files import check_writable_file
    from ..reach.map import ReachConfig, compute_reach_map

    if args.out is None:
        args.out = f"out/reach_{args.robot}"  # a Panda map must not land under the Fetch's name
    check_writable_file(Path(args.out).with_suffix(".npz"), "reach-map file (--out)")
    if args.plot:
        check_writable_file(args.plot, "plot (--plot)")
    cfg = ReachConfig(resolution=args.resolution, n_yaws=args.yaws, restarts=args.restarts, iterations=args.iterations, seed=args.seed,
                      backend=args.backend)
    rmap = compute_reach_map(args.robot, config=cfg, progress=not args.json)
    out = {"robot": args.robot, **rmap.meta, "file": str(rmap.save(args.out))}
    if args.plot:
        out["plot"] = str(rmap.plot(args.plot))
    if not args.json:
        print(f"{args.robot}: {out['targets']} targets in {out['total_s']} s "
              f"(first chunk incl. compile {out['first_chunk_s_including_compile']} s); reachable {out['reachable']:.1%}; wrote {out['file']}")
    return out

#!/usr/bin/env python
"""Reach-map IK backends side by side on the same targets: the pure-JAX chain (``backend="jax"``,
the default) and MJX on the robot model (``backend="mjx"``: ``mjx.kinematics`` + ``mjx.jac``).

Both run ``compute_reach_map`` (default settings: warm strategy, 3 heights, 8 yaws, repair
restarts, collision verdicts from the one native collision-policy checker) on the same region of
the Fetch map, twice in the process: the first call's wall includes compiling (in a fresh,
empty persistent compilation cache), the second is the wall after compile. Also: the FK +
Jacobian alone, vmapped over 4096 random configurations, and the agreement of the verdicts.

    python benchmarks/bench_reach_backends.py [--cells 20] [--robot fetch]

Writes ``benchmarks/results/reach_backends.json``.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="fetch")
    ap.add_argument("--cells", type=int, default=20, help="region side in cells (1 cm)")
    ap.add_argument("--x0", type=float, default=0.66)
    ap.add_argument("--y0", type=float, default=-0.28)
    ap.add_argument("--out", default=str(RESULTS / "reach_backends.json"))
    args = ap.parse_args()
    os.environ["SR_MJX_CACHE_DIR"] = tempfile.mkdtemp(prefix="sr_mjx_bench_")  # compile from scratch

    import jax
    import jax.numpy as jnp
    import numpy as np

    from sr_mjx.assets.robots import get_robot
    from sr_mjx.reach.kinematics import ChainKinematics, build_chain
    from sr_mjx.reach.map import ReachConfig, compute_reach_map
    from sr_mjx.reach.mjx_kinematics import MjxKinematics
    from sr_mjx.world.table import TableSpec

    res = 0.01
    region = (args.x0, args.x0 + (args.cells - 1) * res, args.y0, args.y0 + (args.cells - 1) * res)
    robot = get_robot(args.robot)
    chain = build_chain(robot)
    qs = jnp.asarray(np.random.default_rng(0).uniform(chain.lower, chain.upper, size=(4096, len(chain.lower))), jnp.float32)
    out = {"benchmark": "reach_backends", "robot": robot.name, "region_m": [round(v, 4) for v in region], "resolution_m": res,
           "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "jax_device": str(jax.devices()[0])},
           "versions": {"jax": jax.__version__}, "backends": {}}
    maps = {}
    for backend in ("jax", "mjx"):
        kin = ChainKinematics(chain) if backend == "jax" else MjxKinematics(robot)
        f = jax.jit(jax.vmap(kin.fk_jac))
        t = time.perf_counter()
        jax.block_until_ready(f(qs))
        fk_first = time.perf_counter() - t
        t = time.perf_counter()
        for _ in range(5):
            jax.block_until_ready(f(qs))
        fk_s = (time.perf_counter() - t) / 5
        cfg = ReachConfig(resolution=res, backend=backend)
        t = time.perf_counter()
        m1 = compute_reach_map(robot.name, TableSpec(), cfg, region=region)
        first = time.perf_counter() - t
        t = time.perf_counter()
        m2 = compute_reach_map(robot.name, TableSpec(), cfg, region=region)
        warm = time.perf_counter() - t
        assert np.array_equal(m1.reachable, m2.reachable)
        maps[backend] = m2
        out["backends"][backend] = {
            "map_first_call_s_incl_compile": round(first, 3), "map_wall_after_compile_s": round(warm, 3),
            "compile_s_approx": round(first - warm, 3), "collision_check_s": m2.meta["collision_check_s"],
            "ik_s_after_compile": round(warm - m2.meta["collision_check_s"], 3),
            "targets": m2.meta["targets"], "targets_solved": m2.meta["targets_solved"], "repaired_targets": m2.meta["repaired_targets"],
            "targets_per_s_after_compile": round(m2.meta["targets_solved"] / warm, 1),
            "ik_converged": round(m2.meta["ik_converged"], 5), "reachable": round(m2.meta["reachable"], 5),
            "fk_jac_4096_configs_s": round(fk_s, 5), "fk_jac_first_call_s_incl_compile": round(fk_first, 3)}
        print(backend, json.dumps(out["backends"][backend]))
    a, b = maps["jax"].reachable, maps["mjx"].reachable
    bj, bm = out["backends"]["jax"], out["backends"]["mjx"]
    out["agreement"] = {"verdicts_equal_fraction": float((a == b).mean()), "targets": int(a.size),
                        "reachable_only_jax": int((a & ~b).sum()), "reachable_only_mjx": int((b & ~a).sum())}
    out["faster_after_compile"] = "jax" if bj["map_wall_after_compile_s"] <= bm["map_wall_after_compile_s"] else "mjx"
    out["mjx_over_jax"] = {"map_wall_after_compile": round(bm["map_wall_after_compile_s"] / bj["map_wall_after_compile_s"], 2),
                           "ik_after_compile": round(bm["ik_s_after_compile"] / max(bj["ik_s_after_compile"], 1e-9), 2),
                           "compile": round(bm["compile_s_approx"] / max(bj["compile_s_approx"], 1e-9), 2),
                           "fk_jac": round(bm["fk_jac_4096_configs_s"] / bj["fk_jac_4096_configs_s"], 2)}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps({k: out[k] for k in ("agreement", "faster_after_compile", "mjx_over_jax")}))


if __name__ == "__main__":
    main()

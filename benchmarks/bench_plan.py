#!/usr/bin/env python
"""Planning benchmark: standoff feasibility queries for Fetch on the default (empty) table.

A query is SceneReplica's screening test for one grasp (``first_feasible_grasp`` with one
top-down grasp, no target object): IK of the standoff pose 10 cm above the grasp, the straight
approach down to the grasp, and an OMPL RRTConnect plan from home to the standoff solutions.
Targets: random top-down grasps with the grasp centre at x in [0.50, 0.75] m, y in [-0.25, 0.25]
m, 5-15 cm above the table top, random yaw; kept when both the grasp and the standoff pose have a
collision-free IK solution (IK-reachable). Reported: median and 95th-percentile time per query
(one process, after a warm-up that compiles the JAX IK), success rate on the reachable targets,
and validity checks per second of the planner's checker (``mj_kinematics`` + ``mj_collision``)
against the naive ``mj_forward`` checker, replayed on the states the queries checked and end to
end on the same queries. ``--workers N`` also runs the queries on N processes (``plan_many``).

Run by hand: ``python benchmarks/bench_plan.py [--queries 200] [--workers 2]``; writes
``benchmarks/results/plan.json``.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from sr_mjx.plan.description import WorldDescription
from sr_mjx.plan.grasp_choice import first_feasible_grasp
from sr_mjx.plan.parallel import PlanQuery, plan_many
from sr_mjx.plan.planner import WorldPlanner
from sr_mjx.plan.poses import standoff_pose, top_down_pose
from sr_mjx.world.table import TableSpec

RESULTS = Path(__file__).resolve().parent / "results"


def targets(planner: WorldPlanner, table: TableSpec, n: int, seed: int):
    """``n`` IK-reachable top-down grasps (and how many were drawn to find them)."""
    rng = np.random.default_rng(seed)
    out, drawn = [], 0
    while len(out) < n:
        drawn += 1
        x, y = rng.uniform(0.50, 0.75), rng.uniform(-0.25, 0.25)
        G = top_down_pose([x, y, table.top_z + rng.uniform(0.05, 0.15)], rng.uniform(-np.pi, np.pi))
        if len(planner.ik(G)[0]) and len(planner.ik(standoff_pose(G))[0]):
            out.append(G)
        if drawn > 20 * n + 100:
            raise SystemExit(f"only {len(out)} of {drawn} random targets are IK-reachable")
    return out, drawn


def run(planner: WorldPlanner, grasps) -> dict:
    times, ok, checks, ompl = [], [], [], []
    for G in grasps:
        c0 = planner.checker.n_checks
        t0 = time.perf_counter()
        choice = first_feasible_grasp(planner, None, G[None])
        times.append(time.perf_counter() - t0)
        ok.append(choice.success)
        checks.append(planner.checker.n_checks - c0)
        ompl.append(choice.plan.planning_time if choice.plan else 0.0)
    t = np.array(times)
    return {"median_ms": round(1e3 * float(np.median(t)), 3), "p95_ms": round(1e3 * float(np.percentile(t, 95)), 3),
            "max_ms": round(1e3 * float(t.max()), 3), "mean_ms": round(1e3 * float(t.mean()), 3),
            "success_rate": round(float(np.mean(ok)), 4), "median_checks": int(np.median(checks)),
            "median_ompl_solve_ms": round(1e3 * float(np.median(ompl)), 3), "ok": ok, "total_checks": int(np.sum(checks))}


def record_states(planner: WorldPlanner, grasps, limit: int) -> np.ndarray:
    """The arm configurations the checker saw while answering ``grasps`` (at most ``limit``)."""
    seen = []
    inner = planner.checker.valid

    def recording(q):
        if len(seen) < limit:
            seen.append(np.array(q, float))
        return inner(q)

    planner.checker.valid = recording
    try:
        for G in grasps:
            first_feasible_grasp(planner, None, G[None])
    finally:
        del planner.checker.valid
    return np.array(seen)


def checks_per_second(planner: WorldPlanner, states: np.ndarray) -> float:
    valid = planner.checker.valid
    t0 = time.perf_counter()
    for q in states:
        valid(q)
    return len(states) / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--queries", type=int, default=200, help="IK-reachable targets to query (default 200)")
    ap.add_argument("--workers", type=int, default=1, help="also run the queries on this many processes (default 1: serial only)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--replay-states", type=int, default=50_000, help="states replayed for the checks/s comparison")
    ap.add_argument("--out", default=str(RESULTS / "plan.json"))
    args = ap.parse_args()

    table = TableSpec()
    desc = WorldDescription("fetch", table.to_dict(), [])
    world = desc.build()
    fast = WorldPlanner(world, seed=args.seed)
    naive = WorldPlanner(world, seed=args.seed, checker="forward")
    t0 = time.perf_counter()
    grasps, drawn = targets(fast, table, args.queries, args.seed)
    t_targets = time.perf_counter() - t0
    t0 = time.perf_counter()
    for G in grasps[:3]:  # warm-up: compiles the JAX IK and straight-line IK
        first_feasible_grasp(fast, None, G[None])
        first_feasible_grasp(naive, None, G[None])
    t_warm = time.perf_counter() - t0

    res_fast = run(fast, grasps)
    res_naive = run(naive, grasps)
    states = record_states(fast, grasps, args.replay_states)
    cps_fast = checks_per_second(fast, states)
    cps_naive = checks_per_second(naive, states)
    agree = float(np.mean([fast.checker.valid(q) == naive.checker.valid(q) for q in states[:5000]]))

    parallel = None
    if args.workers > 1:
        queries = [PlanQuery("grasp", G[None]) for G in grasps]
        t0 = time.perf_counter()
        outs = plan_many(desc, queries, workers=args.workers, planner_options={"seed": args.seed})
        wall = time.perf_counter() - t0
        per = np.array([o.seconds for o in outs])
        parallel = {"workers": args.workers, "wall_s_including_worker_start": round(wall, 3),
                    "queries_per_s": round(len(queries) / wall, 2), "median_ms_in_worker": round(1e3 * float(np.median(per)), 3),
                    "success_rate": round(float(np.mean([o.success for o in outs])), 4),
                    "same_outcomes_as_serial": float(np.mean([o.success == s for o, s in zip(outs, res_fast["ok"])]))}

    for r in (res_fast, res_naive):
        r.pop("ok")
    out = {
        "benchmark": "standoff feasibility queries (first_feasible_grasp, one top-down grasp, no target object), Fetch, default table",
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "processor": platform.processor()},
        "config": {"queries": args.queries, "seed": args.seed, "planner": fast.planner_name, "time_limit_s": fast.time_limit,
                   "resolution_rad": fast.resolution, "clearance_m": fast.checker.clearance, "simplify": fast.simplify,
                   "ik_seeds": fast.ik_seeds, "standoff_m": 0.10, "approach_step_m": 0.01,
                   "targets": "x 0.50-0.75 m, y -0.25-0.25 m, 5-15 cm above the top, random yaw, top-down"},
        "targets": {"drawn": drawn, "ik_reachable": len(grasps), "reachable_fraction": round(len(grasps) / drawn, 4),
                    "search_s": round(t_targets, 2)},
        "warmup_s_including_jax_compile": round(t_warm, 2),
        "checker_kinematics_collision": res_fast,
        "checker_naive_mj_forward": res_naive,
        "validity_checks_per_s": {"kinematics_collision": round(cps_fast), "naive_mj_forward": round(cps_naive),
                                  "speedup": round(cps_fast / cps_naive, 2), "replayed_states": len(states),
                                  "verdict_agreement": agree},
        "parallel": parallel,
        "targets_from_issue": {"median_ms_below": 50, "success_rate_at_least": 0.95,
                               "median_met": res_fast["median_ms"] < 50, "success_met": res_fast["success_rate"] >= 0.95},
        "note": "Outside reference: VAMP plans for a Panda in about 35 us per plan on one core (SIMD sphere models); "
                "these queries also include JAX IK of the standoff pose and a straight-line approach check.",
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1))
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

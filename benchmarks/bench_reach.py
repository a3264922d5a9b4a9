#!/usr/bin/env python
"""Reach-map benchmark: the full table map for Fetch (JAX path) against a native-MuJoCo baseline
(mj_jac + numpy DLS per target in a Python loop, same iterations, restarts and thresholds) on a
sample of the same targets. Run by hand: ``python benchmarks/bench_reach.py [--resolution 0.01]``.
Writes ``benchmarks/results/reach.json``. The native threaded batch baseline is not implemented yet.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import mujoco
import numpy as np

from sr_mjx.reach import ReachConfig, compute_reach_map, table_grid
from sr_mjx.robots import EE_SITE, FETCH, default_qpos, robot_model
from sr_mjx.world import TableSpec

RESULTS = Path(__file__).resolve().parent / "results"


def native_ik(model, data, robot, target_pos, target_rot, seeds, iterations, pos_tol, rot_tol, lower, upper):
    qadr = [model.jnt_qposadr[model.joint(j).id] for j in robot.arm_joints]
    dadr = [model.jnt_dofadr[model.joint(j).id] for j in robot.arm_joints]
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    sid = model.site(EE_SITE).id
    for q0 in seeds:
        data.qpos[:] = default_qpos(robot, model, arm_q=q0)
        for _ in range(iterations):
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            p, R = data.site_xpos[sid], data.site_xmat[sid].reshape(3, 3)
            e = np.concatenate([target_pos - p, 0.5 * sum(np.cross(R[:, k], target_rot[:, k]) for k in range(3))])
            mujoco.mj_jacSite(model, data, jp, jr, sid)
            J = np.vstack([jp[:, dadr], jr[:, dadr]])
            dq = J.T @ np.linalg.solve(J @ J.T + 0.02**2 * np.eye(6), e)
            dq *= min(1.0, 0.4 / (np.abs(dq).max() + 1e-12))
            data.qpos[qadr] = np.clip(data.qpos[qadr] + dq, lower, upper)
        mujoco.mj_kinematics(model, data)
        R = data.site_xmat[sid].reshape(3, 3)
        if np.linalg.norm(target_pos - data.site_xpos[sid]) <= pos_tol and np.arccos(np.clip((np.trace(R.T @ target_rot) - 1) / 2, -1, 1)) <= rot_tol:
            return True
    return False


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--resolution", type=float, default=0.01)
    ap.add_argument("--native-sample", type=int, default=200)
    args = ap.parse_args()
    table = TableSpec()
    cfg = ReachConfig(resolution=args.resolution)
    t0 = time.perf_counter()
    rmap = compute_reach_map("fetch", table, cfg)
    wall = time.perf_counter() - t0
    n = rmap.meta["targets"]
    # the same map again: compile is then cached in-process, so this is the steady-state cost
    t0 = time.perf_counter()
    compute_reach_map("fetch", table, cfg)
    steady = time.perf_counter() - t0
    # native baseline on a random sample of the same targets
    m = robot_model("fetch")
    d = mujoco.MjData(m)
    lim = FETCH.joint_limits(m)
    rng = np.random.default_rng(0)
    xs, ys = table_grid(table, cfg.resolution, cfg.edge_margin)
    t_native = 0.0
    for _ in range(args.native_sample):
        ix, iy, ih, iw = rng.integers(len(xs)), rng.integers(len(ys)), rng.integers(len(cfg.heights)), rng.integers(cfg.n_yaws)
        yaw = iw * np.pi / cfg.n_yaws
        c, s = np.cos(yaw), np.sin(yaw)
        x, y = np.array([0, 0, -1.0]), np.array([c, s, 0.0])
        R = np.stack([x, y, np.cross(x, y)], axis=1)
        seeds = rng.uniform(lim[:, 0], lim[:, 1], size=(cfg.restarts, 7))
        seeds[0] = FETCH.home
        t1 = time.perf_counter()
        ok = native_ik(m, d, FETCH, np.array([xs[ix], ys[iy], table.top_z + cfg.heights[ih]]), R, seeds, cfg.iterations, cfg.pos_tol, np.radians(cfg.rot_tol_deg), lim[:, 0], lim[:, 1])
        t_native += time.perf_counter() - t1
    per_target_native = t_native / args.native_sample
    out = {"benchmark": "reach", "backend_note": "JAX jit(vmap) on CPU, float32; native = MuJoCo C FK/Jacobian + numpy in one Python thread",
           "machine": {"cpus": os.cpu_count()}, "robot": "fetch", "resolution_m": cfg.resolution, "targets": n,
           "heights_m": cfg.heights, "yaws": cfg.n_yaws, "restarts": cfg.restarts, "iterations": cfg.iterations,
           "thresholds": {"pos_m": cfg.pos_tol, "rot_deg": cfg.rot_tol_deg},
           "jax_first_run_s": round(wall, 2), "jax_first_chunk_including_compile_s": rmap.meta["first_chunk_s_including_compile"],
           "jax_steady_s": round(steady, 2), "jax_targets_per_s": round(n / steady, 1),
           "native_loop_s_per_target": round(per_target_native, 5), "native_loop_extrapolated_full_map_s": round(per_target_native * n, 1),
           "native_sample": args.native_sample, "speedup_vs_native_loop": round(per_target_native * n / steady, 2),
           "target_s": 10.0, "target_met": steady < 10.0, "reachable_fraction": rmap.meta["reachable"],
           "note": "native baseline is IK only (no collision check), so the JAX figure, which includes the capsule collision check, is the conservative side"}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "reach.json").write_text(json.dumps(out, indent=1))
    rmap.save(RESULTS / "reach_fetch_map")
    rmap.plot(RESULTS / "reach_fetch.png")
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

#!/usr/bin/env python
"""Reach-map benchmark, side by side on the same targets, iterations and thresholds:

1. JAX path: ``compute_reach_map`` (jit + vmap, float32), the full table map, IK + capsule
   collision; warm strategy (default) and the independent-restarts strategy.
2. Native loop: MuJoCo C kinematics + ``mj_jacSite`` + numpy DLS, one target at a time in Python,
   the same warm scheme, on a random sample of (cell, height) items, extrapolated.
3. Native threaded batch: ``mujoco.batch.Batch`` (C++ thread pool, 2 threads) computing
   kinematics and Jacobians for a whole batch of items per iteration, numpy DLS vectorised over
   the batch, same scheme, on a larger sample, extrapolated.
The native paths do IK only (no collision check): they are the favourable side of the comparison.
Also reported: agreement of reachable verdicts (JAX vs native) on the sample, compile time in a
fresh process with the persistent cache, and agreement of the capsule collision model with native
MuJoCo mesh contacts on the map's solutions.

Run by hand: ``python benchmarks/bench_reach.py``; writes ``benchmarks/results/reach.json`` and the
Fetch and Panda maps (``reach_<robot>_map.npz/.json``, ``reach_<robot>.png``).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import batch as mjbatch

from sr_mjx.assets.robots import EE_SITE, FETCH, default_qpos
from sr_mjx.reach.arm_collision import build_arm_capsules, collision_margin
from sr_mjx.reach.kinematics import build_chain
from sr_mjx.reach.map import ReachConfig, compute_reach_map
from sr_mjx.world.compose import compose_world
from sr_mjx.world.table import TableSpec

RESULTS = Path(__file__).resolve().parent / "results"


def top_down(yaw):
    x, y = np.array([0.0, 0.0, -1.0]), np.array([np.cos(yaw), np.sin(yaw), 0.0])
    return np.stack([x, y, np.cross(x, y)], axis=1)


def rot_err(R, Rt):
    return 0.5 * (np.cross(R[..., :, 0], Rt[..., :, 0]) + np.cross(R[..., :, 1], Rt[..., :, 1]) + np.cross(R[..., :, 2], Rt[..., :, 2]))


def angle(R, Rt):
    return np.arccos(np.clip((np.einsum("...ij,...ij->...", R, Rt) - 1) / 2, -1, 1))


class NativeArm:
    """Index bookkeeping shared by both native baselines."""

    def __init__(self, robot, model):
        self.robot, self.model = robot, model
        self.qadr = np.array([model.jnt_qposadr[model.joint(j).id] for j in robot.arm_joints])
        self.dadr = np.array([model.jnt_dofadr[model.joint(j).id] for j in robot.arm_joints])
        self.site = model.site(EE_SITE).id
        self.body = model.site_bodyid[self.site]
        lim = robot.joint_limits(model)
        self.lo, self.hi = lim[:, 0], lim[:, 1]
        self.q0 = default_qpos(robot, model)


def warm_step_sign(robot):
    chain = build_chain(robot)
    axis = chain.site_rot.T @ chain.joint_axis[-1]
    return -1.0 / axis[0] if abs(axis[0]) > 0.5 else -1.0


def native_loop_item(arm: NativeArm, data, pos, cfg, seeds, sign):
    """Warm scheme for one (cell, height) item: returns converged flags per yaw."""
    m = arm.model
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    step = sign * np.pi / cfg.n_yaws
    out, prev = [], None
    for k in range(cfg.n_yaws):
        Rt = top_down(k * np.pi / cfg.n_yaws)
        inits = seeds if k == 0 else [np.clip(prev + np.eye(7)[-1] * step, arm.lo, arm.hi), np.asarray(arm.robot.home)]
        iters = cfg.iterations if k == 0 else cfg.warm_iterations
        best = None
        for q0 in inits:
            data.qpos[:] = arm.q0
            data.qpos[arm.qadr] = q0
            for _ in range(iters):
                mujoco.mj_kinematics(m, data)
                mujoco.mj_comPos(m, data)
                p, R = data.site_xpos[arm.site], data.site_xmat[arm.site].reshape(3, 3)
                e = np.concatenate([pos - p, rot_err(R, Rt)])
                mujoco.mj_jacSite(m, data, jp, jr, arm.site)
                J = np.vstack([jp[:, arm.dadr], jr[:, arm.dadr]])
                dq = J.T @ np.linalg.solve(J @ J.T + 0.02**2 * np.eye(6), e)
                dq *= min(1.0, 0.4 / (np.abs(dq).max() + 1e-12))
                data.qpos[arm.qadr] = np.clip(data.qpos[arm.qadr] + dq, arm.lo, arm.hi)
            mujoco.mj_kinematics(m, data)
            pe = np.linalg.norm(pos - data.site_xpos[arm.site])
            re = angle(data.site_xmat[arm.site].reshape(3, 3), Rt)
            ok = pe <= cfg.pos_tol and re <= np.radians(cfg.rot_tol_deg)
            score = (0 if ok else 1e3) + pe / cfg.pos_tol + re / np.radians(cfg.rot_tol_deg)
            if best is None or score < best[0]:
                best = (score, ok, data.qpos[arm.qadr].copy())
        out.append(best[1])
        prev = best[2]
    return np.array(out)


def native_batch_items(arm: NativeArm, pos, cfg, seeds, sign, nthread):
    """Warm scheme for many items at once on a mujoco.batch thread pool."""
    m = arm.model
    n = len(pos)
    step = sign * np.pi / cfg.n_yaws
    out = np.zeros((n, cfg.n_yaws), bool)
    prev = None
    rot_tol = np.radians(cfg.rot_tol_deg)
    for k in range(cfg.n_yaws):
        Rt = top_down(k * np.pi / cfg.n_yaws)
        if k == 0:
            inits = np.transpose(seeds, (1, 0, 2))  # (R, n, 7)
        else:
            turned = np.clip(prev + np.eye(7)[-1] * step, arm.lo, arm.hi)
            inits = np.stack([turned, np.broadcast_to(np.asarray(arm.robot.home), turned.shape)])
        iters = cfg.iterations if k == 0 else cfg.warm_iterations
        R_ = len(inits)
        b = mjbatch.Batch(m, n * R_, nthread=nthread)
        qpos = b.bind("qpos")
        qpos[:] = arm.q0
        qpos[:, arm.qadr] = inits.reshape(-1, 7)
        P = np.tile(pos, (R_, 1))
        for _ in range(iters):
            b.forward(stage=mujoco.mjtStage.mjSTAGE_POS)
            sp, sR = b.bind("site_xpos")[:, arm.site], b.bind("site_xmat")[:, arm.site].reshape(-1, 3, 3)
            jp, jr = b.jac(arm.body, sp)
            J = np.concatenate([jp[:, :, arm.dadr], jr[:, :, arm.dadr]], axis=1)
            e = np.concatenate([P - sp, rot_err(sR, Rt)], axis=1)
            A = J @ np.transpose(J, (0, 2, 1)) + 0.02**2 * np.eye(6)
            dq = np.einsum("nji,nj->ni", J, np.linalg.solve(A, e[..., None])[..., 0])
            dq *= np.minimum(1.0, 0.4 / (np.abs(dq).max(axis=1, keepdims=True) + 1e-12))
            qpos[:, arm.qadr] = np.clip(qpos[:, arm.qadr] + dq, arm.lo, arm.hi)
        b.forward(stage=mujoco.mjtStage.mjSTAGE_POS)
        sp, sR = b.bind("site_xpos")[:, arm.site], b.bind("site_xmat")[:, arm.site].reshape(-1, 3, 3)
        pe = np.linalg.norm(P - sp, axis=1).reshape(R_, n)
        re = angle(sR, Rt).reshape(R_, n)
        ok = (pe <= cfg.pos_tol) & (re <= rot_tol)
        score = np.where(ok, 0, 1e3) + pe / cfg.pos_tol + re / rot_tol
        best = np.argmin(score, axis=0)
        out[:, k] = ok[best, np.arange(n)]
        prev = qpos[:, arm.qadr].reshape(R_, n, 7)[best, np.arange(n)].copy()
    return out


def capsule_agreement(rmap, table, n=400, seed=0):
    """Table + self collision verdicts of the capsule model vs native MuJoCo mesh contacts on
    random arm configurations near the table (native self contacts enabled for this check)."""
    robot = FETCH
    chain = build_chain(robot)
    arm = build_arm_capsules(robot, chain)
    table_only = dataclasses.replace(arm, self_pairs=np.zeros((0, 2), int), static_pairs=np.zeros((0, 2), int))
    f = jax.jit(jax.vmap(lambda q: collision_margin(table_only, chain, table, q)))
    rng = np.random.default_rng(seed)
    qs = rng.uniform(chain.lower, chain.upper, size=(n, 7))
    cap = np.asarray(f(jnp.asarray(qs, jnp.float32))) < 0
    world = compose_world(robot, [], table)
    m, d = world.model, mujoco.MjData(world.model)
    top = m.geom("table:top").id
    fingers = {m.body(b).id for b in ("robot0:r_gripper_finger_link", "robot0:l_gripper_finger_link")}
    nat = np.zeros(n, bool)
    for i, q in enumerate(qs):
        d.qpos[:] = default_qpos(robot, m, arm_q=q)
        mujoco.mj_forward(m, d)
        for c in d.contact[: d.ncon]:
            if top in (c.geom1, c.geom2) and c.dist < 0:
                other = c.geom2 if c.geom1 == top else c.geom1
                if m.geom_bodyid[other] not in fingers:
                    nat[i] = True
    return {"configs": n, "agreement": float(np.mean(cap == nat)), "capsule_only_collisions": float(np.mean(cap & ~nat)),
            "native_only_collisions": float(np.mean(nat & ~cap)), "what": "arm vs table top, fingers excluded, random configurations"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--resolution", type=float, default=0.01)
    ap.add_argument("--loop-sample", type=int, default=60, help="items for the native Python loop")
    ap.add_argument("--batch-sample", type=int, default=1024, help="items for the native threaded batch")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    table = TableSpec()
    cfg = ReachConfig(resolution=args.resolution)
    if args.child:  # compile cost in a fresh process (persistent cache warm)
        t0 = time.perf_counter()
        m = compute_reach_map("fetch", table, ReachConfig(resolution=0.2))
        print(json.dumps({"first_chunk_s": m.meta["first_chunk_s_including_compile"], "process_s": time.perf_counter() - t0}))
        return
    t0 = time.perf_counter()
    compute_reach_map("fetch", table, cfg)
    first_wall = time.perf_counter() - t0
    rmap = compute_reach_map("fetch", table, cfg)  # steady state: compiled in-process
    restarts = compute_reach_map("fetch", table, dataclasses.replace(cfg, strategy="restarts"))
    restarts = compute_reach_map("fetch", table, dataclasses.replace(cfg, strategy="restarts"))
    child = json.loads(subprocess.run([sys.executable, __file__, "--child"], capture_output=True, text=True, check=True).stdout.strip().splitlines()[-1])

    robot = FETCH
    model = robot.spec().compile()
    arm = NativeArm(robot, model)
    sign = warm_step_sign(robot)
    nx, ny, nh = len(rmap.xs), len(rmap.ys), len(cfg.heights)
    rng = np.random.default_rng(0)
    n_items_solved = rmap.meta["targets_solved"] // cfg.n_yaws

    def sample(k):
        ii = rng.integers(nx, size=k)
        jj = rng.integers(ny, size=k)
        hh = rng.integers(nh, size=k)
        pos = np.stack([rmap.xs[ii], rmap.ys[jj], table.top_z + np.asarray(cfg.heights)[hh]], axis=1)
        seeds = rng.uniform(arm.lo, arm.hi, size=(k, cfg.restarts, 7))
        seeds[:, 0] = robot.home
        return ii, jj, hh, pos, seeds

    ii, jj, hh, pos, seeds = sample(args.loop_sample)
    data = mujoco.MjData(model)
    t0 = time.perf_counter()
    loop_ok = np.array([native_loop_item(arm, data, p, cfg, s, sign) for p, s in zip(pos, seeds)])
    loop_s = (time.perf_counter() - t0) / args.loop_sample
    ik_agree_loop = float(np.mean(loop_ok == rmap.reachable[ii, jj, hh]))

    ii, jj, hh, pos, seeds = sample(args.batch_sample)
    batch = {}
    for nthread in (1, 2):
        t0 = time.perf_counter()
        b_ok = native_batch_items(arm, pos, cfg, seeds, sign, nthread)
        batch[nthread] = (time.perf_counter() - t0) / args.batch_sample
    ik_agree_batch = float(np.mean(b_ok == rmap.reachable[ii, jj, hh]))

    best_native = min(loop_s, batch[1], batch[2]) * n_items_solved
    out = {
        "benchmark": "reach", "machine": {"cpus": os.cpu_count()}, "robot": "fetch", "resolution_m": cfg.resolution,
        "targets": rmap.meta["targets"], "targets_solved_inside_reach_sphere": rmap.meta["targets_solved"],
        "heights_m": cfg.heights, "yaws": cfg.n_yaws,
        "ik": {"strategy": cfg.strategy, "first_yaw_seeds": cfg.restarts, "first_yaw_iterations": cfg.iterations,
               "next_yaw_seeds": 2, "next_yaw_iterations": cfg.warm_iterations, "damping": 0.02},
        "thresholds": {"pos_m": cfg.pos_tol, "rot_deg": cfg.rot_tol_deg},
        "jax_warm": {"first_run_in_process_s": round(first_wall, 2), "steady_s": rmap.meta["total_s"],
                     "targets_per_s": round(rmap.meta["targets"] / rmap.meta["total_s"], 1), "reachable_fraction": rmap.meta["reachable"],
                     "note": "IK + mesh collision under the collision policy + manipulability, float32, CPU"},
        "jax_restarts": {"steady_s": restarts.meta["total_s"], "reachable_fraction": restarts.meta["reachable"],
                         "agreement_with_warm": float(np.mean(restarts.reachable == rmap.reachable)),
                         "reachable_only_with_restarts": float(np.mean(restarts.reachable & ~rmap.reachable))},
        "compile": {"fresh_process_first_chunk_s_with_persistent_cache": round(child["first_chunk_s"], 2)},
        "native_loop": {"s_per_item": round(loop_s, 5), "extrapolated_full_map_s": round(loop_s * n_items_solved, 1),
                        "sample_items": args.loop_sample, "ik_verdict_agreement_with_jax": ik_agree_loop},
        "native_batch_threads": {str(k): {"s_per_item": round(v, 6), "extrapolated_full_map_s": round(v * n_items_solved, 1)} for k, v in batch.items()},
        "native_batch_ik_verdict_agreement_with_jax": ik_agree_batch, "native_batch_sample_items": args.batch_sample,
        "speedup_vs_best_native": round(best_native / rmap.meta["total_s"], 2),
        "targets_met": {"under_10_s": rmap.meta["total_s"] < 10.0, "at_least_2x_native": best_native / rmap.meta["total_s"] >= 2.0},
        "collision_agreement": capsule_agreement(rmap, table),
        "note": "native baselines do IK only (no collision), so they are the favourable side; item = (cell, height) with 8 yaws",
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "reach.json").write_text(json.dumps(out, indent=1))
    rmap.save(RESULTS / "reach_fetch_map")
    rmap.plot(RESULTS / "reach_fetch.png")
    panda = compute_reach_map("panda", table, cfg)
    panda.save(RESULTS / "reach_panda_map")
    panda.plot(RESULTS / "reach_panda.png")
    out["panda"] = {"total_s_including_compile": panda.meta["total_s"], "reachable_fraction": panda.meta["reachable"]}
    (RESULTS / "reach.json").write_text(json.dumps(out, indent=1))
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

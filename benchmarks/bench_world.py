#!/usr/bin/env python
"""World benchmark: compile time and step time of Fetch + table + 5 objects, MJX vs native.

Run by hand: ``python benchmarks/bench_world.py [--batches 16 64] [--steps 20]``.
Writes ``benchmarks/results/world_step.json``. Compile is timed apart from stepping; the
persistent-cache compile is timed in a fresh subprocess that compiles the same function.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"
OBJECTS = ("003_cracker_box", "005_tomato_soup_can", "024_bowl", "035_power_drill", "011_banana")


def five_object_world(variant: str):
    from sr_mjx.assets.objects import load_object
    from sr_mjx.assets.robots import FETCH
    from sr_mjx.world.compose import PlacedObject, compose_world, resting_pose
    from sr_mjx.world.table import TableSpec

    table = TableSpec()
    placed = []
    for i, oid in enumerate(OBJECTS):
        m = load_object(oid, "proxy")
        placed.append(PlacedObject(m, resting_pose(m, 0, 0.7, -0.44 + 0.22 * i, 0.5 * i, table, lift=0.002)))
    return compose_world(FETCH, placed, table, variant)


def mjx_compile_and_step(batch: int, steps: int) -> dict:
    import jax

    from sr_mjx.world.sim import _mjx_stepper, mjx_batch

    world = five_object_world("mjx")
    d = world.initial_data()
    qpos = np.repeat(d.qpos[None], batch, 0)
    t0 = time.perf_counter()
    mx, dxb = mjx_batch(world, qpos, np.zeros((batch, world.model.nv)), np.repeat(d.ctrl[None], batch, 0))
    t_put = time.perf_counter() - t0
    fn = _mjx_stepper(1, "matmul")  # one device: the batch below is not split; MJX's edge decisions
    t0 = time.perf_counter()
    compiled = fn.lower(mx, dxb).compile()
    t_compile = time.perf_counter() - t0
    out = compiled(mx, dxb)
    jax.block_until_ready(out)
    reps = 3 * steps
    t0 = time.perf_counter()
    for _ in range(reps):
        out = compiled(mx, out)
    jax.block_until_ready(out)
    dt = (time.perf_counter() - t0) / reps * steps
    finite = bool(np.all(np.isfinite(np.asarray(out.qpos))))
    return {"batch": batch, "steps_per_call": steps, "put_model_s": round(t_put, 2), "compile_s": round(t_compile, 2),
            "call_s": round(dt, 4), "env_steps_per_s": round(batch * steps / dt, 1), "finite": finite,
            "contacts_per_world": int(out._impl.contact.dist.shape[-1])}


def native_step(batch: int, steps: int, threads: int) -> dict:
    import mujoco
    from mujoco import rollout

    world = five_object_world("native")
    m = world.model
    d = world.initial_data()
    state = np.zeros((batch, mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
    mujoco.mj_getState(m, d, state[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    state[:] = state[0]
    ctrl = np.repeat(np.repeat(d.ctrl[None, None], steps, 1), batch, 0)
    datas = [mujoco.MjData(m) for _ in range(threads)]
    rollout.rollout(m, datas, state, ctrl, persistent_pool=True)
    t0 = time.perf_counter()
    reps = 3
    for _ in range(reps):
        states, _ = rollout.rollout(m, datas, state, ctrl, persistent_pool=True)
    dt = (time.perf_counter() - t0) / reps
    mjx_world = five_object_world("mjx")  # the same capsule world that MJX steps
    datas2 = [mujoco.MjData(mjx_world.model) for _ in range(threads)]
    d2 = mjx_world.initial_data()
    state2 = np.zeros((batch, mujoco.mj_stateSize(mjx_world.model, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
    mujoco.mj_getState(mjx_world.model, d2, state2[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    state2[:] = state2[0]
    rollout.rollout(mjx_world.model, datas2, state2, ctrl, persistent_pool=True)
    t0 = time.perf_counter()
    for _ in range(reps):
        rollout.rollout(mjx_world.model, datas2, state2, ctrl, persistent_pool=True)
    dt2 = (time.perf_counter() - t0) / reps
    return {"batch": batch, "steps": steps, "threads": threads,
            "mesh_robot_world_env_steps_per_s": round(batch * steps / dt, 1),
            "mjx_variant_world_env_steps_per_s": round(batch * steps / dt2, 1),
            "finite": bool(np.all(np.isfinite(states)))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--batches", type=int, nargs="+", default=[16, 64])
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--child", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    from sr_mjx.common.cache import enable_jax_compilation_cache

    if args.child:
        enable_jax_compilation_cache()
        print(json.dumps(mjx_compile_and_step(args.child, args.steps)))
        return
    import jax
    import mujoco

    cache_dir = enable_jax_compilation_cache()
    out = {"benchmark": "world_step", "world": f"fetch + table + {len(OBJECTS)} proxy objects", "objects": OBJECTS,
           "machine": {"cpus": os.cpu_count(), "platform": platform.platform()},
           "versions": {"jax": jax.__version__, "mujoco": mujoco.__version__}, "timestep_s": 0.002,
           "mjx": [], "native": []}
    for b in args.batches:
        # each batch size compiles in a fresh process; the first sees a cold cache for that shape
        # only if the cache was cleared: report both runs.
        runs = []
        for _ in range(2):
            res = subprocess.run([sys.executable, __file__, "--child", str(b), "--steps", str(args.steps)], capture_output=True, text=True, check=True)
            runs.append(json.loads(res.stdout.strip().splitlines()[-1]))
        entry = runs[1]
        entry["compile_s_first_process"] = runs[0]["compile_s"]
        entry["compile_s_second_process_persistent_cache"] = runs[1]["compile_s"]
        out["mjx"].append(entry)
        print("mjx", entry, flush=True)
    for b in args.batches:
        for threads in (1, 2):
            r = native_step(b, 100, threads)
            out["native"].append(r)
            print("native", r, flush=True)
    out["jax_cache_dir"] = str(cache_dir)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "world_step.json").write_text(json.dumps(out, indent=1))
    print(f"wrote {RESULTS / 'world_step.json'}")


if __name__ == "__main__":
    main()

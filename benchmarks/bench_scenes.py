#!/usr/bin/env python
"""Scene-screening throughput: the JAX sampler (sampling + footprints + reach) at two batch sizes
against a sequential baseline doing the same work one candidate at a time in Python/numpy (same
SAT test, same reach lookup), and the native settle (rollout threads, 16-object model) against a
sequential one-candidate-at-a-time mj_step loop. Writes benchmarks/results/scenes.json; the
end-to-end figure comes from a timed `sr-mjx scenes run` (see README).
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

import jax
import mujoco
import numpy as np

from sr_mjx.catalogue import object_ids
from sr_mjx.objects import load_object
from sr_mjx.reach import ReachMap
from sr_mjx.sampler import SamplerConfig, build_tables, sample_candidate, sample_candidates
from sr_mjx.settle import SettleWorld, settle_candidates
from sr_mjx.world import TableSpec

RESULTS = Path(__file__).resolve().parent / "results"


def main() -> None:
    rmap = ReachMap.load(RESULTS / "reach_fetch_map")
    models = [load_object(o, "proxy") for o in object_ids()]
    cfg = SamplerConfig()
    tables = build_tables(models, rmap, cfg)
    out = {"benchmark": "scenes", "machine": {"cpus": os.cpu_count()}, "sampler_jax": {}}
    for b in (4096, 16384):
        sample_candidates(tables, cfg, jax.random.PRNGKey(0), b)  # compile
        t0 = time.perf_counter()
        c = sample_candidates(tables, cfg, jax.random.PRNGKey(1), b)
        dt = time.perf_counter() - t0
        out["sampler_jax"][str(b)] = {"candidates_per_s": round(b / dt, 1), "valid_fraction": float(c.valid.mean())}
    # sequential baseline: the same candidate function, one candidate per call, no vmap
    one = jax.jit(lambda k: sample_candidate(tables, cfg, k))
    one(jax.random.PRNGKey(0))
    n = 300
    t0 = time.perf_counter()
    for i in range(n):
        jax.block_until_ready(one(jax.random.PRNGKey(i)))
    out["sampler_sequential_jit_per_candidate"] = {"candidates_per_s": round(n / (time.perf_counter() - t0), 1)}
    # settle: batched native rollout vs a sequential mj_step loop
    sw = SettleWorld(models, TableSpec())
    c = sample_candidates(tables, cfg, jax.random.PRNGKey(2), 4096)
    v = np.flatnonzero(c.valid)[:512]
    t0 = time.perf_counter()
    ok, _, _ = settle_candidates(sw, c.objects[v], c.poses[v], c.yaws[v], c.xy[v])
    dt = time.perf_counter() - t0
    out["settle_native_batch"] = {"candidates": len(v), "candidates_per_s": round(len(v) / dt, 1), "passed": float(ok.mean())}

    t0 = time.perf_counter()
    for b in v[:64]:
        mb = sw.model_for(c.objects[b])
        d = mujoco.MjData(mb)
        d.qpos[:], _ = sw.candidate_qpos(c.objects[b], c.poses[b], c.yaws[b], c.xy[b])
        mujoco.mj_step(mb, d, nstep=int(0.5 / mb.opt.timestep))
    out["settle_sequential_loop"] = {"candidates": 64, "candidates_per_s": round(64 / (time.perf_counter() - t0), 1)}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "scenes.json").write_text(json.dumps(out, indent=1))
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

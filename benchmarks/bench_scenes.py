#!/usr/bin/env python
"""Scene-screening throughput, side by side in one run:

- sampling + footprints + reach: the JAX sampler (jit + vmap) at two batch sizes; the same
  function jitted and called once per candidate; and a sequential Python baseline with shapely
  polygons (one candidate at a time, same placement rules, exact polygon distance);
- settle: the native batched rollout (threads, 16-object model) against a sequential
  one-candidate-at-a-time mj_step loop;
- ``--end-to-end``: a timed ``sr-mjx scenes run`` (10,000 candidates -> OMPL -> 20 selected and
  rendered scenes) in a fresh directory, with its per-stage figures.

Writes benchmarks/results/scenes.json. Needs shapely for the baseline (``pip install shapely``).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jax
import mujoco
import numpy as np

from sr_mjx.assets.catalogue import object_ids
from sr_mjx.assets.objects import load_object
from sr_mjx.reach.map import ReachMap
from sr_mjx.scenes.sampler import (
    SamplerConfig,
    build_tables,
    sample_candidate,
    sample_candidates,
)
from sr_mjx.scenes.settle import SettleWorld, settle_candidates
from sr_mjx.world.table import TableSpec

RESULTS = Path(__file__).resolve().parent / "results"


def shapely_candidate(rng: np.random.Generator, models, tables, cfg: SamplerConfig):
    """One candidate the slow way: Python loops, shapely polygons, the same rules as the sampler
    (objects, stable pose by probability, yaw, front cell, anchored neighbours, table bounds,
    reach, clearance). Returns True when all five objects found a spot."""
    from shapely import affinity
    from shapely.geometry import Polygon

    objs = rng.choice(len(models), 5, replace=False)
    placed, centres = [], []
    x0, y0, res = tables.grid
    box = tables.table_box
    for i, o in enumerate(objs):
        probs = np.exp(tables.pose_logits[o])
        pose = rng.choice(len(probs), p=probs / probs.sum())
        yaw = rng.uniform(0, 2 * np.pi)
        base = Polygon(tables.footprints[o, pose])
        found = False
        for _ in range(cfg.tries):
            if i == 0:
                xy = tables.front_cells[rng.integers(len(tables.front_cells))]
            else:
                a = rng.integers(i)
                r = tables.radius[o, pose] + centres[a][1]
                d = rng.uniform(0.6, 1.0) * r + rng.uniform(0, cfg.spread)
                t = rng.uniform(0, 2 * np.pi)
                raw = centres[a][0] + d * np.array([np.cos(t), np.sin(t)])
                xy = np.round((raw - [x0, y0]) / res) * res + [x0, y0]
            poly = affinity.translate(affinity.rotate(base, yaw, origin=(0, 0), use_radians=True), xy[0], xy[1])
            bx0, by0, bx1, by1 = poly.bounds
            if not (bx0 >= box[0] and bx1 <= box[1] and by0 >= box[2] and by1 <= box[3]):
                continue
            if any(poly.distance(q) < cfg.clearance for q in placed):
                continue
            ix, iy = int(round((xy[0] - x0) / res)), int(round((xy[1] - y0) / res))
            if not (0 <= ix < tables.reach_frac.shape[0] and 0 <= iy < tables.reach_frac.shape[1]) or tables.reach_frac[ix, iy] < cfg.min_reach_fraction:
                continue
            placed.append(poly)
            centres.append((xy, tables.radius[o, pose]))
            found = True
            break
        if not found:
            return False
    return True


def end_to_end() -> dict:
    """Time `sr-mjx scenes run` from an empty directory (the reach map is computed inside the timing)."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "sr_mjx.cli", "scenes", "run", "--out", tmp, "--json"], capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise SystemExit(f"scenes run failed:\n{proc.stderr[-2000:]}")
        summary = json.loads((Path(tmp) / "selection_summary.json").read_text())
        progress = [json.loads(line) for line in (Path(tmp) / "progress.jsonl").read_text().splitlines()]
        selected = json.loads((Path(tmp) / "scenes_selected.json").read_text())
        n_images = len(list((Path(tmp) / "images").glob("*_rgb.png")))
    return {"wall_s": round(wall, 1), "candidates": summary["filters"]["sampled"], "sample_s": round(sum(p["sample_s"] for p in progress), 2),
            "settle_s": round(sum(p["settle_s"] for p in progress), 2), "filters": summary["filters"], "planned": summary.get("planned"),
            "plan_pool": summary.get("pool"), "count_range_used": summary.get("count_range_used"), "score_nats": summary.get("score_nats"),
            "random_valid_mean": summary.get("random_valid_mean"), "random_valid_max": summary.get("random_valid_max"),
            "object_counts": summary.get("object_counts"), "selected": len(selected["scenes"]), "rgb_images": n_images,
            "note": "wall time from an empty directory: includes the reach map, JAX compiles, grasp-set copy, settle, OMPL, selection and renders"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--end-to-end", action="store_true")
    args = ap.parse_args()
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
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    ok = [shapely_candidate(rng, models, tables, cfg) for _ in range(n)]
    out["sampler_sequential_python_shapely"] = {"candidates_per_s": round(n / (time.perf_counter() - t0), 1), "valid_fraction": float(np.mean(ok))}
    best = max(v["candidates_per_s"] for v in out["sampler_jax"].values())
    out["sampler_speedup_vs_shapely"] = round(best / out["sampler_sequential_python_shapely"]["candidates_per_s"], 1)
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
        mb = sw.world.model
        d = mujoco.MjData(mb)
        d.qpos[:], _ = sw.candidate_qpos(c.objects[b], c.poses[b], c.yaws[b], c.xy[b])
        mujoco.mj_step(mb, d, nstep=int(0.5 / mb.opt.timestep))
    out["settle_sequential_loop"] = {"candidates": 64, "candidates_per_s": round(64 / (time.perf_counter() - t0), 1)}
    if args.end_to_end:
        out["end_to_end"] = end_to_end()
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "scenes.json").write_text(json.dumps(out, indent=1))
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

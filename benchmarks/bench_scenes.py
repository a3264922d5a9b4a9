#!/usr/bin/env python
"""Scene-screening throughput, side by side in one run:

- sampling + footprints + reach: the JAX sampler (jit + vmap) at two batch sizes; the same
  function jitted and called once per candidate; and a sequential Python baseline with shapely
  polygons (one candidate at a time, same placement rules, exact polygon distance);
- settle with the early exit against the full 0.5 s on the same candidates (verdict agreement);
- ``--planned FILE``: OMPL seconds per object and per scene (median, p95) of a job's verdicts;
- ``--end-to-end``: timed ``sr-mjx scenes run`` in fresh directories, set mode and screening mode
  (the whole screen before selection) on the same seed and candidates, with per-stage figures.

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
import numpy as np

from sr_mjx.assets.catalogue import object_ids
from sr_mjx.assets.objects import load_object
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


def end_to_end(mode: str, candidates: int, max_planned: int | None = None) -> dict:
    """Time `sr-mjx scenes run --mode MODE` from an empty directory (reach map, compiles, grasp
    sets, screening, selection and renders all inside the timing)."""
    with tempfile.TemporaryDirectory() as tmp:
        argv = [sys.executable, "-m", "sr_mjx.cli", "scenes", "run", "--out", tmp, "--mode", mode, "--candidates", str(candidates), "--json"]
        if max_planned is not None:
            argv += ["--max-planned", str(max_planned)]
        t0 = time.perf_counter()
        proc = subprocess.run(argv, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise SystemExit(f"scenes run failed:\n{proc.stderr[-2000:]}")
        summary = json.loads((Path(tmp) / "selection_summary.json").read_text())
        selected = json.loads((Path(tmp) / "scenes_selected.json").read_text())
        n_images = len(list((Path(tmp) / "images").glob("*_rgb.png")))
        planned = Path(tmp) / "planned.jsonl"
        ompl = ompl_times(planned) if planned.is_file() and planned.stat().st_size else None
        out = {"mode": mode, "wall_s": round(wall, 1), "candidates": candidates, "max_planned": max_planned, "filters": summary["filters"],
               "score_nats": summary.get("score_nats"), "random_valid_mean": summary.get("random_valid_mean"),
               "count_range_used": summary.get("count_range_used"), "selected": len(selected["scenes"]), "rgb_images": n_images,
               "ompl": ompl}
        if mode == "set":
            out.update({"pool": summary["pool"], "checked": summary["checked"], "swaps": summary["swaps"],
                        "polishing_swaps": summary.get("polishing_swaps"), "stage_s": summary["seconds"]})
        else:
            progress = [json.loads(line) for line in (Path(tmp) / "progress.jsonl").read_text().splitlines()]
            out.update({"pool": summary.get("pool"), "planned": summary.get("planned"),
                        "stage_s": {"sample": round(sum(p["sample_s"] for p in progress), 2), "settle": round(sum(p["settle_s"] for p in progress), 2)}})
    return out


def settle_side_by_side(models, rmap, tables, cfg, n: int) -> dict:
    """The same ``n`` candidates settled with the early exit and for the full 0.5 s: throughput,
    verdict agreement, final-pose differences and when the early exit let candidates go."""
    from dataclasses import replace

    from sr_mjx.scenes.settle import DROP_HEIGHT, SettleConfig, _settle_native

    sw = SettleWorld(models, TableSpec())
    c = sample_candidates(tables, cfg, jax.random.PRNGKey(2), 4 * n)
    v = np.flatnonzero(c.valid)[:n]
    res = {"stress": settle_stress(models, rmap, cfg, sw, n // 2)}
    early, full = SettleConfig(), replace(SettleConfig(), check_every_s=0.0)
    settle_candidates(sw, c.objects[v[:8]], c.poses[v[:8]], c.yaws[v[:8]], c.xy[v[:8]], early)  # thread pool warm-up
    for name, sc in (("early_exit", early), ("full", full)):
        t0 = time.perf_counter()
        ok, final, reasons = settle_candidates(sw, c.objects[v], c.poses[v], c.yaws[v], c.xy[v], sc)
        dt = time.perf_counter() - t0
        res[name] = {"candidates": len(v), "seconds": round(dt, 2), "candidates_per_s": round(len(v) / dt, 1), "passed": int(ok.sum()),
                     "_ok": ok, "_final": final}
    res["verdict_agreement"] = float(np.mean(res["early_exit"]["_ok"] == res["full"]["_ok"]))
    diff = np.linalg.norm(res["early_exit"]["_final"][..., :3] - res["full"]["_final"][..., :3], axis=-1)
    res["final_position_difference_mm"] = {"median": round(float(np.median(diff)) * 1e3, 3), "max": round(float(diff.max()) * 1e3, 3)}
    loaded = [sw.candidate_qpos(c.objects[b], c.poses[b], c.yaws[b], c.xy[b]) for b in v]
    qpos, targets = np.array([q for q, _ in loaded]), np.array([t for _, t in loaded])
    steps = _settle_native(sw, c.objects[v], qpos, int(round(early.seconds / sw.world.model.opt.timestep)), early, targets)[2]
    t = steps * sw.world.model.opt.timestep
    res["early_exit"]["exit_time_s"] = {"median": round(float(np.median(t)), 3), "p95": round(float(np.percentile(t, 95)), 3),
                                        "max": round(float(t.max()), 3), "ran_full": int((t >= early.seconds - 1e-9).sum())}
    for name in ("early_exit", "full"):
        del res[name]["_ok"], res[name]["_final"]
    res["speedup"] = round(res["early_exit"]["candidates_per_s"] / res["full"]["candidates_per_s"], 2)
    res["drop_height_m"] = DROP_HEIGHT
    res["note"] = ("drop 1 mm above the resting pose (a 14 ms fall); blocks of 0.02 s; a candidate leaves once every placed object "
                   "is below half the rest thresholds at two block ends in a row, after 0.04 s at least; the full run is 250 steps "
                   "of 2 ms")
    return res


def stressed_candidates(models, rmap, cfg, n: int, clearance: float = -0.015, seed: int = 3):
    """(candidates, the first ``n`` valid rows) from the scene job's sampler with footprints
    allowed to overlap by up to ``-clearance`` m, so objects push each other, tip and slide."""
    from dataclasses import replace

    loose = replace(cfg, clearance=clearance)
    c = sample_candidates(build_tables(models, rmap, loose), loose, jax.random.PRNGKey(seed), 4 * n)
    return c, np.flatnonzero(c.valid)[:n]


def settle_stress(models, rmap, cfg, sw, n: int) -> dict:
    """Verdict agreement of the early exit with the full run where settling fails: candidates
    sampled with footprints allowed to overlap by up to 1.5 cm (``stressed_candidates``)."""
    from dataclasses import replace

    from sr_mjx.scenes.settle import SettleConfig

    c, v = stressed_candidates(models, rmap, cfg, n)
    ok_e, _, why_e = settle_candidates(sw, c.objects[v], c.poses[v], c.yaws[v], c.xy[v], SettleConfig())
    ok_f, _, why_f = settle_candidates(sw, c.objects[v], c.poses[v], c.yaws[v], c.xy[v], replace(SettleConfig(), check_every_s=0.0))
    return {"candidates": len(v), "rejected_full": int((~ok_f).sum()), "rejected_early_exit": int((~ok_e).sum()),
            "verdict_agreement": float(np.mean(ok_e == ok_f)), "reasons_full": sorted({r.split(" ")[0] for r in why_f if r != "ok"})}


def ompl_times(planned: Path) -> dict:
    """Per object and per scene, median and 95th percentile OMPL seconds of a job's verdicts."""
    rows = [json.loads(line) for line in planned.read_text().splitlines() if line.strip()]
    per_obj = [v["seconds"] for r in rows for v in r["objects"].values() if "seconds" in v]
    per_scene = [r["seconds"] for r in rows]
    feas = [r["seconds"] for r in rows if r["feasible"]]

    def stats(x):
        return {"n": len(x), "median_s": round(float(np.median(x)), 3), "p95_s": round(float(np.percentile(x, 95)), 3)} if x else None

    return {"file": str(planned), "per_object": stats(per_obj), "per_scene": stats(per_scene), "per_feasible_scene": stats(feas)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--end-to-end", action="store_true")
    ap.add_argument("--settle-candidates", type=int, default=1024)
    ap.add_argument("--candidates", type=int, default=10000, help="candidates of the end-to-end runs")
    ap.add_argument("--max-planned", type=int, default=800, help="survivors the screening-mode run sends to OMPL")
    ap.add_argument("--planned", default=None, help="a job's planned.jsonl for the OMPL per-object and per-scene times")
    args = ap.parse_args()
    from sr_mjx.scenes.job import load_or_compute_reach

    with tempfile.TemporaryDirectory() as tmp:  # the job's map (from the user cache when there)
        rmap = load_or_compute_reach(Path(tmp), "fetch", TableSpec(), 0.01)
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
    out["sampler_jax"]["best_candidates_per_s"] = best
    out["sampler_speedup_vs_shapely"] = round(best / out["sampler_sequential_python_shapely"]["candidates_per_s"], 1)
    out["settle"] = settle_side_by_side(models, rmap, tables, cfg, args.settle_candidates)
    if args.planned:
        out["ompl"] = ompl_times(Path(args.planned))
    previous = json.loads((RESULTS / "scenes.json").read_text()) if (RESULTS / "scenes.json").is_file() else {}
    for part in ("end_to_end", "ompl"):  # parts not rerun this time are kept from the last run that made them
        if part in previous and part not in out:
            out[part] = {**previous[part], "kept_from_an_earlier_run": True} if isinstance(previous[part], dict) else previous[part]
    if args.end_to_end:  # the set mode against screening (the code before the set mode), same seed and candidates
        out["end_to_end"] = {"set": end_to_end("set", args.candidates), "screening": end_to_end("screening", args.candidates, args.max_planned)}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "scenes.json").write_text(json.dumps(out, indent=1))
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

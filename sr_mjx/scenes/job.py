"""The scene-generation job: streamed, resumable candidate screening, OMPL filter, selection,
the SceneReplica-20 replica and reference images. Every stage reads and writes files under one
output directory, so a run can be stopped and resumed, and stages rerun on their own.

Files (``out/``):
- ``reach_<robot>.npz/.json``: the reach map used (computed once).
- ``progress.jsonl``: one line per finished chunk (filter counts); ``survivors.jsonl``: one line
  per candidate that passed footprints, reach and settle. Both are appended and flushed per chunk;
  ``--resume`` skips finished chunks (chunk c is sampled from ``fold_in(seed, c)``, so a resumed run
  produces exactly the survivors of an uninterrupted one).
- ``planned.jsonl``: the OMPL verdict per survivor (appended per scene, resumable).
- ``scenes_selected.json``, ``selection_summary.json``, ``scenes_replica.json``, ``images/``.
"""
from __future__ import annotations

import time
import warnings
from dataclasses import asdict
from pathlib import Path

import jax
import numpy as np

from .. import __version__
from ..assets.catalogue import object_ids
from ..assets.objects import load_object
from ..assets.robots import get_robot
from ..common.errors import FileFormatError, SrMjxError
from ..common.files import atomic_write_json, check_writable_dir
from ..common.jsonl import append_jsonl, read_jsonl, rewrite_jsonl, sum_fields
from ..reach.map import ReachConfig, ReachMap, compute_reach_map
from ..world.table import TableSpec
from .config import JobConfig, load_job_header
from .files import Scene, SceneObject, near_to_far, random_order, save_scenes
from .grasp_pool import ensure_grasp_sets
from .rows import parse_planned_row, parse_progress_row, parse_survivor_row
from .sampler import (
    REJECT_FOOTPRINT,
    REJECT_REACH,
    SAMPLER_VERSION,
    SamplerConfig,
    build_tables,
    sample_candidates,
)
from .settle import SettleConfig, SettleWorld, settle_candidates

BUILTIN_REACH_DIR = Path(__file__).resolve().parents[2] / "assets" / "reach"  # scripts/make_builtin_caches.py


def load_or_compute_reach(out: Path, robot: str, table: TableSpec, resolution: float) -> ReachMap:
    """The job's reach map: ``out/reach_<robot>`` when it was made for this table and resolution
    by this version, else the user cache's copy or the one that ships for the default table at
    1 cm (both under ``reach_cache_key``, so a change of code or versions recomputes), else
    computed (and saved in the job and the cache)."""
    from ..common import cache

    stem = out / f"reach_{robot}"
    config = ReachConfig(resolution=resolution)
    if stem.with_suffix(".npz").is_file():
        try:
            rmap = ReachMap.load(stem)
        except FileFormatError as exc:
            warnings.warn(f"recomputing the reach map: {exc}", stacklevel=2)
        else:
            if rmap.config == config and rmap.table == table:
                return rmap
    name = f"{robot}-{reach_cache_key(robot, table, config)}"
    cached = cache.cache_root() / "reach" / name
    for source in (cached, BUILTIN_REACH_DIR / name):  # the user cache, then the maps that ship (default table, 1 cm)
        if source.with_suffix(".npz").is_file():
            try:
                rmap = ReachMap.load(source)
            except FileFormatError:
                continue
            if rmap.config == config and rmap.table == table:
                rmap.save(stem)
                return rmap
    rmap = compute_reach_map(robot, table, config)
    rmap.save(stem)
    cached.parent.mkdir(parents=True, exist_ok=True)
    rmap.save(cached)
    return rmap


def reach_cache_key(robot: str, table: TableSpec, config: ReachConfig) -> str:
    """What a reach map depends on: robot, table, settings, the code that computes it (the reach
    package, the robot models and collision policy, hashed) and the versions of MuJoCo and
    gymnasium-robotics (the robot files)."""
    from importlib import metadata

    from ..common import cache

    src = Path(__file__).resolve().parents[1]
    files = sorted((src / "reach").glob("*.py")) + [src / "assets" / f for f in ("robots.py", "hand.py", "capsules.py", "gripper.py", "mjcf.py")] + \
        [src / "world" / "collision_policy.py", src / "world" / "compose.py"]
    versions = [metadata.version(p) for p in ("mujoco", "gymnasium-robotics", "jax")]
    return cache.cache_key(robot, repr(table.to_dict()), repr(config), __version__, *versions, *(f.read_bytes() for f in files))


class Screener:
    """Objects, sampler tables and the settle world for one job (built once)."""

    def __init__(self, cfg: JobConfig, out: Path, table: TableSpec = TableSpec(), sampler: SamplerConfig = SamplerConfig(),
                 settle: SettleConfig = SettleConfig()):
        self.cfg, self.out, self.table = cfg, out, table
        self.ids = object_ids()
        self.models = [load_object(o, cfg.source, cfg.ycb_root) for o in self.ids]
        self.reach = load_or_compute_reach(out, cfg.robot, table, cfg.reach_resolution)
        self.sampler_cfg, self.settle_cfg = sampler, settle
        self.grasp_dir, self.graspable = ensure_grasp_sets(cfg, out, models=self.models)
        mask = [self.graspable[o] if cfg.graspable_poses_only else None for o in self.ids]
        self.tables = build_tables(self.models, self.reach, sampler, pose_masks=mask)
        self.settle_world = SettleWorld(self.models, table)

    def sample_chunk(self, key, batch: int, fixed_objects=None, n_keep: int | None = None):
        """Sample ``batch`` candidates (one compiled shape) and keep the first ``n_keep`` (default
        all): the candidates (``sampler.Candidates``), the indices that passed footprints and
        reach, and the counts."""
        t0 = time.perf_counter()
        c = sample_candidates(self.tables, self.sampler_cfg, key, batch, fixed_objects)
        n_keep = batch if n_keep is None else min(int(n_keep), batch)
        reject = c.reject[:n_keep]
        counts = {"sampled": n_keep, "rejected_footprint": int((reject == REJECT_FOOTPRINT).sum()),
                  "rejected_reach": int((reject == REJECT_REACH).sum()), "sample_s": round(time.perf_counter() - t0, 3)}
        return c, np.flatnonzero(c.valid[:n_keep]), counts

    def pool_rows(self, c, valid) -> list[dict]:
        """Rows (``rows.parse_pool_row``) of the candidates ``valid`` of ``c``: objects, stable
        poses, yaws, XY positions (m) and reach-map cells, before settling."""
        res = self.reach.config.resolution
        origin = np.array([self.reach.xs[0], self.reach.ys[0]])
        out = []
        for b in valid:
            xy = c.xy[b]
            out.append({"index": int(b), "objects": [self.ids[o] for o in c.objects[b]], "stable_poses": c.poses[b].tolist(),
                        "yaws": c.yaws[b].tolist(), "xy": np.asarray(xy, float).round(6).tolist(),
                        "cells": np.round((xy - origin) / res).astype(int).tolist()})
        return out

    def settle_rows(self, rows: list[dict]) -> tuple[np.ndarray, np.ndarray | None, list[str]]:
        """Settle the candidates described by pool ``rows`` (one batched rollout): (passed (B,),
        final poses (B, N, 7) [x y z qx qy qz qw], reasons)."""
        if not rows:
            return np.zeros(0, bool), None, []
        index = {o: k for k, o in enumerate(self.ids)}
        objects = np.array([[index[o] for o in r["objects"]] for r in rows])
        poses = np.array([r["stable_poses"] for r in rows])
        yaws = np.array([r["yaws"] for r in rows], float)
        xy = np.array([r["xy"] for r in rows], float)
        ok, final, reasons = settle_candidates(self.settle_world, objects, poses, yaws, xy, self.settle_cfg)
        return ok, final, list(reasons)

    def screen_chunk(self, key, batch: int, fixed_objects=None, n_keep: int | None = None) -> tuple[list[dict], dict]:
        """Sample ``batch`` candidates (one compiled shape), keep the first ``n_keep`` (default all)
        and filter them; survivors as dict rows and per-filter counts."""
        c, v, counts = self.sample_chunk(key, batch, fixed_objects, n_keep)
        t0 = time.perf_counter()
        ok, final, reasons = settle_candidates(self.settle_world, c.objects[v], c.poses[v], c.yaws[v], c.xy[v], self.settle_cfg) if len(v) else (np.zeros(0, bool), None, [])
        t_settle = time.perf_counter() - t0
        counts.update({"rejected_settle": int((~ok).sum()), "passed_settle": int(ok.sum()), "settle_s": round(t_settle, 3)})
        rows = self.pool_rows(c, v[ok])
        for r, poses in zip(rows, final[ok] if len(v) else []):
            del r["xy"]  # a survivor row holds the settled poses instead
            r["poses"] = np.asarray(poses).tolist()
        return rows, counts


def open_job_dir(out: Path, cfg: JobConfig, header: dict, resume: bool, outputs) -> None:
    """Start or resume the job in ``out``: resuming needs ``job.json`` to hold ``cfg`` (an error
    names the settings that differ); a new job writes ``header`` as ``job.json`` in a directory
    that holds no earlier job (its ``job.json`` or any of the ``outputs`` files): finished work is
    never deleted, the caller resumes it or chooses another directory."""
    job_path = out / "job.json"
    left = [Path(p).name for p in outputs if Path(p).is_file()]
    if resume and job_path.is_file():
        old, sampler, old_mode, old_selection_seed = load_job_header(out)
        mode = header.get("mode", "screening")
        if old_mode != mode:
            # the two modes keep their finished work in different files: a screening resume of a
            # set-mode job would take every chunk as unfinished and empty survivors.jsonl
            raise SrMjxError(f"--resume of the {old_mode}-mode job in {str(out)!r} as a {mode}-mode run: the modes keep different files; "
                             f"resume it in {old_mode} mode ({'sr-mjx scenes run' if old_mode == 'set' else '--mode screening'}) or choose another --out")
        if old != cfg:
            diff = {k: (getattr(old, k), getattr(cfg, k)) for k in asdict(cfg) if getattr(old, k) != getattr(cfg, k)}
            raise SrMjxError(f"--resume with other settings than the run in {str(out)!r} (recorded, asked): {diff}")
        if old_selection_seed is not None and header.get("selection_seed", old_selection_seed) != old_selection_seed:
            raise SrMjxError(f"--resume of the job in {str(out)!r} with --select-seed {header['selection_seed']}: it selects with "
                             f"{old_selection_seed}, and its recorded checks belong to that search; resume with that seed or choose another --out")
        if sampler != SAMPLER_VERSION:
            raise SrMjxError(f"the job in {str(out)!r} sampled its candidates with sampler version {sampler}, this sr_mjx samples with "
                             f"{SAMPLER_VERSION}: resuming would mix two candidate distributions; start a new job in another --out")
        return
    if left and resume:
        raise SrMjxError(f"{out} holds {', '.join(left)} without job.json: not a job directory sr_mjx wrote, so it cannot be "
                         "resumed; choose another --out")
    held = (["job.json"] if job_path.is_file() else []) + left
    if held:
        raise SrMjxError(f"{out} already holds a scene job ({', '.join(held)}); pass --resume to continue it or choose another --out")
    atomic_write_json(job_path, {**header, "sampler": SAMPLER_VERSION})


def generate(cfg: JobConfig, out: str | Path, resume: bool = False, progress: bool = True, stop_after_chunks: int | None = None) -> dict:
    """Stream ``cfg.n_candidates`` candidates through footprints, reach and settle, appending
    survivors to ``survivors.jsonl``. Returns the summed filter counts."""
    out = check_writable_dir(out, "job directory")
    prog_path, surv_path = out / "progress.jsonl", out / "survivors.jsonl"
    open_job_dir(out, cfg, {"job": asdict(cfg), "sr_mjx": __version__, "mode": "screening"}, resume, (prog_path, surv_path, out / "planned.jsonl"))
    done = {r["chunk"] for r in read_jsonl(prog_path, parse_progress_row, repair=True)}
    # drop survivors of a chunk that stopped before its progress line was written
    rows = read_jsonl(surv_path, parse_survivor_row, repair=True)
    kept = [r for r in rows if r["chunk"] in done]
    if len(kept) != len(rows):
        rewrite_jsonl(surv_path, kept)
    screener = Screener(cfg, out)
    ran = 0
    for c, key, batch in pending_chunks(cfg, done, progress, "screen"):
        rows, counts = screener.screen_chunk(key, cfg.chunk, n_keep=batch)  # fixed compiled shape
        for r in rows:
            r["chunk"] = c
        append_jsonl(surv_path, rows)
        append_jsonl(prog_path, [{"chunk": c, **counts, "survivors": len(rows)}])
        ran += 1
        if stop_after_chunks is not None and ran >= stop_after_chunks:
            break
    return summed_counts(out)


def pending_chunks(cfg: JobConfig, done: set[int], progress: bool, desc: str):
    """The job's chunks not in ``done``, as (chunk c, its key ``fold_in(seed, c)``, candidates
    kept of it: the last chunk may be partly used), with a progress bar over the candidates."""
    n_chunks = -(-cfg.n_candidates // cfg.chunk)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=cfg.n_candidates, unit="cand", desc=desc, initial=min(len(done) * cfg.chunk, cfg.n_candidates))
    base = jax.random.PRNGKey(cfg.seed)
    try:
        for c in range(n_chunks):
            if c in done:
                continue
            batch = min(cfg.chunk, cfg.n_candidates - c * cfg.chunk)
            yield c, jax.random.fold_in(base, c), batch
            if bar is not None:
                bar.update(batch)
    finally:
        if bar is not None:
            bar.close()


def summed_counts(out: Path) -> dict:
    return sum_fields(read_jsonl(Path(out) / "progress.jsonl", parse_progress_row))


def survivor_scene(row: dict, scene_id: int, cfg: JobConfig, table: TableSpec, filters: list[str]) -> Scene:
    objs = row["objects"]
    poses = row["poses"]
    xy = np.array([p[:2] for p in poses])
    seed = (cfg.seed * 1_000_003 + row["chunk"] * 10_007 + row["index"]) % 2**63  # replica chunks are negative
    return Scene(scene_id, cfg.robot, table, [SceneObject(o, p, int(s), c) for o, p, s, c in zip(objs, poses, row["stable_poses"], row["cells"])],
                 near_to_far(objs, xy, get_robot(cfg.robot).base_pos[:2]), random_order(objs, seed), cfg.seed, cfg.source, filters,
                 {"chunk": row["chunk"], "index": row["index"]})


def check_set_request(n: int, n_candidates: int | None = None, max_planned: int | None = None, require_plan: bool = True) -> None:
    """Fail at once when a job can only fail at its selection: fewer candidates, or fewer scenes
    sent to the OMPL filter, than scenes to select."""
    if n_candidates is not None and n_candidates < n:
        raise SrMjxError(f"--candidates {n_candidates} cannot give {n} scenes (--n): at most one scene per candidate")
    if require_plan and max_planned is not None and max_planned < n:
        raise SrMjxError(f"--max-planned {max_planned} sends fewer scenes to the OMPL filter than the {n} to select (--n); "
                         "raise it or pass --no-plan")


def select_stage(cfg: JobConfig, out: str | Path, n: int = 20, count_range=(5, 7), seed: int = 0, require_plan: bool = True) -> dict:
    """Select ``n`` scenes from the survivors (those with an OMPL plan when ``require_plan``);
    writes ``scenes_selected.json`` and ``selection_summary.json``."""
    from .select import select_relaxed

    out = Path(out)
    if n < 1 or count_range[0] > count_range[1] or count_range[0] < 0:
        raise SrMjxError(f"select {n} scenes with object counts in {list(count_range)}: need n >= 1 and 0 <= min <= max")
    table = TableSpec()
    rows = read_jsonl(out / "survivors.jsonl", parse_survivor_row)
    filters = ["footprint", "reach", "settle"]
    if require_plan:
        verdict = {(r["chunk"], r["index"]): r for r in read_jsonl(out / "planned.jsonl", parse_planned_row)}
        rows = [r for r in rows if verdict.get((r["chunk"], r["index"]), {}).get("feasible")]
        filters.append("ompl")
    if len(rows) < n:
        raise SrMjxError(f"only {len(rows)} candidate scenes passed every filter in {str(out)!r}; need {n} (generate more candidates)")
    objs, poses = [r["objects"] for r in rows], [r["stable_poses"] for r in rows]
    sel, used, note = select_relaxed(objs, poses, object_ids(), n, count_range, seed)
    scenes = [survivor_scene(rows[i], k, cfg, table, filters) for k, i in enumerate(sel.chosen)]
    summary = {"filters": summed_counts(out), "planned": len(read_jsonl(out / "planned.jsonl", parse_planned_row)), "pool": len(rows),
               "count_range_requested": list(count_range), "count_range_used": list(used), "note": note, "selection_seed": seed, **sel.summary()}
    save_scenes(out / "scenes_selected.json", scenes, {"job": asdict(cfg), "selection": sel.summary()})
    atomic_write_json(out / "selection_summary.json", summary)
    return summary

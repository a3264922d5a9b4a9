"""Set mode of the scene job (the default of ``sr-mjx scenes run``): screen lazily.

The cheap filters (sampling, footprints, reach: ``sampler``) run on every candidate and build the
*pool*; the selection (``select``) works on the whole pool; only the chosen scenes go through the
expensive filters, settle (``settle``) and the whole-pick OMPL filter (``plan_filter``). A chosen
scene that fails either is replaced by the best swap from the pool (``select.best_swap``: the
highest score that keeps the object counts in range), and the new ones are checked in turn, until
the whole set passes every filter. Screening mode (``job.generate`` + ``plan_filter.plan_stage``)
runs every candidate through every filter instead; both give scenes that passed the same filters.

Files (``out/``, all appended per step and read back on a rerun, so a stopped job resumes and
repeats no check): ``pool_progress.jsonl`` and ``pool.jsonl`` (the pool, per sampled chunk),
``settled.jsonl`` (each settle verdict), ``survivors.jsonl`` (the settled poses of those that
passed) and ``planned.jsonl`` (each OMPL verdict), then ``scenes_selected.json`` and
``selection_summary.json`` as in screening mode.
"""
from __future__ import annotations

import os
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from .. import __version__
from ..assets.catalogue import object_ids
from ..common.errors import SrMjxError
from ..common.files import atomic_write_json, check_writable_dir
from ..common.jsonl import append_jsonl, read_jsonl, rewrite_jsonl, sum_fields
from .config import JobConfig
from .files import save_scenes
from .rows import (
    parse_planned_row,
    parse_pool_progress_row,
    parse_pool_row,
    parse_settled_row,
    parse_survivor_row,
)
from .select import PoolIndex, Selection, best_swaps, ranges_around, select_relaxed


def build_pool(screener, cfg: JobConfig, out: Path, progress: bool = True) -> tuple[list[dict], dict]:
    """Sample ``cfg.n_candidates`` in chunks of ``cfg.chunk`` (chunk c from ``fold_in(seed, c)``,
    as in screening mode) through footprints and reach; append the pool per chunk. Chunks already
    in ``pool_progress.jsonl`` are not sampled again. Returns (pool rows, summed counts)."""
    from .job import pending_chunks

    prog_path, pool_path = out / "pool_progress.jsonl", out / "pool.jsonl"
    done = {r["chunk"] for r in read_jsonl(prog_path, parse_pool_progress_row, repair=True)}
    rows = read_jsonl(pool_path, parse_pool_row, repair=True)
    kept = [r for r in rows if r["chunk"] in done]
    if len(kept) != len(rows):  # a chunk stopped before its progress line: sample it again
        rewrite_jsonl(pool_path, kept)
    for c, key, batch in pending_chunks(cfg, done, progress, "pool"):
        cands, valid, counts = screener.sample_chunk(key, cfg.chunk, n_keep=batch)
        new = screener.pool_rows(cands, valid)
        for r in new:
            r["chunk"] = c
        append_jsonl(pool_path, new)
        append_jsonl(prog_path, [{"chunk": c, **counts, "pooled": len(new)}])
    total = sum_fields(read_jsonl(prog_path, parse_pool_progress_row))
    pool = sorted(read_jsonl(pool_path, parse_pool_row), key=lambda r: (r["chunk"], r["index"]))
    return pool, total


class _Checks:
    """The expensive filters' verdicts by pool key (chunk, index), read from and appended to the
    job's files."""

    def __init__(self, screener, cfg: JobConfig, out: Path):
        self.screener, self.cfg, self.out = screener, cfg, out
        self.settled = {(r["chunk"], r["index"]): r for r in read_jsonl(out / "settled.jsonl", parse_settled_row, repair=True)}
        self.survivors = {(r["chunk"], r["index"]): r for r in read_jsonl(out / "survivors.jsonl", parse_survivor_row, repair=True)}
        self.planned = {(r["chunk"], r["index"]): r for r in read_jsonl(out / "planned.jsonl", parse_planned_row, repair=True)}
        self.seconds = {"settle": 0.0, "ompl": 0.0}
        self.checked = {"settle": 0, "ompl": 0}
        self._pool = None
        self.workers = max(1, self.cfg.plan_workers or os.cpu_count() or 1)
        if self.workers > 1:  # started now: the workers import while the pool is sampled and selected
            import multiprocessing as mp

            self._pool = mp.get_context("spawn").Pool(self.workers)

    def failed(self, key) -> bool:
        s = self.settled.get(key)
        p = self.planned.get(key)
        return (s is not None and not s["passed"]) or (p is not None and not p["feasible"])

    def passed(self, key) -> bool:
        return key in self.survivors and self.planned.get(key, {}).get("feasible", False)

    def settle(self, rows: list[dict]) -> None:
        rows = [r for r in rows if (r["chunk"], r["index"]) not in self.settled]
        if not rows:
            return
        t0 = time.perf_counter()
        ok, final, reasons = self.screener.settle_rows(rows)
        survivors, verdicts = [], []
        for r, passed, poses, reason in zip(rows, ok, final, reasons):
            key = (r["chunk"], r["index"])
            if passed and key not in self.survivors:  # present already: a run killed between the two appends below
                s = {"chunk": r["chunk"], "index": r["index"], "objects": r["objects"], "stable_poses": r["stable_poses"],
                     "yaws": r["yaws"], "poses": np.asarray(poses).tolist(), "cells": r["cells"]}
                survivors.append(s)
                self.survivors[key] = s
            v = {"chunk": r["chunk"], "index": r["index"], "passed": bool(passed), "reason": str(reason)}
            verdicts.append(v)
            self.settled[key] = v
        append_jsonl(self.out / "survivors.jsonl", survivors)  # poses first: a verdict never lacks them
        append_jsonl(self.out / "settled.jsonl", verdicts)
        self.seconds["settle"] += time.perf_counter() - t0
        self.checked["settle"] += len(rows)

    def plan(self, keys: list) -> None:
        from .plan_filter import plan_survivor

        todo = [self.survivors[k] for k in keys if k in self.survivors and k not in self.planned]
        if not todo:
            return
        t0 = time.perf_counter()
        gdir = str(self.screener.grasp_dir)
        args = [(r, self.cfg.robot, self.cfg.source, self.screener.table.to_dict(), gdir, self.cfg.ycb_root) for r in todo]
        results = self._pool.imap(plan_survivor, args, chunksize=1) if self._pool is not None else map(plan_survivor, args)
        for res in results:
            append_jsonl(self.out / "planned.jsonl", [res])
            self.planned[(res["chunk"], res["index"])] = res
        self.seconds["ompl"] += time.perf_counter() - t0
        self.checked["ompl"] += len(todo)

    def __enter__(self) -> "_Checks":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if self._pool is not None:
            if exc_type is None:
                self._pool.close()
            else:  # an error or an interrupt: do not wait for the plans still running
                self._pool.terminate()
            self._pool.join()
            self._pool = None


def set_mode(cfg: JobConfig, out: str | Path, n: int = 20, count_range=(5, 7), seed: int = 0, resume: bool = False,
             progress: bool = True) -> dict:
    """The whole lazy job: pool, selection, settle and OMPL of the chosen scenes only, swaps
    until every chosen scene passes. Writes ``scenes_selected.json`` and
    ``selection_summary.json``; returns the summary (counts of what each filter checked, score,
    seconds per stage; ``replace_and_polish`` includes the checks it ran)."""
    from .job import Screener, open_job_dir, survivor_scene

    if n < 1 or count_range[0] > count_range[1] or count_range[0] < 0:
        raise SrMjxError(f"select {n} scenes with object counts in {list(count_range)}: need n >= 1 and 0 <= min <= max")
    out = check_writable_dir(out, "job directory")
    open_job_dir(out, cfg, {"job": asdict(cfg), "sr_mjx": __version__, "mode": "set", "selection_seed": seed}, resume,
                 [out / name for name in ("pool_progress.jsonl", "pool.jsonl", "settled.jsonl", "survivors.jsonl", "planned.jsonl",
                                          "progress.jsonl")])
    t0 = time.perf_counter()
    screener = Screener(cfg, out)
    seconds = {"setup": time.perf_counter() - t0}
    with _Checks(screener, cfg, out) as checks:
        t0 = time.perf_counter()
        pool, pool_counts = build_pool(screener, cfg, out, progress)
        seconds["pool"] = time.perf_counter() - t0
        if len(pool) < n:
            raise SrMjxError(f"only {len(pool)} of {cfg.n_candidates} candidates passed footprints and reach; need {n} (more --candidates)")
        search = _SetSearch(pool, checks, n, count_range, seed, checks.workers)
        seconds.update(search.run())
    chosen = sorted(search.chosen)
    pidx, universe, keys = search.pidx, search.universe, search.keys
    c = pidx.scene_counts[chosen].sum(axis=0)
    final = Selection(chosen, PoolIndex.score(pidx.histogram(chosen)), {o: int(c[k]) for k, o in enumerate(universe)},
                      search.random_scores, len(pool))
    filters = ["footprint", "reach", "settle", "ompl"]
    scenes = [survivor_scene(checks.survivors[keys[i]], k, cfg, screener.table, filters) for k, i in enumerate(chosen)]
    settled_fail = sum(not v["passed"] for v in checks.settled.values())
    planned_fail = sum(not v["feasible"] for v in checks.planned.values())
    seconds.update({"settle": checks.seconds["settle"], "ompl": checks.seconds["ompl"]})
    summary = {"mode": "set", "filters": {**pool_counts}, "pool": len(pool),
               "checked": {"settle": len(checks.settled), "settle_rejected": settled_fail, "ompl": len(checks.planned),
                           "ompl_rejected": planned_fail, "this_run": dict(checks.checked)},
               "swaps": search.swaps, "polishing_swaps": search.polished, "initial_score_nats": round(search.initial_score, 4),
               "count_range_requested": list(count_range), "count_range_used": list(search.used), "note": search.note, "selection_seed": seed,
               "seconds": {k: round(v, 2) for k, v in seconds.items()}, **final.summary()}
    save_scenes(out / "scenes_selected.json", scenes, {"job": asdict(cfg), "selection": final.summary()})
    atomic_write_json(out / "selection_summary.json", summary)
    return summary


class _SetSearch:
    """Selection on the pool, then check-and-swap until every chosen scene passes, then
    score-raising swaps of passing scenes (see the module docstring).

    The selection and the swaps see the whole pool, whatever a previous run already checked (its
    verdicts are reused, not repeated), so a resumed job takes the same steps and writes the same
    files as an uninterrupted one."""

    def __init__(self, pool: list[dict], checks: _Checks, n: int, count_range, seed: int, width: int):
        self.pool, self.checks, self.n, self.count_range, self.seed = pool, checks, n, tuple(count_range), seed
        self.width = width  # replacements checked side by side (one per OMPL worker)
        self.keys = [(r["chunk"], r["index"]) for r in pool]
        self.objs, self.poses = [r["objects"] for r in pool], [r["stable_poses"] for r in pool]
        self.universe = object_ids()
        self.pidx = PoolIndex(self.objs, self.poses, self.universe)
        self.banned: set[int] = set()
        self.swaps = self.polished = 0

    def run(self) -> dict:
        t0 = time.perf_counter()
        sel, self.used, self.note = select_relaxed(self.objs, self.poses, self.universe, self.n, self.count_range, self.seed)
        self.initial_score, self.random_scores, self.chosen = sel.score, sel.random_scores, list(sel.chosen)
        t_select = time.perf_counter() - t0
        t0 = time.perf_counter()
        self._check(self.chosen)
        t_check = time.perf_counter() - t0
        t0 = time.perf_counter()
        for i in [i for i in self.chosen if self.checks.failed(self.keys[i])]:
            self.banned.add(i)
            b = self._verified_swap(i, None)
            # no passing swap keeps the counts: widen the range only as far as needed (ranges that
            # still hold the current set's counts, the least widened first)
            wider = ranges_around(self.count_range, self.n, self.used)
            while b is None:
                self.used = next(wider, None)
                if self.used is None:
                    raise SrMjxError(f"set mode: the pool has no passing scene left to replace a failing one (pool {len(self.pool)}, "
                                     f"{len(self.banned)} failed); generate more candidates")
                self.note = f"count range {self.count_range} could not be kept while replacing failing scenes; used {self.used}"
                b = self._verified_swap(i, None)
            self.chosen = [b if x == i else x for x in self.chosen]
            self.swaps += 1
        improved = True  # polish: the set ends at a local optimum of the pool's passing scenes
        while improved:
            improved = False
            score = PoolIndex.score(self.pidx.histogram(self.chosen))
            for a in list(self.chosen):
                b = self._verified_swap(a, score)
                if b is not None:
                    self.chosen = [b if x == a else x for x in self.chosen]
                    self.polished += 1
                    improved = True
                    break
        assert all(self.checks.passed(self.keys[i]) for i in self.chosen)
        return {"select": t_select, "check_selected": t_check, "replace_and_polish": time.perf_counter() - t0}

    def _check(self, idx: list[int]) -> None:
        self.checks.settle([self.pool[i] for i in idx])
        self.checks.plan([self.keys[i] for i in idx if not self.checks.failed(self.keys[i])])

    def _verified_swap(self, out_i: int, must_beat: float | None) -> int | None:
        """The best replacement of ``out_i`` that passes both filters (checked ``width`` at a
        time, best first; failures banned), or None; with ``must_beat``, only swaps whose score
        exceeds it count."""
        while True:
            cands = best_swaps(self.pidx, self.chosen, out_i, self.banned, self.used, k=self.width)
            if must_beat is not None:
                rest = [x for x in self.chosen if x != out_i]
                cands = [b for b in cands if PoolIndex.score(self.pidx.histogram(rest + [b])) > must_beat + 1e-9]
            if not cands:
                return None
            self._check(cands)
            self.banned.update(b for b in cands if self.checks.failed(self.keys[b]))
            good = [b for b in cands if self.checks.passed(self.keys[b])]
            if good:
                return good[0]

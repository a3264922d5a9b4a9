"""Many planning queries on worker processes (OMPL's Python callbacks hold the GIL, so threads do not
help); each worker builds its world and planner once from a picklable ``WorldDescription``.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..common.errors import PlanningError
from .description import WorldDescription
from .grasp_choice import first_feasible_grasp
from .planner import WorldPlanner


@dataclass
class PlanQuery:
    """One query for ``plan_many``. ``kind``: ``"joint"`` (target (n,) rad), ``"pose"`` (target
    4x4 ee pose) or ``"grasp"`` (target (N, 4, 4) grasps of ``object_name``, None for no target
    object: the standoff feasibility test ``first_feasible_grasp``). ``start`` defaults to home."""

    kind: str
    target: np.ndarray
    start: np.ndarray | None = None
    object_name: str | None = None


@dataclass
class QueryOutcome:
    """Picklable summary of one query's result (``path`` (K, n) rad, None when it failed)."""

    success: bool
    reason: str
    seconds: float
    path: np.ndarray | None = None
    grasp_index: int | None = None
    n_checks: int = 0
    planning_time: float = 0.0


def run_query(planner: WorldPlanner, query: PlanQuery, seed: int | None = None) -> QueryOutcome:
    """Answer one ``PlanQuery`` with ``planner`` (serial building block of ``plan_many``), after
    ``planner.reseed(seed)`` when a seed is given (IK seeds and OMPL: the answer then does not
    depend on what the planner answered before)."""
    if seed is not None:
        planner.reseed(seed)
    t0 = time.perf_counter()
    c0 = planner.checker.n_checks
    if query.kind in ("joint", "pose"):
        r = planner.plan(query.target, query.start)
        return QueryOutcome(r.success, r.reason, time.perf_counter() - t0, r.path, None, planner.checker.n_checks - c0, r.planning_time)
    if query.kind == "grasp":
        c = first_feasible_grasp(planner, query.object_name, query.target, query.start)
        return QueryOutcome(c.success, c.reason, time.perf_counter() - t0, c.plan.path if c.success else None, c.index,
                            planner.checker.n_checks - c0, c.plan.planning_time if c.plan else 0.0)
    raise PlanningError(f"query kind must be 'joint', 'pose' or 'grasp', got {query.kind!r}")


def query_seed(seed: int, index: int) -> int:
    """The planning seed of query ``index`` of a ``plan_many`` run seeded ``seed``: independent
    draws for every (seed, index) pair (``numpy.random.SeedSequence``)."""
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0] % (2**31 - 1))


_WORKER: WorldPlanner | None = None


def _worker_init(description: WorldDescription, options: dict) -> None:
    global _WORKER
    # One XLA thread per worker: the workers already use every core.
    os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")
    _WORKER = WorldPlanner.from_description(description, **options)


def _worker_run(seeded: tuple[int, PlanQuery]) -> QueryOutcome:
    return run_query(_WORKER, seeded[1], seeded[0])


def plan_many(description: WorldDescription, queries: Sequence[PlanQuery], workers: int | None = None,
              planner_options: dict | None = None, start_method: str = "spawn") -> list[QueryOutcome]:
    """Answer ``queries`` in order on ``workers`` processes (default: one per core); each worker
    builds the world and planner once. ``workers=1`` runs serially in this process. Processes,
    not threads: OMPL's Python callbacks hold the GIL. ``start_method``: "spawn" or "forkserver".
    Query i is answered after reseeding with a seed drawn from (``planner_options["seed"]``
    (default 0), i) (``query_seed``), so its answer is the same on any number of workers and
    whichever worker takes it, and runs of adjacent seeds are not shifted copies of each other."""
    options = dict(planner_options or {})
    queries = list(queries)
    seeds = [query_seed(int(options.get("seed", 0)), i) for i in range(len(queries))]
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    workers = max(1, min(workers, len(queries)))
    if workers == 1:
        planner = WorldPlanner.from_description(description, **options)
        return [run_query(planner, q, s) for s, q in zip(seeds, queries)]
    if start_method not in ("spawn", "forkserver"):
        raise PlanningError(f"start_method must be 'spawn' or 'forkserver' (JAX and OMPL are not fork-safe), got {start_method!r}")
    ctx = mp.get_context(start_method)
    with ctx.Pool(workers, initializer=_worker_init, initargs=(description, options)) as pool:
        return pool.map(_worker_run, list(zip(seeds, queries)), chunksize=1)

"""OMPL's view of the arm: a RealVector state space within the joint limits, the validity callback,
the discrete motion validator, and one solve of a start-to-goal-region query with path
simplification. Radians; the validity callback decides collisions (``checker``).

Limits: the Fetch roll joints are planned within [-pi, pi] (not as continuous joints). OMPL's
random generator is seeded once per process (``seed_ompl``): its seed is global to the library.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from ..common.errors import PlanningError

# Name -> OMPL geometric planner class (every one exposed by the installed bindings).
PLANNERS = {name: getattr(og, name) for name in (
    "RRTConnect", "RRT", "RRTstar", "InformedRRTstar", "SORRTstar", "PRM", "PRMstar", "KPIECE1",
    "BKPIECE1", "LBKPIECE1", "BITstar", "FMT", "BFMT", "AORRTC") if hasattr(og, name)}
# Planners that add goal states from a second thread: they get one goal state (their second thread
# would otherwise call the Python validity checker while ``solve`` holds the GIL, a deadlock in
# these bindings).
SINGLE_GOAL_PLANNERS = frozenset({"PRM", "PRMstar"})
SIMPLIFY_MODES = ("shortcut", "full", "none")

_SEEDED = False


def seed_ompl(seed: int, force: bool = False) -> None:
    """Seed OMPL's process-wide random generator with ``seed + 1`` (once, unless ``force``).

    OMPL's planners and path simplifier draw their generators' seeds from this one when they are
    made. Without ``force`` the first seed holds, and sampling is reproducible per process and
    query order. With ``force`` the generator is reseeded now (OMPL warns that sampling "will not be
    deterministic"; measured here, the same query after the same forced seed returns the same path,
    whatever was planned before, so the warning is silenced): the benchmark reseeds per pick. A
    solve that runs into its time limit can still end differently on a slower machine."""
    global _SEEDED
    if force or not _SEEDED:
        ou.setLogLevel(ou.LOG_NONE)
        ou.RNG.setSeed(int(seed) + 1)
        _SEEDED = True
    ou.setLogLevel(ou.LOG_WARN)


def planner_class(name: str):
    """The OMPL geometric planner class called ``name`` (case-insensitive): (name, class)."""
    for key, cls in PLANNERS.items():
        if key.lower() == str(name).lower():
            return key, cls
    raise PlanningError(f"unknown planner {name!r}; expected one of: {', '.join(PLANNERS)}")


def simplify_mode(mode) -> str:
    """``"shortcut"``, ``"full"`` or ``"none"`` (True / False / None accepted for the first and last)."""
    mode = {True: "shortcut", False: "none", None: "none"}.get(mode, mode)
    if mode not in SIMPLIFY_MODES:
        raise PlanningError(f"simplify must be one of {SIMPLIFY_MODES}, got {mode!r}")
    return mode


@dataclass
class Solution:
    """One OMPL solve: the path (K, n) rad from the start to one of the goals (None if none was
    found), OMPL's status string and the seconds spent solving and simplifying."""

    path: np.ndarray | None
    status: str
    planning_time: float
    simplify_time: float


class JointSpace:
    """OMPL state space, space information and motion validator for an arm with ``limits`` (n, 2)
    rad. ``valid_state(state)`` is the validity callback; motions are checked every ``resolution``
    rad (L2 joint distance)."""

    def __init__(self, limits: np.ndarray, valid_state: Callable, resolution: float):
        self.limits = np.asarray(limits, float)
        self.n = len(self.limits)
        self.space = ob.RealVectorStateSpace(self.n)
        bounds = ob.RealVectorBounds(self.n)
        for i, (lo, hi) in enumerate(self.limits):
            bounds.setLow(i, float(lo))
            bounds.setHigh(i, float(hi))
        self.space.setBounds(bounds)
        self.si = ob.SpaceInformation(self.space)
        self.si.setStateValidityChecker(valid_state)
        self.si.setStateValidityCheckingResolution(resolution / self.si.getMaximumExtent())
        self.si.setup()
        self._a, self._b = self.space.allocState(), self.space.allocState()

    def set(self, state, q) -> None:
        for i in range(self.n):
            state[i] = float(q[i])

    def get(self, state) -> np.ndarray:
        return np.array([state[i] for i in range(self.n)])

    def within_limits(self, q, tol: float = 1e-9) -> bool:
        q = np.asarray(q, float)
        return bool(np.all(q >= self.limits[:, 0] - tol) and np.all(q <= self.limits[:, 1] + tol))

    def check_motion(self, qa, qb) -> bool:
        """OMPL's discrete motion validator on the straight joint-space segment qa -> qb."""
        self.set(self._a, qa)
        self.set(self._b, qb)
        return bool(self.si.checkMotion(self._a, self._b))

    def solve(self, start: np.ndarray, goals: np.ndarray, planner_cls, time_limit: float, simplify: str = "shortcut",
              simplify_time: float = 0.05) -> Solution:
        """Plan from ``start`` (n,) to any of ``goals`` (K, n) with ``planner_cls`` within
        ``time_limit`` s. ``simplify``: ``"shortcut"`` (reduceVertices, partialShortcutPath,
        reduceVertices; about 1 ms), ``"full"`` (``SimpleSetup.simplifySolution`` for
        ``simplify_time`` s, adding B-spline smoothing) or ``"none"``. The path's end points are
        the exact start and goal."""
        ss = og.SimpleSetup(self.si)
        self.set(self._a, start)
        ss.setStartState(self._a)
        region = ob.GoalStates(self.si)
        for q in goals:
            self.set(self._b, q)
            region.addState(self._b)
        ss.setGoal(region)
        ss.setPlanner(planner_cls(self.si))
        t0 = time.perf_counter()
        status = ss.solve(time_limit)
        planning_time = time.perf_counter() - t0
        status = str(status.asString()) if hasattr(status, "asString") else str(status)
        if not ss.haveExactSolutionPath():
            return Solution(None, status, planning_time, 0.0)
        t0 = time.perf_counter()
        if simplify == "full":
            ss.simplifySolution(simplify_time)
        p = ss.getSolutionPath()
        if simplify == "shortcut":
            ps = og.PathSimplifier(self.si)
            ps.reduceVertices(p)
            ps.partialShortcutPath(p)
            ps.reduceVertices(p)
        path = np.array([self.get(p.getState(k)) for k in range(p.getStateCount())])
        k = int(np.argmin(np.linalg.norm(goals - path[-1], axis=1)))
        path[0], path[-1] = start, goals[k]  # exact (OMPL copies them; remove float noise)
        return Solution(path, status, planning_time, time.perf_counter() - t0)

"""SceneReplica's grasp screening: the grasps of one object tried in its order, each through the
collision-free IK of its standoff pose, the straight approach to it and an OMPL plan to the
standoff. World frame, metres, radians.

An approach is accepted when at least ``min_fraction`` (90 %) of its 1 cm waypoints are feasible
(SceneReplica's rule) *and* it ends where the grasp is: the end effector within
``max_shortfall`` (2 mm) and 2 deg of the grasp pose, so the gripper closes at the grasp it
reports. A line that stops 1 cm short is an infeasible grasp, and the next one is tried.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Iterator

import numpy as np

from ..common.errors import PlanningError
from .cartesian import MIN_FRACTION, CartesianResult, timed_line
from .ik import IK_CHUNK
from .planner import PlanResult, WorldPlanner
from .poses import (
    CARTESIAN_STEP,
    MIN_GRASP_HEIGHT,
    STANDOFF,
    as_grasps,
    line_waypoints,
    order_grasps,
    standoff_pose,
)

MAX_SHORTFALL = 0.002  # m between the approach's end and the grasp it reports
MAX_SHORTFALL_DEG = 2.0


@dataclass
class GraspChoice:
    """One grasp that passed (or the reason none did): its index into the input, its plan to the
    standoff pose and its straight approach; ``failures`` maps grasp index -> reason for the
    grasps tried before it."""

    success: bool
    reason: str = ""
    index: int | None = None
    grasp: np.ndarray | None = None
    plan: PlanResult | None = None
    approach: CartesianResult | None = None
    order: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    tried: int = 0
    failures: dict = field(default_factory=dict)  # grasp index -> reason
    furthest_stage: str = "standoff"  # "standoff" or "approach": where the best grasp failed
    seconds: float = 0.0


def check_object(planner: WorldPlanner, name: str) -> None:
    if name not in planner.world.object_bodies:
        raise PlanningError(f"unknown object {name!r} in this world; objects: {', '.join(planner.world.object_bodies) or 'none'}")


def _reaches(planner: WorldPlanner, line: CartesianResult, grasp: np.ndarray, max_shortfall: float) -> tuple[bool, float]:
    """Whether the line's last configuration puts the ee at ``grasp`` (within ``max_shortfall`` m and
    ``MAX_SHORTFALL_DEG``); also the distance short (m)."""
    T = planner.ee_pose(line.path[-1])
    gap = float(np.linalg.norm(T[:3, 3] - grasp[:3, 3]))
    angle = np.degrees(np.arccos(np.clip((np.trace(T[:3, :3].T @ grasp[:3, :3]) - 1) / 2, -1.0, 1.0)))
    return gap <= max_shortfall and angle <= MAX_SHORTFALL_DEG, gap


def feasible_grasps(planner: WorldPlanner, object_name: str | None, grasps_world, start_q=None, standoff: float = STANDOFF,
                    max_grasps: int | None = None, step: float = CARTESIAN_STEP, min_fraction: float = MIN_FRACTION,
                    max_shortfall: float = MAX_SHORTFALL) -> Iterator[GraspChoice]:
    """Every grasp that passes the screening, in SceneReplica's order, as a ``GraspChoice``; the
    last value yielded is a failed ``GraspChoice`` summarising the rest (or all) with reasons.

    Grasps (N, 4, 4) world ee poses are ordered by ``order_grasps`` (too-low grasps dropped,
    nearest to the ee at ``start_q`` first). For each: collision-free IK solutions of the
    standoff pose (``standoff`` m back along the approach axis, target object in collision), the
    straight approach from each to the grasp (target object ignored; accepted as in the module
    docstring), then an OMPL plan from ``start_q`` to the standoff solutions that passed. Standoff
    IK runs batched over ``IK_CHUNK`` grasps at a time. ``object_name=None``: no target object."""
    t_start = time.perf_counter()
    if object_name is not None:
        check_object(planner, object_name)
    grasps = as_grasps(grasps_world)
    start = planner.home if start_q is None else np.asarray(start_q, float)
    order = order_grasps(grasps, planner.ee_pose(start)[:3, 3], planner.world.table.top_z)
    if max_grasps is not None:
        order = order[:max_grasps]
    failures: dict[int, str] = {}
    tried = 0
    ignored = tuple(set(planner.checker.ignored) | ({object_name} if object_name else set()))
    solutions: dict[int, tuple[np.ndarray, int]] = {}
    for pos, i in enumerate(order.tolist()):
        tried += 1
        G = grasps[i]
        S = standoff_pose(G, standoff)
        if i not in solutions:  # standoff IK for the next IK_CHUNK grasps in one batched call
            chunk = order[pos:pos + IK_CHUNK].tolist()
            solved = planner.ik_batch(np.stack([standoff_pose(grasps[j], standoff) for j in chunk]), start)
            solutions.update(zip(chunk, solved))
        cands, n_conv = solutions.pop(i)
        if len(cands) == 0:
            failures[i] = "standoff pose: " + ("no IK solution" if n_conv == 0 else "IK solutions in collision")
            continue
        with planner.scene(ignored, planner.checker.attachment):
            lines = planner.straight_lines(cands, line_waypoints(S[:3, 3], G[:3, 0], standoff, step), G[:3, :3], min_fraction)
        reach = [_reaches(planner, ln, G, max_shortfall) if ln.success else (False, np.inf) for ln in lines]
        good = [k for k, ln in enumerate(lines) if ln.success and reach[k][0]]
        if not good:
            accepted = [k for k, ln in enumerate(lines) if ln.success]
            if accepted:
                short = min(reach[k][1] for k in accepted)
                failures[i] = f"approach: stops {short * 1000:.1f} mm short of the grasp (at most {max_shortfall * 1000:.0f} mm)"
            else:
                failures[i] = f"approach: {max(lines, key=lambda ln: ln.fraction).reason}"
            continue
        plan = planner.plan(cands[good], start)
        if not plan.success:
            failures[i] = f"standoff plan: {plan.reason}"
            continue
        k = good[int(np.argmin(np.linalg.norm(cands[good] - plan.goal, axis=1)))]
        yield GraspChoice(True, "", i, G, plan, timed_line(planner, lines[k]), order, tried, dict(failures), "approach",
                          time.perf_counter() - t_start)
    yield _summary(order, tried, failures, len(grasps), time.perf_counter() - t_start)


def _summary(order, tried: int, failures: dict, n_grasps: int, seconds: float) -> GraspChoice:
    """The failed choice that ends ``feasible_grasps``: why no (further) grasp is feasible."""
    choice = GraspChoice(False, order=order, tried=tried, failures=failures, seconds=seconds)
    if len(order) == 0:
        choice.reason = f"no grasp of {n_grasps} ends at least {MIN_GRASP_HEIGHT * 100:.0f} cm above the table top"
        return choice
    reasons = list(failures.values())
    if not any(r.startswith("standoff plan") for r in reasons) and any(r.startswith("approach") for r in reasons):
        choice.furthest_stage = "approach"
    counts: dict[str, int] = {}
    for r in reasons:
        counts[r.split(":")[0]] = counts.get(r.split(":")[0], 0) + 1
    summary = ", ".join(f"{v} failed at {k}" for k, v in counts.items())
    first = reasons[0] if reasons else "every feasible grasp was used"
    choice.reason = f"none of {tried} grasps is feasible ({summary}); nearest: {first}"
    return choice


def first_feasible_grasp(planner: WorldPlanner, object_name: str | None, grasps_world, start_q=None, **options) -> GraspChoice:
    """The first grasp that passes the screening (``feasible_grasps``), or why none does."""
    return next(feasible_grasps(planner, object_name, grasps_world, start_q, **options))

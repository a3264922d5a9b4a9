"""``WorldPlanner``: OMPL planning for the arm of a robot in a composed ``native`` world, with native
MuJoCo as the collision checker (``checker``).

Frames and units: world = robot base frame on the floor (x forward, z up); metres, radians,
seconds. End-effector poses are 4x4 homogeneous matrices of the ``sr_mjx:ee`` site (grasp
centre; x = approach direction, y = finger closing direction).

A planner answers joint goals, several joint goals (any one may be reached) and pose goals (a goal
region of collision-free IK solutions), and straight-line Cartesian moves (``cartesian``); every
path is simplified and timed (``trajectory``). Per-stage collision scenes (ignored or carried
objects) are set with ``scene``.
"""
from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Iterable

import numpy as np

from ..assets.robots import RobotSpec
from ..common.errors import PlanningError
from ..world.compose import World
from .cartesian import MIN_FRACTION, CartesianResult, straight_lines
from .checker import CLEARANCE, Attachment, CollisionChecker, describe_contacts
from .description import WorldDescription
from .goals import collision_free_ik, ik_seeds
from .ompl_space import (
    SINGLE_GOAL_PLANNERS,
    JointSpace,
    planner_class,
    seed_ompl,
    simplify_mode,
)
from .poses import CARTESIAN_STEP, line_waypoints
from .trajectory import (
    MAX_ACCELERATION,
    MAX_VELOCITY,
    TRAJECTORY_DT,
    Trajectory,
    time_parameterize,
)

RESOLUTION = 0.02  # rad: L2 joint-space distance between states checked along a motion


@dataclass
class PlanResult:
    """Outcome of one joint-space plan. ``path`` (K, n) rad: the (simplified) OMPL path from the
    start to ``goal``; ``reason`` says why when ``success`` is False (never an exception)."""

    success: bool
    reason: str = ""
    path: np.ndarray | None = None
    trajectory: Trajectory | None = None
    goal: np.ndarray | None = None
    planner: str = ""
    status: str = "not run"
    ik_time: float = 0.0  # s
    planning_time: float = 0.0  # s in OMPL solve
    simplify_time: float = 0.0  # s
    total_time: float = 0.0  # s, everything
    n_checks: int = 0
    n_goals: int = 0


class WorldPlanner:
    """OMPL planning for the arm of ``world.robot`` in ``world`` (a ``native`` world).

    State space: the arm joints within ``robot.joint_limits`` (Fetch's torso and head fixed at
    ``robot.fixed_joints``). Motions are checked by OMPL's discrete motion validator every
    ``resolution`` rad (L2 joint distance). ``time_limit`` s bounds each OMPL solve. Trajectories
    are timed with ``max_velocity`` rad/s and ``max_acceleration`` rad/s^2 per joint.
    ``simplify``: ``"shortcut"`` (default), ``"full"`` or ``"none"`` (``JointSpace.solve``).
    Pose goals use the JAX IK with ``ik_seeds`` seeds (home, the start, then random), keeping the
    distinct collision-free solutions as a goal region.
    """

    def __init__(self, world: World, planner: str = "RRTConnect", time_limit: float = 1.0,
                 resolution: float = RESOLUTION, clearance: float = CLEARANCE, simplify: str = "shortcut",
                 simplify_time: float = 0.05, max_velocity: float = MAX_VELOCITY,
                 max_acceleration: float = MAX_ACCELERATION, dt: float = TRAJECTORY_DT, ik_seeds: int = 8,
                 ik_iterations: int = 60, seed: int = 0, checker: str = "kinematics"):
        self.planner_name, _ = planner_class(planner)
        if not (time_limit > 0 and resolution > 0 and max_velocity > 0 and max_acceleration > 0 and ik_seeds >= 2):
            raise PlanningError("time_limit, resolution, max_velocity and max_acceleration must be > 0 and ik_seeds >= 2")
        self.world = world
        self.checker = CollisionChecker(world, clearance, checker)
        self.robot: RobotSpec = world.robot
        self.n = len(self.robot.arm_joints)
        self.limits = self.robot.joint_limits(world.model)
        self.home = np.asarray(self.robot.home, float)
        self.time_limit, self.resolution, self.simplify_time = float(time_limit), float(resolution), simplify_time
        self.simplify = simplify_mode(simplify)
        self.max_velocity, self.max_acceleration, self.dt = max_velocity, max_acceleration, dt
        self.ik_seeds, self.ik_iterations = int(ik_seeds), int(ik_iterations)
        self.rng = np.random.default_rng(seed)
        seed_ompl(seed, force=True)  # ``seed`` holds for OMPL too, not only the first planner's in the process
        self.space = JointSpace(self.limits, self.checker.valid_state, self.resolution)

    def reseed(self, seed: int) -> None:
        """Restart the IK seeds' generator and OMPL's process-wide one (forced) from ``seed``."""
        self.rng = np.random.default_rng(seed)
        seed_ompl(seed, force=True)

    @classmethod
    def from_description(cls, description: WorldDescription, **options) -> "WorldPlanner":
        return cls(description.build(), **options)

    def within_limits(self, q, tol: float = 1e-9) -> bool:
        return self.space.within_limits(q, tol)

    def is_valid(self, q) -> bool:
        """Within joint limits and collision-free in the current collision scene."""
        return self.within_limits(q) and self.checker.valid(np.asarray(q, float))

    def check_motion(self, qa, qb) -> bool:
        """OMPL's discrete motion validator on the straight joint-space segment qa -> qb."""
        return self.space.check_motion(qa, qb)

    def ee_pose(self, q) -> np.ndarray:
        return self.checker.ee_pose(q)

    def timed(self, path, stop_at_waypoints: bool = True, gripper_q=None) -> Trajectory:
        return time_parameterize(path, self.max_velocity, self.max_acceleration, self.dt, stop_at_waypoints,
                                 self.robot.arm_joints, self.robot.gripper_open_q if gripper_q is None else gripper_q)

    @contextmanager
    def scene(self, ignored: Iterable[str] = (), attachment: Attachment | None = None):
        """Collision scene for a block of calls (see ``CollisionChecker``); restored on exit."""
        before = (self.checker.ignored, self.checker.attachment)
        self.checker.configure(ignored, attachment)
        try:
            yield self
        finally:
            self.checker.configure(*before)

    def ik(self, pose, start_q=None, distinct: float = 0.05) -> tuple[np.ndarray, int]:
        """Collision-free IK solutions (K, n) rad of an ee ``pose`` (4x4), nearest to ``start_q``
        first, at least ``distinct`` rad (L2) apart; also returns how many seeds converged."""
        return self.ik_batch(np.asarray(pose, float)[None], start_q, distinct)[0]

    def ik_batch(self, poses, start_q=None, distinct: float = 0.05) -> list[tuple[np.ndarray, int]]:
        """``ik`` for several poses (G, 4, 4) (``goals.collision_free_ik``)."""
        ref = self.home if start_q is None else np.asarray(start_q, float)
        return collision_free_ik(self.robot.name, self.ik_iterations, poses, self.limits,
                                 lambda: ik_seeds(self.rng, self.limits, self.ik_seeds, self.home, start_q),
                                 self.checker.valid, ref, distinct)

    def _goal_configurations(self, goal, start: np.ndarray, result: PlanResult) -> np.ndarray | None:
        """Collision-free goal configurations (K, n) of a joint or pose ``goal``, or None with
        ``result.reason`` set."""
        g = np.asarray(goal, float)
        if g.shape == (4, 4):
            t0 = time.perf_counter()
            goals, n_conv = self.ik(g, start)
            result.ik_time = time.perf_counter() - t0
            if len(goals) == 0:
                what = "no IK solution" if n_conv == 0 else f"{n_conv} IK solutions, all in collision"
                result.reason = f"goal pose unreachable: {what} (pose {np.round(g[:3, 3], 3).tolist()} m)"
                return None
            return goals
        goals = g.reshape(-1, self.n) if (g.ndim == 1 and g.size == self.n) or (g.ndim == 2 and g.shape[1] == self.n) else None
        if goals is None or not np.all(np.isfinite(goals)):
            raise PlanningError(f"goal must be (n,), (K, n) joint values or a 4x4 pose, got shape {g.shape}")
        inside = [q for q in goals if self.within_limits(q)]
        if not inside:
            result.reason = "goal configuration is outside the joint limits"
            return None
        free = [q for q in inside if self.checker.valid(q)]
        if not free:
            result.reason = f"goal configuration is in collision: {describe_contacts(self.checker.contacts(inside[0]))}"
            return None
        return np.array(free)

    def plan(self, goal, start_q=None, planner: str | None = None, time_limit: float | None = None,
             simplify: str | None = None) -> PlanResult:
        """Plan from ``start_q`` (default home) to ``goal``: a joint configuration (n,), several
        (K, n) (any one may be reached), or an ee pose (4, 4) (its IK solutions). Returns a
        ``PlanResult``; failures (invalid start, goal in collision or unreachable, no plan within
        the time limit) come back with a reason, not an exception."""
        t_start, checks0 = time.perf_counter(), self.checker.n_checks
        name, cls = planner_class(planner or self.planner_name)
        limit = float(time_limit or self.time_limit)
        result = PlanResult(False, planner=name)
        start = self.home.copy() if start_q is None else np.asarray(start_q, float).reshape(-1)
        if start.shape != (self.n,) or not np.all(np.isfinite(start)):
            raise PlanningError(f"start must be {self.n} finite joint values, got shape {start.shape}")
        goals = None
        if not self.within_limits(start):
            result.reason = f"start configuration is outside the joint limits: {np.round(start, 3).tolist()}"
        elif not self.checker.valid(start):
            result.reason = f"start configuration is in collision: {describe_contacts(self.checker.contacts(start))}"
        else:
            goals = self._goal_configurations(goal, start, result)
        if goals is not None:
            result.n_goals = len(goals)
            near = np.linalg.norm(goals - start, axis=1)
            if near.min() < 1e-9:
                result.success, result.status, result.path = True, "start is a goal", np.stack([start, goals[near.argmin()]])
            else:
                if name in SINGLE_GOAL_PLANNERS:
                    goals = goals[[int(near.argmin())]]
                sol = self.space.solve(start, goals, cls, limit, self.simplify if simplify is None else simplify_mode(simplify),
                                       self.simplify_time)
                result.status, result.planning_time, result.simplify_time = sol.status, sol.planning_time, sol.simplify_time
                result.success, result.path = sol.path is not None, sol.path
                if sol.path is None:
                    result.reason = f"no plan found within {limit:.2f} s ({name}: {sol.status})"
            if result.success:
                result.goal = result.path[-1].copy()
                result.trajectory = self.timed(result.path)
        result.total_time = time.perf_counter() - t_start
        result.n_checks = self.checker.n_checks - checks0
        return result

    def straight_lines(self, starts, positions, rot, min_fraction: float = MIN_FRACTION, **options) -> list[CartesianResult]:
        """Straight ee moves through waypoint ``positions`` from each of ``starts`` (``cartesian.straight_lines``)."""
        return straight_lines(self, starts, positions, rot, min_fraction, **options)

    def straight_line(self, start_q, direction, distance: float, step: float = CARTESIAN_STEP,
                      min_fraction: float = MIN_FRACTION) -> CartesianResult:
        """Move the ee ``distance`` m along world ``direction`` (3,) from its pose at ``start_q``,
        keeping its orientation, with IK waypoints every ``step`` m."""
        T0 = self.ee_pose(start_q)
        return self.straight_lines(start_q, line_waypoints(T0[:3, 3], direction, distance, step), T0[:3, :3], min_fraction, timed=True)[0]

"""Time-parameterised joint trajectories: the ``Trajectory`` value type (saved as JSON), timing of
joint paths under per-joint velocity and acceleration limits, holds and path resampling.
Radians, seconds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..common.errors import PlanningError
from ..common.files import atomic_write_json, read_json
from ..common.validate import Field

MAX_VELOCITY = 1.0  # rad/s per joint (trajectory timing)
MAX_ACCELERATION = 2.0  # rad/s^2 per joint
TRAJECTORY_DT = 0.02  # s between trajectory samples


@dataclass
class Trajectory:
    """A time-parameterised joint trajectory: ``q[k]`` (rad) at ``times[k]`` (s, from 0).

    ``gripper_q`` is the finger joint target (m, per finger) held during the trajectory (the
    value reached at its end for the close/open stages)."""

    times: np.ndarray  # (T,)
    q: np.ndarray  # (T, n)
    joint_names: tuple[str, ...] = ()
    gripper_q: float | None = None

    @property
    def duration(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0

    def to_dict(self) -> dict:
        return {"format": "sr_mjx.trajectory", "format_version": 1, "units": {"times": "s", "q": "rad", "gripper_q": "m"},
                "joint_names": list(self.joint_names), "gripper_q": self.gripper_q,
                "times": np.round(self.times, 6).tolist(), "q": np.round(self.q, 6).tolist()}

    @classmethod
    def from_dict(cls, d, where: str = "trajectory") -> "Trajectory":
        """A trajectory from its JSON form (``to_dict``), strictly checked."""
        return parse_trajectory(Field(d, where))

    def save(self, path: str | Path) -> Path:
        """Write the trajectory as JSON (see ``to_dict``), atomically."""
        return atomic_write_json(path, self.to_dict(), indent=None)

    @classmethod
    def load(cls, path: str | Path) -> "Trajectory":
        return parse_trajectory(Field(read_json(path, "trajectory file"), str(path)))


TRAJECTORY_KEYS = ("format", "format_version", "units", "joint_names", "gripper_q", "times", "q")


def parse_trajectory(f: Field, extra_keys=()) -> Trajectory:
    """A ``Trajectory`` from ``f`` (exactly ``TRAJECTORY_KEYS`` and ``extra_keys``): times from 0 s,
    non-decreasing and finite, q equal wherever two times are (no jump in zero time); q finite with
    one column per joint name; gripper_q null or within +-0.1 m."""
    f.expect_format("sr_mjx.trajectory", "trajectory")
    d = f.dict(required=TRAJECTORY_KEYS + tuple(extra_keys))
    d["format"].str(choices=("sr_mjx.trajectory",))
    d["format_version"].int(1, 1)
    for key, unit in (("times", "s"), ("q", "rad"), ("gripper_q", "m")):
        d["units"].dict(required=("times", "q", "gripper_q"))[key].str(choices=(unit,))
    names = tuple(n.str(max_len=200) for n in d["joint_names"].list(max_len=64))
    times = d["times"].vector(len(d["times"].list(min_len=1, max_len=10**6)), 0.0, 1e6)
    if times[0] != 0.0 or np.any(np.diff(times) < 0):
        d["times"].fail("times must start at 0 s and never decrease")
    rows = d["q"].list(length=len(times))
    q = d["q"].matrix(len(names) if names else len(rows[0].list(min_len=1, max_len=64)), min_rows=len(times), max_rows=len(times))
    if np.abs(q).max(initial=0.0) > 100.0:
        d["q"].fail("joint values beyond 100 rad")
    still = np.flatnonzero(np.diff(times) == 0)  # a repeated instant: a hold of no duration, not a jump
    moved = still[np.abs(q[still + 1] - q[still]).max(axis=1, initial=0.0) > 1e-9] if len(still) else still
    if len(moved):
        d["q"].fail(f"q changes in zero time at t = {times[moved[0]]} s (samples {moved[0]} and {moved[0] + 1}): a joint jump")
    return Trajectory(times, q, names, d["gripper_q"].optional("float", -0.1, 0.1, unit="m"))


SAFETY = 0.95  # toppra is given this share of each limit: it holds them at its grid points, this covers the samples between


@lru_cache(maxsize=1)
def _quiet_toppra() -> None:
    """toppra logs every solve at INFO; once per process, keep only its warnings."""
    import logging

    logging.getLogger("toppra").setLevel(logging.WARNING)


def _toppra(path: np.ndarray, vmax: float, amax: float):
    """A toppra time-optimal, rest-to-rest joint trajectory through the waypoints ``path`` (K, n):
    a cubic spline in the waypoints' chord length (a straight line for two waypoints)."""
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    _quiet_toppra()
    chord = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]
    n = path.shape[1]
    spline = toppra.SplineInterpolator(chord / chord[-1], path)
    limits = [constraint.JointVelocityConstraint(np.tile([-SAFETY * vmax, SAFETY * vmax], (n, 1))),
              constraint.JointAccelerationConstraint(np.tile([-SAFETY * amax, SAFETY * amax], (n, 1)))]
    grid = max(50, min(400, 4 * len(path)))
    traj = algo.TOPPRA(limits, spline, gridpoints=np.linspace(0.0, 1.0, grid + 1), parametrizer="ParametrizeConstAccel").compute_trajectory(0, 0)
    if traj is None:
        raise PlanningError(f"toppra found no time parameterisation of a {len(path)}-waypoint path")
    return traj


def time_parameterize(path, max_velocity: float = MAX_VELOCITY, max_acceleration: float = MAX_ACCELERATION,
                      dt: float = TRAJECTORY_DT, stop_at_waypoints: bool = True, joint_names=(), gripper_q=None) -> Trajectory:
    """Time a joint path (K, n) rad under per-joint limits ``max_velocity`` rad/s and
    ``max_acceleration`` rad/s^2 with toppra (time-optimal path parameterisation).

    ``stop_at_waypoints``: each segment is its own rest-to-rest straight line, so the timed
    trajectory stays exactly on the path (OMPL paths, whose corners were collision-checked as
    straight segments). Otherwise one rest-to-rest trajectory along a cubic spline through all
    waypoints (the dense IK waypoints of a Cartesian move, where the spline and the polyline
    coincide to well under a millimetre). Either way velocity and acceleration stay within the
    limits at every sample; samples every ``dt`` s plus the end of every piece.
    """
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or len(path) == 0 or not np.all(np.isfinite(path)):
        raise PlanningError(f"path must be (K, n) finite joint values, got shape {path.shape}")
    keep = np.r_[True, np.abs(np.diff(path, axis=0)).max(axis=1) > 1e-9]  # repeated waypoints carry no motion
    path = path[keep]
    pieces = [path[k:k + 2] for k in range(len(path) - 1)] if stop_at_waypoints else ([path] if len(path) > 1 else [])
    times, qs, t0 = [np.zeros(1)], [path[:1]], 0.0
    for piece in pieces:
        traj = _toppra(piece, max_velocity, max_acceleration)
        T = float(traj.duration)
        t = np.append(np.arange(dt, T - 1e-9, dt), T)
        q = np.asarray(traj(t))
        q[-1] = piece[-1]  # the exact end point
        times.append(t0 + t)
        qs.append(q)
        t0 += T
    return Trajectory(np.concatenate(times), np.concatenate(qs), tuple(joint_names), gripper_q)


def hold(q, duration: float, joint_names=(), gripper_q=None) -> Trajectory:
    """Stay at ``q`` for ``duration`` s (gripper close/open stages)."""
    q = np.asarray(q, float)
    return Trajectory(np.array([0.0, duration]), np.stack([q, q]), tuple(joint_names), gripper_q)


def interpolate_path(path, step: float) -> np.ndarray:
    """Joint path (K, n) resampled so consecutive states are at most ``step`` rad apart (L2)."""
    path = np.asarray(path, float)
    out = [path[:1]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, int(math.ceil(np.linalg.norm(b - a) / step)))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.concatenate(out)

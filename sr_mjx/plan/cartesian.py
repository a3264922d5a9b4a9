"""Straight-line end-effector moves: IK waypoints every centimetre, checked for convergence, joint
jumps and collisions, accepted when a large enough prefix is feasible (MoveIt's ``fraction``).
"""
from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from .checker import describe_contacts
from .ik import jit_cartesian
from .trajectory import Trajectory

MIN_FRACTION = 0.9  # a straight-line move is accepted when >= 90 % of its steps are feasible
MAX_JOINT_JUMP = 0.25  # rad: largest joint change allowed between two 1 cm waypoints


@dataclass
class CartesianResult:
    """A straight-line end-effector move: the feasible prefix of its IK waypoints.

    ``fraction`` = feasible steps / steps (MoveIt's convention: the path stops at the first
    infeasible waypoint); ``success`` when ``fraction >= min_fraction``."""

    success: bool
    fraction: float
    path: np.ndarray  # (M, n) rad, starting at the start configuration
    reason: str = ""
    trajectory: Trajectory | None = None


def straight_lines(planner, starts, positions, rot, min_fraction: float = MIN_FRACTION,
                   max_jump: float = MAX_JOINT_JUMP, timed: bool = False) -> list[CartesianResult]:
    """Straight ee moves of ``planner``'s arm through waypoint ``positions`` (W, 3) m at
    orientation ``rot`` (3, 3), one per start configuration in ``starts`` (S, n), IK seeded from
    the previous waypoint (one batched JAX call). A waypoint is feasible when its IK converged, it
    is collision-free, no joint moves more than ``max_jump`` rad and the motion to it passes the
    motion validator; the move keeps the feasible prefix. ``timed``: time the accepted lines
    (else the caller times the one it takes: ``timed_line``)."""
    starts = np.asarray(starts, float).reshape(-1, planner.n)
    positions = np.asarray(positions, float).reshape(-1, 3)
    S, W = len(starts), len(positions)
    pad = max(S, planner.ik_seeds)
    batch = np.concatenate([starts, np.repeat(starts[:1], pad - S, 0)]).astype(np.float32)
    f = jit_cartesian(planner.robot.name, 20)
    res = f(jnp.asarray(positions, jnp.float32), jnp.asarray(rot, jnp.float32), batch)
    qs, ok = np.asarray(res.q, float)[:S], np.asarray(res.converged)[:S]
    lo, hi = planner.limits[:, 0], planner.limits[:, 1]
    out = []
    for s in range(S):
        path, reason = [starts[s]], ""
        for w in range(W):
            q = np.clip(qs[s, w], lo, hi)
            if not ok[s, w]:
                reason = f"IK did not converge at waypoint {w + 1}/{W}"
            elif np.abs(q - path[-1]).max() > max_jump:
                reason = f"joint jump of {np.abs(q - path[-1]).max():.2f} rad at waypoint {w + 1}/{W}"
            elif not planner.checker.valid(q):
                reason = f"waypoint {w + 1}/{W} in collision: {describe_contacts(planner.checker.contacts(q))}"
            elif not planner.check_motion(path[-1], q):
                reason = f"motion to waypoint {w + 1}/{W} in collision"
            if reason:
                break
            path.append(q)
        frac = (len(path) - 1) / max(W, 1)
        success = frac >= min_fraction - 1e-9
        path = np.array(path)
        out.append(CartesianResult(success, frac, path, f"{frac:.0%} of the line feasible; {reason}" if reason else ""))
        if timed and success:
            timed_line(planner, out[-1])
    return out


def timed_line(planner, line: CartesianResult) -> CartesianResult:
    """Give an accepted line its trajectory (one smooth toppra trajectory through its waypoints)."""
    line.trajectory = planner.timed(line.path, stop_at_waypoints=False)
    return line

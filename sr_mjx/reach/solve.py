"""The reach map's batched IK in JAX: every (cell, height) item's yaws solved in one jitted,
vmapped call per fixed-size chunk (compiled once per robot and solver settings).

- ``warm``: per item, yaw 0 from ``restarts`` seeds (the first at home), every next yaw from the
  previous solution with the wrist turned by the yaw step (plus home), ``warm_iterations`` each.
- ``restarts``: per (item, yaw) target, ``restarts`` independent seeds.

Targets are top-down poses of the ``sr_mjx:ee`` site (approach -z, closing direction at the yaw);
converged = within ``pos_tol`` m and ``rot_tol_deg`` deg. Joint values in radians. FK and
Jacobians come from the ``backend``: ``"jax"`` the pure-JAX chain (``kinematics``), ``"mjx"``
MJX on the robot model (``mjx_kinematics``).
"""
from __future__ import annotations

import time
from functools import lru_cache
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..assets.robots import get_robot
from ..common.cache import enable_jax_compilation_cache
from .kinematics import (
    build_chain,
    manipulability,
    reach_sphere,
    sampled_fk,
    solve_ik,
    top_down_rotation,
    wrist_bound,
)


class SolverKey(NamedTuple):
    """The settings that change the compiled solver."""

    n_yaws: int
    restarts: int
    iterations: int
    warm_iterations: int
    pos_tol: float
    rot_tol_deg: float
    backend: str = "jax"  # "jax" (the pure-JAX chain) or "mjx"


BACKENDS = ("jax", "mjx")


@lru_cache(maxsize=4)
def robot_chain(robot_name: str):
    """The robot and its kinematic chain (built once per robot)."""
    enable_jax_compilation_cache()
    robot = get_robot(robot_name)
    return robot, build_chain(robot)


@lru_cache(maxsize=4)
def robot_kinematics(robot_name: str, backend: str):
    """The ``kinematics`` backend for ``solve_ik``: None (the chain's own) for "jax", else MJX's."""
    if backend == "jax":
        return None
    if backend == "mjx":
        from .mjx_kinematics import MjxKinematics

        return MjxKinematics(robot_chain(robot_name)[0])
    raise ValueError(f"unknown kinematics backend {backend!r}; expected one of {BACKENDS}")


@lru_cache(maxsize=4)
def restarts_solver(robot_name: str, key: SolverKey):
    """jit(vmap) over targets (pos (3,), yaw, seeds (R, n)) -> every seed's (q (R, n),
    converged (R,), manipulability (R,)): the caller keeps the first that is also collision-free."""
    robot, chain = robot_chain(robot_name)
    kin = robot_kinematics(robot_name, key.backend)
    rot_tol = np.radians(key.rot_tol_deg)

    def one(pos, yaw, seed):
        res = solve_ik(chain, pos, top_down_rotation(yaw), seed[None], iterations=key.iterations, pos_tol=key.pos_tol, rot_tol=rot_tol,
                       kinematics=kin)
        return res.q, res.converged, manipulability(chain, res.q, kin)

    return jax.jit(jax.vmap(jax.vmap(one, in_axes=(None, None, 0)), in_axes=(0, 0, 0))), chain


@lru_cache(maxsize=4)
def warm_solver(robot_name: str, key: SolverKey):
    """jit(vmap) over (cell, height) items (pos (3,), seeds (R, n)) -> (q (Y, n), converged (Y,),
    manipulability (Y,)) over the ``n_yaws`` yaws, each yaw warm-started from the last. The last
    joint of both arms turns the gripper about its approach axis, so the warm start is nearly
    exact and ``warm_iterations`` suffice."""
    robot, chain = robot_chain(robot_name)
    kin = robot_kinematics(robot_name, key.backend)
    rot_tol = np.radians(key.rot_tol_deg)
    yaws = jnp.arange(key.n_yaws) * jnp.pi / key.n_yaws
    # Turning the last joint by theta turns the gripper about its approach axis (ee x) by
    # theta * (axis . x); a yaw step about world +z is a turn about the downward approach by -step.
    last = int(np.flatnonzero(chain.arm_index == len(chain.lower) - 1)[0])
    axis_in_ee = chain.site_rot.T @ chain.joint_axis[last] if last == len(chain.names) - 1 else None
    along = float(axis_in_ee[0]) if axis_in_ee is not None else 1.0
    step = -(jnp.pi / key.n_yaws) / (along if abs(along) > 0.5 else 1.0)
    home = jnp.asarray(robot.home, jnp.float32)
    lower, upper = jnp.asarray(chain.lower), jnp.asarray(chain.upper)

    def item(pos, seeds):
        first = solve_ik(chain, pos, top_down_rotation(yaws[0]), seeds, iterations=key.iterations, pos_tol=key.pos_tol, rot_tol=rot_tol,
                         kinematics=kin)

        def next_yaw(prev_q, yaw):
            init = jnp.clip(jnp.stack([prev_q.at[-1].add(step), home]), lower, upper)
            res = solve_ik(chain, pos, top_down_rotation(yaw), init, iterations=key.warm_iterations, pos_tol=key.pos_tol, rot_tol=rot_tol,
                           kinematics=kin)
            return res.q, res

        _, rest = jax.lax.scan(next_yaw, first.q, yaws[1:])
        q = jnp.concatenate([first.q[None], rest.q])
        ok = jnp.concatenate([first.converged[None], rest.converged])
        return q, ok, jax.vmap(lambda qq: manipulability(chain, qq, kin))(q)

    return jax.jit(jax.vmap(item)), chain


@lru_cache(maxsize=4)
def _robot_sampled_fk(robot_name: str):
    """``kinematics.sampled_fk`` of the robot's arm, shared by the two bounds below."""
    return sampled_fk(robot_chain(robot_name)[1])


@lru_cache(maxsize=4)
def robot_reach_sphere(robot_name: str) -> tuple[np.ndarray, float]:
    """(centre, radius m) of the sphere the arm's end effector never leaves."""
    return reach_sphere(robot_chain(robot_name)[1], fk=_robot_sampled_fk(robot_name))


@lru_cache(maxsize=4)
def robot_wrist_bound(robot_name: str):
    """``kinematics.WristBound`` of the robot's arm (computed once per robot)."""
    return wrist_bound(robot_chain(robot_name)[1], fk=_robot_sampled_fk(robot_name))


def run_chunks(solver, inputs: list[np.ndarray], n: int, chunk: int, bar=None) -> tuple[list[np.ndarray], float]:
    """Call ``solver`` on fixed-size chunks of ``inputs`` (padded with the last row): the outputs
    concatenated, and the seconds of the first call (compile included)."""
    outs: list[list[np.ndarray]] = []
    t_first = None
    for start in range(0, n, chunk):
        idx = np.arange(start, min(start + chunk, n))
        pad = chunk - len(idx)
        args = [np.concatenate([a[idx], np.repeat(a[idx[-1:]], pad, 0)]) for a in inputs]
        t1 = time.perf_counter()
        res = jax.block_until_ready(solver(*args))
        if t_first is None:
            t_first = time.perf_counter() - t1
        outs.append([np.asarray(r)[: len(idx)] for r in res])
        if bar is not None:
            bar.update(len(idx))
    if not outs:
        return [], 0.0
    return [np.concatenate(parts) for parts in zip(*outs)], t_first or 0.0

"""Pure-JAX inverse kinematics for planning goals and straight-line moves (jit/vmap-able, no OMPL
or MuJoCo state), compiled once per robot and iteration count.

Targets are poses of the ``sr_mjx:ee`` site in the world frame: positions in metres, 3x3 rotation
matrices; joint values in radians.
"""
from __future__ import annotations

from functools import lru_cache, partial

import jax
import jax.numpy as jnp

from ..assets.robots import get_robot
from ..reach.kinematics import IkResult, build_chain, solve_ik

IK_CHUNK = 4  # poses per batched IK call when screening several grasps


def ik_candidates(chain, target_pos, target_rot, seeds, iterations: int = 60) -> IkResult:
    """One damped-least-squares IK solution per seed (no best-of selection).

    ``target_pos`` (3,) m and ``target_rot`` (3, 3) are the end-effector site pose in the world
    frame; ``seeds`` (S, n) rad. Returns an ``IkResult`` whose fields have a leading S axis.
    """
    return jax.vmap(lambda s: solve_ik(chain, target_pos, target_rot, s[None], iterations=iterations))(seeds)


def cartesian_ik(chain, positions, target_rot, q_start, iterations: int = 20) -> IkResult:
    """IK along waypoints ``positions`` (W, 3) m at constant orientation ``target_rot`` (3, 3),
    each solve seeded from the previous solution (the first from ``q_start`` (n,) rad).
    Returns an ``IkResult`` with a leading W axis."""
    def step(q, p):
        r = solve_ik(chain, p, target_rot, q[None], iterations=iterations)
        return r.q, r

    _, out = jax.lax.scan(step, jnp.asarray(q_start, jnp.float32), positions)
    return out


@lru_cache(maxsize=8)
def jit_ik(robot_name: str, iterations: int):
    """jit(vmap over goals) of ``ik_candidates``: (G, 3), (G, 3, 3), (G, S, n) -> (G, S, ...)."""
    from ..common.cache import enable_jax_compilation_cache

    enable_jax_compilation_cache()
    chain = build_chain(get_robot(robot_name))
    return jax.jit(jax.vmap(partial(ik_candidates, chain, iterations=iterations)))


@lru_cache(maxsize=8)
def jit_cartesian(robot_name: str, iterations: int):
    """jit(vmap over start configurations) of ``cartesian_ik``."""
    from ..common.cache import enable_jax_compilation_cache

    enable_jax_compilation_cache()
    chain = build_chain(get_robot(robot_name))
    return jax.jit(jax.vmap(partial(cartesian_ik, chain, iterations=iterations), in_axes=(None, None, 0)))

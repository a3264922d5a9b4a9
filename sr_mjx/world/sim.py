"""Batched stepping of one world, two backends behind one interface.

- ``"native"``: MuJoCo C with ``mujoco.rollout`` over a thread pool (the CPU default: one to two
  orders of magnitude faster than MJX on this CPU, see ``shared/docs/MEASUREMENTS.md`` and
  ``benchmarks/results/world_step.json``).
- ``"mjx"``: ``jax.jit(jax.vmap(mjx.step))`` called once per step, unchanged on a GPU.

Both take a batch of initial states (qpos, qvel; ``(B, nq)``, ``(B, nv)``) and a constant control
``(B, nu)``, step ``nstep`` times and return the final qpos/qvel as numpy arrays. A non-finite
state raises ``SimulationError`` naming the batch rows.
"""
from __future__ import annotations

import os
from functools import lru_cache

import mujoco
import numpy as np

from ..common.errors import SimulationError, SrMjxError
from .compose import World

BACKENDS = ("native", "mjx")


DEFAULT_BACKEND = "native"


def check_finite(qpos: np.ndarray, what: str = "state") -> None:
    bad = ~np.all(np.isfinite(np.asarray(qpos)), axis=-1)
    if np.any(bad):
        rows = np.flatnonzero(bad)
        raise SimulationError(f"non-finite {what} in batch rows {rows[:10].tolist()} ({bad.sum()} of {bad.size})")


_FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS


def full_physics_states(model: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray | None = None) -> np.ndarray:
    """(B, nstate) ``mjSTATE_FULLPHYSICS`` rows at time 0 for a batch of qpos (and qvel, default 0)."""
    qpos = np.atleast_2d(qpos)
    qvel = np.zeros((len(qpos), model.nv)) if qvel is None else np.atleast_2d(qvel)
    state = np.zeros((len(qpos), mujoco.mj_stateSize(model, _FULL)))
    data = mujoco.MjData(model)
    for i in range(len(qpos)):
        data.qpos[:], data.qvel[:] = qpos[i], qvel[i]
        data.time = 0.0
        mujoco.mj_getState(model, data, state[i], _FULL)
    return state


def split_state(model: mujoco.MjModel, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, qvel) views of ``mjSTATE_FULLPHYSICS`` rows (..., nstate)."""
    nq, nv = model.nq, model.nv
    return states[..., 1 : 1 + nq], states[..., 1 + nq : 1 + nq + nv]


def native_rollout_states(models, state: np.ndarray, controls: np.ndarray, threads: int | None = None) -> np.ndarray:
    """``mujoco.rollout`` on ``threads`` threads (default: all cores); ``models`` is one model or
    one per batch row. Returns (B, T, nstate): row k holds the state after step k."""
    from mujoco import rollout

    model0 = models[0] if isinstance(models, (list, tuple)) else models
    datas = [mujoco.MjData(model0) for _ in range(threads or os.cpu_count() or 1)]
    states, _ = rollout.rollout(models, datas, state, controls, persistent_pool=True)
    return states


def rollout_native(world: World, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray, nstep: int, threads: int | None = None):
    """Step every batch row ``nstep`` times with ``mujoco.rollout`` on ``threads`` threads."""
    qpos, qvel, ctrl = map(np.atleast_2d, (qpos, qvel, ctrl))
    controls = np.repeat(ctrl[:, None, :], nstep, axis=1)
    states = native_rollout_states(world.model, full_physics_states(world.model, qpos, qvel), controls, threads)
    out_qpos, out_qvel = split_state(world.model, states[:, -1])
    check_finite(out_qpos, "qpos after native rollout")
    return out_qpos, out_qvel


@lru_cache(maxsize=1)
def _mjx_stepper():
    """jit(vmap(mjx.step)) over the batch axis, compiled once per model shape and batch size.

    Steps are looped in Python: a ``lax.scan`` of 10 steps used 18 GB of host memory while
    compiling the 5-object Fetch world at batch 16 on this CPU (benchmarks/bench_world.py).
    """
    import jax

    from ..common.cache import enable_jax_compilation_cache
    from ..common.mjx import mjx

    enable_jax_compilation_cache()
    return jax.jit(jax.vmap(mjx.step, in_axes=(None, 0)))


def mjx_batch(world: World, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray):
    """(mjx.Model, batched mjx.Data) for the given batch of states."""
    import jax
    import jax.numpy as jnp

    from ..common.mjx import mjx
    from .compose import put_mjx

    mx = put_mjx(world)
    dx = mjx.make_data(world.model)
    batch = len(qpos)
    dxb = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (batch,) + x.shape), dx)
    dxb = dxb.replace(qpos=jnp.asarray(qpos, jnp.float32), qvel=jnp.asarray(qvel, jnp.float32), ctrl=jnp.asarray(ctrl, jnp.float32))
    return mx, dxb


def rollout_mjx(world: World, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray, nstep: int):
    """Step every batch row ``nstep`` times with ``jit(vmap(mjx.step))``."""
    import jax

    qpos, qvel, ctrl = map(np.atleast_2d, (qpos, qvel, ctrl))
    mx, dxb = mjx_batch(world, qpos, qvel, ctrl)
    step = _mjx_stepper()
    out = dxb
    for _ in range(int(nstep)):
        out = step(mx, out)
    jax.block_until_ready(out)
    out_qpos, out_qvel = np.asarray(out.qpos, np.float64), np.asarray(out.qvel, np.float64)
    check_finite(out_qpos, "qpos after MJX rollout")
    return out_qpos, out_qvel


def rollout(world: World, qpos, qvel, ctrl, nstep: int, backend: str = DEFAULT_BACKEND):
    """Batched rollout on ``backend`` ("native" or "mjx"); returns final (qpos, qvel).

    Non-finite input states are rejected up front (MuJoCo would silently reset such a row).
    """
    check_finite(np.atleast_2d(qpos), "initial qpos")
    check_finite(np.atleast_2d(qvel), "initial qvel")
    if backend == "native":
        return rollout_native(world, qpos, qvel, ctrl, nstep)
    if backend == "mjx":
        if world.variant != "mjx":
            raise SrMjxError("the MJX backend needs a world composed with variant='mjx'")
        return rollout_mjx(world, qpos, qvel, ctrl, nstep)
    raise SrMjxError(f"unknown backend {backend!r}; expected one of {BACKENDS}")

"""Batched stepping of one world, two backends behind one interface.

- ``"native"``: MuJoCo C with ``mujoco.rollout`` over a thread pool (the CPU default: one to two
  orders of magnitude faster than MJX on this CPU, see ``shared/docs/MEASUREMENTS.md`` and
  ``benchmarks/results/world_step.json``).
- ``"mjx"``: ``jax.jit(jax.vmap(mjx.step))`` called once per step, unchanged on a GPU; with
  several local devices (GPUs, or a CPU's cores as forced host devices) the batch's rows are split
  over them (``common.mjx_devices``).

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
    one per batch row. Returns (B, T, nstate): row k holds the state after step k.

    A state that blows up (NaN, infinite or huge) MuJoCo does not pass on: it warns, resets that
    row's data to the model's rest state and steps on, so the row would come back finite and
    plausible. Such a row is found by its clock (a reset sets the time back) and returned as NaN
    from the step where it was reset, so every caller sees it as the blow-up it was (MJX gives
    NaN itself)."""
    model0 = models[0] if isinstance(models, (list, tuple)) else models
    datas = [mujoco.MjData(model0) for _ in range(threads or os.cpu_count() or 1)]
    check_finite(np.reshape(controls, (len(controls), -1)), "control")
    return clocked_rollout(models, datas, state, controls, persistent_pool=True)


CLOCK_OFFSET_S = 1.0  # s added to the clock during a native rollout: a reset (time back to 0) shows even at step 0


def clocked_rollout(models, datas, state: np.ndarray, controls: np.ndarray, **options) -> np.ndarray:
    """``mujoco.rollout.rollout`` (``options`` passed on) with blow-ups made visible: a row whose input
    state is not finite, or that MuJoCo reset on the way (found by its clock, started
    ``CLOCK_OFFSET_S`` ahead so that a reset at the first step shows too), is NaN from then on.
    Returns (B, T, nstate) with the clock as the caller's ``state`` started it."""
    from mujoco import rollout

    state = np.array(np.atleast_2d(state), dtype=np.float64)
    bad_input = ~np.all(np.isfinite(state), axis=1)
    state[:, 0] += CLOCK_OFFSET_S
    states, _ = rollout.rollout(models, datas, state, controls, **options)
    B, T = states.shape[:2]
    dt = np.array([m.opt.timestep for m in models] if isinstance(models, (list, tuple)) else [models.opt.timestep] * B)
    expected = state[:, :1] + dt[:, None] * np.arange(1, T + 1)[None]
    off = np.abs(states[:, :, 0] - expected) > 0.5 * dt[:, None]
    off[bad_input] = True
    for b in np.flatnonzero(off.any(axis=1)):
        states[b, int(np.argmax(off[b])):] = np.nan
    states[:, :, 0] -= CLOCK_OFFSET_S
    return states


def rollout_native(world: World, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray, nstep: int, threads: int | None = None):
    """Step every batch row ``nstep`` times with ``mujoco.rollout`` on ``threads`` threads."""
    qpos, qvel, ctrl = map(np.atleast_2d, (qpos, qvel, ctrl))
    controls = np.repeat(ctrl[:, None, :], nstep, axis=1)
    states = native_rollout_states(world.model, full_physics_states(world.model, qpos, qvel), controls, threads)
    out_qpos, out_qvel = split_state(world.model, states[:, -1])
    check_finite(out_qpos, "qpos after native rollout")
    return out_qpos, out_qvel


def _edge_rules(settings) -> str:
    """The edge-contact rules (``common.mjx_sat_matmul``) a step at ``settings`` is traced with."""
    return settings.edge_rules if settings is not None else "matmul"


def _traced_step(edge_rules: str):
    """``mjx.step(mx, d)`` whose trace runs the edge-contact ``edge_rules``."""
    from ..common.mjx import mjx
    from ..common.mjx_sat_matmul import rules_for_trace

    def step(mx, d):
        with rules_for_trace(edge_rules):
            return mjx.step(mx, d)

    return step


@lru_cache(maxsize=8)
def _mjx_stepper(n_devices: int, edge_rules: str):
    """jit(vmap(mjx.step)) over the batch axis, compiled once per model shape and batch size, its
    rows split over ``n_devices`` devices (``common.mjx_devices``), traced with the edge-contact
    ``edge_rules`` (``common.mjx_sat_matmul``).

    Steps are looped in Python: a ``lax.scan`` of 10 steps used 18 GB of host memory while
    compiling the 5-object Fetch world at batch 16 on this CPU (benchmarks/bench_world.py).
    """
    import jax

    from ..common.cache import enable_jax_compilation_cache
    from ..common.mjx_devices import sharded_jit

    enable_jax_compilation_cache()
    return sharded_jit(jax.vmap(_traced_step(edge_rules), in_axes=(None, 0)), n_devices, 1, 1)


_MJX_CONTROL_STEPPERS: dict = {}


MODEL_AS_ARGUMENT = True
"""``mjx_control_stepper``'s default: the ``mjx.Model`` goes into the compiled step as an argument
(its arrays are inputs), not closed over (its arrays baked in as constants). A compiled step then
serves every model of the same structure (same sizes and static fields): the trial worlds of one
object's stable poses differ only in numbers, so they share one compile instead of one each.
Measured in ``benchmarks/study_mjx_model_argument.py`` (``results/mjx_model_argument_{proxy,ycb}.json``):
on single-part objects each later pose took 4-6 s instead of ~28 s; the warm step was 8-20 % slower."""


@lru_cache(maxsize=8)
def _mjx_control_step_with_model(n_devices: int, edge_rules: str):
    """jit(vmap(step)) of (mx, dx, ctrl): the model unbatched, each batch row's control set first;
    the rows split over ``n_devices`` devices (``common.mjx_devices``), traced with the
    edge-contact ``edge_rules``."""
    import jax

    from ..common.mjx_devices import sharded_jit

    traced = _traced_step(edge_rules)

    def step(mx, dx, u):
        return traced(mx, dx.replace(ctrl=u))

    return sharded_jit(jax.vmap(step, in_axes=(None, 0, 0)), n_devices, 1, 2)


def mjx_stepper_devices(model_as_argument: bool | None = None) -> int:
    """How many devices ``mjx_control_stepper``'s step splits its rows over: every device
    ``common.mjx_devices.device_count`` allows with the model as an argument, one when the step
    closes over it."""
    from ..common.mjx_devices import device_count

    as_arg = MODEL_AS_ARGUMENT if model_as_argument is None else bool(model_as_argument)
    return device_count() if as_arg else 1


def mjx_control_stepper(model: mujoco.MjModel, settings=None, model_as_argument: bool | None = None):
    """(mx, step) for ``model``: ``mx = mjx.put_model`` of the model (at ``settings``, a
    ``common.mjx_settings.MjxSettings``, when given) and ``step(dx, ctrl)``, a
    ``jit(vmap(mjx.step))`` that sets each batch row's control (B, nu) before stepping it, traced
    with ``settings``' edge-contact rules (default ``matmul``, MJX's decisions). Cached
    per model, settings and MJX hull-face cap (``common.mjx_hull_faces``; a few models at a time). ``model_as_argument`` (default
    ``MODEL_AS_ARGUMENT``): pass ``mx`` to one shared compiled step rather than closing over it;
    that step splits its rows over ``mjx_stepper_devices()`` devices, so ``dx`` and ``ctrl`` must
    be batches of a multiple of that many rows, placed by ``common.mjx_devices.put_rows``."""
    import jax

    from ..common.cache import enable_jax_compilation_cache
    from ..common.mjx import mjx
    from ..common.mjx_devices import put_whole
    from ..common.mjx_hull_faces import face_vertex_cap

    enable_jax_compilation_cache()
    as_arg = MODEL_AS_ARGUMENT if model_as_argument is None else bool(model_as_argument)
    n_devices = mjx_stepper_devices(as_arg)
    key = (id(model), settings, as_arg, n_devices, face_vertex_cap())  # the face cap shapes the mjx.Model
    hit = _MJX_CONTROL_STEPPERS.get(key)
    if hit is None or hit[0] is not model:  # ids of freed models are reused
        if len(_MJX_CONTROL_STEPPERS) > 16:
            _MJX_CONTROL_STEPPERS.clear()
        mx = mjx.put_model(settings.apply(model) if settings is not None else model)
        if as_arg:
            mx = put_whole(mx, n_devices)
            shared = _mjx_control_step_with_model(n_devices, _edge_rules(settings))

            def step(dx, u, mx=mx):
                return shared(mx, dx, u)
        else:
            traced = _traced_step(_edge_rules(settings))

            def one(dx, u, mx=mx, traced=traced):
                return traced(mx, dx.replace(ctrl=u))

            step = jax.jit(jax.vmap(one))
        hit = _MJX_CONTROL_STEPPERS[key] = (model, mx, step)
    return hit[1], hit[2]


def mjx_padded_batch(n: int, n_devices: int = 1) -> int:
    """The batch size ``mjx_rollout_states`` compiles for ``n`` rows: the next power of two, at
    least 8, rounded up to a multiple of ``n_devices``."""
    from ..common.mjx_devices import rows_for_devices

    return rows_for_devices(max(8, 1 << (n - 1).bit_length()), n_devices)


def _padded_index(n: int, size: int) -> np.ndarray:
    """Row indices of a batch of ``n`` rows padded to ``size`` with copies of its last row."""
    return np.r_[np.arange(n), np.full(size - n, n - 1)]


def mjx_rollout_states(model: mujoco.MjModel, state: np.ndarray, controls: np.ndarray, settings=None,
                       keep: set[int] | None = None, model_as_argument: bool | None = None) -> dict[int, np.ndarray]:
    """``native_rollout_states`` on MJX: every batch row from its ``mjSTATE_FULLPHYSICS`` row of
    ``state`` (B, nstate; its qpos and qvel) under ``controls`` (B, T, nu), one ``jit(vmap(mjx.step))``
    call per step (float32 on the device, float64 in JAX's 64-bit mode: ``mjx_float``). Returns step index k -> (B, nstate) state after step
    k (float64; time, qpos and qvel from MJX, every other field as in ``state``) for each k in
    ``keep`` (default: every step). The batch is padded to a power of two (at least 8), so one
    compile serves every batch of a size class (and, with the model as an argument, every model of
    the same structure; see ``mjx_control_stepper``), and to a multiple of the devices its rows are
    split over (``common.mjx_devices``)."""
    import jax.numpy as jnp

    from ..common.mjx_devices import put_rows

    state, controls = np.atleast_2d(state), np.asarray(controls)
    n, T = controls.shape[:2]
    if len(state) != n:
        raise SrMjxError(f"{len(state)} initial states for {n} control sequences")
    mx, step = mjx_control_stepper(model, settings, model_as_argument)
    n_devices = mjx_stepper_devices(model_as_argument)
    B = mjx_padded_batch(n, n_devices)
    pad = _padded_index(n, B)
    qpos0, qvel0 = split_state(model, state[pad])
    dx = put_rows(batched_mjx_data(model, qpos0, qvel0, controls[pad, 0]), n_devices)
    ctrl = put_rows(jnp.asarray(controls[pad], mjx_float()), n_devices)
    keep = set(range(T)) if keep is None else set(keep)
    kept = {}
    for k in range(T):
        dx = step(dx, ctrl[:, k])
        if k in keep:
            kept[k] = (dx.time, dx.qpos, dx.qvel)
    out = {}
    for k, (t, q, v) in kept.items():
        rows = state.copy()
        rows[:, 0] = np.asarray(t, np.float64)[:n]
        rows[:, 1 : 1 + model.nq] = np.asarray(q, np.float64)[:n]
        rows[:, 1 + model.nq : 1 + model.nq + model.nv] = np.asarray(v, np.float64)[:n]
        out[k] = rows
    return out


def mjx_float():
    """The float type MJX's batches are put on the device in: float32, or float64 when JAX's 64-bit
    mode is on (``JAX_ENABLE_X64=1`` before jax is imported, or ``jax.config.update``), so that
    every field of an ``mjx.Data`` (``mjx.make_data`` follows the same mode) has one width."""
    import jax
    import jax.numpy as jnp

    return jnp.float64 if jax.config.jax_enable_x64 else jnp.float32


def jax_broadcast(tree, batch: int):
    """Every leaf of a pytree (an ``mjx.Data``) repeated along a new leading batch axis."""
    import jax
    import jax.numpy as jnp

    return jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (batch,) + x.shape), tree)


def batched_mjx_data(model: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray):
    """A batched mjx.Data (``mjx_float``: float32 unless JAX's 64-bit mode is on) of ``model``
    holding the given (B, nq) / (B, nv) / (B, nu) states."""
    import jax.numpy as jnp

    from ..common.mjx import mjx

    f = mjx_float()
    return jax_broadcast(mjx.make_data(model), len(qpos)).replace(
        qpos=jnp.asarray(qpos, f), qvel=jnp.asarray(qvel, f), ctrl=jnp.asarray(ctrl, f))


def mjx_batch(world: World, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray, settings=None):
    """(mjx.Model at ``settings``' solver caps when given, batched mjx.Data) for the given batch
    of states."""
    from .compose import put_mjx

    return put_mjx(world, settings), batched_mjx_data(world.model, qpos, qvel, ctrl)


def rollout_mjx(world: World, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray, nstep: int, settings=None):
    """Step every batch row ``nstep`` times with ``jit(vmap(mjx.step))``, the rows split over the
    devices ``common.mjx_devices.device_count`` allows; ``settings``
    (``common.mjx_settings.MjxSettings``): the MJX copy's solver caps (default: the model's) and
    the edge-contact rules its step is traced with (default ``matmul``)."""
    import jax

    from ..common.mjx_devices import device_count, put_rows, put_whole, rows_for_devices

    qpos, qvel, ctrl = map(np.atleast_2d, (qpos, qvel, ctrl))
    n, n_devices = len(qpos), device_count()
    pad = _padded_index(n, rows_for_devices(n, n_devices))
    mx, dxb = mjx_batch(world, qpos[pad], qvel[pad], ctrl[pad], settings)
    mx, out = put_whole(mx, n_devices), put_rows(dxb, n_devices)
    step = _mjx_stepper(n_devices, _edge_rules(settings))
    for _ in range(int(nstep)):
        out = step(mx, out)
    jax.block_until_ready(out)
    out_qpos, out_qvel = np.asarray(out.qpos, np.float64)[:n], np.asarray(out.qvel, np.float64)[:n]
    check_finite(out_qpos, "qpos after MJX rollout")
    return out_qpos, out_qvel


def rollout(world: World, qpos, qvel, ctrl, nstep: int, backend: str = DEFAULT_BACKEND, mjx_settings=None):
    """Batched rollout on ``backend`` ("native" or "mjx"); returns final (qpos, qvel).
    ``mjx_settings`` (MJX only, a ``common.mjx_settings.MjxSettings``): the MJX copy's
    solver caps and edge-contact rules (default: the model's own caps, ``matmul``).

    Non-finite input states and controls are rejected up front (MuJoCo would silently reset such
    a row, or run on with another control); a row that blows up on the way raises
    ``SimulationError`` on either backend.
    """
    check_finite(np.atleast_2d(qpos), "initial qpos")
    check_finite(np.atleast_2d(qvel), "initial qvel")
    check_finite(np.atleast_2d(ctrl), "control")
    if backend == "native":
        return rollout_native(world, qpos, qvel, ctrl, nstep)
    if backend == "mjx":
        if world.variant != "mjx":
            raise SrMjxError("the MJX backend needs a world composed with variant='mjx'")
        return rollout_mjx(world, qpos, qvel, ctrl, nstep, mjx_settings)
    raise SrMjxError(f"unknown backend {backend!r}; expected one of {BACKENDS}")

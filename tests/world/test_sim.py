import numpy as np
import pytest

from sr_mjx.common.errors import SimulationError, SrMjxError
from sr_mjx.world.sim import check_finite, rollout


def test_mjx_vmapped_batch_stays_finite(small_mjx_world, batch_states):
    """jit(vmap(mjx.step)) over a batch of worlds runs and every row stays finite, objects on the table."""
    qpos, qvel, ctrl = batch_states
    out, _ = rollout(small_mjx_world, qpos, qvel, ctrl, 100, backend="mjx")
    assert out.shape == qpos.shape and np.all(np.isfinite(out))
    z_top = small_mjx_world.table.top_z
    for s in small_mjx_world.object_qpos_slices():
        assert np.all(out[:, s][:, 2] > z_top)


def test_native_and_mjx_agree(small_mjx_world, batch_states):
    """Native rollout and MJX end within 2 mm of each other on the same batch."""
    qpos, qvel, ctrl = batch_states
    native, _ = rollout(small_mjx_world, qpos, qvel, ctrl, 100, backend="native")
    mjx_out, _ = rollout(small_mjx_world, qpos, qvel, ctrl, 100, backend="mjx")
    for s in small_mjx_world.object_qpos_slices():
        np.testing.assert_allclose(native[:, s][:, :3], mjx_out[:, s][:, :3], atol=0.002)


def test_nan_state_raises_simulation_error(small_mjx_world, batch_states):
    """A NaN in the initial state is reported with its batch row, not returned silently."""
    qpos, qvel, ctrl = batch_states
    qpos = qpos.copy()
    qpos[2, 0] = np.nan
    with pytest.raises(SimulationError, match=r"rows \[2\]"):
        rollout(small_mjx_world, qpos, qvel, ctrl, 5, backend="native")
    with pytest.raises(SimulationError):
        check_finite(np.array([[0.0, np.inf]]))


def test_a_native_row_that_blows_up_is_reported_not_reset(small_mjx_world, batch_states):
    """A finite but absurd spin (1e11 rad/s) makes MuJoCo reset that row to its rest state and
    step on: the rollout reports the row (it used to come back finite, at the model's qpos0), and
    its states are NaN from the reset on while the other rows are untouched."""
    from sr_mjx.world.sim import full_physics_states, native_rollout_states

    qpos, qvel, ctrl = batch_states
    qvel = qvel.copy()
    qvel[1, 5] = 1e11
    with pytest.raises(SimulationError, match=r"rows \[1\]"):
        rollout(small_mjx_world, qpos, qvel, ctrl, 20, backend="native")
    m = small_mjx_world.model
    states = native_rollout_states(m, full_physics_states(m, qpos, qvel), np.zeros((len(qpos), 20, m.nu)))
    assert np.isnan(states[1, -1]).all() and np.isfinite(states[[0, 2, 3]]).all()
    one_step = native_rollout_states(m, full_physics_states(m, qpos, qvel), np.zeros((len(qpos), 1, m.nu)))
    assert np.isnan(one_step[1]).all()  # a reset at the very first step shows too (the clock runs ahead during the rollout)
    again = native_rollout_states(m, states[:, -1], np.zeros((len(qpos), 3, m.nu)))
    assert np.isnan(again[1]).all() and np.isfinite(again[[0, 2, 3]]).all()  # a NaN state fed on stays NaN, not reset to rest


def test_a_non_finite_control_is_refused():
    """MuJoCo would only warn about a NaN control and run on with another one (a one-slider
    model: the table worlds of these tests have no actuator)."""
    import mujoco

    from sr_mjx.world.sim import full_physics_states, native_rollout_states

    m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><joint name="s" type="slide"/><geom size="0.1"/></body></worldbody>'
                                       '<actuator><position joint="s" kp="10"/></actuator></mujoco>')
    controls = np.zeros((4, 5, 1))
    controls[3, 2, 0] = np.nan
    with pytest.raises(SimulationError, match=r"control in batch rows \[3\]"):
        native_rollout_states(m, full_physics_states(m, np.zeros((4, 1))), controls)


def test_unknown_backend(small_mjx_world, batch_states):
    """An unknown backend name is an SrMjxError naming the choices."""
    with pytest.raises(SrMjxError, match="native"):
        rollout(small_mjx_world, *batch_states, 1, backend="warp")


def test_mjx_rollout_states_follows_each_steps_control_as_native_does(small_mjx_world, batch_states):
    """The per-step-control MJX rollout (the trials' and the execution's) keeps the asked steps in
    the native rollout's state layout, and ends within 2 mm of native on the same controls."""
    from sr_mjx.world.sim import full_physics_states, mjx_rollout_states, native_rollout_states

    qpos, qvel, ctrl = batch_states
    m = small_mjx_world.model
    state = full_physics_states(m, qpos, qvel)
    controls = np.repeat(ctrl[:, None], 40, axis=1)
    native = native_rollout_states(m, state, controls, threads=1)
    kept = mjx_rollout_states(m, state, controls, keep={9, 39})
    assert sorted(kept) == [9, 39] and kept[39].shape == native[:, 39].shape
    assert np.allclose(kept[39][:, 0], native[:, 39, 0])  # time
    for s in small_mjx_world.object_qpos_slices():
        q_native, q_mjx = native[:, 39, 1:1 + m.nq][:, s], kept[39][:, 1:1 + m.nq][:, s]
        np.testing.assert_allclose(q_native[:, :3], q_mjx[:, :3], atol=0.002)


def test_mjx_models_of_one_structure_share_one_compiled_step(small_mjx_world, batch_states):
    """With the model as a jit argument (the default), a second model that differs only in numbers
    (friction here; an object's stable poses in the trials) reuses the first one's compiled step,
    the states match the closed-over model's, and a model with other numbers (half gravity) is
    stepped with its own numbers by the same compiled step."""
    import copy

    from sr_mjx.world.sim import _mjx_control_step_with_model, full_physics_states, mjx_rollout_states, mjx_stepper_devices

    qpos, qvel, ctrl = batch_states
    m = small_mjx_world.model
    m2 = copy.copy(m)
    m2.geom_friction[:, 0] *= 0.9
    state = full_physics_states(m, qpos, qvel)
    controls = np.repeat(ctrl[:, None], 5, axis=1)
    arg = mjx_rollout_states(m, state, controls, keep={4}, model_as_argument=True)[4]
    shared = _mjx_control_step_with_model(mjx_stepper_devices(), "matmul")
    compiled = shared._cache_size()
    mjx_rollout_states(m2, state, controls, keep={4}, model_as_argument=True)
    assert compiled >= 1 and shared._cache_size() == compiled
    closed = mjx_rollout_states(m, state, controls, keep={4}, model_as_argument=False)[4]
    np.testing.assert_allclose(arg, closed, atol=1e-5)
    m3 = copy.copy(m)  # the passed model's numbers are the ones stepped, not the first model's: half gravity
    m3.opt.gravity[:] = 0.5 * m.opt.gravity
    half = mjx_rollout_states(m3, state, controls, keep={4}, model_as_argument=True)[4]
    assert shared._cache_size() == compiled and not np.allclose(half, arg, atol=1e-6)


def test_each_workloads_mjx_step_is_traced_with_its_own_edge_rules():
    """Two MJX steppers of one model in one process, at settings asking for MJX's own edge
    decisions ("matmul", the execution's) and for "segments" (the settle's): on a can standing on a
    table tilted 0-0.5 deg the first puts some penetrating contacts beyond the can (a rim edge
    against a far table edge), the second none; so each compiled step keeps its workload's rules."""
    import jax.numpy as jnp
    import trimesh

    from sr_mjx.common.mjx_collision_check import support_placements
    from sr_mjx.common.mjx_settings import MjxSettings
    from sr_mjx.world.sim import batched_mjx_data, mjx_control_stepper

    can = trimesh.creation.cylinder(radius=0.034, height=0.1, sections=24)
    standing = support_placements(can, np.array([0.3, 0.3, 0.02]), 128, seed=0, tilt_deg=(0.0, 0.5))
    pressed = standing.native_dist < -1e-4
    reach = float(np.linalg.norm(can.vertices, axis=1).max()) + 1e-3
    m = standing.model
    n = len(standing.pos)
    farthest = {}
    for rules in ("matmul", "segments"):
        _, step = mjx_control_stepper(m, MjxSettings(edge_rules=rules), model_as_argument=False)
        d = batched_mjx_data(m, np.repeat(m.qpos0[None], n, 0), np.zeros((n, m.nv)), np.zeros((n, m.nu)))
        d = d.replace(mocap_pos=jnp.asarray(standing.pos[:, None], jnp.float32), mocap_quat=jnp.asarray(standing.quat[:, None], jnp.float32))
        c = step(d, jnp.zeros((n, m.nu), jnp.float32))._impl.contact
        dist, pos = np.asarray(c.dist), np.asarray(c.pos)
        farthest[rules] = np.where(dist < 0, np.linalg.norm(pos, axis=-1), 0.0).max(axis=1)
    assert (farthest["matmul"][pressed] > reach).sum() > 0
    assert (farthest["segments"][pressed] > reach).sum() == 0


def test_mjx_batch_takes_one_float_width_from_jax_64_bit_mode(small_mjx_world, batch_states):
    """The batched mjx.Data is float32 by default and float64 throughout in JAX's 64-bit mode
    (no field left at float32 beside float64 ones)."""
    import jax
    from jax.experimental import enable_x64

    from sr_mjx.world.sim import batched_mjx_data

    qpos, qvel, ctrl = batch_states

    def float_widths():
        d = batched_mjx_data(small_mjx_world.model, qpos, qvel, ctrl)
        return {x.dtype.name for x in jax.tree_util.tree_leaves(d) if x.dtype.kind == "f"}

    assert float_widths() == {"float32"}
    with enable_x64():
        assert float_widths() == {"float64"}

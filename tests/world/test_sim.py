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


def test_unknown_backend(small_mjx_world, batch_states):
    """An unknown backend name is an SrMjxError naming the choices."""
    with pytest.raises(SrMjxError, match="native"):
        rollout(small_mjx_world, *batch_states, 1, backend="warp")

"""An MJX batch split over several devices gives each row the state it has on one."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from sr_mjx.common import mjx_devices
from sr_mjx.common.errors import SrMjxError
from sr_mjx.common.mjx_devices import ENV, HOST_DEVICES_FLAG, device_count, request_cpu_devices

# In a fresh process with two forced host devices: the same rollouts on one device and split over
# two (a table and a can dropped from 5 heights: 3 padding rows make 8 on 2 devices; 5 rows of the
# settle rollout get one padding row), through both MJX paths (the control stepper of the trials
# and the execution, and the settle rollout).
CHILD = r"""
import json, os
import numpy as np
from sr_mjx.assets.objects import load_object
from sr_mjx.world.compose import PlacedObject, compose_world, resting_pose
from sr_mjx.world.sim import _mjx_control_step_with_model, _mjx_stepper, full_physics_states, mjx_rollout_states, rollout_mjx
from sr_mjx.world.table import TableSpec

table = TableSpec()
can = load_object("007_tuna_fish_can", "proxy")
world = compose_world(None, [PlacedObject(can, resting_pose(can, 0, 0.7, 0.0, 0.3, table, lift=0.003))], table, variant="mjx")
m = world.model
qpos = np.repeat(world.initial_data().qpos[None], 5, axis=0)
qpos[:, 2] += np.linspace(0.0, 0.01, 5)
qvel, ctrl = np.zeros((5, m.nv)), np.zeros((5, 6, m.nu))
out = {}
for n in ("1", "2"):
    os.environ["SR_MJX_MJX_DEVICES"] = n
    states = mjx_rollout_states(m, full_physics_states(m, qpos, qvel), ctrl, keep={5})[5]
    q_settle, _ = rollout_mjx(world, qpos, qvel, ctrl[:, 0], 6)
    out[n] = {"states": states.tolist(), "settle": q_settle.tolist(),
              "split_compiles": [_mjx_control_step_with_model(2, "matmul")._cache_size(), _mjx_stepper(2, "matmul")._cache_size()]}
print(json.dumps(out))
"""


def test_device_count_refuses_more_devices_than_jax_has(monkeypatch):
    monkeypatch.setenv(ENV, "64")
    with pytest.raises(SrMjxError, match=r"JAX has \d+ local \w+ device"):
        device_count()


def test_device_count_refuses_a_word(monkeypatch):
    monkeypatch.setenv(ENV, "two")
    with pytest.raises(SrMjxError, match="whole number"):
        device_count()


def test_request_cpu_devices_adds_the_host_device_count(monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_enable_fast_math=false")
    monkeypatch.setattr(mjx_devices, "_jax_backends_started", lambda: False)
    assert request_cpu_devices(3)
    assert os.environ["XLA_FLAGS"] == f"--xla_cpu_enable_fast_math=false {HOST_DEVICES_FLAG}=3"


def test_request_cpu_devices_keeps_a_count_already_set(monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", f"{HOST_DEVICES_FLAG}=4")
    monkeypatch.setattr(mjx_devices, "_jax_backends_started", lambda: False)
    assert not request_cpu_devices(2) and os.environ["XLA_FLAGS"] == f"{HOST_DEVICES_FLAG}=4"


def test_request_cpu_devices_does_nothing_once_jax_has_started(monkeypatch):
    monkeypatch.delenv("XLA_FLAGS", raising=False)
    monkeypatch.setattr(mjx_devices, "_jax_backends_started", lambda: True)
    assert not request_cpu_devices(2) and "XLA_FLAGS" not in os.environ


def test_rows_split_over_two_devices_match_one_device():
    import numpy as np

    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2")
    proc = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=env, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    # the second run split its rows, and each split step compiled once for its 6 steps (the empty
    # fields of mjx.Data go whole, as the step returns them)
    assert out["1"]["split_compiles"] == [0, 0] and out["2"]["split_compiles"] == [1, 1]
    np.testing.assert_allclose(out["2"]["states"], out["1"]["states"], atol=1e-6)
    np.testing.assert_allclose(out["2"]["settle"], out["1"]["settle"], atol=1e-6)
    assert np.shape(out["2"]["settle"]) == (5, len(out["2"]["settle"][0]))

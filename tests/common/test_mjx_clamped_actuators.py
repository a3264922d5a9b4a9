"""MJX's implicit integrator with force-clamped actuators (``common.mjx_clamped_actuators``)
against native MuJoCo: a 0.5 kg slide driven by a force-limited position servo, one step."""
import mujoco
import numpy as np
import pytest

from sr_mjx.common import mjx_clamped_actuators
from sr_mjx.common.errors import SrMjxError

SLIDE = """<mujoco><option timestep="0.002" integrator="implicitfast" gravity="0 0 0"/>
<worldbody><body><joint name="j" type="slide" axis="1 0 0"/><geom type="box" size=".01 .01 .01" mass="0.5"/></body></worldbody>
<actuator><position joint="j" kp="5000" kv="75" forcerange="-30 30" forcelimited="true"/></actuator></mujoco>"""
TARGETS = (-0.06, -0.001, 0.06)  # m: saturated (-30 N), within the range (-5 N), saturated (+30 N)


@pytest.fixture(scope="module")
def slide():
    return mujoco.MjModel.from_xml_string(SLIDE)


def _native_speeds(m) -> np.ndarray:
    out = []
    for target in TARGETS:
        d = mujoco.MjData(m)
        d.ctrl[0] = target
        mujoco.mj_step(m, d)
        out.append(d.qvel[0])
    return np.array(out)


def _mjx_speeds(m) -> np.ndarray:
    """Speed after one step from rest on MJX, one ``jit(vmap(mjx.step))`` traced here."""
    import jax
    import jax.numpy as jnp

    from sr_mjx.common.mjx import mjx

    mx, d0 = mjx.put_model(m), mjx.make_data(m)
    step = jax.jit(jax.vmap(lambda u: mjx.step(mx, d0.replace(ctrl=u[None])).qvel[0]))
    return np.asarray(step(jnp.asarray(TARGETS, jnp.float32)), np.float64)


def test_importing_mjx_installs_the_fix():
    from sr_mjx.common.mjx import mjx  # noqa: F401

    assert mjx_clamped_actuators.installed()


def test_an_unknown_setting_is_refused_naming_the_variable(monkeypatch):
    monkeypatch.setenv(mjx_clamped_actuators.ENV, "sometimes")
    with pytest.raises(SrMjxError, match=mjx_clamped_actuators.ENV):
        mjx_clamped_actuators.wanted()


def test_a_clamped_servo_is_undamped_on_mjx_as_natively(slide):
    """Saturated either way the slide gains F / M * dt = 0.12 m/s natively and on MJX; within its
    range the servo's kv damps it implicitly on both (F / (M + dt kv) * dt)."""
    native, fixed = _native_speeds(slide), _mjx_speeds(slide)
    np.testing.assert_allclose(native, [-0.12, -5.0 / 0.65 * 0.002, 0.12], rtol=1e-9)
    np.testing.assert_allclose(fixed, native, rtol=1e-5)


def test_mjx_own_code_damps_the_clamped_servo(slide):
    """The defect the fix removes: MJX's own code gives the saturated slide 0.092 m/s (75 N s/m of
    damping that native MuJoCo does not apply)."""
    with mjx_clamped_actuators.upstream_code():
        upstream = _mjx_speeds(slide)
    np.testing.assert_allclose(upstream[[0, 2]], [-30.0 / 0.65 * 0.002, 30.0 / 0.65 * 0.002], rtol=1e-5)

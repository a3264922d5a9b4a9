"""A fix for MJX's implicit integrators (mujoco-mjx 3.17.0): a force-clamped actuator adds no
velocity damping, as in native MuJoCo.

The defect (measured, ``tests/common/test_mjx_clamped_actuators.py``): with ``implicitfast`` (the
grasp trials' and the robots' integrator) MuJoCo folds each actuator's velocity derivative (a
position servo's ``-kv``) into the mass matrix, ``M - dt * qDeriv``. Native MuJoCo
(``engine_derivative.c``, ``mjd_actuator_vel``) skips an actuator whose force is clamped by its
``forcerange``: that force is pinned at the bound and no longer depends on the velocity. MJX's
``derivative.deriv_smooth_vel`` adds every actuator's derivative, clamped or not, so a saturated
servo is damped on MJX and not natively. A 0.5 kg slide pushed by a position servo (kp 5000 N/m,
kv 75 N s/m) saturated at 30 N reaches 0.120 m/s after one 2 ms step natively and 0.092 m/s on
MJX, as if 75 N s/m of damping acted. The grasp trials' fingers squeeze at their force limit from
the close to the end of the lift, so on MJX every squeezing finger carried that damping: a finger
pushed against its open stop by the object bounced 1-2 mm off it on MJX and rested on it natively
(the sugar-box scan's disagreeing trials, ``benchmarks/bench_mjx_agreement.py``).

The fix: the rewritten function multiplies each actuator's velocity derivative by 0 where
``actuator_forcelimited`` and ``actuator_force`` lies at or beyond either end of ``forcerange``,
native MuJoCo's test. Everything else is MJX's code. ``install`` rewrites that statement of the
upstream source and swaps ``derivative.deriv_smooth_vel`` (which ``forward.implicit`` and
``inverse`` call through the module); ``sr_mjx.common.mjx`` calls it on import. Set
``SR_MJX_MJX_IMPLICIT=upstream`` before the import to run MJX's own code. If the upstream source
no longer holds the statement (another mujoco-mjx version), ``install`` raises, naming it.
"""
from __future__ import annotations

import contextlib
import inspect
import os
import textwrap

from .errors import SrMjxError

ENV = "SR_MJX_MJX_IMPLICIT"

_TARGET = "    vel = bias_vel + gain_vel * ctrl\n"
_NATIVE = (
    "    vel = bias_vel + gain_vel * ctrl\n"
    "    _clamped = (jp.asarray(m.actuator_forcelimited) != 0) & (\n"
    "        (d.actuator_force <= m.actuator_forcerange[:, 0]) | (d.actuator_force >= m.actuator_forcerange[:, 1]))\n"
    "    vel = jp.where(_clamped, 0.0, vel)\n"
)
_state = {"installed": False, "upstream": None, "fixed": None}


def installed() -> bool:
    """Whether this process's MJX skips the velocity derivative of force-clamped actuators."""
    return _state["installed"]


def wanted() -> bool:
    """False when ``SR_MJX_MJX_IMPLICIT=upstream`` asks for MJX's own code."""
    value = os.environ.get(ENV, "fixed").strip().lower()
    if value not in ("fixed", "upstream"):
        raise SrMjxError(f"{ENV} must be 'fixed' or 'upstream', got {value!r}")
    return value == "fixed"


def install() -> None:
    """Swap ``derivative.deriv_smooth_vel`` for the rewritten function (idempotent). Call before
    the first jit trace of an MJX step: compiled functions keep the code they were traced with."""
    if _state["installed"]:
        return
    from mujoco.mjx._src import derivative

    source = textwrap.dedent(inspect.getsource(derivative.deriv_smooth_vel))
    if source.count(_TARGET) != 1:
        raise SrMjxError("mujoco-mjx's derivative.deriv_smooth_vel no longer has the statement "
                         f"{_TARGET.strip()!r} that sr_mjx.common.mjx_clamped_actuators amends; check whether this "
                         f"mujoco-mjx version still needs the fix, or set {ENV}=upstream")
    namespace = dict(vars(derivative))
    exec(compile(source.replace(_TARGET, _NATIVE), derivative.__file__, "exec"), namespace)  # noqa: S102
    _state["upstream"], _state["fixed"] = derivative.deriv_smooth_vel, namespace["deriv_smooth_vel"]
    derivative.deriv_smooth_vel = _state["fixed"]
    _state["installed"] = True


@contextlib.contextmanager
def upstream_code():
    """Within the block, MJX's own ``deriv_smooth_vel`` (for A/B measurements): only functions
    first traced inside the block use it."""
    from mujoco.mjx._src import derivative

    if not _state["installed"]:
        yield
        return
    derivative.deriv_smooth_vel = _state["upstream"]
    try:
        yield
    finally:
        derivative.deriv_smooth_vel = _state["fixed"]

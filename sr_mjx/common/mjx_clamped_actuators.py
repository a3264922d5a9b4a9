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
upstream source (``common.mjx_source_patch``) and swaps ``derivative.deriv_smooth_vel`` (which ``forward.implicit`` and
``inverse`` call through the module); ``sr_mjx.common.mjx`` calls it on import. Set
``SR_MJX_MJX_IMPLICIT=upstream`` before the import to run MJX's own code. If the upstream source
no longer holds the statement (another mujoco-mjx version), ``install`` raises, naming it.
"""
from __future__ import annotations

from .mjx_source_patch import SourcePatch

ENV = "SR_MJX_MJX_IMPLICIT"

_PATCH = SourcePatch(
    module="mujoco.mjx._src.derivative",
    function="deriv_smooth_vel",
    target="    vel = bias_vel + gain_vel * ctrl\n",
    replacement=(
        "    vel = bias_vel + gain_vel * ctrl\n"
        "    _clamped = (jp.asarray(m.actuator_forcelimited) != 0) & (\n"
        "        (d.actuator_force <= m.actuator_forcerange[:, 0]) | (d.actuator_force >= m.actuator_forcerange[:, 1]))\n"
        "    vel = jp.where(_clamped, 0.0, vel)\n"
    ),
    env=ENV,
    owner="sr_mjx.common.mjx_clamped_actuators",
)

installed = _PATCH.installed  # whether this process's MJX skips the derivative of force-clamped actuators
wanted = _PATCH.wanted  # False when SR_MJX_MJX_IMPLICIT=upstream asks for MJX's own code
install = _PATCH.install  # swap derivative.deriv_smooth_vel (idempotent), before the first trace
upstream_code = _PATCH.upstream_code  # a block in which MJX's own deriv_smooth_vel is in place

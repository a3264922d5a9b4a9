"""The independent pick audit finds what the planner must not do: a carried object pushed into
another object, an arm link in the head, the hand in another object."""
from __future__ import annotations

import numpy as np

from sr_mjx.plan.audit import audit_pick
from sr_mjx.plan.pick import PickResult
from sr_mjx.plan.trajectory import hold

from .helpers import BOX, CAN


def _pick(stage, q, ee_T_object=None):
    traj = hold(q, 1.0, (), 0.0)
    return PickResult(True, stages={stage: traj}, ee_T_object=ee_T_object)


def test_a_carried_object_in_another_object_is_a_violation(planner, world):
    """The box carried where the can stands: a violation naming both, deeper than a centimetre."""
    q = planner.home
    ee_T_obj = np.linalg.inv(planner.ee_pose(q)) @ planner.checker.body_pose(CAN)
    audit = audit_pick(world, _pick("dropoff", q, ee_T_obj), BOX)
    assert audit.violations and audit.worst > 0.01
    assert any({BOX, CAN} == {v[2], v[3]} for v in audit.violations)


def test_an_arm_link_in_the_head_is_a_violation(world):
    """The old Fetch home puts upperarm_roll into head_tilt: the audit says so."""
    old_home = np.array([0.272, -1.215, -0.449, 1.672, 0.167, 1.151, -0.221])
    audit = audit_pick(world, _pick("standoff", old_home), BOX)
    assert any({"robot0:head_tilt_link", "robot0:upperarm_roll_link"} == {v[2], v[3]} for v in audit.violations)


def test_home_is_clean(planner, world):
    """At home, nothing touches anything (the audit has no false alarm there)."""
    audit = audit_pick(world, _pick("home", planner.home), BOX)
    assert audit.states == 2 and not audit.violations and audit.worst == 0.0  # a hold is two samples

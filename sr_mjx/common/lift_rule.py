"""The one rule for "the grasp held the object through the lift", shared by the grasp trials
(``grasps.trials.classify``: what the database predicts) and the benchmark's judge
(``bench.taxonomy.lifted``: what the robot is scored on), so the prediction and the observation
are the same measurement. Pure function of plain numbers, metres.

Held: the object rose at least ``LIFT_SHARE`` of the planned lift, its distance to the hand's
grasp point (the robot's ee site; the trial gripper's grasp frame origin) changed by at most
``HELD_SLIP`` since the fingers closed, and at least one finger touches it at the end. Both
apply it at the same moment, the end of the lift (grasp protocol 8; protocols 1-7 judged the
trials 0.2 s later, after a hold, README "one moment for the judge").

Grasp protocols 1-6 judged trials by a rule of their own (>= 80 % of the lift from the object's
start, 2 mm above rest, and a finger touching): a sugar box or cracker box that slid 5-6 cm down
between the fingers but stayed in them failed the trials and passed the benchmark (README,
"one lift rule").
"""
from __future__ import annotations

LIFT_SHARE = 0.5  # of the planned lift the object must rise to count as lifted
HELD_SLIP = 0.05  # m: an object whose distance to the hand changed less than this moved with it


def held_through_lift(rise_m: float | None, planned_lift_m: float, slip_m: float | None, touching_fingers: int) -> bool:
    """The object rose ``rise_m`` (from rest, before the close) of a ``planned_lift_m`` lift, slid
    ``slip_m`` in the hand since the close and touches ``touching_fingers`` fingers after the lift:
    was it held (module docstring)? None (not measured) is not held."""
    return (rise_m is not None and slip_m is not None and rise_m >= LIFT_SHARE * planned_lift_m
            and slip_m <= HELD_SLIP and touching_fingers >= 1)

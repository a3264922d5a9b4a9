"""Judging a pick from the simulated truth, with the failure taxonomy of SceneReplica's
supplement (Table 1). Pure functions of plain numbers. World frame, metres.

Outcome types: ``S`` (success: the object was placed in the drop-off bin), ``PEF`` (perception
failure), ``PLF`` (planning failure), ``EF`` (execution failure); ``SIM`` marks a physics blow-up
(not a SceneReplica category, counted apart). Phases: ``pre`` / ``during`` / ``post`` grasping.

Rules, in order (Table 1, and where sr_mjx adds a rule it says so):
1. no estimate of the target -> PEF pre, ``target_not_recognised``;
2. no complete plan for any grasp -> PEF pre (``no_plan_obstacle_misperceived``) if the worst
   obstacle's perception error exceeds the threshold, else -- added: Table 1 names only the
   obstacle -- PEF pre (``no_plan_target_misperceived``) if the target's does, else PLF pre
   (``no_plan:<stage>``, the furthest stage that failed);
3. planned but not lifted (the object did not rise with the hand and sit between the fingers
   after the lift): if another object moved more than ``HIT_DISTANCE`` before the end of the lift
   it ``hit_obstacle`` -> PEF during when the obstacles' or the target's error exceeds the
   threshold (Table 1's planning failure needs "no perception failure"), else PLF during; otherwise ``failed_to_lift`` -> PEF during when the target's error exceeds the
   threshold, else PLF during;
4. lifted but not released inside the bin -> EF post, ``dropped_in_transit`` (not with the hand
   when it reached the drop-off) or ``released_outside_bin``;
5. placed -> S (``disturbed_neighbour`` when another object moved more than ``HIT_DISTANCE``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..common.lift_rule import HELD_SLIP, held_through_lift

TYPES = ("S", "PEF", "PLF", "EF", "SIM")
PHASES = ("pre", "during", "post")
DEFAULT_THRESHOLD = 0.02  # m ADD-S: the usual "pose correct" threshold (PROTOCOL_NOTES)
HIT_DISTANCE = 0.01  # m: an obstacle moved this much was hit


@dataclass(frozen=True)
class PickFacts:
    """What happened in one pick, as numbers. Perception errors are ADD-S in m (``math.inf`` for a
    missed object); ``obstacle_error`` is the worst over the other objects on the table (0 with
    none). Physics facts are None when nothing was executed."""

    target_recognised: bool
    planned: bool
    failed_stage: str | None
    target_error: float
    obstacle_error: float
    simulation_error: str | None = None
    rise: float | None = None  # m, target z gain from the pick's start to the end of the lift
    planned_lift: float = 0.25
    slip_after_lift: float | None = None  # m, change of the target-centre-to-ee-site distance from the close to the lift's end
    touching_fingers: int = 0
    slip_at_dropoff: float | None = None  # m, the same change by the end of the move to the drop-off
    in_bin: bool = False
    moved_before_lift: float = 0.0  # m, the largest displacement of another object by the end of the lift
    moved_total: float = 0.0  # m, ... by the end of the pick


@dataclass(frozen=True)
class Verdict:
    type: str
    phase: str | None
    reason: str
    grasp_success: bool
    pick_place_success: bool
    disturbed: bool


def lifted(f: PickFacts) -> bool:
    """The object rose with the hand and touches a finger after the lift: the rule the grasp trials
    judge by too (``common.lift_rule.held_through_lift``)."""
    return held_through_lift(f.rise, f.planned_lift, f.slip_after_lift, f.touching_fingers)


def judge(f: PickFacts, threshold: float = DEFAULT_THRESHOLD) -> Verdict:
    """The outcome of one pick (module docstring)."""
    if not (threshold > 0 and math.isfinite(threshold)):
        raise ValueError(f"perception threshold must be a positive number of metres, got {threshold!r}")
    bad_target, bad_obstacle = f.target_error > threshold, f.obstacle_error > threshold
    disturbed = f.moved_total > HIT_DISTANCE
    if not f.target_recognised:
        return Verdict("PEF", "pre", "target_not_recognised", False, False, False)
    if not f.planned:
        if bad_obstacle:
            return Verdict("PEF", "pre", "no_plan_obstacle_misperceived", False, False, False)
        if bad_target:
            return Verdict("PEF", "pre", "no_plan_target_misperceived", False, False, False)
        return Verdict("PLF", "pre", f"no_plan:{f.failed_stage or 'standoff'}", False, False, False)
    if f.simulation_error:
        return Verdict("SIM", None, f"simulation_error: {f.simulation_error}", False, False, disturbed)
    if not lifted(f):
        if f.moved_before_lift > HIT_DISTANCE:
            return Verdict("PEF" if bad_obstacle or bad_target else "PLF", "during", "hit_obstacle", False, False, True)
        return Verdict("PEF" if bad_target else "PLF", "during", "failed_to_lift", False, False, disturbed)
    if not f.in_bin:
        dropped = f.slip_at_dropoff is None or f.slip_at_dropoff > HELD_SLIP
        return Verdict("EF", "post", "dropped_in_transit" if dropped else "released_outside_bin", True, False, disturbed)
    return Verdict("S", None, "disturbed_neighbour" if disturbed else "placed", True, True, disturbed)

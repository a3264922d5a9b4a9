"""The failure taxonomy of SceneReplica's Table 1, rule by rule."""
from __future__ import annotations

import math

import pytest

from sr_mjx.bench.taxonomy import PickFacts, judge

GOOD = dict(target_recognised=True, planned=True, failed_stage=None, target_error=0.0, obstacle_error=0.0, rise=0.24,
            slip_after_lift=0.002, touching_fingers=2, slip_at_dropoff=0.003, in_bin=True)


def verdict(**change):
    return judge(PickFacts(**{**GOOD, **change}))


def test_placed_object_is_a_success_with_both_successes():
    v = verdict()
    assert (v.type, v.phase, v.grasp_success, v.pick_place_success) == ("S", None, True, True)


def test_missed_target_is_a_pre_grasp_perception_failure():
    v = verdict(target_recognised=False, planned=False, target_error=math.inf)
    assert (v.type, v.phase, v.reason) == ("PEF", "pre", "target_not_recognised")


def test_no_plan_with_a_misperceived_obstacle_is_a_perception_failure():
    v = verdict(planned=False, failed_stage="standoff", obstacle_error=0.05)
    assert (v.type, v.phase, v.reason) == ("PEF", "pre", "no_plan_obstacle_misperceived")


def test_no_plan_with_good_perception_is_a_planning_failure_naming_the_stage():
    v = verdict(planned=False, failed_stage="lift", obstacle_error=0.005)
    assert (v.type, v.phase, v.reason) == ("PLF", "pre", "no_plan:lift")


@pytest.mark.parametrize("error,expected", [(0.05, "PEF"), (0.01, "PLF")])
def test_failed_lift_type_follows_the_target_error(error, expected):
    v = verdict(target_error=error, rise=0.0, touching_fingers=0, in_bin=False)
    assert (v.type, v.phase, v.reason, v.grasp_success) == (expected, "during", "failed_to_lift", False)


@pytest.mark.parametrize("obstacle,target,expected", [(0.05, 0.0, "PEF"), (0.0, 0.05, "PEF"), (0.0, 0.01, "PLF")])
def test_hitting_an_obstacle_is_a_planning_failure_only_without_a_perception_failure(obstacle, target, expected):
    v = verdict(obstacle_error=obstacle, target_error=target, rise=0.0, in_bin=False, moved_before_lift=0.03)
    assert (v.type, v.phase, v.reason) == (expected, "during", "hit_obstacle")


def test_object_rising_but_not_between_the_fingers_is_not_lifted():
    assert verdict(touching_fingers=0, in_bin=False).reason == "failed_to_lift"


def test_object_sliding_in_the_hand_during_the_lift_is_not_lifted():
    assert verdict(slip_after_lift=0.08, in_bin=False).reason == "failed_to_lift"


@pytest.mark.parametrize("slip,reason", [(0.5, "dropped_in_transit"), (0.005, "released_outside_bin")])
def test_lifted_but_not_placed_is_a_post_grasp_execution_failure(slip, reason):
    v = verdict(in_bin=False, slip_at_dropoff=slip)
    assert (v.type, v.phase, v.reason, v.grasp_success, v.pick_place_success) == ("EF", "post", reason, True, False)


def test_physics_blow_up_is_recorded_apart():
    assert verdict(simulation_error="non-finite state at step 3").type == "SIM"


def test_threshold_must_be_positive():
    with pytest.raises(ValueError, match="threshold"):
        judge(PickFacts(**GOOD), threshold=0.0)

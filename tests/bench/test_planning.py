"""Planning a benchmark pick: the stable pose an estimate matches, the grasps tried, a missed target."""
from __future__ import annotations

import numpy as np

from sr_mjx.assets.objects import load_object
from sr_mjx.bench.pipelines import get_pipeline
from sr_mjx.bench.planning import PickRequest, matching_stable_pose, offline_grasps, plan_request
from sr_mjx.common.poses import pose_to_xyzquat, xyzquat_to_pose
from sr_mjx.perception.pose_noise import rotation_about
from sr_mjx.scenes.grasp_pool import grasp_set_poses
from sr_mjx.world.compose import resting_pose

from .conftest import CAN, GELATIN, GRASPS, open_scene
from .helpers import TABLE, plan_grasps

# Two offline grasps of the standing can (the database's trial success 0.9 each), tried in this
# order (nearest the hand first): 70 comes from the robot's side and its right, 9 from its left.
# SHELF, a box 18 cm above grasp 70's wrist (centre, half extents; m), leaves its standoff and
# approach free and blocks its lift; grasp 9's whole pick passes beside it.
LIFT_BLOCKED, LIFT_CLEAR = 70, 9
SHELF = ((0.5, -0.2, 1.04), (0.04, 0.04, 0.02))


def test_estimate_matches_the_stable_pose_it_rests_in():
    model = load_object(GELATIN, "proxy")
    for k in range(len(model.stable_poses)):
        assert matching_stable_pose(model, resting_pose(model, k, 0.6, 0.0, 1.1, TABLE)) == k


def test_estimate_tilted_away_from_every_stable_pose_matches_none():
    model = load_object(GELATIN, "proxy")
    T = xyzquat_to_pose(resting_pose(model, 0, 0.6, 0.0, 0.0, TABLE))
    T[:3, :3] = rotation_about([1.0, 0.0, 0.0], np.radians(45)) @ T[:3, :3]
    assert matching_stable_pose(model, pose_to_xyzquat(T)) is None


def test_only_grasps_that_held_in_the_matched_pose_are_tried():
    pose = open_scene().objects[1].pose
    grasps, index = offline_grasps(GRASPS, "fetch", GELATIN, pose, 1)
    _, success = grasp_set_poses(GRASPS, "fetch", GELATIN, 1)
    assert len(grasps) == len(index) == int((success > 0).sum()) and np.all(success[index] > 0)
    assert np.allclose(grasps[0], xyzquat_to_pose(pose) @ grasp_set_poses(GRASPS, "fetch", GELATIN, 1)[0][index[0]])


def test_missed_target_is_not_planned():
    sc = open_scene()
    est = {CAN: None, GELATIN: tuple(sc.objects[1].pose)}
    plan = plan_request(PickRequest("t", CAN, "fetch", sc.table.to_dict(), "proxy", est, get_pipeline("model_based_oracle"), GRASPS, 0))
    assert not plan.success and plan.estimated_missing and plan.grasps_tried == 0


def test_a_grasp_whose_lift_cannot_be_planned_is_skipped_for_the_next():
    """SceneReplica moves on to the next grasp when the pick cannot go on: with the shelf over it,
    grasp 70's approach plans but its lift does not, so the pick is planned (and would be
    executed) with grasp 9; without the shelf grasp 70 plans whole."""
    sc = open_scene()
    can = next(o for o in sc.objects if o.object_id == CAN)
    grasps = xyzquat_to_pose(can.pose) @ grasp_set_poses(GRASPS, "fetch", CAN, can.stable_pose)[0][[LIFT_BLOCKED, LIFT_CLEAR]]
    assert plan_grasps(sc, CAN, grasps[:1]).success
    plan = plan_grasps(sc, CAN, grasps, obstacles={"003_cracker_box": SHELF})
    assert [(a["index"], a["failed_stage"]) for a in plan.attempts] == [(0, "lift"), (1, None)]
    assert "003_cracker_box" in plan.attempts[0]["reason"]
    assert plan.success and plan.grasp_index == 1 and np.allclose(plan.grasp, grasps[1])
    assert np.linalg.norm(plan.grasp_reached[:3, 3] - grasps[1][:3, 3]) <= 0.002  # the stages lead to grasp 9

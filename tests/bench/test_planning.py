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
from .helpers import TABLE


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

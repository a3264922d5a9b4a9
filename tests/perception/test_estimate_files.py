"""Reading pose and grasp estimate files: frames, lookups, and the errors malformed files get."""
from __future__ import annotations

import json

import numpy as np
import pytest

from sr_mjx.common.poses import pose_to_xyzquat, xyzquat_to_pose
from sr_mjx.perception.estimate_files import EstimateFileError, StepKey, load_estimates, state_digest

CAN = "005_tomato_soup_can"
POSE = [0.6, -0.1, 0.8, 0.0, 0.0, 0.3826834, 0.9238795]
CAM = [[0.0, -0.6, 0.8, 0.1], [-1.0, 0.0, 0.0, 0.0], [0.0, -0.8, -0.6, 1.4], [0.0, 0.0, 0.0, 1.0]]


def _write(tmp_path, doc, name="f.json"):
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return p


def _poses(frame="world", objects=None, **step):
    s = {"scene_id": 0, "order": "random", "seed": 0, "step": 1, "objects": {CAN: POSE} if objects is None else objects, **step}
    return {"format": "sr_mjx.pose_estimates", "format_version": 1, "frame": frame, "steps": [s]}


def test_world_frame_pose_is_read_as_given(tmp_path):
    f = load_estimates(_write(tmp_path, _poses()), "poses")
    np.testing.assert_allclose(f.poses(StepKey(0, "random", 0, 1), [CAN])[CAN], POSE, atol=1e-7)


def test_camera_frame_pose_is_moved_to_the_world(tmp_path):
    in_cam = pose_to_xyzquat(np.linalg.inv(np.asarray(CAM)) @ xyzquat_to_pose(POSE))
    f = load_estimates(_write(tmp_path, _poses("camera", {CAN: in_cam}, camera_to_world=CAM)), "poses")
    got = f.poses(StepKey(0, "random", 0, 1), [CAN])[CAN]
    np.testing.assert_allclose(xyzquat_to_pose(got), xyzquat_to_pose(POSE), atol=1e-9)


def test_an_object_not_listed_or_null_is_a_miss(tmp_path):
    f = load_estimates(_write(tmp_path, _poses(objects={"009_gelatin_box": None})), "poses")
    assert f.poses(StepKey(0, "random", 0, 1), [CAN, "009_gelatin_box"]) == {CAN: None, "009_gelatin_box": None}


def test_a_step_the_file_lacks_is_an_error_naming_it(tmp_path):
    f = load_estimates(_write(tmp_path, _poses()), "poses")
    with pytest.raises(EstimateFileError, match="no entry for scene 0 order random seed 0 step 2"):
        f.poses(StepKey(0, "random", 0, 2), [CAN])


def test_grasps_come_best_score_first_in_the_world_frame(tmp_path):
    doc = {"format": "sr_mjx.grasp_estimates", "format_version": 1, "frame": "camera",
           "steps": [{"scene_id": 2, "order": "nearest_first", "seed": 1, "step": 0, "camera_to_world": CAM,
                      "grasps": {CAN: [{"pose": POSE, "score": 0.2}, {"pose": [0, 0, 0.5, 0, 0, 0, 1], "score": 0.9}]}}]}
    poses, scores = load_estimates(_write(tmp_path, doc), "grasps").grasps(StepKey(2, "nearest_first", 1, 0), CAN)
    assert scores.tolist() == [0.9, 0.2]
    np.testing.assert_allclose(poses[0][:3, 3], np.asarray(CAM)[:3, :3] @ [0, 0, 0.5] + np.asarray(CAM)[:3, 3])


def test_state_digest_changes_with_a_millimetre_and_not_with_a_micron():
    a = {CAN: np.asarray(POSE)}
    assert state_digest(a) == state_digest({CAN: np.asarray(POSE) + [1e-6, 0, 0, 0, 0, 0, 0]})
    assert state_digest(a) != state_digest({CAN: np.asarray(POSE) + [2e-3, 0, 0, 0, 0, 0, 0]})


def test_digest_mismatch_marks_the_step_diverged(tmp_path):
    f = load_estimates(_write(tmp_path, _poses(state_digest=state_digest({CAN: np.asarray(POSE)}))), "poses")
    key = StepKey(0, "random", 0, 1)
    assert f.diverged(key, {CAN: np.asarray(POSE)}) is False
    assert f.diverged(key, {CAN: np.asarray(POSE) + [0.05, 0, 0, 0, 0, 0, 0]}) is True


def test_exported_poses_are_compared_within_a_tolerance_not_by_rounding(tmp_path):
    """A step with the exported ``state_poses``: a state 0.1 um across the digest's rounding
    boundary (x 0.60049995 against 0.60050005) and the same rotation with the other quaternion
    sign are the same scene; 2 mm or a missing object is a diverged one. The digest alone calls
    the first pair different."""
    at = [0.60049995, -0.1, 0.8, 0.0, 0.0, 0.3826834, 0.9238795]
    across = [0.60050005, *at[1:]]
    assert state_digest({CAN: np.asarray(at)}) != state_digest({CAN: np.asarray(across)})
    f = load_estimates(_write(tmp_path, _poses(state_poses={CAN: at}, state_digest=state_digest({CAN: np.asarray(at)}))), "poses")
    key = StepKey(0, "random", 0, 1)
    assert f.diverged(key, {CAN: np.asarray(across)}) is False
    assert f.diverged(key, {CAN: np.r_[across[:3], -np.asarray(across[3:])]}) is False
    assert f.diverged(key, {CAN: np.asarray(at) + [2e-3, 0, 0, 0, 0, 0, 0]}) is True
    assert f.diverged(key, {}) is True


def test_a_state_pose_without_a_rotation_is_refused_not_matched_to_any():
    """A zero quaternion in ``state_poses`` would normalise to NaN and match every rotation."""
    from sr_mjx.perception.estimate_files import same_state

    assert not same_state({CAN: [0.6, -0.1, 0.8, 0.0, 0.0, 0.0, 0.0]}, {CAN: POSE})


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.update(format="sr_mjx.grasp_estimates"), "not an sr_mjx pose estimate file"),
    (lambda d: d.update(frame="base"), "'base' is not one of"),
    (lambda d: d["steps"][0].update(order="far_first"), "steps\\[0\\].order"),
    (lambda d: d["steps"][0]["objects"].update({CAN: [0.6, 0, 0.8, 0, 0, 0, 2.0]}), "unit length"),
    (lambda d: d["steps"][0]["objects"].update({CAN: [0.6, 0, 0.8]}), "expected 7 entries"),
    (lambda d: d["steps"].append(dict(d["steps"][0])), "listed twice"),
    (lambda d: d.update(frame="camera"), "needs camera_to_world"),
    (lambda d: (d.update(frame="camera"), d["steps"][0].update(camera_to_world=[[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])),
     "not a rigid transform"),
    (lambda d: (d.update(frame="camera"), d["steps"][0].update(camera_to_world=[[1, 0, 0, 0.5], [0, 1, 0, 0], [0, 0, -1, 1.5], [0, 0, 0, 1]])),
     "reflection"),
    (lambda d: d["steps"][0].pop("step"), "missing key"),
    (lambda d: d["steps"][0].update(state_poses={CAN: [0.6, 0, 0.8, 0, 0, 0, 0]}), "state_poses.*unit length"),
])
def test_malformed_pose_file_gets_the_projects_error(tmp_path, mutate, message):
    doc = _poses()
    mutate(doc)
    with pytest.raises(EstimateFileError, match=message):
        load_estimates(_write(tmp_path, doc), "poses")


def test_malformed_grasp_file_names_the_bad_field(tmp_path):
    doc = {"format": "sr_mjx.grasp_estimates", "format_version": 1, "frame": "world",
           "steps": [{"scene_id": 0, "order": "random", "seed": 0, "step": 0, "grasps": {CAN: [{"pose": POSE}]}}]}
    with pytest.raises(EstimateFileError, match=r"grasps.005_tomato_soup_can\[0\]: missing key\(s\) \['score'\]"):
        load_estimates(_write(tmp_path, doc), "grasps")


def test_a_file_that_is_not_json_gets_the_projects_error(tmp_path):
    p = tmp_path / "bad.json"
    p.write_text("{not json")
    with pytest.raises(EstimateFileError, match="bad.json"):
        load_estimates(p, "poses")

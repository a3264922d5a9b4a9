"""SceneReplica's grasp screening and pick sequence (every stage re-checked densely) and the pick-plan file."""
from __future__ import annotations

import json

import numpy as np
import pytest

from sr_mjx.assets.robots import FETCH
from sr_mjx.common.errors import SrMjxError
from sr_mjx.common.poses import pose_matrix
from sr_mjx.plan.pick import first_feasible_grasp, plan_pick, plan_scene_object
from sr_mjx.plan.poses import top_down_pose

from .helpers import BOX, BOX_XY, TABLE, assert_path_ok, box_grasp


def test_first_feasible_grasp_skips_infeasible_grasps(planner, dense):
    """A low grasp is dropped, a blocked one fails with its reason, the box grasp wins."""
    low = top_down_pose([0.6, 0.1, TABLE.top_z + 0.01], 0.0)
    # nearer to the ee at home than the box grasp, but pointing back at the robot: its standoff
    # (10 cm further out) puts the fingers into the box
    blocked = pose_matrix([BOX_XY[0] - 0.06, 0.0, box_grasp()[2, 3]], np.array([[-1.0, 0, 0], [0, 1, 0], [0, 0, -1]]).T)
    good = box_grasp()
    choice = first_feasible_grasp(planner, BOX, np.stack([low, blocked, good]))
    assert choice.success, choice.reason
    assert choice.index == 2 and 0 not in choice.order.tolist()
    assert "standoff" in choice.failures[1]
    assert choice.approach.fraction >= 0.9
    assert_path_ok(planner, dense, choice.plan.path, planner.home)
    assert_path_ok(planner, dense, choice.approach.path, ignore=(BOX,))
    none = first_feasible_grasp(planner, BOX, np.stack([low, blocked]))
    assert not none.success and "none of 1 grasps" in none.reason
    assert "cm above the table" in first_feasible_grasp(planner, BOX, low[None]).reason


def test_plan_pick_of_the_standing_box(planner, dense, tmp_path):
    """The whole pick sequence succeeds; every stage's path is collision-free under its rules;
    the approach ends at the grasp and the lift ends about 25 cm higher."""
    grasp = box_grasp()
    low = top_down_pose([0.6, 0.1, TABLE.top_z + 0.01], 0.0)
    result = plan_pick(planner, BOX, np.stack([low, grasp]))
    assert result.success, (result.failed_stage, result.reason)
    assert list(result.stages) == ["standoff", "approach", "close", "lift", "dropoff", "open", "retreat"]
    assert result.grasp_index == 1
    ignore = {"standoff": (), "approach": (BOX,), "close": (BOX,), "lift": (BOX,), "dropoff": (BOX,), "open": (BOX,), "retreat": (BOX,)}
    for name, traj in result.stages.items():
        assert_path_ok(planner, dense, traj.q, ignore=ignore[name])
    for a, b in zip(list(result.stages.values())[:-1], list(result.stages.values())[1:]):
        np.testing.assert_allclose(a.q[-1], b.q[0], atol=1e-9)  # stages join up
    at_grasp = planner.ee_pose(result.stages["approach"].q[-1])
    assert np.linalg.norm(at_grasp[:3, 3] - grasp[:3, 3]) < 0.003
    lift = planner.ee_pose(result.stages["lift"].q[-1])[2, 3] - at_grasp[2, 3]
    assert abs(lift - 0.25) < 0.015 and abs(result.lift_height - lift) < 1e-9
    assert result.stages["close"].gripper_q == FETCH.gripper_closed_q
    saved = json.loads(result.save(tmp_path / "pick.json", FETCH).read_text())
    assert saved["success"] and [s["name"] for s in saved["stages"]] == list(result.stages)


def test_plan_scene_object_writes_the_pick_plan(description, tmp_path):
    scene = tmp_path / "scene.json"
    scene.write_text(json.dumps(description.to_dict()))
    summary = plan_scene_object(scene, BOX, tmp_path / "out" / "plan.json")
    assert summary["success"], summary["reason"]
    data = json.loads((tmp_path / "out" / "plan.json").read_text())
    assert data["format"] == "sr_mjx.pick_plan" and data["object"] == BOX and len(data["stages"]) == 7
    assert len(data["stages"][0]["q"][0]) == 7 and data["stages"][0]["joint_names"] == list(FETCH.arm_joints)
    with pytest.raises(SrMjxError, match="not in scene"):
        plan_scene_object(scene, "024_bowl", tmp_path / "x.json")
    with pytest.raises(SrMjxError, match="not 'panda'"):
        plan_scene_object(scene, BOX, tmp_path / "x.json", robot="panda")

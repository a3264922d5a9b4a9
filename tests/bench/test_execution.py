"""Executing a planned pick with the whole robot: controls, tracking and the grip."""
from __future__ import annotations

import numpy as np
import pytest

from sr_mjx.bench.execution import ExecutionWorld, PickRun, execute, pick_controls
from sr_mjx.bench.pipelines import get_pipeline
from sr_mjx.bench.planning import PickRequest, plan_request
from sr_mjx.common.errors import SrMjxError

from .conftest import CAN, GRASPS, open_scene


@pytest.fixture(scope="module")
def executed():
    sc = open_scene()
    poses = {o.object_id: tuple(o.pose) for o in sc.objects}
    plan = plan_request(PickRequest("t", CAN, "fetch", sc.table.to_dict(), "proxy", poses, get_pipeline("model_based_oracle"), GRASPS, 5))
    ew = ExecutionWorld.build("fetch", sc.table.to_dict(), [(o, "proxy", p) for o, p in poses.items()])
    ctrl, marks = pick_controls(ew.world, plan.stages)
    trace = execute([PickRun(ew, ew.initial_qpos(poses), ctrl, marks, CAN)])[0]
    return plan, ew, ctrl, marks, trace


def test_controls_cover_every_stage_then_settle(executed):
    plan, ew, ctrl, marks, _ = executed
    assert list(marks)[:-1] == list(plan.stages) and marks["end"] == len(ctrl)
    total = sum(t.duration for t in plan.stages.values())
    assert abs(marks["home"] * 0.002 - total) < 0.02 * len(plan.stages)


def test_hand_tracks_the_plan_to_within_a_centimetre_at_the_grasp(executed):
    plan, ew, _, _, trace = executed
    assert np.linalg.norm(trace.ee_at["approach"] - plan.grasp_world[:3, 3]) < 0.01


def test_fingers_hold_the_can_after_the_lift(executed):
    *_, trace = executed
    assert trace.touching_fingers == 2 and trace.opening_after_lift > 0.03


def test_removed_objects_wait_off_the_table(executed):
    _, ew, *_ = executed
    q = ew.initial_qpos({o.object_id: o.pose for o in open_scene().objects}, removed={CAN})
    assert ew.object_pose(q, CAN)[0] < -1.0 and ew.object_pose(q, CAN)[2] < 0.2


def test_mjx_backend_is_refused_for_whole_robot_execution():
    with pytest.raises(SrMjxError, match="native backend only"):
        execute([], backend="mjx")

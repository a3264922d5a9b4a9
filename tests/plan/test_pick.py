"""SceneReplica's grasp screening and whole pick sequence (every stage re-checked densely,
velocity and acceleration limits at every sample) and the pick-plan file."""
from __future__ import annotations

import json

import numpy as np
import pytest

from sr_mjx.assets.robots import FETCH
from sr_mjx.common.poses import pose_matrix
from sr_mjx.plan.grasp_choice import first_feasible_grasp
from sr_mjx.plan.pick import STAGES, PickResult, plan_pick
from sr_mjx.plan.poses import top_down_pose
from sr_mjx.plan.trajectory import MAX_ACCELERATION, MAX_VELOCITY

from .helpers import BOX, BOX_XY, TABLE, assert_path_ok, box_grasp


def test_first_feasible_grasp_skips_infeasible_grasps(planner, dense):
    """A low grasp is dropped, a blocked one fails with its reason, the box grasp wins."""
    low = top_down_pose([0.6, 0.1, TABLE.top_z + 0.01], 0.0)
    # pointing back at the robot: its standoff (10 cm further out) puts the fingers into the box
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


def test_an_approach_that_stops_short_is_not_a_grasp(planner):
    """A straight approach feasible for 90 % of its length, whose last centimetre would put the
    fingertips into the table, passes SceneReplica's fraction rule but does not reach its grasp:
    the grasp is infeasible ("short of the grasp") and the next one is taken, which ends within
    2 mm of its own grasp pose."""
    z_short = TABLE.top_z + 0.038  # fingertips 3.85 cm below the site: only the last waypoint hits the table
    short = top_down_pose([0.58, 0.25, z_short], 0.0)
    free = top_down_pose([0.62, 0.3, TABLE.top_z + 0.12], 0.0)
    choice = first_feasible_grasp(planner, None, np.stack([short, free]))
    assert choice.success and choice.index == 1, choice.reason
    assert "short of the grasp" in choice.failures[0]
    reached = planner.ee_pose(choice.approach.path[-1])
    assert np.linalg.norm(reached[:3, 3] - free[:3, 3]) <= 0.002


def _limits_hold(traj) -> bool:
    if len(traj.times) < 3:
        return True
    dt = np.diff(traj.times)
    vel = np.diff(traj.q, axis=0) / np.maximum(dt, 1e-12)[:, None]
    acc = np.diff(vel, axis=0) / (0.5 * (dt[1:] + dt[:-1]))[:, None]
    return np.abs(vel).max() <= MAX_VELOCITY + 1e-6 and np.abs(acc).max() <= MAX_ACCELERATION * 1.001


def test_plan_pick_of_the_standing_box(planner, dense, world, tmp_path):
    """The whole pick succeeds: every stage collision-free under its rules and within the
    velocity and acceleration limits at every sample, and the independent audit (native MuJoCo,
    the carried box moved with the hand from the close on) finds no contact it forbids; the
    gripper closes at the grasp it reports; the lift ends about 25 cm higher; the wrist turns
    30 deg; the file round-trips."""
    from sr_mjx.plan.audit import audit_pick

    grasp = box_grasp()
    low = top_down_pose([0.6, 0.1, TABLE.top_z + 0.01], 0.0)
    result = plan_pick(planner, BOX, np.stack([low, grasp]))
    assert result.success, (result.failed_stage, result.reason)
    assert list(result.stages) == list(STAGES) and result.grasp_index == 1
    for name, traj in result.stages.items():
        assert_path_ok(planner, dense, traj.q, ignore=(BOX,) if name != "standoff" else ())
        assert _limits_hold(traj), name
    audit = audit_pick(world, result, BOX)
    assert audit.states > 100 and not audit.violations, audit.violations[:3]
    for a, b in zip(list(result.stages.values())[:-1], list(result.stages.values())[1:]):
        np.testing.assert_allclose(a.q[-1], b.q[0], atol=1e-9)  # stages join up
    at_grasp = planner.ee_pose(result.stages["approach"].q[-1])
    np.testing.assert_allclose(result.grasp_reached, at_grasp, atol=1e-9)
    assert np.linalg.norm(at_grasp[:3, 3] - grasp[:3, 3]) <= 0.002
    lift = planner.ee_pose(result.stages["lift"].q[-1])[2, 3] - at_grasp[2, 3]
    assert abs(lift - 0.25) < 0.015 and abs(result.lift_height - lift) < 1e-9
    turn = result.stages["wrist"].q[-1] - result.stages["wrist"].q[0]
    assert abs(abs(turn[-1]) - np.radians(30)) < 1e-6 and np.abs(turn[:-1]).max() < 1e-6
    assert result.stages["close"].gripper_q == FETCH.gripper_closed_q == result.stages["dropoff"].gripper_q
    assert result.stages["open"].gripper_q == FETCH.gripper_open_q
    np.testing.assert_allclose(result.stages["home"].q[-1], planner.home, atol=1e-9)
    back = PickResult.load(result.save(tmp_path / "pick.json", FETCH))
    assert back.success and list(back.stages) == list(STAGES) and back.attempts == result.attempts
    assert json.loads((tmp_path / "pick.json").read_text())["format_version"] == 2


def test_a_grasp_whose_lift_fails_gives_way_to_the_next(planner, monkeypatch):
    """When a grasp's approach plans but its lift does not, the pick is not taken with that grasp:
    the next grasp is tried, and the attempts record both."""
    grasp = box_grasp()
    turned = grasp.copy()
    turned[:3, 1:3] *= -1  # the same grasp, fingers the other way round
    calls = []
    real = planner.straight_line

    def lift_fails_once(q, direction, distance, **kw):
        if np.allclose(direction, [0, 0, 1]) and not calls:
            calls.append(1)
            from sr_mjx.plan.cartesian import CartesianResult

            return CartesianResult(False, 0.3, np.asarray(q)[None], "30% of the line feasible; forced")
        return real(q, direction, distance, **kw)

    monkeypatch.setattr(planner, "straight_line", lift_fails_once)
    result = plan_pick(planner, BOX, np.stack([grasp, turned]))
    assert result.success, result.reason
    assert [a["failed_stage"] for a in result.attempts] == ["lift", None]
    assert result.grasp_index == result.attempts[1]["index"]


def test_attempts_list_the_grasps_screened_out_before_the_taken_one(planner):
    """A grasp whose standoff fails before the taken grasp is listed in the attempts with its
    stage, as a failed pick lists it."""
    blocked = pose_matrix([BOX_XY[0] - 0.06, 0.0, box_grasp()[2, 3]], np.array([[-1.0, 0, 0], [0, 1, 0], [0, 0, -1]]).T)
    result = plan_pick(planner, BOX, np.stack([blocked, box_grasp()]))
    assert result.success, result.reason
    assert [(a["index"], a["failed_stage"]) for a in result.attempts] == [(0, "standoff"), (1, None)]


def test_a_pick_that_plans_in_full_wins_over_one_that_failed_at_home(planner, monkeypatch):
    """The last stage failing for the first grasp does not outrank the next grasp's full plan."""
    grasp = box_grasp()
    turned = grasp.copy()
    turned[:3, 1:3] *= -1
    calls = []
    real = planner.plan

    def home_fails_once(goal, start=None, **kw):
        if np.shape(goal) == planner.home.shape and np.allclose(goal, planner.home) and not calls:
            calls.append(1)
            from sr_mjx.plan.planner import PlanResult

            return PlanResult(False, "no plan found; forced")
        return real(goal, start, **kw)

    monkeypatch.setattr(planner, "plan", home_fails_once)
    result = plan_pick(planner, BOX, np.stack([grasp, turned]))
    assert [a["failed_stage"] for a in result.attempts] == ["home", None]
    assert result.success and result.failed_stage is None
    assert result.grasp_index == result.attempts[1]["index"]


def _edited_plan(path, edit):
    d = json.loads(path.read_text())
    edit(d)
    path.write_text(json.dumps(d))
    return path


def _set(d, **values):
    d.update(values)


@pytest.mark.parametrize("edit,message", [
    (lambda d: _set(d, success=False, failed_stage="standoff"), "failed pick names the stage"),
    (lambda d: _set(d, success=False, failed_stage=None), "failed pick names the stage"),
    (lambda d: _set(d, object="not_an_object"), "object"),
    (lambda d: _set(d, ee_T_object=None), "ee_T_object"),
    (lambda d: d["stages"].pop(3), "gap"),
    (lambda d: d["stages"][4]["q"].__setitem__(0, [x + 1.0 for x in d["stages"][4]["q"][0]]), "does not start where"),
])
def test_a_contradictory_pick_plan_file_is_refused(planner, tmp_path, edit, message):
    """Files that contradict themselves (a failure with every later stage, no stage named, an
    unknown object, a success without the carried pose, a missing stage, stages that do not join)."""
    from sr_mjx.common.errors import FileFormatError

    result = plan_pick(planner, BOX, box_grasp()[None])
    assert result.success, result.reason
    path = _edited_plan(result.save(tmp_path / "pick.json", FETCH), edit)
    with pytest.raises(FileFormatError, match=message):
        PickResult.load(path)

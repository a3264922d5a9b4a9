"""Executing a planned pick with the whole robot: controls, tracking, the grip and the measured
diagnostics of each pick."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sr_mjx.assets.gripper import FETCH_GRIPPER, GRIP_FORCE_SHARE
from sr_mjx.bench.diagnostics import TRACKING_BOUND_DEG, TRACKING_BOUND_M
from sr_mjx.bench.execution import ExecutionWorld, PickRun, execute, pick_controls
from sr_mjx.bench.pipelines import get_pipeline
from sr_mjx.bench.planning import PickRequest, plan_request
from sr_mjx.bench.taxonomy import HELD_SLIP
from sr_mjx.common.errors import SrMjxError
from sr_mjx.common.poses import xyzquat_to_pose
from sr_mjx.scenes.grasp_pool import grasp_set_poses

from .conftest import CAN, GRASPS, open_scene
from .helpers import plan_grasps

HIGH_SCORED_GRASP = 13  # the soup can's offline grasp 13 (top-down): the database's trial success 1.0 standing
GRIP = 2 * GRIP_FORCE_SHARE * FETCH_GRIPPER.finger_force  # N: both fingers squeezing as commanded


@pytest.fixture(scope="module")
def executed():
    sc = open_scene()
    poses = {o.object_id: tuple(o.pose) for o in sc.objects}
    plan = plan_request(PickRequest("t", CAN, "fetch", sc.table.to_dict(), "proxy", poses, get_pipeline("model_based_oracle"), GRASPS, 5))
    ew = ExecutionWorld.build("fetch", sc.table.to_dict(), [(o, "proxy", p) for o, p in poses.items()])
    ctrl, marks = pick_controls(ew.world, plan.stages)
    trace = execute([PickRun(ew, ew.initial_qpos(poses), ctrl, marks, CAN)])[0]
    return plan, ew, ctrl, marks, trace


@pytest.fixture(scope="module")
def high_scored(executed):
    """The can's ``HIGH_SCORED_GRASP`` alone, planned by ``plan_pick`` and executed in the scene's
    execution world: (its database score, the plan, the trace)."""
    _, ew, *_ = executed
    sc = open_scene()
    can = next(o for o in sc.objects if o.object_id == CAN)
    grasps, success = grasp_set_poses(GRASPS, "fetch", CAN, can.stable_pose)
    plan = plan_grasps(sc, CAN, (xyzquat_to_pose(can.pose) @ grasps[HIGH_SCORED_GRASP])[None])
    assert plan.success, plan.reason
    poses = {o.object_id: tuple(o.pose) for o in sc.objects}
    ctrl, marks = pick_controls(ew.world, plan.stages)
    return float(success[HIGH_SCORED_GRASP]), plan, execute([PickRun(ew, ew.initial_qpos(poses), ctrl, marks, CAN)])[0]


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


def test_unknown_execution_backend_is_refused():
    with pytest.raises(SrMjxError, match="unknown execution backend 'warp'"):
        execute([], backend="warp")


def test_mjx_twin_is_the_scene_with_primitive_links_the_objects_parts_and_the_same_joints(executed):
    """The MJX twin has the same joints and finger force, no robot mesh (capsule arm links, the
    hand's bounding boxes) and each object's own convex parts, as many as the native world's."""
    _, ew, *_ = executed
    twin = ew.mjx_twin()
    a, b = ew.world.model, twin.model
    assert twin.variant == "mjx" and twin is ew.mjx_twin()
    assert [a.joint(i).name for i in range(a.njnt)] == [b.joint(i).name for i in range(b.njnt)]
    robot_meshes = [i for i in range(b.ngeom) if b.geom_type[i] == mujoco.mjtGeom.mjGEOM_MESH and b.geom_bodyid[i] not in
                    {b.body(o).id for o in ew.slices}]
    assert robot_meshes == [] and np.allclose(a.actuator_forcerange, b.actuator_forcerange)
    palm = b.body("robot0:gripper_link").id
    assert [b.geom_type[g] for g in range(b.ngeom) if b.geom_bodyid[g] == palm] == [mujoco.mjtGeom.mjGEOM_BOX]
    collides = lambda m, g: m.geom_contype[g] or m.geom_conaffinity[g]  # noqa: E731
    for o in ew.slices:
        parts = lambda m: sum(1 for g in range(m.ngeom) if m.geom_bodyid[g] == m.body(o).id and collides(m, g))  # noqa: E731
        assert parts(b) == parts(a) == len(ew.models[o].collision_parts)


@pytest.fixture(scope="module")
def mid_standoff(executed):
    """40 steps (80 ms) of the planned standoff from its midpoint, the arm started at rest at the
    reference there, executed on both backends: (native trace, MJX trace, the arm's qpos slots)."""
    _, ew, ctrl, marks, _ = executed
    m, robot = ew.world.model, ew.world.robot
    adr = [m.jnt_qposadr[m.joint(j).id] for j in robot.arm_joints]
    act = [m.actuator(f"act:{j}").id for j in robot.arm_joints]
    s = marks["standoff"] // 2
    q0 = ew.initial_qpos({o.object_id: tuple(o.pose) for o in open_scene().objects})
    q0[adr] = ctrl[s, act]
    run = PickRun(ew, q0, ctrl[s:s + 40], {"standoff": 40, "end": 40}, CAN)
    native, mjx_trace = execute([run])[0], execute([run], backend="mjx")[0]
    return q0, native, mjx_trace, adr


def test_mjx_execution_moves_the_arm_as_native_does(mid_standoff):
    """The same controls on the MJX twin (float32, capsule links) and the native world move every
    arm joint alike: within 1 mrad of each other, where the arm itself moved > 10 mrad."""
    q0, native, mjx_trace, adr = mid_standoff
    assert native.error is None and mjx_trace.error is None
    moved = np.abs(native.final[adr] - q0[adr]).max()
    assert moved > 0.01 and np.abs(mjx_trace.final[adr] - native.final[adr]).max() < 1e-3


def test_a_grasp_the_database_scores_highly_is_executed_and_lifted(high_scored, executed):
    """The database's >= 0.9 grasp of the standing can, executed by the whole robot: the can rises
    at least 15 cm with the hand, held by both fingers, without slipping in the hand."""
    score, plan, trace = high_scored
    ew = executed[1]
    assert score >= 0.9 and plan.grasp_index == 0
    rise = ew.object_pose(trace.at["lift"], CAN)[2] - ew.object_pose(trace.at["close"], CAN)[2]
    hand_rise = trace.ee_at["lift"][2] - trace.ee_at["close"][2]
    assert rise >= 0.15 and abs(rise - hand_rise) < 0.01
    assert trace.touching_fingers == 2 and trace.diagnostics.lift_slip_m < HELD_SLIP


@pytest.mark.parametrize("pick", ["high_scored", "executed"])
def test_hand_tracking_error_at_the_grasp_stays_under_the_bound(pick, request):
    trace = request.getfixturevalue(pick)[-1]
    d = trace.diagnostics
    assert d.grasp_position_error_m < TRACKING_BOUND_M and d.grasp_rotation_error_deg < TRACKING_BOUND_DEG, d
    assert 0 < d.approach_joint_error_rad < 0.05


def test_tracking_error_is_measured_against_the_planned_grasp_pose(high_scored):
    """The reference is the grasp the plan reached (its last approach waypoint's forward kinematics)."""
    _, plan, trace = high_scored
    measured = np.linalg.norm(trace.ee_at["approach"] - plan.grasp_reached[:3, 3])
    assert abs(trace.diagnostics.grasp_position_error_m - measured) < 1e-9


def test_close_diagnostics_show_both_fingers_squeezing_the_can(high_scored):
    d = high_scored[-1].diagnostics
    assert d.close_touching == [True, True]
    assert abs(d.close_force_n - GRIP) < 0.05 * GRIP and abs(d.lift_force_n - GRIP) < 0.05 * GRIP
    assert abs(d.close_finger_m[0] - d.close_finger_m[1]) < 0.002 and 0.03 < sum(d.close_finger_m) < 0.08


def test_a_weak_grip_shows_as_low_force_and_slip_in_the_diagnostics(executed):
    """A grip at 2 % of the robot's force does not hold the can: the record's cause is measured, a
    close force far under the grip's and the can slipping in the hand during the lift."""
    _, _, ctrl, marks, _ = executed
    sc = open_scene()
    poses = {o.object_id: tuple(o.pose) for o in sc.objects}
    weak = ExecutionWorld.build("fetch", sc.table.to_dict(), [(o, "proxy", p) for o, p in poses.items()], grip_force_scale=0.02)
    d = execute([PickRun(weak, weak.initial_qpos(poses), ctrl, marks, CAN)])[0].diagnostics
    assert d.close_force_n < 0.1 * GRIP and d.lift_slip_m > HELD_SLIP, d


def test_fingers_close_at_the_gripper_finger_speed(executed):
    """During the close the fingers' reference runs at the gripper's finger speed and the fingers
    follow it: no finger moves faster than 1.5 x 0.05 m/s (the stepped target of protocol 3
    reached 1-2 m/s)."""
    _, ew, ctrl, marks, _ = executed
    m = ew.world.model
    a = [m.actuator(f"act:{j}").id for j in ew.world.robot.gripper_joints]
    close = ctrl[marks["approach"]:marks["close"]][:, a]
    assert np.allclose(np.diff(close[:200], axis=0), -FETCH_GRIPPER.finger_speed * 0.002)
    from sr_mjx.world.sim import full_physics_states, native_rollout_states, split_state

    sc = open_scene()
    s0 = full_physics_states(m, ew.initial_qpos({o.object_id: tuple(o.pose) for o in sc.objects}))
    states = native_rollout_states(m, s0, ctrl[None, : marks["close"]], threads=1)
    dofs = [m.jnt_dofadr[m.joint(j).id] for j in ew.world.robot.gripper_joints]
    qvel = split_state(m, states[0, marks["approach"]:])[1][:, dofs]
    assert np.abs(qvel).max() < 1.5 * FETCH_GRIPPER.finger_speed


def test_a_blow_up_in_the_padding_after_a_picks_end_is_not_the_picks():
    """A group pads shorter picks to its longest; a NaN there is not the pick's failure, one
    within its own steps is, at its first step."""
    from sr_mjx.bench.execution import first_nonfinite_step

    states = np.zeros((10, 4))
    states[7, 2] = np.nan
    assert first_nonfinite_step(states, 6) is None
    assert first_nonfinite_step(states, 8) == 7
    states[3, 0] = np.inf
    assert first_nonfinite_step(states, 8) == 3

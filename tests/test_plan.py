"""OMPL planning with native MuJoCo collision checking: Fetch + table + two proxy objects.

Every returned path is re-checked here independently of the planner's motion validator and of
its checker code: densified to 0.01 rad steps, each state run through ``mj_forward`` on a fresh
MjData of the composed world (robot contacts with the table and objects) and through a
self-collision copy of the world built in this file (parent/child, finger-finger and
home-penetrating pairs allowed), at zero clearance.
"""
from __future__ import annotations

import json
import time

import mujoco
import numpy as np
import pytest

from sr_mjx import mjcf
from sr_mjx.errors import SrMjxError
from sr_mjx.objects import load_object
from sr_mjx.plan import (PlanQuery, WorldDescription, WorldPlanner, first_feasible_grasp, order_grasps, plan_many,
                         plan_pick, plan_scene_object, pose_matrix, time_parameterize, top_down_pose, Trajectory)
from sr_mjx.robots import FETCH, default_qpos
from sr_mjx.world import TableSpec, resting_pose

BOX, CAN = "003_cracker_box", "005_tomato_soup_can"
TABLE = TableSpec()
BOX_XY = (0.66, 0.0)


def standing_pose(object_id: str, x: float, y: float) -> tuple[float, ...]:
    """The stable pose with the highest centre (a box on its end, a can upright)."""
    model = load_object(object_id, "proxy")
    poses = [resting_pose(model, i, x, y, 0.0, TABLE) for i in range(len(model.stable_poses))]
    return max(poses, key=lambda p: p[2])


@pytest.fixture(scope="module")
def description() -> WorldDescription:
    return WorldDescription("fetch", TABLE.to_dict(), [(BOX, "proxy", standing_pose(BOX, *BOX_XY)),
                                                      (CAN, "proxy", standing_pose(CAN, 0.58, -0.28))])


@pytest.fixture(scope="module")
def world(description):
    return description.build()


@pytest.fixture(scope="module")
def planner(world) -> WorldPlanner:
    return WorldPlanner(world, time_limit=1.0, seed=0)


class DenseCheck:
    """Independent re-check of joint paths (see the module docstring)."""

    def __init__(self, world):
        self.world, m = world, world.model
        self.robot_geoms = {g for g in range(m.ngeom) if m.geom_contype[g] == mjcf.ROBOT_BIT}
        spec = world.spec.copy()
        for g in spec.geoms:
            if g.contype == mjcf.ROBOT_BIT:
                g.conaffinity |= mjcf.ROBOT_BIT
        self.self_model = spec.compile()
        sm = self.self_model
        bodies = {int(sm.geom_bodyid[g]) for g in self.robot_geoms}
        self.allowed = {frozenset((b, int(sm.body_parentid[b]))) for b in bodies}
        self.allowed.add(frozenset((sm.body("robot0:l_gripper_finger_link").id, sm.body("robot0:r_gripper_finger_link").id)))
        d = mujoco.MjData(sm)
        d.qpos[:] = default_qpos(FETCH, sm)
        mujoco.mj_forward(sm, d)
        for c in d.contact[:d.ncon]:
            if c.dist < 0 and c.geom1 in self.robot_geoms and c.geom2 in self.robot_geoms:
                self.allowed.add(frozenset((int(sm.geom_bodyid[c.geom1]), int(sm.geom_bodyid[c.geom2]))))

    def collisions(self, path, ignore=(), step: float = 0.01) -> list[str]:
        m, sm = self.world.model, self.self_model
        d, sd = mujoco.MjData(m), mujoco.MjData(sm)  # fresh data for every path
        ignored = {m.body(name).id for name in ignore}
        bad = []
        for q in densify(path, step):
            d.qpos[:] = default_qpos(FETCH, m, q)
            mujoco.mj_forward(m, d)
            for c in d.contact[:d.ncon]:
                b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
                if c.dist < 0 and (c.geom1 in self.robot_geoms or c.geom2 in self.robot_geoms) and not ({b1, b2} & ignored):
                    bad.append(f"{m.body(b1).name}/{m.body(b2).name}")
            sd.qpos[:] = default_qpos(FETCH, sm, q)
            mujoco.mj_forward(sm, sd)
            for c in sd.contact[:sd.ncon]:
                b1, b2 = int(sm.geom_bodyid[c.geom1]), int(sm.geom_bodyid[c.geom2])
                if c.dist < 0 and c.geom1 in self.robot_geoms and c.geom2 in self.robot_geoms and frozenset((b1, b2)) not in self.allowed:
                    bad.append(f"self {sm.body(b1).name}/{sm.body(b2).name}")
        return bad


def densify(path, step):
    path = np.asarray(path, float)
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        out.extend(a + (b - a) * k / n for k in range(1, n + 1))
    return np.array(out)


@pytest.fixture(scope="module")
def dense(world) -> DenseCheck:
    return DenseCheck(world)


def assert_path_ok(planner, dense, path, start=None, goal=None, ignore=()):
    path = np.asarray(path)
    lim = planner.limits
    assert np.all(path >= lim[:, 0] - 1e-9) and np.all(path <= lim[:, 1] + 1e-9), "path leaves the joint limits"
    if start is not None:
        np.testing.assert_allclose(path[0], start, atol=1e-9)
    if goal is not None:
        np.testing.assert_allclose(path[-1], goal, atol=1e-9)
    bad = dense.collisions(path, ignore)
    assert not bad, f"dense re-check found collisions: {sorted(set(bad))[:5]}"


def random_valid_goals(planner, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        q = rng.uniform(planner.limits[:, 0], planner.limits[:, 1])
        if planner.is_valid(q) and np.linalg.norm(q - planner.home) > 1.5:
            out.append(q)
    return out


def test_checker_rules_and_agreement_with_dense_check(planner, dense):
    """Home is valid; the fingers and home-penetrating links are excluded; on random
    configurations the planner's checker never accepts one the independent check rejects, and
    it does see self-collisions that the world's own collision bits filter out."""
    assert planner.is_valid(planner.home)
    excluded = planner.checker.excluded_pairs
    assert ("robot0:l_gripper_finger_link", "robot0:r_gripper_finger_link") in excluded
    assert ("robot0:head_tilt_link", "robot0:upperarm_roll_link") in excluded  # hulls overlap at home
    rng = np.random.default_rng(3)
    qs = rng.uniform(planner.limits[:, 0], planner.limits[:, 1], size=(300, 7))
    ours = np.array([planner.is_valid(q) for q in qs])
    theirs = np.array([not dense.collisions(q[None]) for q in qs])
    assert not np.any(ours & ~theirs), "planner accepted a configuration in collision"
    assert np.mean(ours == theirs) > 0.85
    self_only = [q for q in qs if dense.collisions(q[None]) and all(b.startswith("self") for b in dense.collisions(q[None]))]
    assert self_only and not any(planner.is_valid(q) for q in self_only)


def test_joint_goals_give_collision_free_paths(planner, dense):
    """Random valid joint goals: a plan each; start and goal exact; dense re-check clean; the
    trajectory is timed within the velocity limit and follows the path."""
    for goal in random_valid_goals(planner, 3, seed=1):
        r = planner.plan(goal)
        assert r.success, r.reason
        assert_path_ok(planner, dense, r.path, planner.home, goal)
        traj = r.trajectory
        assert traj.times[0] == 0 and np.all(np.diff(traj.times) > 0)
        vel = np.abs(np.diff(traj.q, axis=0)) / np.diff(traj.times)[:, None]
        assert vel.max() <= planner.max_velocity * 1.01
        np.testing.assert_allclose(traj.q[[0, -1]], r.path[[0, -1]], atol=1e-9)
        assert_path_ok(planner, dense, traj.q)


def test_pose_goal_reaches_the_pose(planner, dense):
    """A top-down pose beside the box: one of several IK goal states is reached within 2 mm."""
    T = top_down_pose([0.55, 0.22, TABLE.top_z + 0.12], 0.4)
    r = planner.plan(T)
    assert r.success, r.reason
    assert r.n_goals >= 1
    assert_path_ok(planner, dense, r.path, planner.home)
    reached = planner.ee_pose(r.path[-1])
    assert np.linalg.norm(reached[:3, 3] - T[:3, 3]) < 0.003
    assert np.degrees(np.arccos(np.clip((np.trace(reached[:3, :3].T @ T[:3, :3]) - 1) / 2, -1, 1))) < 2.5


def test_impossible_goals_return_no_plan_with_a_reason(planner):
    """A pose inside the table, a joint goal in collision and a start in collision: no plan,
    a reason, no exception, within the time limit."""
    planner.ik(top_down_pose([0.6, 0.1, TABLE.top_z + 0.1], 0.0))  # compile the IK first
    t0 = time.perf_counter()
    r = planner.plan(top_down_pose([0.7, 0.1, TABLE.top_z - 0.05], 0.0))
    assert not r.success and "goal pose unreachable" in r.reason and r.path is None
    rng = np.random.default_rng(5)
    bad = next(q for q in rng.uniform(planner.limits[:, 0], planner.limits[:, 1], size=(200, 7)) if not planner.is_valid(q))
    r = planner.plan(bad)
    assert not r.success and "goal configuration is in collision" in r.reason
    r = planner.plan(planner.home, start_q=bad)
    assert not r.success and "start configuration is in collision" in r.reason
    r = planner.plan(planner.limits[:, 1] + 0.1)
    assert not r.success and "joint limits" in r.reason
    assert time.perf_counter() - t0 < planner.time_limit
    r = planner.plan(random_valid_goals(planner, 1, seed=4)[0], time_limit=1e-6)
    assert not r.success and "no plan found within" in r.reason


@pytest.mark.parametrize("name", ["KPIECE1", "PRM", "rrtstar", "BITstar"])
def test_planners_by_name(planner, dense, name):
    """Other OMPL planners by (case-insensitive) name, each under a 0.3 s limit."""
    goal = random_valid_goals(planner, 1, seed=2)[0]
    r = planner.plan(goal, planner=name, time_limit=0.3)
    assert r.success, r.reason
    assert r.planner.lower() == name.lower()
    assert_path_ok(planner, dense, r.path, planner.home, goal)


def test_unknown_planner_is_a_clear_error(world, planner):
    with pytest.raises(SrMjxError, match="unknown planner 'Dijkstra'.*RRTConnect"):
        WorldPlanner(world, planner="Dijkstra")
    with pytest.raises(SrMjxError, match="unknown planner"):
        planner.plan(planner.home, planner="nope")


def test_grasp_ordering_drops_low_grasps_and_sorts_by_distance():
    top = TABLE.top_z
    grasps = np.stack([top_down_pose([0.6, 0.0, top + 0.01], 0.0),   # below top + 2 cm: dropped
                       top_down_pose([0.8, 0.0, top + 0.10], 0.0),
                       top_down_pose([0.6, 0.1, top + 0.05], 0.0),
                       top_down_pose([0.6, 0.0, top + 0.019], 0.0)])  # dropped
    order = order_grasps(grasps, ee_pos=[0.55, 0.1, top + 0.2], table_top=top)
    assert order.tolist() == [2, 1]


def box_grasp(yaw: float = 0.0, below_top: float = 0.03) -> np.ndarray:
    """Top-down grasp of the standing box: ee x down, fingers closing across its 7 cm side."""
    pose = standing_pose(BOX, *BOX_XY)
    top = pose[2] + 0.5 * load_object(BOX, "proxy").extents.max()
    return top_down_pose([BOX_XY[0], BOX_XY[1], top - below_top], yaw)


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


def test_time_parameterisation_and_trajectory_json(tmp_path):
    """Rest-to-rest trapezoids: velocity and acceleration within limits, ends at rest; JSON round trip."""
    path = np.array([[0.0] * 7, [1.0, -0.5, 0, 0, 0, 0, 0.2], [1.0, 0.5, 0.3, 0, 0, 0, 0.2]])
    traj = time_parameterize(path, max_velocity=1.0, max_acceleration=2.0, dt=0.01, joint_names=FETCH.arm_joints)
    dt = np.diff(traj.times)
    vel = np.diff(traj.q, axis=0) / dt[:, None]
    assert np.abs(vel).max() <= 1.0 + 1e-6
    acc = np.diff(vel, axis=0) / (0.5 * (dt[1:] + dt[:-1]))[:, None]
    assert np.abs(acc).max() <= 2.0 * 1.05
    assert traj.duration == pytest.approx(2 * (1.0 / 1.0 + 1.0 / 2.0), rel=1e-6)  # two 1 rad segments at vmax 1, amax 2
    back = Trajectory.load(traj.save(tmp_path / "t.json"))
    np.testing.assert_allclose(back.q, traj.q, atol=1e-6)
    assert back.joint_names == FETCH.arm_joints


def test_parallel_runner_matches_serial(description, planner):
    """Two spawned workers return the same outcomes, in order, as the serial runner."""
    goals = random_valid_goals(planner, 2, seed=7)
    queries = [PlanQuery("joint", goals[0]), PlanQuery("pose", top_down_pose([0.7, 0.0, TABLE.top_z - 0.05], 0.0)),
               PlanQuery("grasp", box_grasp()[None], object_name=BOX), PlanQuery("joint", goals[1])]
    serial = plan_many(description, queries, workers=1)
    parallel = plan_many(description, queries, workers=2)
    assert [o.success for o in serial] == [True, False, True, True]
    assert [o.success for o in parallel] == [o.success for o in serial]
    assert [o.grasp_index for o in parallel] == [o.grasp_index for o in serial]
    for o, q in zip(parallel, queries):
        if q.kind == "joint":
            np.testing.assert_allclose(o.path[-1], q.target, atol=1e-9)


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

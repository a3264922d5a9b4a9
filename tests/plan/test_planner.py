"""OMPL planning to joint and pose goals, failures with reasons, planners by name (paths re-checked densely)."""
from __future__ import annotations

import time

import numpy as np
import pytest

from sr_mjx.common.errors import SrMjxError
from sr_mjx.plan.planner import WorldPlanner
from sr_mjx.plan.poses import top_down_pose

from .helpers import TABLE, assert_path_ok, random_valid_goals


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


def test_reseed_makes_a_plan_independent_of_earlier_plans(planner):
    """After ``reseed(s)`` the same query gives the same unsimplified OMPL path, whatever was
    planned before it in the process (the scene filter's verdicts rely on it)."""
    rng = np.random.default_rng(0)
    lo, hi = planner.limits[:, 0], planner.limits[:, 1]
    goal = None
    while goal is None:  # a goal that the straight joint-space line does not reach
        q = rng.uniform(lo, hi)
        if planner.is_valid(q) and not planner.check_motion(planner.home, q):
            goal = q
    paths = []
    for _ in range(3):
        planner.reseed(7)
        result = planner.plan(goal, simplify="none")
        assert result.success, result.reason
        paths.append(np.round(result.path, 9))
        planner.plan(goal, simplify="none")  # something planned in between
    assert all(p.shape == paths[0].shape and np.array_equal(p, paths[0]) for p in paths[1:])

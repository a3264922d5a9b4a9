"""Trajectory timing (toppra) within the velocity and acceleration limits at every sample, and the
trajectory JSON."""
from __future__ import annotations

import numpy as np
import pytest

from sr_mjx.assets.robots import FETCH
from sr_mjx.plan.trajectory import Trajectory, time_parameterize


def _limits(traj):
    """Largest finite-difference joint velocity and acceleration over the samples."""
    dt = np.diff(traj.times)
    vel = np.diff(traj.q, axis=0) / dt[:, None]
    acc = np.diff(vel, axis=0) / (0.5 * (dt[1:] + dt[:-1]))[:, None]
    return np.abs(vel).max(), np.abs(acc).max()


def test_rest_to_rest_segments_are_near_time_optimal_within_limits(tmp_path):
    """Stopping at waypoints: limits hold at every sample, the duration is within 10 % of the
    two-trapezoid optimum, the path's corners are passed exactly; JSON round trip."""
    path = np.array([[0.0] * 7, [1.0, -0.5, 0, 0, 0, 0, 0.2], [1.0, 0.5, 0.3, 0, 0, 0, 0.2]])
    traj = time_parameterize(path, max_velocity=1.0, max_acceleration=2.0, dt=0.01, joint_names=FETCH.arm_joints)
    v, a = _limits(traj)
    assert v <= 1.0 + 1e-6 and a <= 2.0 + 1e-6
    optimum = 2 * (1.0 / 1.0 + 1.0 / 2.0)  # two 1 rad segments at vmax 1, amax 2
    assert optimum <= traj.duration <= 1.1 * optimum
    assert min(np.abs(traj.q - path[1]).max(axis=1)) < 1e-9  # the corner is a sample
    back = Trajectory.load(traj.save(tmp_path / "t.json"))
    np.testing.assert_allclose(back.q, traj.q, atol=1e-6)
    assert back.joint_names == FETCH.arm_joints


def test_smooth_timing_of_a_cornered_waypoint_path_keeps_the_limits():
    """One trajectory through many waypoints with corners (a Cartesian move's IK path): the
    acceleration limit holds at every sample (one trapezoid over the polyline broke it 8-fold)."""
    s = np.linspace(0.0, 1.0, 26)
    path = np.stack([0.6 * s, 0.3 * np.sin(6 * s), np.where(s < 0.5, s, 1 - s), *np.zeros((4, len(s)))], axis=1)
    traj = time_parameterize(path, max_velocity=1.0, max_acceleration=2.0, dt=0.02, stop_at_waypoints=False)
    v, a = _limits(traj)
    assert v <= 1.0 + 1e-6 and a <= 2.0 * 1.001
    np.testing.assert_allclose(traj.q[[0, -1]], path[[0, -1]], atol=1e-9)


def test_a_path_without_motion_is_a_single_sample():
    """Repeated waypoints carry no motion: the trajectory is the start, at t = 0."""
    traj = time_parameterize(np.zeros((3, 7)))
    assert traj.times.tolist() == [0.0] and traj.q.shape == (1, 7)


@pytest.mark.parametrize("bad", [np.zeros((0, 7)), np.full((2, 7), np.nan)])
def test_bad_paths_are_planning_errors(bad):
    """Empty or non-finite paths raise the planning error."""
    from sr_mjx.common.errors import PlanningError

    with pytest.raises(PlanningError):
        time_parameterize(bad)


def test_a_trajectory_file_that_jumps_in_zero_time_is_refused(tmp_path):
    """A repeated time stamp is a hold; the same instant with another q is a jump no robot makes
    and is refused, naming the instant (a hold of no duration still loads)."""
    import json

    from sr_mjx.common.errors import SrMjxError

    traj = Trajectory(np.array([0.0, 0.0, 1.0]), np.array([[0.0] * 7, [0.0] * 7, [0.5] * 7]), FETCH.arm_joints, None)
    path = traj.save(tmp_path / "hold.json")
    assert len(Trajectory.load(path).times) == 3
    d = json.loads(path.read_text())
    d["q"][1] = [3.0] * 7
    path.write_text(json.dumps(d))
    with pytest.raises(SrMjxError, match="zero time at t = 0.0 s"):
        Trajectory.load(path)

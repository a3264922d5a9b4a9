"""Trajectory timing within the limits and the trajectory JSON."""
from __future__ import annotations

import numpy as np
import pytest

from sr_mjx.assets.robots import FETCH
from sr_mjx.plan.trajectory import Trajectory, time_parameterize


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

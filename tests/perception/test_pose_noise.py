"""The Gaussian pose-error model."""
from __future__ import annotations

import numpy as np
import pytest

from sr_mjx.common.errors import SrMjxError
from sr_mjx.common.poses import xyzquat_to_pose
from sr_mjx.perception.pose_noise import ORACLE, PoseNoise, estimate_poses

POSES = np.array([[0.6, -0.1, 0.8, 0, 0, 0, 1.0], [0.7, 0.2, 0.77, 0, 0, 0.3826834, 0.9238795]])


def test_oracle_returns_the_truth():
    est = estimate_poses(POSES, ORACLE, np.random.default_rng(0))
    assert all(np.allclose(e, p) for e, p in zip(est, POSES))


def test_translation_error_has_the_stated_spread():
    noise = PoseNoise(sigma_xy=0.01, sigma_z=0.003)
    rng = np.random.default_rng(1)
    d = np.array([estimate_poses(POSES[:1], noise, rng)[0][:3] - POSES[0, :3] for _ in range(2000)])
    assert np.allclose(d.std(axis=0), [0.01, 0.01, 0.003], rtol=0.1) and np.allclose(d.mean(axis=0), 0, atol=1e-3)


def test_rotation_error_is_about_the_object_centre():
    est = estimate_poses(POSES[:1], PoseNoise(sigma_rot=0.2), np.random.default_rng(2))[0]
    assert np.allclose(est[:3], POSES[0, :3])
    R = xyzquat_to_pose(est)[:3, :3]
    assert np.degrees(np.arccos((np.trace(R) - 1) / 2)) > 0.1


def test_misses_happen_at_the_stated_rate():
    rng = np.random.default_rng(3)
    est = [estimate_poses(POSES, PoseNoise(miss_prob=0.3), rng) for _ in range(500)]
    rate = np.mean([e is None for pair in est for e in pair])
    assert abs(rate - 0.3) < 0.05


def test_same_seed_same_estimates():
    noise = PoseNoise(0.01, 0.003, 0.1, 0.1)
    a = estimate_poses(POSES, noise, np.random.default_rng(4))
    b = estimate_poses(POSES, noise, np.random.default_rng(4))
    assert all((x is None and y is None) or np.array_equal(x, y) for x, y in zip(a, b))


@pytest.mark.parametrize("bad", [dict(sigma_xy=-0.01), dict(sigma_rot=float("nan")), dict(miss_prob=1.5)])
def test_bad_noise_settings_are_refused(bad):
    with pytest.raises(SrMjxError):
        PoseNoise(**bad)


def test_yaw_only_noise_turns_both_ways_about_the_vertical():
    rng = np.random.default_rng(5)
    noise = PoseNoise(sigma_rot=0.05, yaw_only=True)
    yaws = []
    for _ in range(400):
        R = xyzquat_to_pose(estimate_poses(POSES[:1], noise, rng)[0])[:3, :3]
        assert np.allclose(R[:, 2], [0, 0, 1], atol=1e-9)
        yaws.append(np.arctan2(R[1, 0], R[0, 0]))
    assert abs(np.mean(yaws)) < 0.01 and np.isclose(np.std(yaws), 0.05, rtol=0.15)


def test_visibility_scaled_error_grows_as_the_object_is_hidden():
    noise = PoseNoise(sigma_xy=0.01, visibility_scaled=True)
    d = {f: np.array([estimate_poses(POSES[:1], noise, np.random.default_rng(k), [f])[0][:2] - POSES[0, :2] for k in range(1500)])
         for f in (1.0, 0.5, 0.1)}
    assert d[1.0].std() == pytest.approx(0.01, rel=0.1)
    assert d[0.5].std() == pytest.approx(0.02, rel=0.1)
    assert d[0.1].std() == pytest.approx(0.04, rel=0.1)  # floored at a quarter visible: at most 4x


def test_visibility_scaled_model_misses_objects_below_its_minimum():
    noise = PoseNoise(sigma_xy=0.01, visibility_scaled=True, min_visible=0.1)
    est = estimate_poses(POSES, noise, np.random.default_rng(0), [0.05, 0.6])
    assert est[0] is None and est[1] is not None


def test_fully_visible_objects_get_the_unscaled_draws():
    plain, scaled = PoseNoise(sigma_xy=0.01, sigma_rot=0.1), PoseNoise(sigma_xy=0.01, sigma_rot=0.1, visibility_scaled=True)
    a = estimate_poses(POSES, plain, np.random.default_rng(5))
    b = estimate_poses(POSES, scaled, np.random.default_rng(5), [1.0, 1.0])
    assert all(np.allclose(x, y) for x, y in zip(a, b))


def test_visibility_scaled_model_needs_the_fractions():
    with pytest.raises(SrMjxError, match="visible fraction"):
        estimate_poses(POSES, PoseNoise(sigma_xy=0.01, visibility_scaled=True), np.random.default_rng(0))

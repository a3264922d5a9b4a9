"""Pose conversions: [x y z qx qy qz qw] to 4 x 4 and back, and the error for a pose that is none."""
import numpy as np
import pytest

from sr_mjx.common.errors import SrMjxError
from sr_mjx.common.poses import pose_to_xyzquat, xyzquat_to_pose


def test_a_pose_survives_the_round_trip():
    p = [0.6, -0.1, 0.8, 0.0, 0.0, 0.3826834, 0.9238795]
    assert np.allclose(pose_to_xyzquat(xyzquat_to_pose(p)), p, atol=1e-7)


def test_the_quaternion_is_read_scalar_last_as_scipy_reads_it():
    """Pinned to an outside convention (a swap of x y z w in both directions would survive the
    round trip): [qx qy qz qw] = [0 0 sin(pi/8) cos(pi/8)] is 45 deg about +z, as scipy's xyzw."""
    from scipy.spatial.transform import Rotation

    q = [0.0, 0.0, 0.3826834, 0.9238795]
    T = xyzquat_to_pose([0.1, 0.2, 0.3, *q])
    np.testing.assert_allclose(T[:3, :3], Rotation.from_quat(q).as_matrix(), atol=1e-7)
    np.testing.assert_allclose(T[:3, 0], [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0], atol=1e-7)
    np.testing.assert_allclose(T[:3, 3], [0.1, 0.2, 0.3])


def test_a_zero_quaternion_is_refused_naming_it():
    with pytest.raises(SrMjxError, match="quaternion .* must not be zero"):
        xyzquat_to_pose([1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0])

"""Pose conversions: [x y z qx qy qz qw] to 4 x 4 and back, and the error for a pose that is none."""
import numpy as np
import pytest

from sr_mjx.common.errors import SrMjxError
from sr_mjx.common.poses import pose_to_xyzquat, xyzquat_to_pose


def test_a_pose_survives_the_round_trip():
    p = [0.6, -0.1, 0.8, 0.0, 0.0, 0.3826834, 0.9238795]
    assert np.allclose(pose_to_xyzquat(xyzquat_to_pose(p)), p, atol=1e-7)


def test_a_zero_quaternion_is_refused_naming_it():
    with pytest.raises(SrMjxError, match="quaternion .* must not be zero"):
        xyzquat_to_pose([1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0])

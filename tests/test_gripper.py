import numpy as np
import pytest

from sr_mjx.errors import UnknownRobotError
from sr_mjx.gripper import FETCH_GRIPPER, get_gripper, points_in_gripper


def test_points_between_fingers_are_free():
    """A point between the open fingers is not inside the gripper; one inside a finger is."""
    w = 0.06
    assert not points_in_gripper(np.array([[0.0, 0.0, 0.0]]), FETCH_GRIPPER, w)[0]
    assert points_in_gripper(np.array([[0.0, w / 2 + 0.005, 0.0]]), FETCH_GRIPPER, w)[0]


def test_unknown_gripper():
    """An unknown gripper name is an error that lists the grippers."""
    with pytest.raises(UnknownRobotError, match="fetch"):
        get_gripper("robotiq")

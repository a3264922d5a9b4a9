import numpy as np
import pytest

from sr_mjx.assets.gripper import FETCH_GRIPPER, get_gripper, points_in_gripper
from sr_mjx.common.errors import UnknownRobotError


def test_points_between_fingers_are_free():
    """A point between the open fingers is not inside the gripper; one inside a finger is."""
    w = 0.06
    assert not points_in_gripper(np.array([[0.0, 0.0, 0.0]]), FETCH_GRIPPER, w)[0]
    assert points_in_gripper(np.array([[0.0, w / 2 + 0.005, 0.0]]), FETCH_GRIPPER, w)[0]


def test_unknown_gripper():
    """An unknown gripper name is an error that lists the grippers."""
    with pytest.raises(UnknownRobotError, match="fetch"):
        get_gripper("robotiq")


def test_gripper_below_table_detects_the_lower_finger():
    """A top-down grasp with its fingertips 2 cm above the table clears it; 2 cm below does not."""
    from sr_mjx.assets.gripper import gripper_below_table

    G = np.eye(4)
    G[:3, 0], G[:3, 1], G[:3, 2] = [0, 0, -1], [0, 1, 0], [1, 0, 0]  # approach straight down
    G = np.stack([G, G])
    G[0, 2, 3] = FETCH_GRIPPER.fingertip_x + 0.02
    G[1, 2, 3] = FETCH_GRIPPER.fingertip_x - 0.02
    assert gripper_below_table(G, FETCH_GRIPPER, 0.0).tolist() == [False, True]

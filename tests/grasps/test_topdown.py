"""SceneReplica's PCA top-down grasp and the model-free obstacle box."""
import numpy as np
import pytest

from sr_mjx.assets.gripper import FETCH_GRIPPER
from sr_mjx.common.errors import SrMjxError
from sr_mjx.grasps.topdown import pca_obstacle_box, topdown_grasp


def test_topdown_width_equals_short_extent():
    """The top-down grasp of a rotated box closes across its short side: width = short extent + margin."""
    rng = np.random.default_rng(0)
    pts = rng.uniform([-0.08, -0.025, 0.75], [0.08, 0.025, 0.85], size=(3000, 3))
    yaw = 0.6
    R = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    pts = (pts - [0, 0, 0.8]) @ R.T + [0.6, 0.1, 0.8]
    g = topdown_grasp(pts, 0.75, FETCH_GRIPPER, margin=0.01)
    assert g.ok and g.width == pytest.approx(0.05 + 0.01, abs=0.003)
    closing = g.pose[:3, 1]
    assert abs(closing @ R[:, 1]) > 0.99  # along the box's short axis
    assert g.pose[:3, 0] @ [0, 0, -1] > 0.999
    assert g.pose[2, 3] - FETCH_GRIPPER.fingertip_x == pytest.approx(0.85 - FETCH_GRIPPER.finger_length, abs=1e-3)


def test_topdown_rejects_wide_objects_and_bad_clouds():
    """A cloud wider than the gripper is rejected with a reason; a malformed cloud raises."""
    pts = np.random.default_rng(1).uniform([0, 0, 0.75], [0.2, 0.15, 0.8], size=(500, 3))
    g = topdown_grasp(pts, 0.75, FETCH_GRIPPER)
    assert not g.ok and "wide" in g.reason
    with pytest.raises(SrMjxError):
        topdown_grasp(np.zeros((2, 3)), 0.75, FETCH_GRIPPER)


def test_pca_box_covers_cloud():
    """The PCA obstacle box contains its cloud and stands on the table."""
    pts = np.random.default_rng(2).uniform([0.5, -0.1, 0.75], [0.6, 0.1, 0.9], size=(800, 3))
    centre, half, yaw = pca_obstacle_box(pts, 0.75)
    assert centre[2] - half[2] == pytest.approx(0.75)
    R = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    local = (pts[:, :2] - centre[:2]) @ R
    assert np.all(np.abs(local) <= half[:2] + 1e-9)


def test_fingertips_of_a_low_object_stay_just_above_the_planners_clearance():
    """A 1.5 cm tall object: the fingertips go down to TIP_CLEARANCE (6 mm) above the table, not
    to a finger length below its top, and clear the planner's 5 mm."""
    from sr_mjx.grasps.topdown import TIP_CLEARANCE
    from sr_mjx.world.collision_policy import CLEARANCE

    pts = np.random.default_rng(2).uniform([0.5, -0.05, 0.75], [0.6, -0.03, 0.765], size=(800, 3))
    g = topdown_grasp(pts, 0.75, FETCH_GRIPPER)
    tips = g.pose[2, 3] - FETCH_GRIPPER.fingertip_x
    assert tips == pytest.approx(0.75 + TIP_CLEARANCE, abs=1e-6) and tips - 0.75 > CLEARANCE

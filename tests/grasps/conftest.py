"""A sugar-box grasp set shared by the grasp tests."""
import pytest

from sr_mjx.assets.gripper import FETCH_GRIPPER
from sr_mjx.assets.objects import load_object
from sr_mjx.grasps.sampling import generate_grasp_set


@pytest.fixture(scope="module")
def sugar_grasps():
    return generate_grasp_set(load_object("004_sugar_box", "proxy"), FETCH_GRIPPER, count=40, seed=0)

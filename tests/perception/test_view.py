"""The robot's view of a scene state: arm stowed, camera on the objects."""
from __future__ import annotations

import numpy as np

from sr_mjx.bench.execution import ExecutionWorld
from sr_mjx.perception.view import robot_view

from tests.bench.conftest import open_scene


def _view(robot, on_table=None):
    sc = open_scene()
    sc.robot = robot
    ew = ExecutionWorld.build(robot, sc.table.to_dict(), [(o.object_id, "proxy", tuple(o.pose)) for o in sc.objects])
    ids = [o.object_id for o in sc.objects] if on_table is None else on_table
    return sc, robot_view(ew, ew.initial_qpos({o.object_id: o.pose for o in sc.objects}), ids)


def _pixel(cam, p):
    pc = np.linalg.inv(cam.pose) @ np.r_[p, 1.0]
    return np.array([cam.fx * pc[0] / pc[2] + cam.cx, cam.fy * pc[1] / pc[2] + cam.cy]), pc[2]


def test_fetch_head_is_turned_to_frame_the_objects_on_the_table():
    sc, view = _view("fetch")
    assert view.head is not None
    for o in sc.objects:
        uv, z = _pixel(view.camera, np.asarray(o.pose[:3]))
        assert z > 0 and 0 < uv[0] < view.camera.width and 0 < uv[1] < view.camera.height


def test_arm_is_stowed_in_the_view():
    from sr_mjx.assets.robots import get_robot

    robot = get_robot("fetch")
    _, view = _view("fetch")
    m = view.world.model
    q = [view.data.qpos[m.jnt_qposadr[m.joint(j).id]] for j in robot.arm_joints]
    np.testing.assert_allclose(q, robot.stow, atol=1e-9)


def test_an_empty_table_is_viewed_at_its_centre():
    sc, view = _view("fetch", on_table=[])
    uv, z = _pixel(view.camera, np.array([sc.table.centre_x, sc.table.centre_y, sc.table.top_z]))
    assert z > 0 and np.linalg.norm(uv - [view.camera.cx, view.camera.cy]) < 40

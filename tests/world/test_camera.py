"""The Fetch head camera sees the objects, and aiming the head centres a target."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sr_mjx.world.camera import fetch_head_camera
from sr_mjx.world.render import object_point_cloud, render

from .helpers import to_object_frame


def test_fetch_head_camera_sees_both_objects(scene):
    """SceneReplica's 640x480, 60 deg head camera at the home posture sees both objects, and
    their partial clouds lie on the objects."""
    world, data, placed = scene
    cam = fetch_head_camera(world, data)
    assert (cam.width, cam.height) == (640, 480)
    assert cam.fx == pytest.approx(320 / np.tan(np.radians(30))) and cam.hfov_deg == pytest.approx(60.0)
    assert cam.rotation[2, 2] < -0.3  # optical axis points down at the table
    res = render(world, data, cam)
    assert res.rgb.shape == (480, 640, 3) and res.depth.shape == (480, 640)
    robot_geoms = {world.model.geom(g).name for g in np.unique(res.geom_ids) if g >= 0}
    assert any(n.startswith("robot0:") for n in robot_geoms)  # robot drawn (from its collision meshes)
    assert not any(":col" in n for n in robot_geoms)  # objects' collision hulls hidden
    for i, p in enumerate(placed):
        assert (res.segmentation == i).sum() > 100, world.object_bodies[i]
        local = to_object_frame(object_point_cloud(res, None, i), p)
        assert np.all(np.abs(local) <= p.model.extents / 2 + 0.01)
    # the collision geoms can be added to the segmentation; they only add object pixels
    union = render(world, data, cam, what=("segmentation",), seg_collision=True).segmentation
    for i in range(len(placed)):
        assert np.all(union[res.segmentation == i] == i)


def test_aim_head_centres_the_target(scene):
    """After aiming, a point on the table projects to the image centre of the head camera
    (within 1 px) and the head joints stay within their ranges."""
    from sr_mjx.world.camera import aim_head

    world, data, placed = scene
    d = mujoco.MjData(world.model)
    d.qpos[:] = data.qpos
    target = np.array([0.75, -0.25, 0.76])
    pan, tilt = aim_head(world, d, target)
    cam = fetch_head_camera(world, d)
    p = (target - cam.pose[:3, 3]) @ cam.pose[:3, :3]  # camera frame, OpenCV axes
    u, v = cam.fx * p[0] / p[2] + cam.cx, cam.fy * p[1] / p[2] + cam.cy
    assert abs(u - cam.cx) < 1 and abs(v - cam.cy) < 1
    for name, q in (("robot0:head_pan_joint", pan), ("robot0:head_tilt_joint", tilt)):
        lo, hi = world.model.jnt_range[world.model.joint(name).id]
        assert lo <= q <= hi, name


def test_frame_head_centres_the_objects_box_with_every_point_in_view(scene):
    """Framing a near and a far point: both project inside the frame, with their image box
    centred better than aiming at their midpoint."""
    from sr_mjx.world.camera import aim_head, frame_head

    world, data, _ = scene
    pts = np.array([[0.45, 0.1, 0.76], [1.05, -0.2, 0.76]])
    d = mujoco.MjData(world.model)
    d.qpos[:] = data.qpos
    aim_head(world, d, pts.mean(axis=0))
    uv0, _ = fetch_head_camera(world, d).project(pts)
    pan, tilt, slack = frame_head(world, d, pts)
    cam = fetch_head_camera(world, d)
    uv, z = cam.project(pts)
    assert slack > 0 and np.all(z > 0)
    off = lambda u: np.abs(0.5 * (u.min(axis=0) + u.max(axis=0)) - [cam.cx, cam.cy]).max()  # noqa: E731
    assert off(uv) < 2.0 and off(uv) <= off(uv0)


def test_the_panda_fixed_camera_holds_the_whole_table_top(table):
    """The Panda reaches across the table's full width, so its fixed camera must see the whole
    top and 25 cm above it, with a margin."""
    from sr_mjx.assets.robots import PANDA
    from sr_mjx.world.camera import robot_camera
    from sr_mjx.world.compose import compose_world

    world = compose_world(PANDA, [], table)
    cam, head = robot_camera(world, world.initial_data(), np.zeros((1, 3)))
    corners = [(table.centre_x + sx * table.size_x / 2, table.centre_y + sy * table.size_y / 2, table.top_z + h)
               for sx in (-1, 1) for sy in (-1, 1) for h in (0.0, 0.25)]
    uv, z = cam.project(np.array(corners))
    assert head is None and np.all(z > 0)
    assert uv[:, 0].min() > 10 and uv[:, 0].max() < cam.width - 10 and uv[:, 1].min() > 10 and uv[:, 1].max() < cam.height - 10

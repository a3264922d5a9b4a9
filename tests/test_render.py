"""Offscreen rendering: depth is metric z-depth, segmentation and depth back-project onto the
objects, intrinsics (non-square pixels, off-centre principal point) are honoured, the Fetch head
camera sees the objects, and bad inputs fail clearly."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest
from PIL import Image

from sr_mjx import mjcf
from sr_mjx.objects import load_object
from sr_mjx.robots import FETCH
from sr_mjx.world import PlacedObject, compose_world, resting_pose

from sr_mjx.render import (
    CameraSpec,
    RenderError,
    close_renderers,
    depth_to_points,
    fetch_head_camera,
    object_point_cloud,
    render,
    save_pngs,
)

OBJECTS = ("003_cracker_box", "007_tuna_fish_can")
PLACES = ((0.65, -0.15, 0.3), (0.70, 0.20, 0.0))  # x, y, yaw: both in view of the head camera
DOWN_EYE = np.array([1.0, 0.0, 1.75])  # 1 m above the table top, over a free part of it


@pytest.fixture(scope="module")
def scene(table):
    models = [load_object(o, "proxy") for o in OBJECTS]
    placed = [PlacedObject(m, resting_pose(m, 0, x, y, yaw, table)) for m, (x, y, yaw) in zip(models, PLACES)]
    world = compose_world(FETCH, placed, table)
    data = world.initial_data()
    yield world, data, placed
    close_renderers()


def _down_camera(width=160, height=120, eye=DOWN_EYE):
    # looking straight down; image up = world +x
    return CameraSpec.look_at(eye, eye - [0.0, 0.0, 1.0], up=(1.0, 0.0, 0.0), width=width, height=height, hfov_deg=60.0)


def _to_object_frame(points, placed):
    R = mjcf.matrix_from_quat_wxyz(placed.quat_wxyz)
    return (points - np.asarray(placed.pose[:3])) @ R


def _top_face_corners(placed):
    """World corners of the box's upward face (the 4 highest bounding-box corners)."""
    half = placed.model.extents / 2
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    R = mjcf.matrix_from_quat_wxyz(placed.quat_wxyz)
    world = corners @ R.T + np.asarray(placed.pose[:3])
    return world[np.argsort(world[:, 2])[-4:]]


def test_top_down_depth_is_metric_z_depth(scene, table):
    """A camera 1 m above the table, looking straight down, reads 1.000 m at the image centre
    and also near the left and right edges (z-depth, not ray length, which is 1.14 m there)."""
    world, data, _ = scene
    cam = _down_camera()
    res = render(world, data, cam, what=("depth",))
    assert res.depth.shape == (120, 160) and res.depth.dtype == np.float32
    expected = DOWN_EYE[2] - table.top_z
    assert res.depth[59:61, 79:81] == pytest.approx(expected, abs=0.005)
    assert res.depth[60, [4, 155]] == pytest.approx(expected, abs=0.005)  # 0.54 m off axis, on the table
    assert res.rgb is None and res.segmentation is None


def test_segmentation_back_projects_onto_objects_and_table(scene, table):
    """Every back-projected pixel of an object lies in that object's bounding box (1 cm) and
    the table top's pixels lie at the table height (5 mm)."""
    world, data, placed = scene
    cam = CameraSpec.look_at([0.68, 0.02, 1.45], [0.68, 0.02, 0.75], up=(1.0, 0.0, 0.0), width=160, height=120, hfov_deg=60.0)
    res = render(world, data, cam)
    assert res.rgb.shape == (120, 160, 3) and res.rgb.dtype == np.uint8
    assert res.segmentation.dtype == np.int32 and set(np.unique(res.segmentation)) == {-1, 0, 1}
    for i, p in enumerate(placed):
        pts = object_point_cloud(res, cam, i)
        assert len(pts) > 30
        local = _to_object_frame(pts, p)
        assert np.all(np.abs(local) <= p.model.extents / 2 + 0.01), (i, np.abs(local).max(axis=0), p.model.extents / 2)
    top = res.geom_ids == world.model.geom("table:top").id
    assert top.sum() > 1000
    z = depth_to_points(res.depth, cam, top)[:, 2]
    assert np.all(np.abs(z - table.top_z) < 0.005)
    assert np.all(res.segmentation[top] == -1)


def test_off_centre_principal_point_and_non_square_pixels(scene):
    """With fx != fy and the principal point off centre, the box's top face appears exactly
    where the pinhole model puts its corners (2 px), at the right depth, and the whole image
    moves by the principal point's shift."""
    world, data, placed = scene
    box = placed[0]
    eye = np.array([box.pose[0] + 0.05, box.pose[1] - 0.03, 1.60])
    pose = _down_camera(eye=eye).pose
    W, H = 200, 150
    shifted = CameraSpec(W, H, fx=260.0, fy=195.0, cx=W / 2 + 23.4, cy=H / 2 - 16.7, pose=pose)
    res = render(world, data, shifted, what=("depth", "segmentation"))
    corners = _top_face_corners(box)
    uv, z = shifted.project(corners)
    vs, us = np.nonzero(res.segmentation == 0)
    assert abs(us.min() - uv[:, 0].min()) <= 2 and abs(us.max() - uv[:, 0].max()) <= 2
    assert abs(vs.min() - uv[:, 1].min()) <= 2 and abs(vs.max() - uv[:, 1].max()) <= 2
    centre_uv, centre_z = shifted.project(corners.mean(axis=0))
    u, v = np.round(centre_uv[0]).astype(int)
    assert res.segmentation[v, u] == 0
    assert res.depth[v, u] == pytest.approx(centre_z[0], abs=0.005)
    # same camera, principal point moved by (+10, -6) px: the image moves by (+10, -6) px
    moved = CameraSpec(W, H, shifted.fx, shifted.fy, shifted.cx + 10, shifted.cy - 6, pose)
    seg2 = render(world, data, moved, what=("segmentation",)).segmentation
    a = res.segmentation[6:H, 0:W - 10]
    b = seg2[0:H - 6, 10:W]
    assert np.mean(a == b) > 0.999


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
        local = _to_object_frame(object_point_cloud(res, None, i), p)
        assert np.all(np.abs(local) <= p.model.extents / 2 + 0.01)
    # the collision geoms can be added to the segmentation; they only add object pixels
    union = render(world, data, cam, what=("segmentation",), seg_collision=True).segmentation
    for i in range(len(placed)):
        assert np.all(union[res.segmentation == i] == i)


def test_renders_are_repeatable_and_saved_as_pngs(scene, tmp_path):
    """Rendering twice gives the same images (cached renderer); PNGs: RGB, 16-bit mm depth,
    colour-coded segmentation."""
    world, data, _ = scene
    cam = _down_camera()
    a, b = render(world, data, cam), render(world, data, cam)
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth, b.depth) and np.array_equal(a.segmentation, b.segmentation)
    paths = save_pngs(a, tmp_path / "sub" / "view")
    assert sorted(paths) == ["depth", "rgb", "seg"] and all(p.is_file() for p in paths.values())
    assert paths["rgb"].name == "view_rgb.png"
    depth = np.array(Image.open(paths["depth"]))
    assert depth.dtype == np.uint16 and Image.open(paths["depth"]).mode.startswith("I;16")
    np.testing.assert_array_equal(depth, np.round(a.depth * 1000).astype(np.uint16))
    seg = np.array(Image.open(paths["seg"]))
    assert seg.shape == (120, 160, 3) and np.all(seg[a.segmentation == -1] == 0)
    assert np.all(seg[a.segmentation == 0].max(axis=1) > 0)
    assert np.array_equal(np.array(Image.open(paths["rgb"])), a.rgb)


def test_bad_inputs_raise_named_errors(scene):
    world, data, _ = scene
    with pytest.raises(RenderError, match="width"):
        CameraSpec.from_fov(0, 480, 60.0, np.eye(4))
    bad = np.eye(4)
    bad[0, 3] = np.nan
    with pytest.raises(RenderError, match="pose"):
        CameraSpec.from_fov(640, 480, 60.0, bad)
    with pytest.raises(RenderError, match="pose"):
        CameraSpec(64, 48, 50.0, 50.0, 32.0, 24.0, np.diag([1.0, 1.0, 2.0, 1.0]))
    with pytest.raises(RenderError, match="fy"):
        CameraSpec(64, 48, 50.0, -1.0, 32.0, 24.0, np.eye(4))
    with pytest.raises(RenderError, match="hfov_deg"):
        CameraSpec.from_fov(64, 48, 180.0, np.eye(4))
    with pytest.raises(RenderError, match="parallel"):
        CameraSpec.look_at([0, 0, 2], [0, 0, 0], up=(0, 0, 1))
    cam = _down_camera()
    with pytest.raises(RenderError, match="what"):
        render(world, data, cam, what=("normals",))
    res = render(world, data, cam, what=("rgb",))
    with pytest.raises(RenderError, match="no depth"):
        object_point_cloud(res, cam, 0)
    res = render(world, data, cam, what=("depth", "segmentation"))
    with pytest.raises(RenderError, match="object_index"):
        object_point_cloud(res, cam, 2)
    no_robot = compose_world(None, [], world.table)
    with pytest.raises(RenderError, match="head camera"):
        fetch_head_camera(no_robot, no_robot.initial_data())


def test_world_without_visual_geoms_draws_collision_geoms(small_mjx_world):
    """An MJX-variant world has no visual geoms: its objects are drawn from their collision
    hulls, so they still show up (and back-project onto themselves)."""
    world = small_mjx_world
    data = world.initial_data()
    cam = CameraSpec.look_at([0.7, 0.0, 1.5], [0.7, 0.0, 0.75], up=(1.0, 0.0, 0.0), width=160, height=120)
    res = render(world, data, cam)
    for i, name in enumerate(world.object_bodies):
        assert (res.segmentation == i).sum() > 30, name
    assert res.rgb[res.segmentation == 0].mean() > 0


def test_missing_gl_backend_is_a_clear_error(scene, monkeypatch):
    """When no OpenGL backend can be started, the error says what the machine needs."""
    import sr_mjx.render as render_module

    world, data, _ = scene
    monkeypatch.setattr(render_module, "_GL_CLASS", None)
    monkeypatch.setattr(render_module, "_backend_order", lambda: ["no_such_backend"])
    with pytest.raises(render_module.RenderBackendError, match="libosmesa6") as info:
        render(world, data, _down_camera(width=33, height=21))
    assert "EGL" in str(info.value) and "no_such_backend" in str(info.value)


def test_aim_head_centres_the_target(scene):
    """After aiming, a point on the table projects to the image centre of the head camera
    (within 1 px) and the head joints stay within their ranges."""
    from sr_mjx.render import aim_head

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

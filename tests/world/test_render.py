"""Offscreen rendering: depth is metric z-depth, segmentation and depth back-project onto the
objects, intrinsics (non-square pixels, off-centre principal point) are honoured, and bad inputs
fail clearly."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from sr_mjx.common.errors import RenderError
from sr_mjx.world.camera import CameraSpec, depth_to_points, fetch_head_camera
from sr_mjx.world.compose import compose_world
from sr_mjx.world.render import object_point_cloud, render, save_pngs

from .helpers import DOWN_EYE, down_camera, to_object_frame, top_face_corners


def test_top_down_depth_is_metric_z_depth(scene, table):
    """A camera 1 m above the table, looking straight down, reads 1.000 m at the image centre
    and also near the left and right edges (z-depth, not ray length, which is 1.14 m there)."""
    world, data, _ = scene
    cam = down_camera()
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
        local = to_object_frame(pts, p)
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
    pose = down_camera(eye=eye).pose
    W, H = 200, 150
    shifted = CameraSpec(W, H, fx=260.0, fy=195.0, cx=W / 2 + 23.4, cy=H / 2 - 16.7, pose=pose)
    res = render(world, data, shifted, what=("depth", "segmentation"))
    corners = top_face_corners(box)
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


def test_renders_are_repeatable_and_saved_as_pngs(scene, tmp_path):
    """Rendering twice gives the same images (cached renderer); PNGs: RGB, 16-bit mm depth,
    colour-coded segmentation."""
    world, data, _ = scene
    cam = down_camera()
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
    cam = down_camera()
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


def test_textured_render_differs_inside_the_object_mask_only(table, ycb_root):
    """The sugar box drawn with its scan's texture: the pixels inside its mask change (the
    flat palette colour becomes the printed box), the pixels away from it stay the same."""
    from sr_mjx.assets.objects import load_object
    from sr_mjx.world.compose import PlacedObject, resting_pose
    from scipy.ndimage import binary_dilation, binary_erosion

    model = load_object("004_sugar_box", "ycb", ycb_root)
    placed = [PlacedObject(model, resting_pose(model, 0, 0.7, 0.0, 0.4, table))]
    cam = CameraSpec.look_at((0.25, 0.0, 1.3), (0.7, 0.0, table.top_z), width=320, height=240, hfov_deg=45.0)
    images = []
    for textured in (False, True):
        world = compose_world(None, placed, table, textured=textured)
        images.append(render(world, world.initial_data(), cam))
    flat, tex = images
    np.testing.assert_array_equal(flat.segmentation, tex.segmentation)
    mask = flat.object_mask(0)
    assert mask.sum() > 500
    inside = binary_erosion(mask, iterations=2)
    outside = ~binary_dilation(mask, iterations=2)
    diff = np.abs(flat.rgb.astype(int) - tex.rgb.astype(int)).sum(axis=2)
    assert np.mean(diff[inside] > 30) > 0.8
    assert np.all(diff[outside] == 0)


def test_two_worlds_of_one_image_size_rendered_in_turn_each_get_their_own_image(table):
    """Worlds of one image size share a GL context: after world B rendered, world A's next render
    shows A's current state (its box moved 15 cm), not A's previous image from A's buffer."""
    import mujoco

    from sr_mjx.assets.objects import load_object
    from sr_mjx.world.compose import PlacedObject, resting_pose

    box = load_object("003_cracker_box", "proxy")
    a = compose_world(None, [PlacedObject(box, resting_pose(box, 0, 0.7, 0.0, 0.0, table))], table)
    b = compose_world(None, [PlacedObject(box, resting_pose(box, 0, 0.9, 0.3, 0.5, table))], table)
    cam = CameraSpec.look_at([0.7, 0.0, 1.6], [0.7, 0.0, 0.75], up=(1, 0, 0), width=160, height=120)
    da, db = a.initial_data(), b.initial_data()

    def centre_u(world, data):
        v, u = np.nonzero(render(world, data, cam, what=("depth", "segmentation")).segmentation == 0)
        return float(u.mean())

    before = centre_u(a, da)
    centre_u(b, db)
    s = a.object_qpos_slices()[0]
    da.qpos[s.start + 1] += 0.15
    mujoco.mj_forward(a.model, da)
    after = centre_u(a, da)
    assert abs(after - before) > 10  # the box moved in the image; a stale buffer gives the old one
    assert after == pytest.approx(centre_u(a, da), abs=1e-9)

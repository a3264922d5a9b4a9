"""Reference images of scene sets: the Fetch head camera, the Panda's fixed external camera."""
from __future__ import annotations

import json

import numpy as np
from PIL import Image

from sr_mjx.scenes.files import save_scenes
from sr_mjx.scenes.images import render_stage
from sr_mjx.world.camera import CameraSpec

from .helpers import valid_scene


def test_panda_scene_renders_from_its_external_camera_with_every_object_in_view(tmp_path):
    sc = valid_scene()
    sc.robot = "panda"
    save_scenes(tmp_path / "panda.json", [sc])
    written = render_stage(tmp_path / "panda.json", tmp_path / "img")
    cam_file = tmp_path / "img" / f"scene_{sc.scene_id:03d}_camera.json"
    assert str(cam_file) in written and (tmp_path / "img" / "contact_sheet.png").is_file()
    cam = json.loads(cam_file.read_text())
    assert cam["head_pan_tilt_rad"] is None and cam["width"] == 640
    spec = CameraSpec.from_fov(640, 480, 60.0, np.array(cam["camera_to_world"]))
    uv, z = spec.project(np.array([o.pose[:3] for o in sc.objects]))
    assert np.all(z > 0) and np.all((uv >= 0) & (uv < [640, 480]))
    rgb = np.asarray(Image.open(next(p for p in written if p.endswith("rgb.png"))))
    assert rgb.std() > 5


def test_objects_too_far_apart_for_the_head_camera_are_named(tmp_path):
    """Two objects at the near corners of the table span more than the head camera's view: the
    render says which are not fully in view instead of silently cutting them."""
    import pytest

    from tests.bench.helpers import make_scene

    sc = make_scene(4, [("007_tuna_fish_can", 0, 0.46, 0.52, 0.0), ("005_tomato_soup_can", 0, 0.47, -0.52, 0.0)])
    save_scenes(tmp_path / "wide.json", [sc])
    with pytest.warns(UserWarning, match="not fully in the 640x480 view"):
        render_stage(tmp_path / "wide.json", tmp_path / "img")
    cam = json.loads((tmp_path / "img" / f"scene_{sc.scene_id:03d}_camera.json").read_text())
    assert cam["objects_not_fully_in_view"]


def test_a_scene_of_real_scans_renders_with_the_ycb_directory(tmp_path, ycb_root):
    """A scene file of source ycb is read (and physics-checked) with the scans the caller names:
    the render stage passes its YCB directory on to the scene loader."""
    from sr_mjx.assets.objects import load_object
    from sr_mjx.scenes.files import Scene, SceneObject
    from sr_mjx.world.compose import resting_pose
    from sr_mjx.world.table import TableSpec

    table = TableSpec()
    model = load_object("004_sugar_box", "ycb", ycb_root)
    pose = list(resting_pose(model, 0, 0.62, 0.0, 0.3, table))
    x0, y0 = table.centre_x - table.size_x / 2 + 0.02, table.centre_y - table.size_y / 2 + 0.02
    obj = SceneObject("004_sugar_box", pose, 0, [int(round((pose[0] - x0) / 0.01)), int(round((pose[1] - y0) / 0.01))])
    sc = Scene(5, "fetch", table, [obj], ["004_sugar_box"], ["004_sugar_box"], seed=0, source="ycb")
    save_scenes(tmp_path / "ycb.json", [sc])
    written = render_stage(tmp_path / "ycb.json", tmp_path / "img", source="ycb", ycb_root=str(ycb_root))
    assert any(p.endswith("scene_005_rgb.png") for p in written)

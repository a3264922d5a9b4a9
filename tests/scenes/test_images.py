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

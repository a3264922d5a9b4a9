"""The set-up overlay: reference render blended with a live photo, outlines from the render's
segmentation."""
from __future__ import annotations

import copy

import numpy as np
import pytest
from PIL import Image
from scipy.ndimage import distance_transform_edt

from sr_mjx.common.errors import RenderError
from sr_mjx.scenes.files import save_scenes
from sr_mjx.scenes.images import scene_view
from sr_mjx.scenes.overlay import blend_overlay, object_outlines, overlay_stage
from sr_mjx.world.render import render, segmentation_colours

from .helpers import valid_scene


def _render(scene, camera=None):
    view = scene_view(scene, camera)
    return view.camera, render(view.world, view.data, view.camera, what=("rgb", "segmentation"))


def test_outline_of_a_moved_object_lies_off_its_image_and_the_others_fit(tmp_path):
    """The live photo (here a render) has the tuna can 6 cm to the side of its reference pose:
    the overlay's can outline is off the can in the photo, the cracker box outline sits on it."""
    scene = valid_scene()
    moved = copy.deepcopy(scene)
    moved.objects[1].pose[1] += 0.06
    camera, ref = _render(scene)
    _, live = _render(moved, camera)
    Image.fromarray(live.rgb).save(tmp_path / "live.png")
    save_scenes(tmp_path / "scenes.json", [scene])
    out = overlay_stage(tmp_path / "scenes.json", scene.scene_id, tmp_path / "live.png", tmp_path / "overlay.png", camera=camera)
    image = np.asarray(Image.open(out["overlay"]))
    ref_lines = object_outlines(ref.segmentation, 2, 2)
    live_lines = object_outlines(live.segmentation, 2, 1)
    colours = segmentation_colours(2)
    for i in range(2):
        on = ref_lines == i
        assert on.sum() > 50
        assert np.mean(np.all(image[on] == colours[i], axis=1)) > 0.9  # the outline is drawn (labels may cover a few)
        dist = distance_transform_edt(live_lines != i)[on]  # px from the reference outline to the object in the photo
        if i == 1:
            assert np.median(dist) > 8
        else:
            assert np.percentile(dist, 95) <= 2


def test_outlines_mark_each_objects_boundary_pixels():
    seg = np.full((10, 10), -1)
    seg[2:6, 2:6] = 0
    lines = object_outlines(seg, 1)
    assert (lines == 0).sum() == 12  # the 4x4 square's border ring
    assert lines[3, 3] == -1 and lines[2, 2] == 0


def test_live_image_of_another_size_is_refused():
    ref = np.zeros((48, 64, 3), np.uint8)
    with pytest.raises(RenderError, match="64x48"):
        blend_overlay(ref, np.zeros((40, 64, 3), np.uint8), np.full((48, 64), -1), ["a"])


def test_without_a_camera_a_photo_of_another_size_than_the_default_render_is_refused(tmp_path):
    """No camera given: the overlay renders the render stage's default 640x480 view, so a 320x240
    photo is refused (it used to be re-rendered at the photo's size with a 60 deg guess)."""
    scene = valid_scene()
    save_scenes(tmp_path / "scenes.json", [scene])
    Image.fromarray(np.zeros((240, 320, 3), np.uint8)).save(tmp_path / "live.png")
    with pytest.raises(RenderError, match="320x240 but the reference render is 640x480"):
        overlay_stage(tmp_path / "scenes.json", scene.scene_id, tmp_path / "live.png", tmp_path / "overlay.png")

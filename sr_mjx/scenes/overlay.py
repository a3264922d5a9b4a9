"""Set-up overlay: a photo from the real camera blended with the scene's reference render, each
object's outline (from the render's segmentation) drawn on top and labelled, so a person can nudge
the real objects until their silhouettes fill the outlines.

The photo must come from a camera at the render's pose with the render's intrinsics (the camera
JSON the render wrote, or the real camera's calibration given as one); its size must be the
render's (without a camera: the render stage's default view, 640 x 480 at 60 deg).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..common.errors import RenderError
from ..common.files import atomic_write_png


def object_outlines(segmentation: np.ndarray, n_objects: int, width_px: int = 1) -> np.ndarray:
    """(H, W) int32: object index on each object's boundary pixels (a pixel of object i with a
    4-neighbour that is not i, thickened inwards to ``width_px``), -1 elsewhere."""
    from scipy.ndimage import binary_erosion

    seg = np.asarray(segmentation)
    out = np.full(seg.shape, -1, dtype=np.int32)
    cross = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], bool)
    for i in range(n_objects):
        mask = seg == i
        if not mask.any():
            continue
        edge = mask & ~binary_erosion(mask, structure=cross, iterations=width_px, border_value=0)
        out[edge] = i
    return out


def blend_overlay(reference_rgb: np.ndarray, live_rgb: np.ndarray, segmentation: np.ndarray, names: list[str], alpha: float = 0.5,
                  outline_px: int = 2) -> np.ndarray:
    """(H, W, 3) uint8: ``alpha`` x reference + (1 - alpha) x live, each object's outline in its
    segmentation colour (``render.segmentation_colours``) and its name at the outline's top."""
    from PIL import Image, ImageDraw

    from ..world.render import segmentation_colours

    ref, live = np.asarray(reference_rgb), np.asarray(live_rgb)
    if live.ndim == 3 and live.shape[2] == 4:
        live = live[..., :3]
    if live.shape != ref.shape:
        raise RenderError(f"the live image is {live.shape[1]}x{live.shape[0]} but the reference render is {ref.shape[1]}x{ref.shape[0]}: "
                          "take the photo with the render's camera (same resolution and intrinsics) or pass that camera's JSON")
    if not 0.0 <= alpha <= 1.0:
        raise RenderError(f"alpha must be within [0, 1], got {alpha!r}")
    out = np.round(alpha * ref.astype(np.float64) + (1.0 - alpha) * live.astype(np.float64)).astype(np.uint8)
    colours = segmentation_colours(len(names))
    lines = object_outlines(segmentation, len(names), outline_px)
    out[lines >= 0] = colours[lines[lines >= 0]]
    img = Image.fromarray(out)
    draw = ImageDraw.Draw(img)
    for i, name in enumerate(names):
        v, u = np.nonzero(np.asarray(segmentation) == i)
        if len(u):
            draw.text((float(u.min()), max(0.0, float(v.min()) - 12.0)), name, fill=tuple(int(c) for c in colours[i]))
    return np.asarray(img)


def overlay_stage(scene_file: str | Path, scene_id: int, live_image: str | Path, out_file: str | Path, camera=None, alpha: float = 0.5,
                  ycb_root: str | None = None) -> dict:
    """Render scene ``scene_id`` of ``scene_file`` from ``camera`` (a ``CameraSpec``; None: the
    render stage's own choice), blend it with the photo ``live_image`` and write ``out_file``
    (PNG). Returns what was written and the camera used."""
    from PIL import Image

    from ..world.camera_file import camera_record
    from ..world.render import render
    from .files import load_scenes
    from .images import scene_view

    scenes, _ = load_scenes(scene_file, ycb_root=ycb_root)
    chosen = [s for s in scenes if s.scene_id == scene_id]
    if not chosen:
        raise RenderError(f"scene file {str(scene_file)!r} has no scene {scene_id} (it has {sorted(s.scene_id for s in scenes)})")
    try:
        live = np.asarray(Image.open(live_image).convert("RGB"))
    except OSError as exc:
        raise RenderError(f"cannot read the live image {str(live_image)!r}: {exc}") from None
    # without a camera the render stage's own view at its own size (640 x 480, 60 deg): a photo of
    # another size cannot come from that camera, and blend_overlay refuses it rather than
    # re-rendering at the photo's size with intrinsics the photo was not taken with
    view = scene_view(chosen[0], camera, ycb_root=ycb_root)
    res = render(view.world, view.data, view.camera, what=("rgb", "segmentation"))
    names = [o.object_id for o in chosen[0].objects]
    image = blend_overlay(res.rgb, live, res.segmentation, names, alpha)
    out_file = Path(out_file)
    atomic_write_png(out_file, Image.fromarray(image))
    return {"overlay": str(out_file), "camera": camera_record(view.camera), "objects": names, "not_in_view": view.unframed}

"""The camera JSON: one file per reference image (written by ``scenes.images``), read back by
``sr-mjx scenes render|run|replica|overlay --camera FILE`` so a real camera's calibration (or a
render's own camera) can be used again.

Format (lengths in metres, pixels for intrinsics)::

    {"width": 640, "height": 480, "fx": ..., "fy": ..., "cx": ..., "cy": ...,
     "camera_to_world": [[4 x 4]], "axes": "OpenCV (x right, y down, z forward)", ...}

``camera_to_world`` maps camera coordinates (OpenCV axes) to the world frame (the robot base
frame on the floor, x forward, z up). Other keys (the render's head angles, the objects it could
not frame) are informative and ignored on reading.
"""
from __future__ import annotations

import os

import numpy as np

from ..common.errors import FileFormatError, RenderError
from ..common.files import read_json
from ..common.validate import Field
from .camera import MAX_IMAGE_SIDE, CameraSpec

AXES = "OpenCV (x right, y down, z forward)"


INTRINSICS = ("width", "height", "fx", "fy", "cx", "cy")


INFORMATIVE = ("axes", "head_pan_tilt_rad", "objects_not_fully_in_view", "warning", "source")


class CameraFileError(FileFormatError):
    """A camera JSON that is missing, malformed or describes no valid camera."""


def camera_record(camera: CameraSpec, **extra) -> dict:
    """The JSON object for ``camera`` (plus informative ``extra`` keys from ``INFORMATIVE``)."""
    bad = sorted(set(extra) - set(INFORMATIVE))
    if bad:
        raise RenderError(f"camera record keys {bad} are not part of the camera file format ({INFORMATIVE})")
    rec = {"width": camera.width, "height": camera.height, "fx": camera.fx, "fy": camera.fy, "cx": camera.cx, "cy": camera.cy,
           "camera_to_world": np.round(camera.pose, 9).tolist(), "axes": AXES}  # 1e-9: a rotation rounded to 1e-6 can miss the reader's orthonormality check
    rec.update(extra)
    return rec


def load_camera_file(path: str | os.PathLike) -> CameraSpec:
    """The ``CameraSpec`` a camera JSON describes; errors name the file and the field."""
    where = f"camera file {str(path)!r}"
    root = Field(read_json(path, "camera file", CameraFileError), where, error=CameraFileError)
    f = root.dict(required=(*INTRINSICS, "camera_to_world"), optional=INFORMATIVE)
    width, height = (f[k].int(1, MAX_IMAGE_SIDE) for k in ("width", "height"))
    fx, fy = (f[k].float(0.0, 1e6, unit="px") for k in ("fx", "fy"))
    cx, cy = (f[k].float(-1e6, 1e6, unit="px") for k in ("cx", "cy"))
    if fx <= 0 or fy <= 0:
        root.fail(f"focal lengths must be positive pixels, got fx={fx}, fy={fy}")
    pose = f["camera_to_world"].matrix(4, 4, 4)
    try:
        return CameraSpec(width, height, fx, fy, cx, cy, pose)
    except RenderError as exc:
        root.fail(str(exc))

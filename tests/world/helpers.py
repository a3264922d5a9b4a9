"""The rendering tests' objects, places and camera helpers."""
from __future__ import annotations

import numpy as np

from sr_mjx.common import poses
from sr_mjx.world.camera import CameraSpec

OBJECTS = ("003_cracker_box", "007_tuna_fish_can")


PLACES = ((0.65, -0.15, 0.3), (0.70, 0.20, 0.0))  # x, y, yaw: both in view of the head camera


DOWN_EYE = np.array([1.0, 0.0, 1.75])  # 1 m above the table top, over a free part of it


def down_camera(width=160, height=120, eye=DOWN_EYE):
    # looking straight down; image up = world +x
    return CameraSpec.look_at(eye, eye - [0.0, 0.0, 1.0], up=(1.0, 0.0, 0.0), width=width, height=height, hfov_deg=60.0)


def to_object_frame(points, placed):
    R = poses.matrix_from_quat_wxyz(placed.quat_wxyz)
    return (points - np.asarray(placed.pose[:3])) @ R


def top_face_corners(placed):
    """World corners of the box's upward face (the 4 highest bounding-box corners)."""
    half = placed.model.extents / 2
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    R = poses.matrix_from_quat_wxyz(placed.quat_wxyz)
    world = corners @ R.T + np.asarray(placed.pose[:3])
    return world[np.argsort(world[:, 2])[-4:]]

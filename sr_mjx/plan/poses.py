"""End-effector poses for planning: top-down poses, standoffs, straight-line waypoints and
SceneReplica's grasp order. Poses are 4x4 world-frame matrices of the ``sr_mjx:ee`` site (x =
approach, y = closing direction); metres.
"""
from __future__ import annotations

import math

import numpy as np

from ..common.errors import PlanningError
from ..common.poses import pose_matrix

STANDOFF = 0.10  # m back from the grasp along its approach axis


CARTESIAN_STEP = 0.01  # m between IK waypoints of straight-line moves


MIN_GRASP_HEIGHT = 0.02  # m: grasps whose position is lower above the table top are dropped


def top_down_pose(pos, yaw: float = 0.0) -> np.ndarray:
    """End-effector pose at ``pos`` pointing straight down (x = -z), closing direction at ``yaw``."""
    c, s = math.cos(yaw), math.sin(yaw)
    x, y = np.array([0.0, 0.0, -1.0]), np.array([c, s, 0.0])
    return pose_matrix(pos, np.stack([x, y, np.cross(x, y)], axis=1))


def standoff_pose(grasp: np.ndarray, distance: float = STANDOFF) -> np.ndarray:
    """The grasp pose moved ``distance`` m back along its approach axis (ee x)."""
    T = np.array(grasp, dtype=float)
    T[:3, 3] -= distance * T[:3, 0]
    return T


def order_grasps(grasps_world: np.ndarray, ee_pos, table_top: float, min_height: float = MIN_GRASP_HEIGHT) -> np.ndarray:
    """SceneReplica's grasp order: indices of the grasps whose position (the approach's end
    point) is at least ``min_height`` m above the table top, nearest to ``ee_pos`` first."""
    g = as_grasps(grasps_world)
    keep = np.nonzero(g[:, 2, 3] >= table_top + min_height)[0]
    dist = np.linalg.norm(g[keep, :3, 3] - np.asarray(ee_pos, float), axis=1)
    return keep[np.argsort(dist, kind="stable")]


def as_grasps(grasps_world) -> np.ndarray:
    g = np.asarray(grasps_world, dtype=float)
    if g.ndim == 2:
        g = g[None]
    if g.ndim != 3 or g.shape[1:] != (4, 4) or not np.all(np.isfinite(g)):
        raise PlanningError(f"grasps must be finite (N, 4, 4) world poses, got shape {g.shape}")
    return g


def line_waypoints(p0, direction, distance: float, step: float = CARTESIAN_STEP) -> np.ndarray:
    """Waypoints (W, 3) every ``step`` m (at most) from ``p0`` (excluded) to ``p0 + distance * u``."""
    u = np.asarray(direction, float)
    u = u / np.linalg.norm(u)
    n = max(1, int(math.ceil(distance / step - 1e-9)))
    return np.asarray(p0, float) + np.outer(np.arange(1, n + 1) / n * distance, u)

"""SceneReplica's top-down grasps from the PCA of an object's XY point cloud (model-based: the full
model; model-free: a partial cloud), and the PCA-oriented obstacle boxes of the model-free pipeline.
World frame, metres.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..assets.gripper import GripperSpec, get_gripper
from ..common.errors import SrMjxError
from ..world.collision_policy import CLEARANCE

TIP_CLEARANCE = CLEARANCE + 0.001  # m: lowest fingertip height above the table (the planner keeps 5 mm)


@dataclass(frozen=True)
class TopDownGrasp:
    ok: bool
    reason: str
    pose: np.ndarray  # (4, 4) world ee pose (approach -z)
    width: float  # gripper opening needed (object's minor XY extent + margin), m
    yaw: float  # closing direction angle in the world XY plane, rad


def pca_xy(points: np.ndarray):
    """Centre (2,), major axis (2,), minor axis (2,), extents along them (2,) of the XY cloud."""
    xy = np.asarray(points, float)[:, :2]
    centre = xy.mean(axis=0)
    cov = np.cov((xy - centre).T)
    w, v = np.linalg.eigh(cov)
    major, minor = v[:, 1], v[:, 0]
    proj = (xy - centre) @ np.stack([major, minor], axis=1)
    lo, hi = proj.min(axis=0), proj.max(axis=0)
    centre = centre + major * (lo[0] + hi[0]) / 2 + minor * (lo[1] + hi[1]) / 2
    return centre, major, minor, hi - lo


def topdown_grasp(points_world: np.ndarray, table_z: float, gripper: GripperSpec | str, margin: float = 0.01,
                  tip_clearance: float = TIP_CLEARANCE) -> TopDownGrasp:
    """SceneReplica's top-down grasp from a point cloud of one object (world frame).

    The gripper closes along the minor XY principal axis (width = minor extent + ``margin``).
    Height rule: the fingertips go ``finger_length`` below the object's top, but no lower than
    ``tip_clearance`` (6 mm) above the table, so the fingers pass the planner's 5 mm clearance.
    Low objects need the low fingertips: in trials (YCB, Fetch, 40 perturbed each) the lying
    marker was held 0/40 times with the tips 1 cm up, 22/40 at 6 mm; the scissors 0/40 and 12/40.
    """
    gripper = get_gripper(gripper) if isinstance(gripper, str) else gripper
    pts = np.asarray(points_world, float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 5 or not np.all(np.isfinite(pts)):
        raise SrMjxError(f"top-down grasp needs at least 5 finite points of shape (n, 3), got {pts.shape}")
    centre, major, minor, ext = pca_xy(pts)
    width = float(ext[1] + margin)
    top = float(pts[:, 2].max())
    tip_z = max(table_z + tip_clearance, top - gripper.finger_length)
    site_z = tip_z + gripper.fingertip_x  # the approach points down: tips are fingertip_x below the site
    yaw = float(np.arctan2(minor[1], minor[0]))
    x = np.array([0.0, 0.0, -1.0])
    y = np.array([minor[0], minor[1], 0.0])
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = x, y, np.cross(x, y)
    T[:3, 3] = [centre[0], centre[1], site_z]
    if width > gripper.max_opening:
        return TopDownGrasp(False, f"object is {ext[1]:.3f} m wide across its minor axis; the {gripper.name} gripper opens {gripper.max_opening} m", T, width, yaw)
    return TopDownGrasp(True, "ok", T, width, yaw)


def pca_obstacle_box(points_world: np.ndarray, table_z: float):
    """Model-free obstacle: the PCA-oriented XY box of a partial cloud, extruded from the table to
    its highest point. Returns (centre (3,), half extents (3,), yaw rad)."""
    centre, major, _, ext = pca_xy(points_world)
    top = float(np.max(np.asarray(points_world)[:, 2]))
    half = np.array([ext[0] / 2, ext[1] / 2, (top - table_z) / 2])
    return np.array([centre[0], centre[1], table_z + half[2]]), half, float(np.arctan2(major[1], major[0]))

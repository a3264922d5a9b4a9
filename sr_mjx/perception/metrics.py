"""Pose-error metrics of the PoseCNN / YCB-Video conventions: ADD (mean distance between the
model points under the two poses), ADD-S (mean distance to the nearest point of the other
transformed model, for symmetric objects), rotation and translation error. Points in the object
frame (m); poses 4x4 object -> world. Pure numpy / scipy.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

_POINTS: dict = {}  # (object id, source, mesh file) -> model points


MODEL_POINTS = 1000  # ADD / ADD-S model points per object
MODEL_POINTS_SEED = 0


def model_points(model, n: int = MODEL_POINTS) -> np.ndarray:
    """``n`` points (object frame, m) spread uniformly by area over the object's visual mesh, with
    a fixed seed: the ADD / ADD-S model points. (The mesh's vertices would not do: a box proxy has
    8, so a slide along a face, which ADD-S should forgive, counted in full.) The points' spacing
    leaves ADD-S a floor of a few mm: a 1 cm slide along the cracker-box proxy's longest edge
    scores 6.2 mm (5.2 mm with 2,000 points, 2.4 mm with 100,000: the slide's own share)."""
    import trimesh

    key = (model.object_id, model.source, model.mesh_path, n)
    if key not in _POINTS:
        points, _ = trimesh.sample.sample_surface(model.visual, n, seed=MODEL_POINTS_SEED)
        _POINTS[key] = np.asarray(points, float)
    return _POINTS[key]


def _apply(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ T[:3, :3].T + T[:3, 3]


def add(points: np.ndarray, T_true: np.ndarray, T_est: np.ndarray) -> float:
    """ADD (m): mean over model points x of |T_true x - T_est x|."""
    return float(np.linalg.norm(_apply(T_true, points) - _apply(T_est, points), axis=1).mean())


def add_s(points: np.ndarray, T_true: np.ndarray, T_est: np.ndarray) -> float:
    """ADD-S (m): mean over the truly placed points of the distance to the nearest point of the
    model at the estimated pose."""
    d, _ = cKDTree(_apply(T_est, points)).query(_apply(T_true, points), k=1)
    return float(np.mean(d))


def rotation_error(T_true: np.ndarray, T_est: np.ndarray) -> float:
    """Angle (rad) of the rotation between the two orientations."""
    c = (np.trace(T_est[:3, :3] @ T_true[:3, :3].T) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def translation_error(T_true: np.ndarray, T_est: np.ndarray) -> float:
    """Distance (m) between the two positions."""
    return float(np.linalg.norm(T_true[:3, 3] - T_est[:3, 3]))


def estimate_metrics(points: np.ndarray, true_pose, estimated_pose, symmetry_axis: np.ndarray | None = None) -> dict:
    """Every metric of one estimate (poses ``[x y z qx qy qz qw]``; None: missed), rounded to
    0.01 mm / 0.01 deg: ``{"missed", "add_m", "add_s_m", "rotation_deg", "translation_m"}``.
    With the object's ``symmetry_axis`` (object frame, ``symmetry.symmetry_axis``) the rotation
    error ignores turns about it."""
    from ..common.poses import xyzquat_to_pose
    from .symmetry import symmetric_rotation_error

    if estimated_pose is None:
        return {"missed": True, "add_m": None, "add_s_m": None, "rotation_deg": None, "translation_m": None}
    T, E = xyzquat_to_pose(true_pose), xyzquat_to_pose(estimated_pose)
    return {"missed": False, "add_m": round(add(points, T, E), 5), "add_s_m": round(add_s(points, T, E), 5),
            "rotation_deg": round(float(np.degrees(symmetric_rotation_error(T, E, symmetry_axis))), 2),
            "translation_m": round(translation_error(T, E), 5)}

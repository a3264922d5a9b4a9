"""Pose conventions shared by every stage.

- Files store poses as ``[x, y, z, qx, qy, qz, qw]`` (SceneReplica's order, quaternion last, x-first).
- MuJoCo's quaternions are ``[w, x, y, z]``: used only inside, through the two converters here.
- In code a pose is a 4x4 homogeneous matrix (metres; the rotation's columns are the frame's axes).
"""
from __future__ import annotations

import mujoco
import numpy as np

from .errors import SrMjxError


def quat_wxyz_from_matrix(rot: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) -> unit quaternion in MuJoCo's ``[w, x, y, z]`` order."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(rot, dtype=np.float64).ravel())
    return q


def matrix_from_quat_wxyz(q) -> np.ndarray:
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, dtype=np.float64))
    return m.reshape(3, 3)


def quat_angle_deg(qa_wxyz: np.ndarray, qb_wxyz: np.ndarray) -> np.ndarray:
    """Angle (deg) of the rotation between quaternions ``qa`` and ``qb`` (``[..., 4]``, either
    order of components as long as both share it; need not be unit), over the last axis."""
    d = np.abs(np.sum(qa_wxyz * qb_wxyz, axis=-1)) / (np.linalg.norm(qa_wxyz, axis=-1) * np.linalg.norm(qb_wxyz, axis=-1))
    return np.degrees(2 * np.arccos(np.clip(d, -1, 1)))


def pose_to_xyzquat(T: np.ndarray) -> list[float]:
    q = quat_wxyz_from_matrix(T[:3, :3])
    return [float(v) for v in (*T[:3, 3], q[1], q[2], q[3], q[0])]


def xyzquat_to_pose(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    if v.shape != (7,) or not np.all(np.isfinite(v)):
        raise SrMjxError(f"a pose must be 7 finite numbers [x y z qx qy qz qw], got {v.tolist()}")
    n = float(np.linalg.norm(v[3:]))
    if n < 1e-9:
        raise SrMjxError(f"a pose's quaternion [qx qy qz qw] must not be zero, got {v[3:].tolist()} (|q| = {n:.3g})")
    T = np.eye(4)
    T[:3, :3] = matrix_from_quat_wxyz(np.array([v[6], v[3], v[4], v[5]]) / n)
    T[:3, 3] = v[:3]
    return T


def pose_matrix(pos, rot=None) -> np.ndarray:
    """4x4 pose from a position (3,) m and a rotation (3, 3) (identity by default)."""
    T = np.eye(4)
    T[:3, 3] = pos
    if rot is not None:
        T[:3, :3] = rot
    return T

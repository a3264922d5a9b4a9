"""Pose-estimate error models for the benchmark's perception step: ``oracle`` (the simulated truth)
and a Gaussian model (translation noise in the table plane and height, rotation noise about a
random axis, and a miss probability). Poses are ``[x y z qx qy qz qw]`` in the world frame,
metres; angles in radians. Pure numpy: the same seed gives the same estimates.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.errors import SrMjxError
from ..common.poses import pose_to_xyzquat, xyzquat_to_pose


@dataclass(frozen=True)
class PoseNoise:
    """Gaussian pose error: position error N(0, ``sigma_xy``) per table axis and N(0, ``sigma_z``)
    in height (m); orientation error a rotation by |N(0, ``sigma_rot``)| rad about a uniformly random
    axis (``yaw_only``: N(0, ``sigma_rot``) about the vertical, the grasp trials' model); each object
    missed (no estimate) with ``miss_prob``."""

    sigma_xy: float = 0.0
    sigma_z: float = 0.0
    sigma_rot: float = 0.0
    miss_prob: float = 0.0
    yaw_only: bool = False

    def __post_init__(self):
        for name in ("sigma_xy", "sigma_z", "sigma_rot"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0.0 <= v <= 1.0):
                raise SrMjxError(f"pose noise {name} must lie in [0, 1] (m or rad), got {v}")
        if not 0.0 <= self.miss_prob <= 1.0:
            raise SrMjxError(f"pose noise miss_prob must lie in [0, 1], got {self.miss_prob}")

    @property
    def is_oracle(self) -> bool:
        return self.sigma_xy == self.sigma_z == self.sigma_rot == self.miss_prob == 0.0

    def to_dict(self) -> dict:
        return {"sigma_xy_m": self.sigma_xy, "sigma_z_m": self.sigma_z, "sigma_rot_rad": self.sigma_rot, "miss_prob": self.miss_prob,
                "yaw_only": self.yaw_only}


ORACLE = PoseNoise()


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """3x3 rotation by ``angle`` rad about the unit ``axis`` (Rodrigues)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def estimate_poses(true_poses, noise: PoseNoise, rng: np.random.Generator) -> list[np.ndarray | None]:
    """One estimate per true pose (n, 7): a perturbed pose, or None for a miss. The object's
    rotation error is applied about its own centre (world axes), so the estimate's position
    error is exactly the drawn translation."""
    out: list[np.ndarray | None] = []
    for p in np.asarray(true_poses, float).reshape(-1, 7):
        miss = rng.random() < noise.miss_prob
        dxy = rng.normal(0.0, noise.sigma_xy, 2) if noise.sigma_xy else np.zeros(2)
        dz = rng.normal(0.0, noise.sigma_z) if noise.sigma_z else 0.0
        if noise.yaw_only:
            axis = np.array([0.0, 0.0, 1.0])
        else:
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
        angle = rng.normal(0.0, noise.sigma_rot) if noise.sigma_rot else 0.0
        if not noise.yaw_only:  # about a uniformly random axis the sign carries no information
            angle = abs(angle)
        if miss:
            out.append(None)
            continue
        T = xyzquat_to_pose(p)
        T[:3, :3] = rotation_about(axis, angle) @ T[:3, :3]
        T[:3, 3] += [dxy[0], dxy[1], dz]
        out.append(np.asarray(pose_to_xyzquat(T), float))
    return out

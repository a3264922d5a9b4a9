"""Pose-estimate error models for the benchmark's perception step: ``oracle`` (the simulated truth)
and a Gaussian model (translation noise in the table plane and height, rotation noise about a
random axis, and a miss probability), optionally scaled by how much of the object the robot's
camera sees (``perception.visibility``: an object half hidden behind others gets twice the
error; below ``min_visible`` it is missed). Poses are ``[x y z qx qy qz qw]`` in the world frame,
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
    missed (no estimate) with ``miss_prob``. ``visibility_scaled``: every sigma divided by the
    object's visible fraction f, floored at ``VISIBILITY_FLOOR`` (so at most 4x), and an object with
    f < ``min_visible`` missed."""

    sigma_xy: float = 0.0
    sigma_z: float = 0.0
    sigma_rot: float = 0.0
    miss_prob: float = 0.0
    yaw_only: bool = False
    visibility_scaled: bool = False
    min_visible: float = 0.0

    def __post_init__(self):
        for name in ("sigma_xy", "sigma_z", "sigma_rot"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0.0 <= v <= 1.0):
                raise SrMjxError(f"pose noise {name} must lie in [0, 1] (m or rad), got {v}")
        for name in ("miss_prob", "min_visible"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0.0 <= v <= 1.0):
                raise SrMjxError(f"pose noise {name} must lie in [0, 1], got {v}")
        if self.min_visible and not self.visibility_scaled:
            raise SrMjxError("pose noise min_visible needs visibility_scaled")

    @property
    def is_oracle(self) -> bool:
        return self.sigma_xy == self.sigma_z == self.sigma_rot == self.miss_prob == 0.0

    def to_dict(self) -> dict:
        d = {"sigma_xy_m": self.sigma_xy, "sigma_z_m": self.sigma_z, "sigma_rot_rad": self.sigma_rot, "miss_prob": self.miss_prob,
             "yaw_only": self.yaw_only}
        if self.visibility_scaled:  # only where set, so the settings of earlier runs still compare equal
            d.update(visibility_scaled=True, min_visible=self.min_visible)
        return d


ORACLE = PoseNoise()
VISIBILITY_FLOOR = 0.25  # visible fractions below this scale the error as this one does (4x)


def visibility_scale(fraction: float) -> float:
    """How much a ``visibility_scaled`` model's sigmas grow for an object with this visible
    fraction: 1 / max(fraction, ``VISIBILITY_FLOOR``)."""
    return 1.0 / max(float(fraction), VISIBILITY_FLOOR)


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """3x3 rotation by ``angle`` rad about the unit ``axis`` (Rodrigues)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def estimate_poses(true_poses, noise: PoseNoise, rng: np.random.Generator, visible=None) -> list[np.ndarray | None]:
    """One estimate per true pose (n, 7): a perturbed pose, or None for a miss. The object's
    rotation error is applied about its own centre (world axes), so the estimate's position
    error is exactly the drawn translation. ``visible`` (n,): the objects' visible fractions,
    needed by a ``visibility_scaled`` model (the draws are the same; only their scale changes)."""
    poses = np.asarray(true_poses, float).reshape(-1, 7)
    if noise.visibility_scaled:
        if visible is None or len(visible) != len(poses):
            raise SrMjxError("a visibility-scaled pose noise model needs one visible fraction per object")
        scales = [visibility_scale(f) for f in visible]
    else:
        scales = [1.0] * len(poses)
    out: list[np.ndarray | None] = []
    for k, p in enumerate(poses):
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
        if miss or (noise.visibility_scaled and visible[k] < noise.min_visible):
            out.append(None)
            continue
        dxy, dz, angle = dxy * scales[k], dz * scales[k], angle * scales[k]
        T = xyzquat_to_pose(p)
        T[:3, :3] = rotation_about(axis, angle) @ T[:3, :3]
        T[:3, 3] += [dxy[0], dxy[1], dz]
        out.append(np.asarray(pose_to_xyzquat(T), float))
    return out

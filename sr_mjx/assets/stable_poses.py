"""Stable resting poses of an object on a plane, predicted by trimesh and verified in MuJoCo.

A pose is a 4x4 transform taking object-frame points to a frame whose z = 0 plane is the support
surface (the object's lowest point touches z = 0). Yaw about z is free: scene generation adds it.
Prediction: trimesh's quasi-static pose probabilities on the convex hull of the collision parts,
with the centre of mass of the parts. Verification: every candidate is dropped from 5 mm in
native MuJoCo (collision parts, object mass) and kept only if its tilt after 1.5 s stays below
``max_tilt_deg``; some predicted poses (e.g. a can on its rim) topple and are dropped.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import trimesh

from ..common.poses import quat_wxyz_from_matrix
from . import mjcf


@dataclass(frozen=True)
class StablePoses:
    transforms: np.ndarray  # (k, 4, 4) object frame -> support frame (z = 0 is the surface)
    probabilities: np.ndarray  # (k,) renormalised over the kept poses, descending
    tilt_deg: np.ndarray  # (k,) tilt measured in the drop test, degrees

    def __len__(self) -> int:
        return len(self.probabilities)


def parts_center_of_mass(parts: list[trimesh.Trimesh]) -> np.ndarray:
    vols = np.array([p.volume for p in parts])
    coms = np.array([p.center_mass for p in parts])
    return (coms * vols[:, None]).sum(0) / vols.sum()


def predict_stable_poses(parts: list[trimesh.Trimesh]) -> tuple[np.ndarray, np.ndarray]:
    """trimesh's stable poses of the hull of ``parts``: (transforms (k,4,4), probabilities (k,))."""
    hull = trimesh.convex.convex_hull(np.vstack([p.vertices for p in parts]))
    transforms, probs = hull.compute_stable_poses(
        center_mass=parts_center_of_mass(parts), sigma=0.0, n_samples=1, threshold=0.0
    )
    return np.asarray(transforms), np.asarray(probs)


def drop_test_tilt(
    parts: list[trimesh.Trimesh], mass: float, transforms: np.ndarray, seconds: float = 1.5, drop_height: float = 0.005
) -> np.ndarray:
    """Tilt (degrees) of the object's up axis after dropping it in each pose onto a plane.

    All poses are simulated in one native MuJoCo model, 1 m apart so they never touch.
    """
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    floor = spec.worldbody.add_geom()
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = np.array([0.0, 0.0, 1.0])
    mjcf.set_static_collision(floor)
    for i, T in enumerate(transforms):
        pos = T[:3, 3] + np.array([1.0 * i, 0.0, drop_height])
        mjcf.add_object_body(spec, f"obj{i}", parts, mass, pos, quat_wxyz_from_matrix(T[:3, :3]))
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=int(round(seconds / model.opt.timestep)))
    tilts = np.empty(len(transforms))
    for i, T in enumerate(transforms):
        r_final = data.xmat[model.body(f"obj{i}").id].reshape(3, 3)
        up_pred = T[:3, :3].T @ np.array([0.0, 0.0, 1.0])  # world up, in object frame
        up_final = r_final.T @ np.array([0.0, 0.0, 1.0])
        c = np.clip(up_pred @ up_final, -1.0, 1.0)
        tilts[i] = np.degrees(np.arccos(c)) if np.all(np.isfinite(r_final)) else 180.0
    return tilts


def compute_stable_poses(
    parts: list[trimesh.Trimesh],
    mass: float,
    min_probability: float = 0.02,
    max_poses: int = 8,
    max_tilt_deg: float = 5.0,
) -> StablePoses:
    """Predicted poses with probability >= ``min_probability`` that survive the drop test."""
    transforms, probs = predict_stable_poses(parts)
    order = np.argsort(-probs)
    keep = [i for i in order if probs[i] >= min_probability][:max_poses]
    if not keep:
        keep = [int(order[0])]
    transforms, probs = transforms[keep], probs[keep]
    tilts = drop_test_tilt(parts, mass, transforms)
    ok = tilts <= max_tilt_deg
    if not ok.any():  # keep the best one so every object has a pose; its tilt is recorded
        ok = tilts == tilts.min()
    probs = probs[ok] / probs[ok].sum()
    return StablePoses(transforms[ok], probs, tilts[ok])

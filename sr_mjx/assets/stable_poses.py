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


def surface_samples(parts: list[trimesh.Trimesh], n: int, seed: int) -> np.ndarray:
    """``n`` points (object frame) spread over the union of the parts' surfaces by area."""
    areas = np.array([p.area for p in parts])
    counts = np.maximum(1, np.round(n * areas / areas.sum()).astype(int))
    return np.concatenate([trimesh.sample.sample_surface(p, int(k), seed=seed + i)[0] for i, (p, k) in enumerate(zip(parts, counts))])


def same_up_to_yaw(a: np.ndarray, b: np.ndarray, tol: float, yaw_steps: int = 120) -> bool:
    """Whether two support-frame point clouds of one object (the same object-frame samples under
    two resting poses) are one shape on the table up to a turn about the vertical and a shift
    along the table: within ``tol`` m mean nearest-neighbour distance both ways after the best
    turn. Rotations only, so mirror images stay apart (scissors on one face or the other)."""
    from scipy.spatial import cKDTree

    if abs(a[:, 2].max() - b[:, 2].max()) > 2 * tol:  # different heights
        return False
    a, b = a - np.r_[a[:, :2].mean(0), 0.0], b - np.r_[b[:, :2].mean(0), 0.0]
    ra, rb = np.hypot(a[:, 0], a[:, 1]), np.hypot(b[:, 0], b[:, 1])
    if abs(np.sort(ra).mean() - np.sort(rb).mean()) > tol:  # yaw-invariant: mean radius
        return False
    tree_b = cKDTree(b)
    best, best_yaw = np.inf, 0.0
    for yaw in np.linspace(0.0, 2 * np.pi, yaw_steps, endpoint=False):
        c, s = np.cos(yaw), np.sin(yaw)
        d = tree_b.query(a @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T)[0].mean()
        if d < best:
            best, best_yaw = d, yaw
    if best > tol:
        return False
    c, s = np.cos(best_yaw), np.sin(best_yaw)
    return bool(cKDTree(a @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T).query(b)[0].mean() < tol)


def equivalence_tolerance(parts: list[trimesh.Trimesh], n: int = 1500) -> float:
    """The mean point distance (m) under which two poses' clouds of ``n`` surface samples are one
    pose (``same_up_to_yaw``): twice the sampling noise (two independent samples' mean
    nearest-neighbour distance) plus 0.5 mm."""
    from scipy.spatial import cKDTree

    return 2.0 * float(cKDTree(surface_samples(parts, n, 1)).query(surface_samples(parts, n, 0))[0].mean()) + 0.0005


def merge_equivalent(parts: list[trimesh.Trimesh], transforms: np.ndarray, probs: np.ndarray, n: int = 1500) -> tuple[np.ndarray, np.ndarray]:
    """Predicted poses grouped by ``same_up_to_yaw`` (so a pose that differs from another only by
    a turn about the vertical, or by the object's own symmetry, is not a second pose): one
    representative per group, its most probable member, with the group's summed probability, at
    ``equivalence_tolerance``."""
    pts = surface_samples(parts, n, 0)
    tol = equivalence_tolerance(parts, n)
    clouds = [pts @ T[:3, :3].T + T[:3, 3] for T in transforms]
    reps, mass = [], []
    for i in np.argsort(-probs):
        for k, r in enumerate(reps):
            if same_up_to_yaw(clouds[r], clouds[i], tol):
                mass[k] += float(probs[i])
                break
        else:
            reps.append(int(i))
            mass.append(float(probs[i]))
    return transforms[reps], np.asarray(mass)


def compute_stable_poses(
    parts: list[trimesh.Trimesh],
    mass: float,
    min_probability: float = 0.02,
    max_poses: int = 8,
    max_tilt_deg: float = 5.0,
) -> StablePoses:
    """Distinct predicted poses (``merge_equivalent``: poses that differ only by a turn about the
    vertical or the object's own symmetry are one, their probabilities summed) with probability
    >= ``min_probability`` that survive the drop test."""
    transforms, probs = merge_equivalent(parts, *predict_stable_poses(parts))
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

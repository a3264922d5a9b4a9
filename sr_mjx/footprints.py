"""Object footprints on the table and the exact 2-D overlap test (separating axes), in JAX.

A footprint is the convex hull of an object's collision geometry projected on the table plane
when it rests in one stable pose with yaw 0, relative to the object's XY position: an (K, 2)
polygon, counter-clockwise, padded to ``MAX_VERTICES`` by repeating its last vertex (padded edges
have zero length and are masked out of the test). Metres.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from scipy.spatial import ConvexHull

from .convex import farthest_point_indices
from .objects import ObjectModel

MAX_VERTICES = 12


def footprint_polygon(model: ObjectModel, pose_index: int) -> np.ndarray:
    """(MAX_VERTICES, 2) footprint of ``model`` in stable pose ``pose_index`` (object XY origin at 0)."""
    T = model.stable_poses.transforms[pose_index]
    pts = np.vstack([p.vertices for p in model.collision_parts]) @ T[:3, :3].T + T[:3, 3]
    xy = pts[:, :2]
    hull = xy[ConvexHull(xy).vertices]  # counter-clockwise
    if len(hull) > MAX_VERTICES:  # keep the extreme points in their hull order
        keep = np.sort(farthest_point_indices(hull, MAX_VERTICES))
        hull = hull[keep]
    pad = np.repeat(hull[-1:], MAX_VERTICES - len(hull), axis=0)
    return np.vstack([hull, pad])


def transform_polygon(poly, xy, yaw):
    """Rotate a footprint by ``yaw`` and move it to ``xy`` (pure JAX)."""
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    R = jnp.array([[c, -s], [s, c]])
    return poly @ R.T + xy


def _axes(poly):
    edges = jnp.roll(poly, -1, axis=0) - poly
    length = jnp.linalg.norm(edges, axis=1)
    normals = jnp.stack([edges[:, 1], -edges[:, 0]], axis=1) / jnp.maximum(length, 1e-12)[:, None]
    return normals, length > 1e-9


def polygons_overlap(a, b, clearance: float = 0.0):
    """True when convex polygons ``a`` and ``b`` (K, 2) come closer than ``clearance`` m along every
    edge normal of either (separating axis theorem; a gap >= clearance on one axis separates)."""
    na, va = _axes(a)
    nb, vb = _axes(b)
    normals = jnp.concatenate([na, nb])
    valid = jnp.concatenate([va, vb])
    pa, pb = a @ normals.T, b @ normals.T  # (K, 2K)
    gap = jnp.maximum(pb.min(0) - pa.max(0), pa.min(0) - pb.max(0))
    separated = jnp.any(valid & (gap >= clearance))
    return ~separated


def polygons_overlap_np(a: np.ndarray, b: np.ndarray, clearance: float = 0.0) -> bool:
    """numpy twin of ``polygons_overlap`` (used by tests and the sequential baseline)."""
    return bool(jax.device_get(polygons_overlap(jnp.asarray(a), jnp.asarray(b), clearance)))

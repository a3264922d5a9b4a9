"""Convex geometry helpers: vertex-bounded hulls, farthest point sampling, decomposition.

All functions work in the object frame (metres) and are pure numpy; nothing here touches disk.
"""
from __future__ import annotations

import numpy as np
import trimesh

from ..common.errors import MeshError


def farthest_point_indices(points: np.ndarray, count: int, start: int | None = None) -> np.ndarray:
    """Indices of ``count`` points chosen by farthest point sampling (greedy max-min distance).

    Starts at ``start`` or, by default, at the point farthest from the centroid (deterministic).
    """
    points = np.asarray(points, dtype=np.float64)
    n = len(points)
    if count >= n:
        return np.arange(n)
    if start is None:
        start = int(np.argmax(np.linalg.norm(points - points.mean(0), axis=1)))
    chosen = np.empty(count, dtype=np.int64)
    chosen[0] = start
    dist = np.linalg.norm(points - points[start], axis=1)
    for i in range(1, count):
        nxt = int(np.argmax(dist))
        chosen[i] = nxt
        dist = np.minimum(dist, np.linalg.norm(points - points[nxt], axis=1))
    return chosen


def bounded_hull(points: np.ndarray, max_vertices: int) -> trimesh.Trimesh:
    """Convex hull of ``points`` with at most ``max_vertices`` vertices.

    When the exact hull has more, its vertices are thinned by farthest point sampling (which keeps
    the extremes) and the hull is recomputed: a slightly inner approximation, error well under a
    millimetre for 64 vertices on YCB-sized objects.
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 4:
        raise MeshError(f"need at least 4 points of shape (n, 3) for a hull, got {points.shape}")
    if not np.all(np.isfinite(points)):
        raise MeshError("hull points contain NaN or inf")
    try:
        hull = trimesh.convex.convex_hull(points)
    except Exception as exc:  # qhull raises on flat or degenerate input
        raise MeshError(f"degenerate geometry, no 3-D convex hull: {exc}") from exc
    if len(hull.vertices) > max_vertices:
        keep = farthest_point_indices(hull.vertices, max_vertices)
        hull = trimesh.convex.convex_hull(hull.vertices[keep])
    if hull.volume <= 1e-9:
        raise MeshError(f"convex hull has no volume ({hull.volume:.3g} m^3)")
    return hull


def decompose(mesh: trimesh.Trimesh, max_parts: int, max_vertices: int, seed: int = 0) -> list[trimesh.Trimesh]:
    """Approximate convex decomposition with CoACD, each part then vertex-bounded."""
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)),
        threshold=0.08,
        max_convex_hull=max_parts,
        preprocess_resolution=30,
        resolution=1000,
        mcts_iterations=60,
        mcts_max_depth=2,
        seed=seed,
    )
    hulls = []
    for verts, _faces in parts:
        try:
            hulls.append(bounded_hull(verts, max_vertices))
        except MeshError:
            continue  # a sliver part: its volume is covered by its neighbours
    if not hulls:
        raise MeshError("convex decomposition produced no usable part")
    return hulls

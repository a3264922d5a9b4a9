"""Convex geometry helpers: vertex-bounded hulls, farthest point sampling, decomposition.

All functions work in the object frame (metres) and are pure numpy; nothing here touches disk.
"""
from __future__ import annotations

import numpy as np
import trimesh

from ..common.errors import MeshError, SrMjxError


def farthest_point_indices(points: np.ndarray, count: int, start: int | None = None) -> np.ndarray:
    """Indices of ``count`` points chosen by farthest point sampling (greedy max-min distance).

    Starts at ``start`` or, by default, at the point farthest from the centroid (deterministic).
    ``count`` 0 gives no index; a negative ``count`` is an error.
    """
    points = np.asarray(points, dtype=np.float64)
    n = len(points)
    if int(count) != count or count < 0:
        raise SrMjxError(f"farthest point sampling needs a count of 0 or more points, got {count!r}")
    if count == 0:
        return np.zeros(0, dtype=np.int64)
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


def bounded_hull(points: np.ndarray, max_vertices: int, start: int = 12) -> trimesh.Trimesh:
    """Convex hull of ``points`` with at most ``max_vertices`` vertices, an inner approximation
    built greedily: ``start`` extreme vertices (farthest point sampling), then, one at a time,
    the exact hull's vertex farthest outside the current hull, until ``max_vertices`` or until
    every vertex is inside (the worst-case error is what each step removes; thinning by farthest
    point sampling alone cut a thin banana part's ends by centimetres).
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 4:
        raise MeshError(f"need at least 4 points of shape (n, 3) for a hull, got {points.shape}")
    if not np.all(np.isfinite(points)):
        raise MeshError("hull points contain NaN or inf")
    try:
        hull = trimesh.convex.convex_hull(points)
        if len(hull.vertices) > max_vertices:
            V = np.asarray(hull.vertices)
            keep = list(farthest_point_indices(V, min(start, max_vertices)))
            while len(keep) < max_vertices:
                h = trimesh.convex.convex_hull(V[keep])
                offset = np.einsum("ij,ij->i", h.face_normals, h.triangles[:, 0])
                outside = (V @ h.face_normals.T - offset).max(axis=1)
                outside[keep] = -np.inf
                j = int(np.argmax(outside))
                if outside[j] <= 1e-6:
                    break
                keep.append(j)
            hull = trimesh.convex.convex_hull(V[keep])
    except MeshError:
        raise
    except Exception as exc:  # qhull raises on flat or degenerate input
        raise MeshError(f"degenerate geometry, no 3-D convex hull: {exc}") from exc
    if hull.volume <= 1e-9:
        raise MeshError(f"convex hull has no volume ({hull.volume:.3g} m^3)")
    return hull


def decompose(mesh: trimesh.Trimesh, max_parts: int, max_vertices: int, seed: int = 0) -> list[trimesh.Trimesh]:
    """Approximate convex decomposition of a solid with CoACD (concavity threshold 0.02, at most
    ``max_parts`` parts), each part then vertex-bounded."""
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)),
        threshold=0.02,
        max_convex_hull=max_parts,
        preprocess_resolution=100,
        resolution=1000,
        mcts_iterations=30,
        mcts_max_depth=3,
        seed=seed,
    )
    return _usable([v for v, _ in parts], max_vertices, "convex decomposition")


def surface_clusters(mesh: trimesh.Trimesh, n_parts: int, max_vertices: int, samples: int = 20000, seed: int = 0) -> list[trimesh.Trimesh]:
    """Convex parts of a thin-walled open object (a bowl, a mug): the surface sampled evenly,
    clustered by k-means into ``n_parts`` patches, one vertex-bounded hull per patch. A patch of a
    thin wall holds both of its faces, so each hull is a slab of the wall and cavities (the bowl's
    inside, the mug's inside and handle) stay open, where a solid decomposition bridges them."""
    from scipy.cluster.vq import kmeans2

    pts, _ = trimesh.sample.sample_surface_even(mesh, samples, seed=seed)
    _, labels = kmeans2(pts, n_parts, minit="++", seed=np.random.default_rng(seed), iter=30)
    return _usable([pts[labels == c] for c in range(n_parts) if np.sum(labels == c) >= 8], max_vertices, "surface clustering")


def _usable(point_sets, max_vertices: int, what: str) -> list[trimesh.Trimesh]:
    hulls = []
    for pts in point_sets:
        try:
            hulls.append(bounded_hull(pts, max_vertices))
        except MeshError:
            continue  # a sliver part: its volume is covered by its neighbours
    if not hulls:
        raise MeshError(f"{what} produced no usable part")
    return hulls


def collision_parts(mesh: trimesh.Trimesh, method: str, n_parts: int, max_vertices: int) -> list[trimesh.Trimesh]:
    """The convex collision parts of a scan by ``method``: ``"hull"`` (one hull), ``"coacd"``
    (``decompose``) or ``"shell"`` (``surface_clusters``)."""
    if method == "hull":
        return [bounded_hull(mesh.vertices, max_vertices)]
    if method == "coacd":
        return decompose(mesh, n_parts, max_vertices)
    if method == "shell":
        return surface_clusters(mesh, n_parts, max_vertices)
    raise MeshError(f"unknown collision method {method!r}; expected 'hull', 'coacd' or 'shell'")


def inside_any(points: np.ndarray, parts, tol: float = 0.0) -> np.ndarray:
    """Whether points (N, 3) lie inside any convex part (or within ``-tol`` m outside one, for
    ``tol < 0``): the half-space test of each part's faces."""
    inside = np.zeros(len(points), bool)
    for p in parts:
        offset = np.einsum("ij,ij->i", p.face_normals, p.triangles[:, 0])
        inside |= np.all(points @ p.face_normals.T - offset < -tol, axis=1)
    return inside


def surface_deviation(visual: trimesh.Trimesh, parts, n_points: int = 6000, seed: int = 0) -> dict:
    """How far the collision parts' outer surface lies from the scan's surface (one-sided, so an
    open scan is no problem): points sampled on the parts' surfaces by area, those inside or
    within 1 mm of another part dropped (shared faces between parts are not outer surface), and
    their distances to the scan. Returns p50, p95 and max in mm."""
    areas = np.array([p.area for p in parts])
    counts = np.maximum(1, np.round(n_points * areas / areas.sum()).astype(int))
    pts = []
    for i, (part, k) in enumerate(zip(parts, counts)):
        s, _ = trimesh.sample.sample_surface(part, int(k), seed=seed + i)
        others = [q for j, q in enumerate(parts) if j != i]
        pts.append(s[~inside_any(s, others, tol=-1e-3)] if others else s)
    pts = np.concatenate(pts)
    _, dist, _ = trimesh.proximity.closest_point(visual, pts)
    return {f"p{q}_mm": round(float(np.percentile(dist, q)) * 1000, 2) for q in (50, 95)} | {"max_mm": round(float(dist.max()) * 1000, 2)}


def cavity_probes(visual: trimesh.Trimesh, pitch: float = 0.003, min_distance: float = 0.008) -> np.ndarray:
    """Points (N, 3) in the object's open cavities: voxel centres (``pitch`` m) reachable from
    outside the scan (flood fill of the voxelised surface), inside its convex hull by half of
    ``min_distance`` and at least ``min_distance`` m from its surface. A bowl's inside, a mug's
    inside and handle, a clamp's jaws. Works for open scans (the fill follows the surface)."""
    from scipy import ndimage

    vox = visual.voxelized(pitch)
    outside = ~ndimage.binary_fill_holes(np.pad(vox.matrix, 2))
    pts = (np.argwhere(outside) - 2) * pitch + vox.translation
    hull = visual.convex_hull
    offset = np.einsum("ij,ij->i", hull.face_normals, hull.triangles[:, 0])
    pts = pts[np.all(pts @ hull.face_normals.T - offset < -min_distance / 2, axis=1)]
    if not len(pts):
        return pts
    _, dist, _ = trimesh.proximity.closest_point(visual, pts)
    return pts[dist >= min_distance]


def closed_cavity_fraction(visual: trimesh.Trimesh, parts) -> tuple[float, int]:
    """(share of ``cavity_probes`` that some collision part covers, number of probes): 0 when the
    collision geometry keeps every cavity open."""
    probes = cavity_probes(visual)
    if not len(probes):
        return 0.0, 0
    return float(inside_any(probes, parts).mean()), len(probes)

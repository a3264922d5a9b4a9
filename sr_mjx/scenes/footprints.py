"""Object footprints on the table and the exact 2-D overlap test (separating axes), in JAX.

A footprint is a convex polygon that *contains* the convex hull of an object's collision geometry
projected on the table plane when it rests in one stable pose with yaw 0, relative to the object's
XY position: (MAX_VERTICES, 2), counter-clockwise, padded by repeating its last vertex (padded
edges have zero length and are masked out of the test). Hulls with more vertices are reduced to
``MAX_VERTICES`` by an outer simplification (``outer_polygon``), so a footprint never
under-estimates the object: the clearance test stays conservative. Metres.
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from scipy.spatial import ConvexHull

from ..assets.objects import ObjectModel

MAX_VERTICES = 12


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _area(poly: np.ndarray) -> float:
    return 0.5 * float(np.sum(_cross(poly, np.roll(poly, -1, axis=0))))


def _greedy_outer(hull: np.ndarray, k: int) -> np.ndarray:
    """Drop edges one at a time by extending both neighbours until they meet, always the edge
    whose removal adds the least area (only edges whose neighbours converge can go)."""
    poly = [np.asarray(p, float) for p in hull]
    while len(poly) > k:
        n = len(poly)
        best, best_area, best_point = None, np.inf, None
        for i in range(n):
            a, b, c, d = poly[i - 1], poly[i], poly[(i + 1) % n], poly[(i + 2) % n]
            d1, d2 = b - a, d - c
            den = _cross(d1, d2)
            if den <= 1e-15:
                continue
            p = a + (_cross(c - a, d2) / den) * d1  # where the extended edges (a->b) and (c->d) meet
            area = 0.5 * abs(_cross(p - b, c - b))
            if area < best_area:
                best, best_area, best_point = i, area, p
        if best is None:
            break
        poly[best] = best_point
        del poly[(best + 1) % n]
    return np.array(poly)


def _support_outer(hull: np.ndarray, k: int, offset: float) -> np.ndarray:
    """The k-gon of support lines of ``hull`` at k evenly spaced normal directions from ``offset``."""
    ang = offset + 2 * np.pi * np.arange(k) / k
    n = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    h = (hull @ n.T).max(axis=0)
    n2, h2 = np.roll(n, -1, axis=0), np.roll(h, -1)
    den = _cross(n, n2)
    return np.stack([(h * n2[:, 1] - h2 * n[:, 1]) / den, (n[:, 0] * h2 - n2[:, 0] * h) / den], axis=1)


def outer_polygon(hull: np.ndarray, k: int = MAX_VERTICES) -> np.ndarray:
    """A convex CCW polygon of at most ``k`` vertices containing the convex CCW polygon ``hull``:
    the smaller in area of a greedy edge removal and of the best-rotated k-gon of support lines
    (one rotation per hull edge direction). Both only ever enlarge the hull."""
    hull = np.asarray(hull, float)
    if len(hull) <= k:
        return hull
    greedy = _greedy_outer(hull, k)
    options = [greedy] if len(greedy) <= k else []
    e = np.roll(hull, -1, axis=0) - hull
    for a in np.arctan2(e[:, 1], e[:, 0]) - np.pi / 2:  # outward normal angle of each hull edge
        options.append(_support_outer(hull, k, a))
    return min(options, key=_area)


def footprint_hull(model: ObjectModel, pose_index: int) -> np.ndarray:
    """Exact (H, 2) CCW convex hull of the object's collision geometry in stable pose
    ``pose_index``, yaw 0, object XY origin at 0."""
    T = model.stable_poses.transforms[pose_index]
    pts = model.collision_points(T)
    xy = pts[:, :2]
    return xy[ConvexHull(xy).vertices]


def footprint_polygon(model: ObjectModel, pose_index: int) -> np.ndarray:
    """(MAX_VERTICES, 2) outer footprint of ``model`` in stable pose ``pose_index``."""
    poly = outer_polygon(footprint_hull(model, pose_index), MAX_VERTICES)
    pad = np.repeat(poly[-1:], MAX_VERTICES - len(poly), axis=0)
    return np.vstack([poly, pad])


def transform_polygon(poly, xy, yaw):
    """Rotate a footprint by ``yaw`` and move it to ``xy`` (pure JAX)."""
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    R = jnp.array([[c, -s], [s, c]])
    return poly @ R.T + xy


def _edges(poly):
    """Outward unit normals (K, 2), support offsets n.v (K,) and validity (K,) of a CCW polygon."""
    edges = jnp.roll(poly, -1, axis=0) - poly
    length = jnp.linalg.norm(edges, axis=1)
    normals = jnp.stack([edges[:, 1], -edges[:, 0]], axis=1) / jnp.maximum(length, 1e-12)[:, None]
    return normals, jnp.sum(normals * poly, axis=1), length > 1e-9


def polygons_overlap(a, b, clearance: float = 0.0):
    """True when convex CCW polygons ``a`` and ``b`` (K, 2) come closer than ``clearance`` m
    (separating axis theorem: two convex polygons are apart iff one of them has an edge with the
    other entirely on its outer side; only each polygon's vertices against the other's edges are
    projected, 2 K^2 products). Exact for ``clearance`` 0; with a clearance it is exact when an
    edge faces the gap and conservative corner to corner: there it asks ``clearance`` divided by
    the cosine of the angle between the gap and the nearest edge normal, a little more for the
    footprints' obtuse corners, without bound for acute ones (two 11 deg corners tip to tip are refused 9 cm
    apart at a 1 cm clearance)."""
    return overlap_with_edges(a, *_edges(a), b, *_edges(b), clearance)


def footprint_edges(polys: np.ndarray, dtype=np.float32):
    """Outward unit normals (..., K, 2), offsets n . v (..., K) and validity (..., K) of CCW
    polygons (..., K, 2), numpy (the sampler's tables at yaw 0, origin; the numpy SAT twin)."""
    polys = np.asarray(polys, np.float64)
    e = np.roll(polys, -1, axis=-2) - polys
    length = np.linalg.norm(e, axis=-1)
    n = np.stack([e[..., 1], -e[..., 0]], axis=-1) / np.maximum(length, 1e-12)[..., None]
    return n.astype(dtype), np.sum(n * polys, axis=-1).astype(dtype), length > 1e-9


def overlap_with_edges(a, na, da, oka, b, nb, db, okb, clearance: float = 0.0):
    """``polygons_overlap`` with both polygons' edges given (normals, offsets, validity), so
    they are computed once per polygon instead of once per pair."""
    sep_a = jnp.any(oka & ((b @ na.T).min(axis=0) - da >= clearance))
    sep_b = jnp.any(okb & ((a @ nb.T).min(axis=0) - db >= clearance))
    return ~(sep_a | sep_b)


def overlap_of_translates(a, na, da, oka, shifts, b, nb, db, okb, clearance: float = 0.0):
    """(T,) ``overlap_with_edges`` of polygon ``a`` (K, 2) moved by each of ``shifts`` (T, 2) m
    against one polygon ``b``, with ``a``'s edges (normals ``na``, offsets ``da``, validity ``oka``)
    given where ``a`` is unmoved. The same separating-axis test, shared between the shifts: a
    translation t moves every projection on a fixed normal by n . t, so the vertex minima
    min_v (b_v . na_k) and min_v (a_v . nb_k) are computed once per pair of polygons (2 K^2
    products) and each shift costs 4 K instead of 2 K^2."""
    b_on_a = jnp.min(b @ na.T, axis=0)  # (K,) min over b's vertices, per edge of a
    a_on_b = jnp.min(a @ nb.T, axis=0)  # (K,) min over a's (unmoved) vertices, per edge of b
    sep_a = jnp.any(oka[None] & (b_on_a[None] - da[None] - shifts @ na.T >= clearance), axis=1)
    sep_b = jnp.any(okb[None] & (a_on_b[None] + shifts @ nb.T - db[None] >= clearance), axis=1)
    return ~(sep_a | sep_b)


def polygons_overlap_np(a: np.ndarray, b: np.ndarray, clearance: float = 0.0) -> bool:
    """Pure numpy twin of ``polygons_overlap`` (tests and the sequential baseline)."""
    a, b = np.asarray(a, float), np.asarray(b, float)

    def separated(p, q):
        n, d, ok = footprint_edges(p, np.float64)
        return bool(np.any(ok & ((q @ n.T).min(axis=0) - d >= clearance)))

    return not (separated(a, b) or separated(b, a))

"""Rotational symmetry of an object, found from its geometry, and the rotation error that ignores
it: a turn of a can about its own axis changes nothing a camera or a gripper can tell, so it is
no rotation error (SceneReplica's cans, the bowl and the marker).

``symmetry_axis`` tests each principal axis of the object's surface (the eigenvectors of its
exact area-weighted second moment, summed over the triangles, object frame: a surface of
revolution, or a regular prism, has its axis exactly among them, where a PCA of 2,000 samples put
the proxy soup can's 2.7 deg off): the axis is a continuous symmetry axis when turning the surface about it by 30,
60, 90 and 135 deg leaves 99 % of the turned samples within the sampling tolerance of the
surface (99th percentile of the nearest-neighbour distance; tolerance twice that of two
independent samplings plus 1 mm, so a many-sided proxy cylinder counts as round, while a box,
which only a 180 deg turn maps onto itself, and a mug's handle do not). Metres, radians.
"""
from __future__ import annotations

import numpy as np

TEST_ANGLES_DEG = (30.0, 60.0, 90.0, 135.0)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


_AXES: dict = {}  # (object id, source, mesh file) -> axis tuple or None


def symmetry_axis(model) -> np.ndarray | None:
    """The unit axis (object frame, through the surface centroid) about which ``model``'s visual
    surface is rotationally symmetric, or None. Cached per mesh."""
    key = (model.object_id, model.source, model.mesh_path)
    if key not in _AXES:
        _AXES[key] = _axis(model)
    axis = _AXES[key]
    return None if axis is None else np.array(axis)


def _axis(model) -> tuple[float, ...] | None:
    import trimesh
    from scipy.spatial import cKDTree

    mesh = model.visual
    a = np.asarray(trimesh.sample.sample_surface(mesh, 2000, seed=0)[0])
    b = np.asarray(trimesh.sample.sample_surface(mesh, 4000, seed=1)[0])
    c = np.asarray(trimesh.sample.sample_surface(mesh, 4000, seed=2)[0])
    tree = cKDTree(b)
    tol = 2.0 * float(np.percentile(cKDTree(c).query(a)[0], 99)) + 0.001
    centre, second = surface_moments(mesh)
    _, vecs = np.linalg.eigh(second)
    for axis in vecs.T[::-1]:  # largest spread first, as the samples' principal axes were tried
        if all(np.percentile(tree.query((a - centre) @ _rotation(axis, np.radians(t)).T + centre)[0], 99) < tol for t in TEST_ANGLES_DEG):
            return tuple(float(x) for x in axis)
    return None


def surface_moments(mesh) -> tuple[np.ndarray, np.ndarray]:
    """The area-weighted centroid (3,) and central second moment (3, 3) of a triangle surface
    (m, m^2 per unit area), exact: a uniform triangle (a, b, c) of area A contributes
    A / 12 (a a^T + b b^T + c c^T + s s^T), s = a + b + c, to the integral of x x^T."""
    tri = np.asarray(mesh.triangles, float)  # (F, 3, 3)
    area = np.asarray(mesh.area_faces, float)
    total = area.sum()
    centre = (area[:, None] * tri.mean(axis=1)).sum(axis=0) / total
    t = tri - centre
    s = t.sum(axis=1)
    raw = np.einsum("f,fvi,fvj->ij", area, t, t) + np.einsum("f,fi,fj->ij", area, s, s)
    return centre, raw / (12.0 * total)


def symmetric_rotation_error(T_true: np.ndarray, T_est: np.ndarray, axis: np.ndarray | None) -> float:
    """Rotation error (rad) that ignores turns about the object's symmetry ``axis`` (object
    frame): the angle between the axis as the two poses place it; with no axis, the angle of the
    whole relative rotation."""
    if axis is None:
        c = (np.trace(T_est[:3, :3] @ T_true[:3, :3].T) - 1.0) / 2.0
        return float(np.arccos(np.clip(c, -1.0, 1.0)))
    u, v = T_true[:3, :3] @ axis, T_est[:3, :3] @ axis
    return float(np.arccos(np.clip(np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v)), -1.0, 1.0)))

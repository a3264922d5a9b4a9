"""Capsule approximations of robot links, fitted to the links' collision meshes.

Used for the MJX-ready robot (mesh links cost minutes of MJX compile) and for the reach map's
kinematic collision model. Each capsule is given in its body's frame: two end points (m) and a
radius (m); it contains every vertex of the link's collision meshes.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np


@dataclass(frozen=True)
class Capsule:
    body: str
    p0: np.ndarray  # (3,) body frame
    p1: np.ndarray  # (3,) body frame
    radius: float


def fit_capsule(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Smallest-radius capsule along the points' principal axis that contains all points."""
    points = np.asarray(points, dtype=np.float64)
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    axis = vt[0]
    t = (points - centre) @ axis
    radial = np.linalg.norm((points - centre) - np.outer(t, axis), axis=1)
    radius = float(radial.max())
    # Shrink the segment as far as the end caps still cover every point.
    lo_need = t - np.sqrt(np.maximum(radius**2 - radial**2, 0.0))
    hi_need = t + np.sqrt(np.maximum(radius**2 - radial**2, 0.0))
    t0, t1 = float(hi_need.min()), float(lo_need.max())
    if t0 > t1:
        t0 = t1 = 0.5 * (t0 + t1)
    return centre + t0 * axis, centre + t1 * axis, radius


def geom_vertices_in_body(model: mujoco.MjModel, geom_id: int) -> np.ndarray:
    """Vertices of a mesh geom expressed in its body's frame."""
    mesh_id = model.geom_dataid[geom_id]
    start, count = model.mesh_vertadr[mesh_id], model.mesh_vertnum[mesh_id]
    verts = model.mesh_vert[start : start + count]
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.geom_quat[geom_id])
    return verts @ rot.reshape(3, 3).T + model.geom_pos[geom_id]


def mesh_vertices_by_body(model: mujoco.MjModel, bodies: set[str] | None = None) -> dict[str, np.ndarray]:
    """Body name -> (N, 3) vertices (body frame) of its collision meshes, for every body with
    any (only those in ``bodies`` when given), in body order."""
    chunks: dict[int, list[np.ndarray]] = {}
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and model.geom_contype[g] and (bodies is None or model.body(b).name in bodies):
            chunks.setdefault(b, []).append(geom_vertices_in_body(model, g))
    return {model.body(b).name: np.vstack(c) for b, c in sorted(chunks.items())}


@lru_cache(maxsize=8)
def link_capsules(robot_name: str) -> tuple[Capsule, ...]:
    """One capsule per robot body that has mesh collision geoms (robot model, body frames)."""
    from .robots import robot_model

    return tuple(Capsule(body, *fit_capsule(pts)) for body, pts in mesh_vertices_by_body(robot_model(robot_name)).items())


@dataclass(frozen=True)
class LinkBox:
    body: str
    pos: np.ndarray  # (3,) box centre, body frame
    quat_wxyz: np.ndarray  # (4,) box orientation in the body frame
    half_size: np.ndarray  # (3,) m


@lru_cache(maxsize=8)
def hand_boxes(robot_name: str) -> tuple[LinkBox, ...]:
    """One oriented bounding box per collision mesh of the hand bodies (``RobotSpec.hand_bodies``),
    containing its every vertex: for the MJX execution twin, whose hand meets objects and the
    table, where a capsule fitted to a palm mesh bulges centimetres past its faces. Per mesh, not
    per body: the gym Panda's link7 carries the wrist and the hand as two meshes, and one box
    around both stopped the twin's hand 12 mm short of grasps the native hand reached
    (README, "MJX execution")."""
    import trimesh

    from ..common.poses import quat_wxyz_from_matrix
    from .robots import get_robot, robot_model

    model = robot_model(robot_name)
    hand = set(get_robot(robot_name).hand_bodies)
    meshes = [(model.body(int(model.geom_bodyid[g])).name, geom_vertices_in_body(model, g)) for g in range(model.ngeom)
              if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and model.geom_contype[g] and model.body(int(model.geom_bodyid[g])).name in hand]
    out = []
    for body, pts in meshes:
        to_origin, extents = trimesh.bounds.oriented_bounds(pts)
        box_in_body = np.linalg.inv(to_origin)
        out.append(LinkBox(body, box_in_body[:3, 3].copy(), np.asarray(quat_wxyz_from_matrix(box_in_body[:3, :3])), np.asarray(extents, float) / 2))
    return tuple(out)

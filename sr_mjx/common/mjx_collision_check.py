"""MJX's collision distances against native MuJoCo's for one box pressed onto one convex hull (an
object's collision part), over many placements: the checks behind ``common.mjx_convex_fix`` and
``common.mjx_hull_faces`` (``benchmarks/bench_mjx_convex_fix.py``, ``tests/common``).

Frames and units: metres; the hull is re-centred on its centroid at the world origin (the hull's
own frame, unrotated). ``sample_placements`` (a gripper pad) puts the box's thin (closing, local
y) axis along the inward normal of a point sampled uniformly on the hull's surface, spun at random
about that normal and tilted by a few degrees, its face pressed 0 to ``max_depth`` into the hull.
``support_placements`` (a table) tilts a large box's top face at random and presses it 0 to
``max_depth`` into the hull's lowest point along that face's normal: a vertex, an edge or a face
of the hull rests on it (a cylinder's rim, for most tilts).
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from .poses import quat_wxyz_from_matrix


@dataclass(frozen=True)
class Placements:
    """Box poses against one hull: ``pos`` (N, 3) world, ``quat`` (N, 4) wxyz world, and native
    MuJoCo's deepest box-hull distance per pose (``native_dist``, m; negative = penetrating) and
    that contact's normal (``native_normal`` (N, 3), world, from the box to the hull; zero
    without a contact) and native's number of penetrating contact points (``native_count``)."""

    model: mujoco.MjModel
    pos: np.ndarray
    quat: np.ndarray
    native_dist: np.ndarray
    native_normal: np.ndarray
    native_count: np.ndarray


def box_hull_model(hull: trimesh.Trimesh, box_half: np.ndarray) -> mujoco.MjModel:
    """A free-floating mesh hull (its vertices as given, world frame at rest) and a mocap box
    (half-sizes ``box_half``, m)."""
    spec = mujoco.MjSpec()
    spec.add_mesh(name="hull", uservert=np.asarray(hull.vertices).ravel().tolist())
    body = spec.worldbody.add_body(name="object")
    body.add_freejoint()
    body.add_geom(name="hull", type=mujoco.mjtGeom.mjGEOM_MESH, meshname="hull")
    box = spec.worldbody.add_body(name="box", mocap=True)
    box.add_geom(name="box", type=mujoco.mjtGeom.mjGEOM_BOX, size=np.asarray(box_half, float).tolist())
    return spec.compile()


def _centred(hull: trimesh.Trimesh) -> trimesh.Trimesh:
    centred = hull.copy()
    centred.apply_translation(-hull.centroid)
    return centred


def _placed(centred: trimesh.Trimesh, box_half: np.ndarray, pos: np.ndarray, rotations: np.ndarray) -> Placements:
    """The box at ``pos`` (N, 3) with ``rotations`` (N, 3, 3) against ``centred`` at rest, with
    native MuJoCo's deepest box-hull distance (m; inf without contact), its normal and the number
    of penetrating contact points for each."""
    model = box_hull_model(centred, box_half)
    data = mujoco.MjData(model)
    quat = np.array([quat_wxyz_from_matrix(R) for R in rotations])
    dist, normal, count = np.zeros(len(pos)), np.zeros((len(pos), 3)), np.zeros(len(pos), int)
    box = model.geom("box").id
    for i in range(len(pos)):
        data.qpos[:] = [0, 0, 0, 1, 0, 0, 0]
        data.mocap_pos[0], data.mocap_quat[0] = pos[i], quat[i]
        mujoco.mj_forward(model, data)
        contacts = list(data.contact[: data.ncon])
        dist[i] = min((float(c.dist) for c in contacts), default=np.inf)
        count[i] = sum(float(c.dist) < 0 for c in contacts)
        if contacts:
            deepest = min(contacts, key=lambda c: c.dist)
            normal[i] = deepest.frame[:3] * (1.0 if deepest.geom1 == box else -1.0)
    return Placements(model, pos, quat, dist, normal, count)


def sample_placements(hull: trimesh.Trimesh, box_half: np.ndarray, n: int, seed: int = 0, max_depth: float = 0.001,
                      tilt_deg: float = 2.0) -> Placements:
    """``n`` box placements pressed into ``hull`` (see the module docstring), with native MuJoCo's
    distance for each."""
    rng = np.random.default_rng(seed)
    centred = _centred(hull)
    points, faces = trimesh.sample.sample_surface(centred, n, seed=seed)
    half = np.asarray(box_half, float)
    pos, rotations = np.zeros((n, 3)), np.zeros((n, 3, 3))
    for i in range(n):
        normal = centred.face_normals[faces[i]]
        side = np.cross(normal, [0.0, 0.0, 1.0])
        side = side if np.linalg.norm(side) > 1e-3 else np.cross(normal, [1.0, 0.0, 0.0])
        side /= np.linalg.norm(side)
        frame = np.c_[side, normal, np.cross(side, normal)]  # box y along the outward normal
        spin = Rotation.from_rotvec(normal * rng.uniform(-np.pi, np.pi)).as_matrix()
        tilt = Rotation.from_rotvec(rng.normal(0.0, np.radians(tilt_deg), 3)).as_matrix()
        rotations[i] = tilt @ spin @ frame
        pos[i] = points[i] + normal * (half[1] - rng.uniform(0.0, max_depth))
    return _placed(centred, box_half, pos, rotations)


def support_placements(hull: trimesh.Trimesh, box_half: np.ndarray, n: int, seed: int = 0, max_depth: float = 0.002,
                       tilt_deg: tuple[float, float] = (5.0, 85.0)) -> Placements:
    """``n`` placements of a box (half-sizes ``box_half``, local z its top face's normal) under
    ``hull`` (see the module docstring): the top face tilted from the world's +z by an angle drawn
    uniformly in ``tilt_deg`` about a random horizontal axis and spun at random about its normal,
    with native MuJoCo's distance for each."""
    rng = np.random.default_rng(seed)
    centred = _centred(hull)
    vertices = np.asarray(centred.vertices)
    pos, rotations = np.zeros((n, 3)), np.zeros((n, 3, 3))
    for i in range(n):
        heading = rng.uniform(0.0, 2.0 * np.pi)
        axis = np.array([np.cos(heading), np.sin(heading), 0.0])
        tilt = Rotation.from_rotvec(axis * np.radians(rng.uniform(*tilt_deg)))
        rotations[i] = (tilt * Rotation.from_rotvec([0.0, 0.0, rng.uniform(-np.pi, np.pi)])).as_matrix()
        up = rotations[i][:, 2]
        pos[i] = up * (float((vertices @ up).min()) + rng.uniform(0.0, max_depth) - box_half[2])
    return _placed(centred, box_half, pos, rotations)


def _per_placement(placements: Placements, measure):
    """``measure(contact, box_geom_id)`` of MJX's contacts at every placement, one
    ``jit(vmap(mjx.forward))`` traced here, so it uses whichever convex code is installed at the
    call (``mjx_convex_fix``, ``mjx_sat_matmul`` and the rule traced with it) and the face cap in
    force at the call (``mjx_hull_faces``); outputs as float64 arrays."""
    import jax
    import jax.numpy as jnp

    from .mjx import mjx

    m = placements.model
    mx, d0, box = mjx.put_model(m), mjx.make_data(m), m.geom("box").id

    def one(p, q):
        return measure(mjx.forward(mx, d0.replace(mocap_pos=p[None], mocap_quat=q[None]))._impl.contact, box)

    out = jax.jit(jax.vmap(one))(jnp.asarray(placements.pos, jnp.float32), jnp.asarray(placements.quat, jnp.float32))
    return jax.tree_util.tree_map(lambda x: np.asarray(x, np.float64), out)


def mjx_contacts(placements: Placements) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(MJX's deepest box-hull distance (m), its number of penetrating contact points, the
    farthest of those points from the hull's centre (m; 0 without one)) per placement
    (``_per_placement``)."""
    import jax.numpy as jnp

    def measure(c, box):
        farthest = jnp.where(c.dist < 0, jnp.linalg.norm(c.pos, axis=-1), 0.0).max()  # the hull rests centred at the origin
        return c.dist.min(), (c.dist < 0).sum(), farthest

    return tuple(_per_placement(placements, measure))


def mjx_deepest_normals(placements: Placements) -> np.ndarray:
    """MJX's normal (world, from the box to the hull; unit) of its deepest box-hull contact per
    placement (``_per_placement``)."""
    import jax.numpy as jnp

    def measure(c, box):
        k = jnp.argmin(c.dist)
        return c.frame[k, 0] * jnp.where(c.geom[k, 0] == box, 1.0, -1.0)

    return _per_placement(placements, measure)


def mjx_distances(placements: Placements) -> np.ndarray:
    """MJX's deepest box-hull distance (m) per placement (``mjx_contacts``)."""
    return mjx_contacts(placements)[0]


def census(placements: Placements, mjx_dist: np.ndarray, min_depth: float = 1e-4) -> dict:
    """Placements native MuJoCo sees penetrating by more than ``min_depth`` (m); of those, how many
    MJX reports separated (``false_separation``), and MJX's depth error (mm) on them."""
    pen = placements.native_dist < -min_depth
    err = np.abs(mjx_dist[pen] - placements.native_dist[pen]) * 1000.0
    return {"placements": int(len(pen)), "penetrating": int(pen.sum()), "false_separation": int((mjx_dist[pen] > 0).sum()),
            "depth_error_mm_p50": round(float(np.percentile(err, 50)), 4) if len(err) else None,
            "depth_error_mm_p99": round(float(np.percentile(err, 99)), 3) if len(err) else None,
            "depth_error_over_1mm": int((err > 1.0).sum())}

"""Grasp sets: antipodal sampling on the object mesh, gripper collision test, farthest point
sampling, and the grasp-set file; top-down grasps from the PCA of an XY point cloud.

Grasp poses are end-effector poses (the ``sr_mjx:ee`` frame: origin at the grasp centre between
the fingers, x = approach, y = closing direction) in the object's centred frame (``objects``).
Files store them as ``[x, y, z, qx, qy, qz, qw]``.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from . import __version__
from .convex import farthest_point_indices
from .errors import SrMjxError
from .gripper import GripperSpec, get_gripper, gripper_below_table, points_in_gripper
from .mjcf import matrix_from_quat_wxyz, quat_wxyz_from_matrix
from .objects import ObjectModel

FORMAT_VERSION = 1
TIP_INSET = 0.004  # m: the deepest grasps hold the contact this far inside the fingertips


def pose_to_xyzquat(T: np.ndarray) -> list[float]:
    q = quat_wxyz_from_matrix(T[:3, :3])
    return [float(v) for v in (*T[:3, 3], q[1], q[2], q[3], q[0])]


def xyzquat_to_pose(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    if v.shape != (7,) or not np.all(np.isfinite(v)):
        raise SrMjxError(f"a pose must be 7 finite numbers [x y z qx qy qz qw], got {v.tolist()}")
    T = np.eye(4)
    T[:3, :3] = matrix_from_quat_wxyz([v[6], v[3], v[4], v[5]] / np.linalg.norm(v[3:]))
    T[:3, 3] = v[:3]
    return T


@dataclass
class GraspSet:
    """Grasps of one object for one gripper (poses in the object frame)."""

    object_id: str
    gripper: str
    source: str  # geometry source of the object ("ycb" or "proxy")
    poses: np.ndarray  # (N, 4, 4)
    widths: np.ndarray  # (N,) contact distance between the two antipodal points, m
    seed: int
    scores: dict[str, np.ndarray] = field(default_factory=dict)  # name -> (N,)
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.poses)

    def to_dict(self) -> dict:
        grasps = []
        for i in range(len(self)):
            g = {"pose": pose_to_xyzquat(self.poses[i]), "width": float(self.widths[i])}
            g.update({k: float(v[i]) for k, v in self.scores.items()})
            grasps.append(g)
        import mujoco

        versions = {"sr_mjx": __version__, "mujoco": mujoco.__version__, "trimesh": trimesh.__version__, "numpy": np.__version__}
        return {"format": "sr_mjx.graspset", "format_version": FORMAT_VERSION, "sr_mjx": __version__, "versions": versions,
                "object_id": self.object_id, "gripper": self.gripper, "source": self.source, "seed": self.seed,
                "frame": "end-effector site sr_mjx:ee (grasp centre between the fingers) in the object's centred frame; +x = approach, +y = closing",
                "pose_format": "[x, y, z, qx, qy, qz, qw]", "meta": self.meta, "grasps": grasps}

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.to_dict(), indent=1))
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "GraspSet":
        path = Path(path)
        try:
            d = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise SrMjxError(f"cannot read grasp set {str(path)!r}: {exc}") from exc
        if d.get("format") != "sr_mjx.graspset" or "grasps" not in d:
            raise SrMjxError(f"{str(path)!r} is not an sr_mjx grasp-set file")
        grasps = d["grasps"]
        poses = np.array([xyzquat_to_pose(g["pose"]) for g in grasps]).reshape(-1, 4, 4)
        keys = [k for k in (grasps[0] if grasps else {}) if k not in ("pose", "width")]
        scores = {k: np.array([g[k] for g in grasps]) for k in keys}
        return cls(d["object_id"], d["gripper"], d["source"], poses, np.array([g["width"] for g in grasps]), d["seed"], scores, d.get("meta", {}))


def _inside_other_parts(points: np.ndarray, parts, tol: float = 1e-3) -> np.ndarray:
    """Whether points lie strictly inside (by > tol) any convex part (half-space test)."""
    inside = np.zeros(len(points), bool)
    for p in parts:
        eq = np.c_[p.face_normals, -np.einsum("ij,ij->i", p.face_normals, p.triangles[:, 0])]
        d = points @ eq[:, :3].T + eq[:, 3]
        inside |= np.all(d < -tol, axis=1)
    return inside


def antipodal_candidates(model: ObjectModel, gripper: GripperSpec, n_samples: int, friction: float, rng: np.random.Generator):
    """Antipodal contact pairs: (p1, p2, width) with both normals inside the friction cone."""
    mesh = model.visual
    pts, faces = trimesh.sample.sample_surface(mesh, n_samples, seed=int(rng.integers(2**31)))
    normals = mesh.face_normals[faces]
    if model.source == "proxy":  # a union of overlapping parts: keep only the outer surface
        keep = ~_inside_other_parts(pts, model.collision_parts)
        pts, normals = pts[keep], normals[keep]
    origins = pts - normals * 1e-4
    locs, ray_idx, tri = mesh.ray.intersects_location(origins, -normals, multiple_hits=True)
    cos_mu = np.cos(np.arctan(friction))
    best: dict[int, tuple[float, np.ndarray, np.ndarray]] = {}
    dist = np.linalg.norm(locs - pts[ray_idx], axis=1)
    on_surface = ~_inside_other_parts(locs, model.collision_parts) if model.source == "proxy" else np.ones(len(locs), bool)
    for k in np.argsort(dist):
        i = int(ray_idx[k])
        if i in best or dist[k] < 2e-3 or not on_surface[k]:
            continue
        best[i] = (dist[k], locs[k], mesh.face_normals[tri[k]])
    p1, p2, w = [], [], []
    for i, (d, loc, n2) in best.items():
        axis = (loc - pts[i]) / d
        if d > gripper.max_opening - 0.005:
            continue
        if -normals[i] @ axis >= cos_mu and n2 @ axis >= cos_mu:
            p1.append(pts[i])
            p2.append(loc)
            w.append(d)
    return np.array(p1).reshape(-1, 3), np.array(p2).reshape(-1, 3), np.array(w)


def grasp_depths(gripper: GripperSpec, n_depth: int) -> np.ndarray:
    """Where along the approach (ee x, m) the contact pair sits between the fingers: from the
    finger centre (``finger_offset``) to ``TIP_INSET`` inside the fingertips, ``n_depth`` values.
    Deep values are fingertip grasps, the only ones that reach low or thin objects on a table (a
    lying marker's axis is 9.5 mm above it, lying scissors are 15.5 mm tall)."""
    tip = gripper.fingertip_x - TIP_INSET
    return np.linspace(gripper.finger_offset, tip, n_depth) if n_depth > 1 else np.array([gripper.finger_offset])


def grasp_frames(p1, p2, n_approach: int, rng: np.random.Generator, depths=(0.0,)) -> tuple[np.ndarray, np.ndarray]:
    """ee poses (K*n_approach*len(depths), 4, 4) with the contact pair's midpoint ``depth`` m along
    the approach from the ee origin, approach directions spread around the contact axis; returns
    (poses, index of the contact pair)."""
    y = (p2 - p1) / np.linalg.norm(p2 - p1, axis=1, keepdims=True)
    ref = np.where(np.abs(y[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]]))
    u = np.cross(y, ref)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(y, u)
    poses, owner = [], []
    offset = rng.uniform(0, 2 * np.pi, size=len(y))
    mid = 0.5 * (p1 + p2)
    for k in range(n_approach):
        a = offset + 2 * np.pi * k / n_approach
        x = np.cos(a)[:, None] * u + np.sin(a)[:, None] * v
        z = np.cross(x, y)
        for depth in depths:
            T = np.tile(np.eye(4), (len(y), 1, 1))
            T[:, :3, 0], T[:, :3, 1], T[:, :3, 2] = x, y, z
            T[:, :3, 3] = mid - depth * x
            poses.append(T)
            owner.append(np.arange(len(y)))
    return np.concatenate(poses), np.concatenate(owner)


def tabletop_feasible(poses: np.ndarray, model: ObjectModel, gripper: GripperSpec) -> np.ndarray:
    """(N, n_stable) whether each grasp (object frame) keeps the open gripper above the table
    with the object resting in each of its stable poses."""
    T = model.stable_poses.transforms  # object -> support frame, table at z = 0
    G = np.einsum("kij,njl->knil", T, poses).reshape(-1, 4, 4)
    return ~gripper_below_table(G, gripper, 0.0).reshape(len(T), len(poses)).T


def collision_free(poses: np.ndarray, object_points: np.ndarray, gripper: GripperSpec, width: float, margin: float = 0.002) -> np.ndarray:
    """Whether the gripper, opened to ``width``, clears the object's points at each pose."""
    ok = np.ones(len(poses), bool)
    reach = np.linalg.norm([gripper.finger_offset + gripper.finger_length / 2 + gripper.palm_depth + gripper.finger_length, gripper.palm_width / 2 + 0.01, gripper.palm_height / 2 + 0.01])
    for i, T in enumerate(poses):
        near = object_points[np.linalg.norm(object_points - T[:3, 3], axis=1) <= reach]
        if len(near):
            ok[i] = not points_in_gripper((near - T[:3, 3]) @ T[:3, :3], gripper, width, margin).any()
    return ok


def generate_grasp_set(model: ObjectModel, gripper: GripperSpec | str, count: int = 100, seed: int = 0, n_samples: int = 3000,
                       n_approach: int = 8, n_depth: int = 4, friction: float = 0.5, tabletop: bool = True) -> GraspSet:
    """Antipodal grasps of ``model`` for ``gripper``: contact pairs in the friction cone,
    ``n_approach`` approach directions around each contact axis at ``n_depth`` depths between the
    fingers, kept if the open gripper clears the object and (``tabletop``) the table in at least
    one of the object's stable poses, then spread by FPS on the grasp translations to ``count``."""
    gripper = get_gripper(gripper) if isinstance(gripper, str) else gripper
    rng = np.random.default_rng(seed)
    p1, p2, widths = antipodal_candidates(model, gripper, n_samples, friction, rng)
    if len(p1) == 0:
        raise SrMjxError(f"no antipodal contact pair of {model.object_id} fits the {gripper.name} gripper (opening {gripper.max_opening} m)")
    poses, owner = grasp_frames(p1, p2, n_approach, rng, grasp_depths(gripper, n_depth))
    n_candidates = len(poses)
    n_tabletop = n_candidates
    if tabletop:
        keep = tabletop_feasible(poses, model, gripper).any(axis=1)
        poses, owner, n_tabletop = poses[keep], owner[keep], int(keep.sum())
        if n_tabletop == 0:
            raise SrMjxError(f"no antipodal grasp of {model.object_id} keeps the {gripper.name} gripper above the table in any stable pose")
    surface = model.visual.sample(3000, seed=int(rng.integers(2**31)))
    # Collision-check a spread pool (FPS order), doubling it until `count` grasps are free.
    size, checked, ok = 4 * count, 0, np.zeros(0, bool)
    pool = np.zeros(0, np.int64)
    while True:
        if size >= len(poses):  # everything: keep the FPS order checked so far, then the rest
            pool = np.r_[pool[:checked], np.setdiff1d(np.arange(len(poses)), pool[:checked])]
        else:  # greedy FPS from a fixed start: the smaller pool is a prefix of this one
            pool = farthest_point_indices(poses[:, :3, 3], size)
        ok = np.concatenate([ok, collision_free(poses[pool[checked:]], surface, gripper, gripper.max_opening)])
        checked = len(pool)
        if ok.sum() >= count or checked >= len(poses):
            break
        size *= 2
    poses, owner = poses[pool[ok]], owner[pool[ok]]
    if len(poses) == 0:
        raise SrMjxError(f"every antipodal grasp of {model.object_id} collides with the {gripper.name} gripper")
    keep = farthest_point_indices(poses[:, :3, 3], count)
    meta = {"contact_pairs_antipodal": int(len(p1)), "candidate_poses": int(n_candidates), "tabletop_feasible": n_tabletop,
            "pool_checked": int(checked), "pool_collision_free": int(len(poses)), "friction": friction,
            "n_samples": n_samples, "n_approach": n_approach, "depths_m": [round(float(d), 4) for d in grasp_depths(gripper, n_depth)],
            "spread": "farthest point sampling on grasp translations"}
    return GraspSet(model.object_id, gripper.name, model.source, poses[keep], widths[owner[keep]], seed, {}, meta)


@dataclass(frozen=True)
class TopDownGrasp:
    ok: bool
    reason: str
    pose: np.ndarray  # (4, 4) world ee pose (approach -z)
    width: float  # gripper opening needed (object's minor XY extent + margin), m
    yaw: float  # closing direction angle in the world XY plane, rad


def pca_xy(points: np.ndarray):
    """Centre (2,), major axis (2,), minor axis (2,), extents along them (2,) of the XY cloud."""
    xy = np.asarray(points, float)[:, :2]
    centre = xy.mean(axis=0)
    cov = np.cov((xy - centre).T)
    w, v = np.linalg.eigh(cov)
    major, minor = v[:, 1], v[:, 0]
    proj = (xy - centre) @ np.stack([major, minor], axis=1)
    lo, hi = proj.min(axis=0), proj.max(axis=0)
    centre = centre + major * (lo[0] + hi[0]) / 2 + minor * (lo[1] + hi[1]) / 2
    return centre, major, minor, hi - lo


def topdown_grasp(points_world: np.ndarray, table_z: float, gripper: GripperSpec | str, margin: float = 0.01) -> TopDownGrasp:
    """SceneReplica's top-down grasp from a point cloud of one object (world frame).

    The gripper closes along the minor XY principal axis (width = minor extent + ``margin``).
    Height rule: the fingertips go ``finger_length`` below the object's top, but no lower than
    1 cm above the table (low objects are grasped just above the table).
    """
    gripper = get_gripper(gripper) if isinstance(gripper, str) else gripper
    pts = np.asarray(points_world, float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 5 or not np.all(np.isfinite(pts)):
        raise SrMjxError(f"top-down grasp needs at least 5 finite points of shape (n, 3), got {pts.shape}")
    centre, major, minor, ext = pca_xy(pts)
    width = float(ext[1] + margin)
    top = float(pts[:, 2].max())
    tip_z = max(table_z + 0.01, top - gripper.finger_length)
    site_z = tip_z + gripper.fingertip_x  # the approach points down: tips are fingertip_x below the site
    yaw = float(np.arctan2(minor[1], minor[0]))
    x = np.array([0.0, 0.0, -1.0])
    y = np.array([minor[0], minor[1], 0.0])
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = x, y, np.cross(x, y)
    T[:3, 3] = [centre[0], centre[1], site_z]
    if width > gripper.max_opening:
        return TopDownGrasp(False, f"object is {ext[1]:.3f} m wide across its minor axis; the {gripper.name} gripper opens {gripper.max_opening} m", T, width, yaw)
    return TopDownGrasp(True, "ok", T, width, yaw)


def pca_obstacle_box(points_world: np.ndarray, table_z: float):
    """Model-free obstacle: the PCA-oriented XY box of a partial cloud, extruded from the table to
    its highest point. Returns (centre (3,), half extents (3,), yaw rad)."""
    centre, major, _, ext = pca_xy(points_world)
    top = float(np.max(np.asarray(points_world)[:, 2]))
    half = np.array([ext[0] / 2, ext[1] / 2, (top - table_z) / 2])
    return np.array([centre[0], centre[1], table_z + half[2]]), half, float(np.arctan2(major[1], major[0]))

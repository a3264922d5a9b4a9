"""Antipodal grasp sampling on the object mesh: contact pairs in the friction cone, approach
directions and depths around each pair, the gripper's collision and tabletop tests, and farthest
point sampling on the grasp translations.

Frames: every pose here is an ``sr_mjx:ee`` pose (x = approach, y = closing) in the object's centred
frame; lengths in metres.
"""
from __future__ import annotations

import numpy as np
import trimesh

from ..assets.convex import farthest_point_indices, inside_any
from ..assets.gripper import (
    GripperSpec,
    get_gripper,
    gripper_below_table,
    points_in_gripper,
)
from ..assets.objects import ObjectModel
from ..common.errors import SrMjxError
from .grasp_set import GraspSet

TIP_INSET = 0.004  # m: the deepest grasps hold the contact this far inside the fingertips


CONTACT_TOLERANCE = 0.003  # m: a grasp's contacts on the collision geometry may lie this far from the scan's


def _inside_other_parts(points: np.ndarray, parts, tol: float = 1e-3) -> np.ndarray:
    """Whether points lie inside any convex part by more than ``tol`` m."""
    return inside_any(points, parts, tol)


def collision_contacts(p1: np.ndarray, p2: np.ndarray, parts) -> tuple[np.ndarray, np.ndarray]:
    """Where the fingers closing along each contact line (through ``p1`` and ``p2``, (N, 3)) meet
    the collision parts: the line parameters (N,) of the outermost entry and exit points, in
    metres from the pair's midpoint towards ``p2`` (NaN where the line misses every part). The
    scan's own contacts sit at -w/2 and +w/2."""
    mid, u = 0.5 * (p1 + p2), p2 - p1
    u = u / np.linalg.norm(u, axis=1, keepdims=True)
    t_in, t_out = np.full(len(mid), np.inf), np.full(len(mid), -np.inf)
    for part in parts:
        n = part.face_normals
        d = np.einsum("ij,ij->i", n, part.triangles[:, 0])
        nu, slack = u @ n.T, d[None] - mid @ n.T  # inside: t * nu <= slack for every face
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = slack / nu
        lo = np.where(nu < -1e-12, ratio, -np.inf).max(axis=1)
        hi = np.where(nu > 1e-12, ratio, np.inf).min(axis=1)
        parallel_out = np.any((np.abs(nu) <= 1e-12) & (slack < 0), axis=1)
        hit = (lo <= hi) & ~parallel_out
        t_in[hit] = np.minimum(t_in[hit], lo[hit])
        t_out[hit] = np.maximum(t_out[hit], hi[hit])
    missed = ~np.isfinite(t_in)
    t_in[missed], t_out[missed] = np.nan, np.nan
    return t_in, t_out


def agrees_with_collision_geometry(p1, p2, parts, tol: float = CONTACT_TOLERANCE) -> np.ndarray:
    """(N,) whether both contacts of each antipodal pair found on the scan are where the simulated
    collision geometry has its surface along the closing line (within ``tol`` m): a grasp on a
    feature the simulated shape does not have (a can's rim lip, a dent a hull spans) is useless."""
    w = np.linalg.norm(p2 - p1, axis=1)
    t_in, t_out = collision_contacts(p1, p2, parts)
    with np.errstate(invalid="ignore"):
        return (np.abs(t_in + w / 2) <= tol) & (np.abs(t_out - w / 2) <= tol)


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
    (poses, index of the contact pair, depth of each pose)."""
    y = (p2 - p1) / np.linalg.norm(p2 - p1, axis=1, keepdims=True)
    ref = np.where(np.abs(y[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]]))
    u = np.cross(y, ref)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(y, u)
    poses, owner, depth_of = [], [], []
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
            depth_of.append(np.full(len(y), depth))
    return np.concatenate(poses), np.concatenate(owner), np.concatenate(depth_of)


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
    n_antipodal = len(p1)
    agree = agrees_with_collision_geometry(p1, p2, model.collision_parts) if len(p1) else np.zeros(0, bool)
    p1, p2, widths = p1[agree], p2[agree], widths[agree]
    if len(p1) == 0:
        raise SrMjxError(f"no antipodal contact pair of {model.object_id} fits the {gripper.name} gripper (opening {gripper.max_opening} m) "
                         "where its collision geometry agrees with the mesh")
    poses, owner, depths = grasp_frames(p1, p2, n_approach, rng, grasp_depths(gripper, n_depth))
    n_candidates = len(poses)
    n_tabletop = n_candidates
    if tabletop:
        keep = tabletop_feasible(poses, model, gripper).any(axis=1)
        poses, owner, depths, n_tabletop = poses[keep], owner[keep], depths[keep], int(keep.sum())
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
    poses, owner, depths = poses[pool[ok]], owner[pool[ok]], depths[pool[ok]]
    if len(poses) == 0:
        raise SrMjxError(f"every antipodal grasp of {model.object_id} collides with the {gripper.name} gripper")
    keep = farthest_point_indices(poses[:, :3, 3], count)
    meta = {"contact_pairs_antipodal": int(n_antipodal), "contact_pairs_on_collision_geometry": int(len(p1)),
            "contact_tolerance_m": CONTACT_TOLERANCE, "candidate_poses": int(n_candidates), "tabletop_feasible": n_tabletop,
            "pool_checked": int(checked), "pool_collision_free": int(len(poses)), "friction": friction,
            "n_samples": n_samples, "n_approach": n_approach, "depths_m": [round(float(d), 4) for d in grasp_depths(gripper, n_depth)],
            "spread": "farthest point sampling on grasp translations"}
    contacts = 0.5 * (p1 + p2)
    return GraspSet(model.object_id, gripper.name, model.source, poses[keep], widths[owner[keep]], seed, {}, meta,
                    contacts=contacts[owner[keep]], depths=depths[keep])

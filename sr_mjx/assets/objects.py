"""Object models: mesh loading from a real YCB directory or the built-in proxies, one frame
convention, collision geometry and stable poses (both cached on disk).

Frame convention (both sources): the origin is the centre of the mesh's axis-aligned bounding
box, the axes are the axes of the scan (the proxies are built in the same axes, see
``scripts/make_proxies.py``), units are metres.

Sources:
- ``"ycb"``: ``<root>/<id>/{google_16k,tsdf,poisson}/textured.obj`` (or ``nontextured.ply``),
  root given by ``ycb_root`` or ``$SR_MJX_YCB_ROOT``.
- ``"proxy"``: ``assets/objects/<id>.obj`` made of convex parts from the real objects' sizes.
- ``"auto"``: ``"ycb"`` when a root is given (argument or environment), else ``"proxy"``.
"""
from __future__ import annotations

import io
import os
import warnings
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import trimesh

from ..common import cache
from ..common.files import atomic_write_bytes
from ..common.errors import MeshError, SrMjxError, YcbRootError
from . import convex
from .catalogue import CATALOGUE, catalogue_entry
from .stable_poses import StablePoses, compute_stable_poses

ASSETS_DIR = Path(__file__).resolve().parents[2] / "assets"  # the repository's data folder (proxies, grasp database)


PROXY_DIR = ASSETS_DIR / "objects"


BUILTIN_GEOMETRY_DIR = ASSETS_DIR / "geometry"  # derived geometry of the proxies, as the cache holds it (scripts/make_builtin_caches.py)


YCB_SUBDIRS = ("google_16k", "tsdf", "poisson")


YCB_FILES = ("textured.obj", "nontextured.ply", "nontextured.stl")


MAX_HULL_VERTICES = 64
GEOMETRY_VERSION = 2  # 2: greedy bounded hulls, CoACD / surface clusters per catalogue entry, merged stable poses


@dataclass(frozen=True)
class ObjectModel:
    """One object in its centred frame (see the module docstring)."""

    object_id: str
    mass: float  # kg
    source: str  # "ycb" or "proxy"
    mesh_path: str  # the file the geometry came from
    visual: trimesh.Trimesh  # full-resolution mesh, centred
    collision_parts: tuple[trimesh.Trimesh, ...]  # convex, <= MAX_HULL_VERTICES vertices each
    stable_poses: StablePoses
    fidelity: dict  # collision parts' surface vs the visual mesh (``convex.surface_deviation``), mm

    @property
    def extents(self) -> np.ndarray:
        """Axis-aligned bounding-box size (x, y, z) in metres, object frame."""
        return np.asarray(self.visual.extents)

    @property
    def hull_vertex_counts(self) -> list[int]:
        return [len(p.vertices) for p in self.collision_parts]

    def collision_points(self, T: np.ndarray | None = None) -> np.ndarray:
        """The collision parts' vertices (N, 3), moved by the 4x4 ``T`` (object frame if None)."""
        pts = np.vstack([p.vertices for p in self.collision_parts])
        return pts if T is None else pts @ np.asarray(T)[:3, :3].T + np.asarray(T)[:3, 3]

    def hull(self, max_vertices: int = MAX_HULL_VERTICES) -> trimesh.Trimesh:
        """One convex hull of all collision parts, at most ``max_vertices`` vertices."""
        return convex.bounded_hull(np.vstack([p.vertices for p in self.collision_parts]), max_vertices)

    def describe(self) -> dict:
        return {
            "object_id": self.object_id,
            "source": self.source,
            "mesh_path": self.mesh_path,
            "mass_kg": self.mass,
            "extents_m": [round(float(e), 4) for e in self.extents],
            "stable_poses": len(self.stable_poses),
            "stable_pose_probabilities": [round(float(p), 3) for p in self.stable_poses.probabilities],
            "collision_parts": len(self.collision_parts),
            "hull_vertices": self.hull_vertex_counts,
            "surface_deviation_mm": self.fidelity,
        }


def ycb_root_from_env() -> Path | None:
    value = os.environ.get("SR_MJX_YCB_ROOT")
    return Path(value) if value else None


def find_ycb_mesh(object_id: str, ycb_root: str | os.PathLike) -> Path:
    """The mesh file of ``object_id`` under a YCB root; clear errors when it is not there."""
    root = Path(ycb_root)
    if not root.is_dir():
        raise YcbRootError(f"YCB directory {str(root)!r} does not exist (from --ycb-root or SR_MJX_YCB_ROOT)")
    obj_dir = root / object_id
    for sub in YCB_SUBDIRS:
        for fname in YCB_FILES:
            candidate = obj_dir / sub / fname
            if candidate.is_file():
                return candidate
    tried = ", ".join(f"{sub}/{YCB_FILES[0]}" for sub in YCB_SUBDIRS)
    raise YcbRootError(f"no mesh for {object_id} under {str(obj_dir)!r} (looked for {tried})")


def load_mesh(path: str | os.PathLike) -> trimesh.Trimesh:
    """Read a mesh file as one triangle mesh (metres) and check that it is usable."""
    path = Path(path)
    try:
        with warnings.catch_warnings():
            # a scan's NaN vertex normal (the YCB tuna can's OBJ has one "vn nan nan nan") makes
            # trimesh's vertex merge cast NaN to an integer key; file normals are not used here
            warnings.filterwarnings("ignore", "invalid value encountered in cast", RuntimeWarning)
            loaded = trimesh.load(str(path), force="mesh", process=True)
    except Exception as exc:
        raise MeshError(f"cannot read mesh {str(path)!r}: {exc}") from exc
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise MeshError(f"mesh {str(path)!r} has no triangles")
    if not np.all(np.isfinite(loaded.vertices)):
        raise MeshError(f"mesh {str(path)!r} has NaN or infinite vertices")
    loaded.merge_vertices(merge_tex=True, merge_norm=True)
    if np.max(loaded.extents) > 2.0 or np.min(loaded.extents) <= 1e-4:
        raise MeshError(
            f"mesh {str(path)!r} has extents {np.round(loaded.extents, 4).tolist()} m; expected a "
            "tabletop object in metres (each side between 0.1 mm and 2 m)"
        )
    return loaded


def centre_mesh(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Copy of ``mesh`` translated so its bounding-box centre is the origin."""
    out = mesh.copy()
    out.apply_translation(-out.bounds.mean(axis=0))
    return out


def _proxy_parts(mesh_path: Path) -> tuple[trimesh.Trimesh, list[trimesh.Trimesh]]:
    """A proxy OBJ is a union of convex parts, one connected component each."""
    raw = trimesh.load(str(mesh_path), force="mesh", process=False)
    offset = -raw.bounds.mean(axis=0)
    raw.apply_translation(offset)
    parts = [convex.bounded_hull(c.vertices, MAX_HULL_VERTICES) for c in raw.split(only_watertight=False)]
    return raw, parts


FIDELITY_KEYS = ("p50_mm", "p95_mm", "max_mm")


def _save_geometry(path: Path, parts: list[trimesh.Trimesh], poses: StablePoses, fidelity: dict) -> None:
    arrays = {f"v{i}": p.vertices for i, p in enumerate(parts)}
    arrays.update({f"f{i}": p.faces for i, p in enumerate(parts)})
    buffer = io.BytesIO()  # one write through atomic_write_bytes: a per-process temporary name,
    # so two workers computing the same entry on a cold cache never truncate each other's file
    np.savez(buffer, n_parts=len(parts), pose_T=poses.transforms, pose_p=poses.probabilities, pose_tilt=poses.tilt_deg,
             fidelity=np.array([fidelity[k] for k in FIDELITY_KEYS]), **arrays)
    atomic_write_bytes(path, buffer.getvalue())


def _load_geometry(path: Path) -> tuple[list[trimesh.Trimesh], StablePoses, dict]:
    with np.load(path) as z:
        parts = [trimesh.Trimesh(z[f"v{i}"], z[f"f{i}"], process=False) for i in range(int(z["n_parts"]))]
        poses = StablePoses(z["pose_T"], z["pose_p"], z["pose_tilt"])
        fidelity = {k: float(v) for k, v in zip(FIDELITY_KEYS, z["fidelity"])}
    return parts, poses, fidelity


def load_object(object_id: str, source: str = "auto", ycb_root: str | os.PathLike | None = None) -> ObjectModel:
    """Load one of the 16 objects with its collision parts and verified stable poses.

    Derived geometry is cached in ``$SR_MJX_CACHE_DIR/geometry`` keyed by the mesh bytes and the
    parameters, so the decomposition and drop tests run once per mesh.
    """
    entry = catalogue_entry(object_id)
    root = Path(ycb_root) if ycb_root is not None else ycb_root_from_env()
    if source == "auto":
        source = "ycb" if root is not None else "proxy"
    if source == "ycb":
        if root is None:
            raise YcbRootError("source 'ycb' needs a YCB directory: pass --ycb-root or set SR_MJX_YCB_ROOT")
        return _load_cached(entry.object_id, "ycb", str(find_ycb_mesh(entry.object_id, root)))
    if source == "proxy":
        path = PROXY_DIR / f"{entry.object_id}.obj"
        if not path.is_file():
            raise SrMjxError(f"built-in proxy {str(path)!r} is missing; regenerate with scripts/make_proxies.py")
        return _load_cached(entry.object_id, "proxy", str(path))
    raise SrMjxError(f"unknown object source {source!r}; expected 'auto', 'ycb' or 'proxy'")


def geometry_entry_name(object_id: str, source: str, mesh_path: str | os.PathLike) -> str:
    """The file name of an object's derived geometry in the cache (and in ``BUILTIN_GEOMETRY_DIR``):
    keyed by the mesh bytes and every parameter the collision parts and stable poses depend on."""
    entry = CATALOGUE[object_id]
    key = cache.cache_key(Path(mesh_path).read_bytes(), source, str(entry.mass), str(MAX_HULL_VERTICES), entry.collision,
                          str(entry.parts), str(GEOMETRY_VERSION))
    return f"{object_id}-{source}-{key}.npz"


@lru_cache(maxsize=64)
def _load_cached(object_id: str, source: str, mesh_path: str) -> ObjectModel:
    entry = CATALOGUE[object_id]
    path = Path(mesh_path)
    if source == "proxy":
        visual, parts = _proxy_parts(path)
    else:
        visual = centre_mesh(load_mesh(path))
        parts = None
    name = geometry_entry_name(object_id, source, path)
    shipped = BUILTIN_GEOMETRY_DIR / name  # the proxies' entries ship with the package
    # A shipped entry wins over the user's cache under the same key: the stable poses of a
    # symmetric proxy are a tie-break among equivalent poses (probabilities equal to the last
    # bits), so a recomputation may store another, equivalent one, and the shipped grasp sets
    # are scored in the shipped poses.
    cache_file = shipped if shipped.is_file() else cache.geometry_cache_dir() / name
    poses = None
    if cache_file.is_file():
        try:
            parts, poses, fidelity = _load_geometry(cache_file)
        except Exception:
            if cache_file != shipped:
                cache_file.unlink(missing_ok=True)  # a torn or stale entry is recomputed
            cache_file = cache.geometry_cache_dir() / name
            poses = None
    if poses is None:
        if parts is None:
            parts = convex.collision_parts(visual, entry.collision, entry.parts, MAX_HULL_VERTICES)
        poses = compute_stable_poses(parts, entry.mass)
        fidelity = convex.surface_deviation(visual, parts)
        _save_geometry(cache_file, parts, poses, fidelity)
    return ObjectModel(object_id, entry.mass, source, str(path), visual, tuple(parts), poses, fidelity)


def box_model(object_id: str, half_extents, mass: float = 0.2) -> ObjectModel:
    """An axis-aligned box of ``half_extents`` (m) standing in for ``object_id``: what a model-free
    pipeline knows of an object (a PCA box of its partial cloud, ``perception.model_free``)."""
    import trimesh

    from .stable_poses import StablePoses

    half = np.asarray(half_extents, float)
    if half.shape != (3,) or not np.all(np.isfinite(half)) or np.any(half <= 0):
        raise MeshError(f"box half extents of {object_id} must be 3 positive numbers, got {half_extents!r}")
    box = trimesh.creation.box(extents=2 * half)
    T = np.eye(4)
    T[2, 3] = half[2]
    return ObjectModel(object_id, float(mass), "box", f"box:{','.join(f'{v:.4f}' for v in half)}", box, (box,),
                       StablePoses(T[None], np.ones(1), np.zeros(1)), {})

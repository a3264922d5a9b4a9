"""The scans' own textures for reference renders.

A ``google_16k`` folder ships ``textured.obj`` with per-vertex texture coordinates, a
``textured.mtl`` and the ``texture_map.png`` it names. ``object_texture`` reads them into an
``ObjectTexture``: the mesh in the object's centred frame (``objects``: the bounding-box centre is
the origin, metres) with one (u, v) per vertex, and the image file. Built-in proxies and meshes
without texture coordinates have none (``None``); the renders then keep their flat colours.

MuJoCo samples a 2-D texture with v = 0 at the image's first (top) row, the OBJ convention puts
v = 0 at the bottom, so the coordinates are returned already flipped (``1 - v``) for MuJoCo.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from .objects import ObjectModel


@dataclass(frozen=True)
class ObjectTexture:
    """A textured mesh in the object's centred frame."""

    vertices: np.ndarray  # (N, 3) m, object frame
    faces: np.ndarray  # (F, 3) int
    texcoords: np.ndarray  # (N, 2), MuJoCo convention (v = 0 at the image's top row)
    image_path: Path  # the texture image (PNG or JPEG)


def object_texture(model: ObjectModel) -> ObjectTexture | None:
    """The scan's texture for ``model``, or None (a proxy, a box, a mesh without texture
    coordinates or without its image)."""
    if model.source != "ycb" or not model.mesh_path.lower().endswith(".obj"):
        return None
    return _load(model.mesh_path, tuple(np.round(model.visual.bounds[0], 9)))


@lru_cache(maxsize=32)
def _load(mesh_path: str, centred_min: tuple[float, ...]) -> ObjectTexture | None:
    import trimesh

    try:
        mesh = trimesh.load(mesh_path, force="mesh", process=False)
    except Exception:  # noqa: BLE001 - an unreadable texture only costs the colours
        return None
    uv = getattr(mesh.visual, "uv", None)
    material = getattr(mesh.visual, "material", None)
    if uv is None or len(uv) != len(mesh.vertices) or material is None:
        return None
    image_path = _image_file(Path(mesh_path).resolve())
    if image_path is None:
        return None
    used = np.asarray(mesh.vertices)[np.unique(np.asarray(mesh.faces))]
    # the same translation ``objects.centre_mesh`` applied to the loaded (merged) mesh: both
    # have the same referenced vertices, so the same lower bound maps to the same point
    offset = np.asarray(centred_min) - used.min(axis=0)
    vertices = np.asarray(mesh.vertices, dtype=np.float64) + offset
    texcoords = np.column_stack([uv[:, 0], 1.0 - uv[:, 1]]).astype(np.float64)
    return ObjectTexture(vertices, np.asarray(mesh.faces, dtype=np.int32), texcoords, image_path)


def _image_file(obj_path: Path) -> Path | None:
    """The image named by the OBJ's material library (``map_Kd``), else ``texture_map.png``."""
    for line in _lines(obj_path):
        if line.startswith("mtllib "):
            mtl = obj_path.parent / line.split(None, 1)[1].strip()
            for mline in _lines(mtl):
                if mline.startswith("map_Kd "):
                    image = obj_path.parent / mline.split(None, 1)[1].strip()
                    if image.is_file():
                        return image
    fallback = obj_path.parent / "texture_map.png"
    return fallback if fallback.is_file() else None


def _lines(path: Path) -> list[str]:
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            head = []
            for i, line in enumerate(f):
                head.append(line.strip())
                if i > 2000 and path.suffix == ".obj":  # mtllib sits in the header
                    break
            return head
    except OSError:
        return []

"""Scene files: a validated, versioned JSON format for one scene or a set of scenes.

A scene: id, robot, table (``TableSpec`` fields), and per object its id, pose
``[x, y, z, qx, qy, qz, qw]`` (world = robot base frame on the floor), stable-pose index and grid
cell; both pick orders (near-to-far by XY distance from the robot base, and a fixed random order);
the seed, the filters it passed, the geometry source and the package version.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..assets.catalogue import CATALOGUE
from ..common.errors import SceneFileError
from ..world.table import TableSpec

FORMAT = "sr_mjx.scenes"


FORMAT_VERSION = 1


@dataclass
class SceneObject:
    object_id: str
    pose: list[float]  # [x, y, z, qx, qy, qz, qw], world frame
    stable_pose: int
    cell: list[int]  # grid cell (ix, iy) of the object's XY position in the reach map


@dataclass
class Scene:
    scene_id: int
    robot: str
    table: TableSpec
    objects: list[SceneObject]
    order_near_to_far: list[str]
    order_random: list[str]
    seed: int
    source: str = "proxy"
    filters_passed: list[str] = field(default_factory=list)
    meta: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["table"] = self.table.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict, where: str = "scene") -> "Scene":
        try:
            objects = [SceneObject(str(o["object_id"]), [float(v) for v in o["pose"]], int(o["stable_pose"]), [int(c) for c in o["cell"]]) for o in d["objects"]]
            scene = cls(int(d["scene_id"]), str(d["robot"]), TableSpec(**d["table"]), objects, list(d["order_near_to_far"]),
                        list(d["order_random"]), int(d["seed"]), str(d.get("source", "proxy")), list(d.get("filters_passed", [])), dict(d.get("meta", {})))
        except (KeyError, TypeError, ValueError) as exc:
            raise SceneFileError(f"{where}: malformed scene ({type(exc).__name__}: {exc})") from exc
        scene.validate(where)
        return scene

    def validate(self, where: str = "scene") -> None:
        ids = [o.object_id for o in self.objects]
        for o in self.objects:
            if o.object_id not in CATALOGUE:
                raise SceneFileError(f"{where}: unknown object {o.object_id!r}")
            p = np.asarray(o.pose)
            if p.shape != (7,) or not np.all(np.isfinite(p)) or abs(np.linalg.norm(p[3:]) - 1) > 1e-3:
                raise SceneFileError(f"{where}: pose of {o.object_id} must be 7 finite numbers with a unit quaternion, got {o.pose}")
            if not self.table.contains_xy(p[:2]):
                raise SceneFileError(f"{where}: {o.object_id} at {p[:2].round(3).tolist()} is off the table")
        for name, order in (("order_near_to_far", self.order_near_to_far), ("order_random", self.order_random)):
            if sorted(order) != sorted(ids):
                raise SceneFileError(f"{where}: {name} {order} does not list the scene's objects {ids}")

    def object_poses(self) -> dict[str, list[float]]:
        return {o.object_id: o.pose for o in self.objects}


def near_to_far(object_ids: list[str], xy: np.ndarray, base_xy=(0.0, 0.0)) -> list[str]:
    d = np.linalg.norm(np.asarray(xy) - np.asarray(base_xy), axis=1)
    return [object_ids[i] for i in np.argsort(d, kind="stable")]


def random_order(object_ids: list[str], seed: int) -> list[str]:
    return [object_ids[i] for i in np.random.default_rng(seed).permutation(len(object_ids))]


def save_scenes(path: str | Path, scenes: list[Scene], header: dict | None = None) -> Path:
    """Write a scene set atomically (temp file + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = {"format": FORMAT, "format_version": FORMAT_VERSION, "sr_mjx": __version__, **(header or {}),
           "pose_format": "[x, y, z, qx, qy, qz, qw], world = robot base frame on the floor",
           "scenes": [s.to_dict() for s in scenes]}
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(path)
    return path


def load_scenes(path: str | Path) -> tuple[list[Scene], dict]:
    """Read and validate a scene set (or a single-scene file); clear errors for bad files."""
    path = Path(path)
    if not path.is_file():
        raise SceneFileError(f"scene file {str(path)!r} does not exist")
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise SceneFileError(f"{str(path)!r} is not valid JSON (truncated?): {exc}") from exc
    if not isinstance(doc, dict):
        raise SceneFileError(f"{str(path)!r} must hold a JSON object")
    if "scenes" not in doc and "objects" in doc:  # one scene
        return [Scene.from_dict(doc, str(path))], {}
    if doc.get("format") != FORMAT:
        raise SceneFileError(f"{str(path)!r} is not an sr_mjx scene file (format {doc.get('format')!r})")
    header = {k: v for k, v in doc.items() if k != "scenes"}
    return [Scene.from_dict(d, f"{path}: scene {i}") for i, d in enumerate(doc["scenes"])], header

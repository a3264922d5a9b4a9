"""Scene files: a validated, versioned JSON format for one scene or a set of scenes.

A scene: id, robot, table (``TableSpec`` fields), and per object its id, pose
``[x, y, z, qx, qy, qz, qw]`` (world = robot base frame on the floor), stable-pose index and grid
cell; both pick orders (near-to-far by XY distance from the robot base, and a fixed random order);
the seed, the filters it passed, the geometry source and the package version.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..common.errors import SceneFileError
from ..common.files import atomic_write_json, read_json
from ..common.validate import Field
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
    def from_dict(cls, d, where: str = "scene", check_physics: bool = True, ycb_root=None, grid_resolution: float = 0.01) -> "Scene":
        """Parse and validate one scene (``scene_checks``); ``where`` names it in errors."""
        from .scene_checks import check_scene, parse_scene

        scene = parse_scene(Field(d, where, error=SceneFileError), cls, SceneObject)
        check_scene(scene, where, physics=check_physics, ycb_root=ycb_root, grid_resolution=grid_resolution)
        return scene

    def object_poses(self) -> dict[str, list[float]]:
        return {o.object_id: o.pose for o in self.objects}


def near_to_far(object_ids: list[str], xy: np.ndarray, base_xy=(0.0, 0.0)) -> list[str]:
    d = np.linalg.norm(np.asarray(xy) - np.asarray(base_xy), axis=1)
    return [object_ids[i] for i in np.argsort(d, kind="stable")]


def random_order(object_ids: list[str], seed: int) -> list[str]:
    return [object_ids[i] for i in np.random.default_rng(seed).permutation(len(object_ids))]


def save_scenes(path: str | Path, scenes: list[Scene], header: dict | None = None) -> Path:
    """Write a scene set atomically (temporary file, fsync, rename)."""
    doc = {"format": FORMAT, "format_version": FORMAT_VERSION, "sr_mjx": __version__, **(header or {}),
           "pose_format": "[x, y, z, qx, qy, qz, qw], world = robot base frame on the floor",
           "scenes": [s.to_dict() for s in scenes]}
    return atomic_write_json(path, doc)


HEADER_KEYS = ("format", "format_version", "sr_mjx", "pose_format", "job", "selection", "replica_of", "report")


def load_scenes(path: str | Path, check_physics: bool = True, ycb_root=None) -> tuple[list[Scene], dict]:
    """Read and validate a scene set (or a single-scene file). Every field is checked for type and
    range, and each scene for physics (``scene_checks.check_scene``): a file that fails raises
    ``SceneFileError`` naming the file, the scene and the problem."""
    path = Path(path)
    doc = read_json(path, "scene file", SceneFileError)
    where = str(path)
    if isinstance(doc, dict) and "scenes" not in doc and "objects" in doc:  # one scene
        return [Scene.from_dict(doc, where, check_physics, ycb_root)], {}
    top = Field(doc, where, error=SceneFileError)
    top.expect_format(FORMAT, "scene")
    top = top.dict(required=("format", "format_version", "scenes"),
                                                       optional=tuple(k for k in HEADER_KEYS if k not in ("format", "format_version")))
    top["format"].str(choices=(FORMAT,))
    top["format_version"].int(FORMAT_VERSION, FORMAT_VERSION)
    for key in ("sr_mjx", "pose_format", "replica_of"):
        if key in top:
            top[key].str()
    resolution = 0.01
    if "job" in top:
        from .config import parse_job_config

        resolution = parse_job_config(top["job"]).reach_resolution
    for key in ("selection", "report"):
        if key in top and not isinstance(top[key].value, (dict, list)):
            top[key].fail("expected an object or a list")
    entries = top["scenes"].list(min_len=1, max_len=100_000)
    scenes = [Scene.from_dict(e.value, f"{where}: scenes[{i}]", check_physics, ycb_root, resolution) for i, e in enumerate(entries)]
    ids = [s.scene_id for s in scenes]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise SceneFileError(f"{where}: scene_id {dup[:5]} used by more than one scene (their images would overwrite each other)")
    header = {k: v for k, v in doc.items() if k != "scenes"}
    return scenes, header

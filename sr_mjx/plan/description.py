"""Picklable world descriptions: a world by name (robot, table fields, objects with their source and
pose), so worker processes can build their own planning world.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from ..assets.robots import get_robot
from ..common.errors import PlanningError
from ..world.compose import PlacedObject, World, compose_world
from ..world.table import TableSpec


@dataclass
class WorldDescription:
    """A world by name, picklable for worker processes: robot name, ``TableSpec`` fields and
    ``(object_id, source, pose [x y z qx qy qz qw])`` per object. Same as the scene JSON form
    ``{"robot": ..., "table": {...}, "objects": [{"object_id", "source", "pose"}]}``."""

    robot: str
    table: dict = field(default_factory=dict)
    objects: list[tuple[str, str, tuple[float, ...]]] = field(default_factory=list)
    ycb_root: str | None = None  # for objects of source "ycb" (default: $SR_MJX_YCB_ROOT)

    def build(self) -> World:
        """Compose the ``native`` world (objects loaded through the geometry cache)."""
        from ..assets.objects import load_object

        try:
            table = TableSpec(**self.table)
        except TypeError as exc:
            raise PlanningError(f"table fields must be among {list(TableSpec().to_dict())}; got {sorted(self.table)}") from exc
        placed = [PlacedObject(load_object(oid, source, self.ycb_root), tuple(float(v) for v in pose)) for oid, source, pose in self.objects]
        return compose_world(get_robot(self.robot), placed, table, variant="native")

    def to_dict(self) -> dict:
        return {"robot": self.robot, "table": dict(self.table),
                "objects": [{"object_id": o, "source": s, "pose": list(map(float, p))} for o, s, p in self.objects]}

    @classmethod
    def from_dict(cls, d: dict) -> "WorldDescription":
        try:
            objects = [(o["object_id"], o.get("source", "auto"), tuple(float(v) for v in o["pose"])) for o in d.get("objects", [])]
            return cls(str(d["robot"]), dict(d.get("table", {})), objects)
        except (KeyError, TypeError, ValueError) as exc:
            raise PlanningError(f"scene must have 'robot' and objects with 'object_id' and 'pose'; {exc!r}") from exc

    @classmethod
    def load(cls, path: str | Path) -> "WorldDescription":
        try:
            return cls.from_dict(json.loads(Path(path).read_text()))
        except (OSError, json.JSONDecodeError) as exc:
            raise PlanningError(f"cannot read scene file {str(path)!r}: {exc}") from exc

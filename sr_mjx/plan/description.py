"""Picklable world descriptions: a world by name (robot, table fields, objects with their source and
pose), so worker processes can build their own planning world.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..assets.robots import get_robot
from ..common.errors import PlanningError
from ..common.files import read_json
from ..common.validate import Field
from ..world.compose import PlacedObject, World, compose_world
from ..world.table import TableSpec, parse_table


@dataclass
class WorldDescription:
    """A world by name, picklable for worker processes: robot name, ``TableSpec`` fields and
    ``(object_id, source, pose [x y z qx qy qz qw])`` per object. Same as the scene JSON form
    ``{"robot": ..., "table": {...}, "objects": [{"object_id", "source", "pose"}]}``."""

    robot: str
    table: dict = field(default_factory=dict)
    objects: list[tuple[str, str, tuple[float, ...]]] = field(default_factory=list)
    ycb_root: str | None = None  # for objects of source "ycb" (default: $SR_MJX_YCB_ROOT)
    boxes: dict = field(default_factory=dict)  # object id -> half extents (m): the object is that box (model-free)

    def build(self, variant: str = "native", **compose_options) -> World:
        """Compose the world (``variant``: ``"native"``, or ``"mjx"`` with capsule links and object
        hulls; objects loaded through the geometry cache; those in ``boxes`` replaced by boxes of
        those half extents, centred at their pose); ``compose_options`` go to ``compose_world``
        (e.g. ``impratio``, ``integrator``)."""
        from ..assets.objects import box_model, load_object

        try:
            table = TableSpec(**self.table)
        except TypeError as exc:
            raise PlanningError(f"table fields must be among {list(TableSpec().to_dict())}; got {sorted(self.table)}") from exc
        placed = [PlacedObject(box_model(oid, self.boxes[oid]) if oid in self.boxes else load_object(oid, source, self.ycb_root),
                               tuple(float(v) for v in pose)) for oid, source, pose in self.objects]
        return compose_world(get_robot(self.robot), placed, table, variant=variant, **compose_options)

    def to_dict(self) -> dict:
        return {"robot": self.robot, "table": dict(self.table),
                "objects": [{"object_id": o, "source": s, "pose": list(map(float, p))} for o, s, p in self.objects]}

    @classmethod
    def from_dict(cls, d, where: str = "world description") -> "WorldDescription":
        """From the JSON form (``to_dict``), strictly checked: known robot, a full table, catalogue
        objects each with a pose with a unit quaternion and optionally a source (default "auto")."""
        from ..assets.catalogue import CATALOGUE
        from ..assets.robots import ROBOTS

        f = Field(d, where).dict(required=("robot", "table", "objects"))
        table = parse_table(f["table"])
        objects = []
        for o in f["objects"].list(max_len=64):
            od = o.dict(required=("object_id", "pose"), optional=("source",))
            source = od["source"].str(choices=("auto", "proxy", "ycb")) if "source" in od else "auto"
            objects.append((od["object_id"].str(choices=CATALOGUE), source, tuple(od["pose"].pose().tolist())))
        return cls(f["robot"].str(choices=ROBOTS), table.to_dict(), objects)

    @classmethod
    def load(cls, path: str | Path) -> "WorldDescription":
        return cls.from_dict(read_json(path, "scene file"), str(path))

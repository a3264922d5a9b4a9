"""The table: a rectangular top on four legs, SceneReplica's geometry by default (metres, world
frame = robot base frame on the floor, x forward, z up).
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..assets import mjcf
from ..common.errors import WorldError
from .appearance import TABLE_LEG_RGBA, TABLE_TOP_RGBA


@dataclass(frozen=True)
class TableSpec:
    """A rectangular table; SceneReplica's geometry by default.

    The top surface is ``height`` m above the floor, centred ``centre_x`` m in front of the robot
    base; ``size_x`` is its depth (along x, away from the robot) and ``size_y`` its width.
    """

    centre_x: float = 0.8
    centre_y: float = 0.0
    height: float = 0.75
    size_x: float = 0.8
    size_y: float = 1.2
    thickness: float = 0.04

    def __post_init__(self):
        for name in ("height", "size_x", "size_y", "thickness"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise WorldError(f"table {name} must be a positive number of metres, got {v!r}")
        if self.thickness >= self.height:
            raise WorldError(f"table thickness {self.thickness!r} m must be less than its height {self.height!r} m (the top would reach the floor)")

    @property
    def top_z(self) -> float:
        return self.height

    def contains_xy(self, xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether points (..., 2) lie on the top, at least ``margin`` m inside its edges."""
        xy = np.asarray(xy)
        return (np.abs(xy[..., 0] - self.centre_x) <= self.size_x / 2 - margin) & (
            np.abs(xy[..., 1] - self.centre_y) <= self.size_y / 2 - margin
        )

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("centre_x", "centre_y", "height", "size_x", "size_y", "thickness")}


TABLE_LIMITS = {"centre_x": (-5.0, 5.0), "centre_y": (-5.0, 5.0), "height": (0.05, 3.0), "size_x": (0.05, 5.0),
                "size_y": (0.05, 5.0), "thickness": (0.001, 1.0)}  # m, what a file may say


def parse_table(f) -> TableSpec:
    """A ``TableSpec`` from a file's table object (``common.validate.Field``): exactly its six
    fields, in metres, within ``TABLE_LIMITS`` (no defaults for missing fields), the top thinner
    than the table is high."""
    t = f.dict(required=tuple(TABLE_LIMITS))
    try:
        return TableSpec(**{k: t[k].float(*TABLE_LIMITS[k], unit="m") for k in TABLE_LIMITS})
    except WorldError as exc:  # TableSpec's own rules between the fields (the top thinner than the table is high)
        f.fail(str(exc))


def add_table(spec: mujoco.MjSpec, table: TableSpec, legs: bool = True) -> None:
    """Table top (box) and four legs as static world geoms."""
    top = spec.worldbody.add_geom()
    top.name = "table:top"
    top.type = mujoco.mjtGeom.mjGEOM_BOX
    top.size = np.array([table.size_x / 2, table.size_y / 2, table.thickness / 2])
    top.pos = np.array([table.centre_x, table.centre_y, table.height - table.thickness / 2])
    top.rgba = np.array(TABLE_TOP_RGBA)
    top.friction = np.array(mjcf.OBJECT_FRICTION)
    mjcf.set_static_collision(top)
    if not legs:
        return
    leg_h = table.height - table.thickness
    for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)]):
        leg = spec.worldbody.add_geom()
        leg.name = f"table:leg{i}"
        leg.type = mujoco.mjtGeom.mjGEOM_BOX
        leg.size = np.array([0.025, 0.025, leg_h / 2])
        leg.pos = np.array([table.centre_x + sx * (table.size_x / 2 - 0.04), table.centre_y + sy * (table.size_y / 2 - 0.04), leg_h / 2])
        leg.rgba = np.array(TABLE_LEG_RGBA)
        mjcf.set_static_collision(leg)

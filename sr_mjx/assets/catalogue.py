"""The 16 SceneReplica YCB objects: ids, names and masses (kg, from the official YCB list)."""
from __future__ import annotations

from dataclasses import dataclass

from ..common.errors import UnknownObjectError


@dataclass(frozen=True)
class YcbObject:
    """One catalogue entry. ``object_id`` is the YCB folder name, e.g. ``"003_cracker_box"``."""

    object_id: str
    mass: float  # kg
    decompose: bool  # concave: collision is a small convex decomposition, not one hull

    @property
    def number(self) -> str:
        return self.object_id.split("_", 1)[0]

    @property
    def name(self) -> str:
        return self.object_id.split("_", 1)[1]


_ENTRIES = [
    ("003_cracker_box", 0.411, False),
    ("004_sugar_box", 0.514, False),
    ("005_tomato_soup_can", 0.349, False),
    ("006_mustard_bottle", 0.603, False),
    ("007_tuna_fish_can", 0.171, False),
    ("008_pudding_box", 0.187, False),
    ("009_gelatin_box", 0.097, False),
    ("010_potted_meat_can", 0.370, False),
    ("011_banana", 0.066, False),
    ("021_bleach_cleanser", 1.131, False),
    ("024_bowl", 0.147, True),
    ("025_mug", 0.118, True),
    ("035_power_drill", 0.895, True),
    ("037_scissors", 0.082, True),
    ("040_large_marker", 0.0158, False),
    ("052_extra_large_clamp", 0.202, True),
]


CATALOGUE: dict[str, YcbObject] = {oid: YcbObject(oid, m, d) for oid, m, d in _ENTRIES}


def object_ids() -> list[str]:
    """The 16 object ids in catalogue order."""
    return list(CATALOGUE)


def resolve_object_id(name: str) -> str:
    """Accept ``"003_cracker_box"``, ``"003"`` or ``"cracker_box"``; return the full id."""
    key = str(name).strip()
    if key in CATALOGUE:
        return key
    for oid, entry in CATALOGUE.items():
        if key in (entry.number, entry.name):
            return oid
    raise UnknownObjectError(
        f"unknown object {name!r}; expected one of the 16 SceneReplica objects: "
        + ", ".join(CATALOGUE)
    )


def catalogue_entry(name: str) -> YcbObject:
    return CATALOGUE[resolve_object_id(name)]

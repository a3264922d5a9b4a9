"""The 16 SceneReplica YCB objects: ids, names and masses (kg, from the official YCB list)."""
from __future__ import annotations

from dataclasses import dataclass

from ..common.errors import UnknownObjectError


@dataclass(frozen=True)
class YcbObject:
    """One catalogue entry. ``object_id`` is the YCB folder name, e.g. ``"003_cracker_box"``."""

    object_id: str
    mass: float  # kg
    collision: str = "hull"  # how a scan becomes collision geometry (``convex.collision_parts``)
    parts: int = 1  # convex parts asked of the decomposition

    @property
    def number(self) -> str:
        return self.object_id.split("_", 1)[0]

    @property
    def name(self) -> str:
        return self.object_id.split("_", 1)[1]


# Collision geometry of a scan, chosen by measurement (``sr-mjx info`` prints the fidelity): one
# convex hull where the object is nearly convex; CoACD for solid concave shapes; surface clusters
# for thin-walled open ones (bowl, mug), which keep their cavities open. See ``convex``.
_ENTRIES = [
    ("003_cracker_box", 0.411, "hull", 1),
    ("004_sugar_box", 0.514, "hull", 1),
    ("005_tomato_soup_can", 0.349, "hull", 1),
    ("006_mustard_bottle", 0.603, "hull", 1),
    ("007_tuna_fish_can", 0.171, "hull", 1),
    ("008_pudding_box", 0.187, "hull", 1),
    ("009_gelatin_box", 0.097, "hull", 1),
    ("010_potted_meat_can", 0.370, "hull", 1),
    ("011_banana", 0.066, "coacd", 8),
    ("021_bleach_cleanser", 1.131, "hull", 1),
    ("024_bowl", 0.147, "shell", 32),
    ("025_mug", 0.118, "shell", 48),
    ("035_power_drill", 0.895, "coacd", 16),
    ("037_scissors", 0.082, "coacd", 16),
    ("040_large_marker", 0.0158, "hull", 1),
    ("052_extra_large_clamp", 0.202, "coacd", 24),
]

CATALOGUE: dict[str, YcbObject] = {oid: YcbObject(oid, m, c, k) for oid, m, c, k in _ENTRIES}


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

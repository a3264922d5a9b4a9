"""The grasp-set file: grasps of one object for one gripper, as end-effector poses in the object's
centred frame, with their contact widths and scores.

Grasp poses are poses of the ``sr_mjx:ee`` site (origin at the grasp centre between the fingers,
x = approach, y = closing direction) in the object frame (``assets.objects``). Files store them as
``[x, y, z, qx, qy, qz, qw]``.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from .. import __version__
from ..common.errors import SrMjxError
from ..common.poses import pose_to_xyzquat, xyzquat_to_pose

FORMAT_VERSION = 1


@dataclass
class GraspSet:
    """Grasps of one object for one gripper (poses in the object frame)."""

    object_id: str
    gripper: str
    source: str  # geometry source of the object ("ycb" or "proxy")
    poses: np.ndarray  # (N, 4, 4)
    widths: np.ndarray  # (N,) contact distance between the two antipodal points, m
    seed: int
    scores: dict[str, np.ndarray] = field(default_factory=dict)  # name -> (N,)
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.poses)

    def to_dict(self) -> dict:
        grasps = []
        for i in range(len(self)):
            g = {"pose": pose_to_xyzquat(self.poses[i]), "width": float(self.widths[i])}
            g.update({k: float(v[i]) for k, v in self.scores.items()})
            grasps.append(g)
        import mujoco

        versions = {"sr_mjx": __version__, "mujoco": mujoco.__version__, "trimesh": trimesh.__version__, "numpy": np.__version__}
        return {"format": "sr_mjx.graspset", "format_version": FORMAT_VERSION, "sr_mjx": __version__, "versions": versions,
                "object_id": self.object_id, "gripper": self.gripper, "source": self.source, "seed": self.seed,
                "frame": "end-effector site sr_mjx:ee (grasp centre between the fingers) in the object's centred frame; +x = approach, +y = closing",
                "pose_format": "[x, y, z, qx, qy, qz, qw]", "meta": self.meta, "grasps": grasps}

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.to_dict(), indent=1))
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "GraspSet":
        path = Path(path)
        try:
            d = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise SrMjxError(f"cannot read grasp set {str(path)!r}: {exc}") from exc
        if d.get("format") != "sr_mjx.graspset" or "grasps" not in d:
            raise SrMjxError(f"{str(path)!r} is not an sr_mjx grasp-set file")
        grasps = d["grasps"]
        poses = np.array([xyzquat_to_pose(g["pose"]) for g in grasps]).reshape(-1, 4, 4)
        keys = [k for k in (grasps[0] if grasps else {}) if k not in ("pose", "width")]
        scores = {k: np.array([g[k] for g in grasps]) for k in keys}
        return cls(d["object_id"], d["gripper"], d["source"], poses, np.array([g["width"] for g in grasps]), d["seed"], scores, d.get("meta", {}))

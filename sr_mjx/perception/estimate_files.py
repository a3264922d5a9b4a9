"""Real estimators by file: a pose estimator's or a grasp network's output for the images
``sr-mjx bench export`` wrote, read back by ``sr-mjx bench run --poses FILE`` / ``--grasp-file FILE``.

A *step* is one pick of one episode: ``(scene_id, order, seed, step)`` with ``step`` the pick's
index in the order (0-4), the same key as the export's ``index.json`` and the run's records.
Poses are ``[x y z qx qy qz qw]`` (metres; the quaternion is normalised on reading), of the
object frame of the scene file's object model, in the frame the file names:

- ``"world"``: the robot base frame on the floor (x forward, z up), as the scene files;
- ``"camera"``: the step's camera frame, OpenCV axes (x right, y down, z forward); each step
  then carries ``camera_to_world`` (4 x 4), copied from the export (the templates the export
  writes already hold it).

Pose estimates (``--poses``)::

    {"format": "sr_mjx.pose_estimates", "format_version": 1, "frame": "world" | "camera",
     "steps": [{"scene_id": 0, "order": "nearest_first", "seed": 0, "step": 0,
                "camera_to_world": [[4 x 4]],            # frame "camera" only
                "state_digest": "...",                   # optional: the export's, see below
                "objects": {"005_tomato_soup_can": [x, y, z, qx, qy, qz, qw] | null, ...}}]}

An object on the table that a step does not list, or lists as null, was not detected (a miss);
objects a step lists that are not on the table are ignored.

Grasp estimates (``--grasp-file``): the same step keys, and per object a list of grasps, each the
pose of the ``sr_mjx:ee`` site (the README's grasp frame: origin midway between the fingers'
inner faces, at the middle of the Fetch's pads along the approach, 42 mm behind the Panda's
fingertips; +x the approach out of the palm, +y the closing direction) and a score::

    {"format": "sr_mjx.grasp_estimates", "format_version": 1, "frame": "world" | "camera",
     "steps": [{"scene_id": 0, "order": "nearest_first", "seed": 0, "step": 0,
                "camera_to_world": [[4 x 4]], "state_digest": "...",
                "grasps": {"005_tomato_soup_can": [{"pose": [x, y, z, qx, qy, qz, qw], "score": 0.93}, ...]}}]}

``state_poses`` (optional; the export writes it: id -> world pose of each object on the table) ties
a step to the scene state that was exported: a run whose scene has come out differently at that
step (an earlier pick went otherwise: an object missing or moved by more than 1 mm or 2 mrad)
marks the pick ``diverged`` in its record. A step without it falls back to ``state_digest`` (the
same poses rounded to 1 mm and 1e-3: a rounding, so a state at a rounding boundary can differ by
0.1 um and still count as diverged). Malformed
files raise ``EstimateFileError`` naming the file, the field and the problem.
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field

import numpy as np

from ..assets.catalogue import object_ids
from ..common.errors import FileFormatError, SrMjxError
from ..common.files import file_sha256, read_json
from ..common.poses import pose_to_xyzquat, quat_angle_deg, xyzquat_to_pose
from ..common.validate import Field

POSES_FORMAT, GRASPS_FORMAT, FORMAT_VERSION = "sr_mjx.pose_estimates", "sr_mjx.grasp_estimates", 1
FRAMES = ("world", "camera")
ORDERS = ("nearest_first", "random")
MAX_GRASPS_PER_OBJECT = 10_000
MAX_ID = 10**9  # scene ids and seeds


class EstimateFileError(FileFormatError):
    """A pose or grasp estimate file that is missing, malformed or does not fit the run."""


@dataclass(frozen=True, order=True)
class StepKey:
    """One pick of one episode (see the module docstring)."""

    scene_id: int
    order: str
    seed: int
    step: int

    def __str__(self) -> str:
        return f"scene {self.scene_id} order {self.order} seed {self.seed} step {self.step}"

    def to_dict(self) -> dict:
        return {"scene_id": self.scene_id, "order": self.order, "seed": self.seed, "step": self.step}


STATE_POSITION_TOL_M = 1e-3  # a step's scene is the exported one when every object lies within these
STATE_ROTATION_TOL_RAD = 2e-3


def state_digest(poses: dict) -> str:
    """A short digest of a scene state: the ids of the objects on the table with their poses
    (``[x y z qx qy qz qw]``, world frame) rounded to 1 mm and 1e-3 (quaternion sign fixed). A
    rounding, not a tolerance: two states 0.1 um apart across a rounding boundary differ, so a step
    that carries ``state_poses`` is compared by ``same_state`` instead."""
    parts = []
    for oid in sorted(poses):
        p = np.asarray(poses[oid], float)
        q = p[3:] * (1.0 if p[6] >= 0 else -1.0)
        parts.append(f"{oid}:" + ",".join(f"{v:.3f}" for v in (*p[:3], *q)) + ";")
    return hashlib.sha256("".join(parts).encode()).hexdigest()[:16]


def same_state(exported: dict, truth: dict) -> bool:
    """Whether two scene states (id -> ``[x y z qx qy qz qw]``, world frame) hold the same objects,
    each within ``STATE_POSITION_TOL_M`` and ``STATE_ROTATION_TOL_RAD`` (either quaternion sign)."""
    if set(exported) != set(truth):
        return False
    for oid, p in exported.items():
        a, b = np.asarray(p, float), np.asarray(truth[oid], float)
        angle = np.radians(quat_angle_deg(a[3:], b[3:]))
        if not (np.linalg.norm(a[:3] - b[:3]) <= STATE_POSITION_TOL_M and angle <= STATE_ROTATION_TOL_RAD):  # NaN: not the same
            return False
    return True


@dataclass
class _Step:
    camera_to_world: np.ndarray | None
    digest: str | None
    entries: dict = field(default_factory=dict)  # object id -> world-frame value
    state_poses: dict | None = None  # object id -> exported world pose (7,), when the file has them


@dataclass
class EstimateFile:
    """A read estimate file: ``kind`` ``"poses"`` or ``"grasps"``, the file's ``sha256``, its steps."""

    path: str
    kind: str
    sha256: str
    steps: dict  # StepKey -> _Step

    def step(self, key: StepKey) -> _Step:
        try:
            return self.steps[key]
        except KeyError:
            raise EstimateFileError(f"{self.kind} file {self.path!r} has no entry for {key}; it must cover every pick of the run "
                                    "(export the run's steps with `sr-mjx bench export`)") from None

    def diverged(self, key: StepKey, truth: dict) -> bool | None:
        """Whether the run's scene at ``key`` (``truth``: id -> pose of the objects on the table)
        differs from the exported one: by ``same_state`` when the step carries the exported poses
        (``state_poses``), else by its digest; None when it carries neither."""
        step = self.step(key)
        if step.state_poses is not None:
            return not same_state(step.state_poses, truth)
        return None if step.digest is None else step.digest != state_digest(truth)

    def poses(self, key: StepKey, on_table: list[str]) -> dict:
        """World-frame pose estimates (id -> (7,) or None) of the ``on_table`` objects."""
        entries = self.step(key).entries
        return {o: entries.get(o) for o in on_table}

    def grasps(self, key: StepKey, object_id: str) -> tuple[np.ndarray, np.ndarray]:
        """The grasps for ``object_id`` at ``key``: world-frame ee poses (N, 4, 4) and scores (N,),
        best score first."""
        poses, scores = self.step(key).entries.get(object_id, (np.zeros((0, 4, 4)), np.zeros(0)))
        order = np.argsort(-scores, kind="stable")
        return poses[order], scores[order]


def _world_pose(p: np.ndarray, cam: np.ndarray | None) -> np.ndarray:
    T = xyzquat_to_pose(np.concatenate([p[:3], p[3:] / np.linalg.norm(p[3:])]))
    return T if cam is None else cam @ T


def load_estimates(path: str | os.PathLike, kind: str) -> EstimateFile:
    """Read a ``kind`` (``"poses"`` or ``"grasps"``) estimate file; see the module docstring."""
    if kind not in ("poses", "grasps"):
        raise SrMjxError(f"estimate file kind must be 'poses' or 'grasps', got {kind!r}")
    label = "pose estimate" if kind == "poses" else "grasp estimate"
    where = f"{label} file {str(path)!r}"
    raw = read_json(path, f"{label} file", EstimateFileError)
    root = Field(raw, where, error=EstimateFileError)
    root.expect_format(POSES_FORMAT if kind == "poses" else GRASPS_FORMAT, label)
    top = root.dict(required=("format", "format_version", "frame", "steps"), optional=("source", "comment"))
    top["format_version"].int(FORMAT_VERSION, FORMAT_VERSION)
    frame = top["frame"].str(choices=FRAMES)
    entry_key = "objects" if kind == "poses" else "grasps"
    known = set(object_ids())
    steps = {}
    for s in top["steps"].list(max_len=1_000_000):
        d = s.dict(required=("scene_id", "order", "seed", "step", entry_key), optional=("camera_to_world", "state_digest", "state_poses"))
        key = StepKey(d["scene_id"].int(0, MAX_ID), d["order"].str(choices=ORDERS), d["seed"].int(0, MAX_ID), d["step"].int(0, 63))
        if key in steps:
            s.fail(f"{key} is listed twice")
        cam = None
        if frame == "camera":
            if "camera_to_world" not in d:
                s.fail("a camera-frame file needs camera_to_world (4 x 4) in every step")
            cam = d["camera_to_world"].matrix(4, 4, 4)
            if not (np.allclose(cam[3], [0, 0, 0, 1]) and np.allclose(cam[:3, :3] @ cam[:3, :3].T, np.eye(3), atol=1e-4)):
                d["camera_to_world"].fail("is not a rigid transform (rotation and last row [0 0 0 1])")
            if np.linalg.det(cam[:3, :3]) < 0.0:
                d["camera_to_world"].fail("is a reflection (its 3 x 3 part has determinant -1), not a rotation")
        digest = d["state_digest"].str(max_len=64) if "state_digest" in d else None
        state_poses = None
        if "state_poses" in d:
            sp = d["state_poses"]
            if not isinstance(sp.value, dict):
                sp.fail("expected an object mapping object ids to world poses [x y z qx qy qz qw]")
            state_poses = {oid: np.asarray(v.pose(), float) for oid, v in sp.mapping().items()}  # a unit quaternion each
        objects = d[entry_key]
        if not isinstance(objects.value, dict):
            objects.fail("expected an object mapping object ids to " + ("poses" if kind == "poses" else "grasp lists"))
        entries = {}
        for oid, v in objects.mapping().items():
            if oid not in known:
                objects.fail(f"unknown object id {oid!r} (expected SceneReplica's YCB ids, e.g. 005_tomato_soup_can)")
            if kind == "poses":
                p = v.optional("pose")
                entries[oid] = None if p is None else np.asarray(pose_to_xyzquat(_world_pose(p, cam)), float)
            else:
                gs = v.list(max_len=MAX_GRASPS_PER_OBJECT)
                poses, scores = [], []
                for g in gs:
                    gd = g.dict(required=("pose", "score"))
                    poses.append(_world_pose(gd["pose"].pose(), cam))
                    scores.append(gd["score"].float(-1e6, 1e6))
                entries[oid] = (np.stack(poses) if poses else np.zeros((0, 4, 4)), np.asarray(scores, float))
        steps[key] = _Step(cam, digest, entries, state_poses)
    return EstimateFile(str(path), kind, file_sha256(path), steps)

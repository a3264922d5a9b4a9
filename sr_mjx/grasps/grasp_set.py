"""The grasp-set file: grasps of one object for one gripper, as end-effector poses in the object's
centred frame, with their contacts, widths and scores.

Frames, exactly: a grasp ``pose`` is the pose of the ``sr_mjx:ee`` site in the object's centred
frame (``assets.objects``), stored as ``[x, y, z, qx, qy, qz, qw]``; +x is the approach, +y the
closing direction, +z = x cross y. The site is the Fetch's ``gripper_link`` origin, between the
finger pads at the middle of their length, and for the Panda 0.1034 m beyond the flange, between
the finger roots. The antipodal contacts' midpoint, ``contact`` (object frame, m), lies ``depth``
metres ahead of the site along +x (0 = at the site; up to 4 mm short of the fingertips for
fingertip grasps); ``width`` is the distance between the two contacts.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from .. import __version__
from ..common.files import atomic_write_json, read_json
from ..common.poses import pose_to_xyzquat, xyzquat_to_pose
from ..common.validate import Field

FORMAT_VERSION = 2  # 2: contact and depth per grasp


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
    contacts: np.ndarray | None = None  # (N, 3) antipodal contacts' midpoint, object frame, m
    depths: np.ndarray | None = None  # (N,) m from the ee site to the contact midpoint along +x

    def __post_init__(self):
        if self.depths is None:
            self.depths = np.zeros(len(self.poses))
        if self.contacts is None:
            self.contacts = self.poses[:, :3, 3] + self.depths[:, None] * self.poses[:, :3, 0]

    def __len__(self) -> int:
        return len(self.poses)

    def to_dict(self) -> dict:
        grasps = []
        for i in range(len(self)):
            g = {"pose": pose_to_xyzquat(self.poses[i]), "width": float(self.widths[i]),
                 "contact": [round(float(v), 6) for v in self.contacts[i]], "depth": round(float(self.depths[i]), 6)}
            g.update({k: float(v[i]) for k, v in self.scores.items()})
            grasps.append(g)
        import mujoco

        versions = {"sr_mjx": __version__, "mujoco": mujoco.__version__, "trimesh": trimesh.__version__, "numpy": np.__version__}
        return {"format": "sr_mjx.graspset", "format_version": FORMAT_VERSION, "sr_mjx": __version__, "versions": versions,
                "object_id": self.object_id, "gripper": self.gripper, "source": self.source, "seed": self.seed,
                "frame": ("pose: the end-effector site sr_mjx:ee in the object's centred frame, +x = approach, +y = closing; contact: the "
                          "antipodal contacts' midpoint (object frame), depth m ahead of the site along +x"),
                "pose_format": "[x, y, z, qx, qy, qz, qw]", "meta": self.meta, "grasps": grasps}

    def save(self, path: str | Path) -> Path:
        """Write the set as JSON, atomically."""
        return atomic_write_json(path, self.to_dict())

    @classmethod
    def load(cls, path: str | Path) -> "GraspSet":
        """Read a grasp-set file; every field is checked (``FileFormatError`` names the file,
        the field and the problem)."""
        return parse_grasp_set(Field(read_json(path, "grasp-set file"), str(path)))


TOP_KEYS = ("format", "format_version", "sr_mjx", "versions", "object_id", "gripper", "source", "seed", "frame", "pose_format", "meta", "grasps")
RATE_SCORE = re.compile(r"(success_rate(_pose\d+|_best_pose)?|exact_success_pose\d+)$")
COUNT_SCORE = re.compile(r"n_(success|slipped|missed|table_collision|unstable)$")
MAX_GRASPS = 100_000


GRASPABILITY_KEYS = ("min_success", "confidence", "poses")
GRASPABILITY_OPTIONAL = ("trials_per_candidate", "max_trials_per_candidate", "candidates_per_pose", "seed", "backend")
POSE_VERDICT_KEYS = ("graspable", "successes", "trials", "lower_bound")
POSE_VERDICT_OPTIONAL = ("undecided", "candidate", "upper_bound", "rounds")


def _check_graspability(gr: Field) -> None:
    """The stage-2 record (``graspability.confirm_graspable``): known keys only, and every pose's
    verdict consistent with its own counts: the Wilson bounds recomputed from successes / trials
    at the record's confidence (to the file's 4 decimals; a pose with no candidate has no trials
    and bounds 0), graspable exactly when the lower bound clears ``min_success``. ``undecided`` is
    only type-checked: it depends on the other candidates' bounds, which the record does not keep."""
    from .graspability import wilson_interval

    if not isinstance(gr.value, dict):
        gr.fail("expected an object")
    gd = gr.dict(required=GRASPABILITY_KEYS, optional=GRASPABILITY_OPTIONAL)
    min_success, confidence = gd["min_success"].float(0.0, 1.0), gd["confidence"].float(0.5, 0.999999)
    if confidence <= 0.5:
        gd["confidence"].fail(f"{confidence} must lie in (0.5, 1)")
    for k in ("trials_per_candidate", "max_trials_per_candidate", "candidates_per_pose", "seed"):
        if k in gd:
            gd[k].int(0, 2**63 - 1)
    for p in gd["poses"].list(max_len=64):
        pd = p.dict(required=POSE_VERDICT_KEYS, optional=POSE_VERDICT_OPTIONAL)
        graspable = pd["graspable"].bool()
        n = pd["trials"].int(0, 10**6)
        k = pd["successes"].int(0, n)
        lo, hi = (float(b) for b in wilson_interval(k, n, confidence)) if n > 0 else (0.0, 0.0)  # no trials: no candidate, bounds 0
        for name, bound in (("lower_bound", lo), ("upper_bound", hi)):
            if name in pd and abs(pd[name].float(0.0, 1.0) - bound) > 1e-4:
                pd[name].fail(f"is not the Wilson bound of {k} / {n} at {confidence} ({bound:.4f})")
        if graspable != (n > 0 and lo >= min_success):
            pd["graspable"].fail(f"contradicts its counts: {k} / {n} has a lower bound {lo:.4f} against min_success {min_success}")
        if "undecided" in pd:
            pd["undecided"].bool()
        if "rounds" in pd:
            pd["rounds"].int(0, 10**6)


def parse_grasp_set(f: Field) -> GraspSet:
    """A ``GraspSet`` from its JSON form (``GraspSet.to_dict``), strictly checked."""
    from ..assets.catalogue import CATALOGUE
    from ..assets.gripper import GRIPPERS

    f.expect_format("sr_mjx.graspset", "grasp-set")
    d = f.dict(required=TOP_KEYS)
    d["format"].str(choices=("sr_mjx.graspset",))
    d["format_version"].int(FORMAT_VERSION, FORMAT_VERSION)
    for k in ("sr_mjx", "frame", "pose_format"):
        d[k].str()
    d["versions"].mapping()
    meta = d["meta"]
    if not isinstance(meta.value, dict):
        meta.fail("expected an object")
    m = meta.mapping()
    if "geometry_digest" in m:
        m["geometry_digest"].str(max_len=64)
    if "topdown_success_pose" in m:
        [r.float(0.0, 1.0) for r in m["topdown_success_pose"].list(max_len=64)]
    if "graspability" in m:
        _check_graspability(m["graspability"])
    if "scoring" in m:
        sc = m["scoring"]
        if not isinstance(sc.value, dict):
            sc.fail("expected an object")
        sd = sc.mapping(required=("protocol",))
        sd["protocol"].int(0, 10**6)
        for k in ("n_perturb", "exact_trials", "trials", "trials_simulated", "seed"):
            if k in sd:
                sd[k].int(1 if k == "n_perturb" else 0, 2**63 - 1)
        if "trials" in sd and "trials_simulated" in sd and sd["trials_simulated"].value > sd["trials"].value:
            sd["trials_simulated"].fail("more trials simulated than run")
    grasps = d["grasps"].list(max_len=MAX_GRASPS)
    keys = sorted(grasps[0].value) if grasps and isinstance(grasps[0].value, dict) else ["pose", "width"]
    score_keys = [k for k in keys if k not in ("pose", "width", "contact", "depth")]
    for k in score_keys:
        if not (RATE_SCORE.match(k) or COUNT_SCORE.match(k)):
            grasps[0].fail(f"unknown score {k!r}")
    poses, widths, contacts, depths, scores = [], [], [], [], {k: [] for k in score_keys}
    for g in grasps:
        gd = g.dict(required=("pose", "width", "contact", "depth", *score_keys))
        contacts.append(gd["contact"].vector(3, -1.0, 1.0))
        depths.append(gd["depth"].float(0.0, 0.2, unit="m"))
        poses.append(xyzquat_to_pose(gd["pose"].pose()))
        if np.abs(poses[-1][:3, 3]).max() > 1.0:
            gd["pose"].fail("grasp position is more than 1 m from the object's centre")
        widths.append(gd["width"].float(0.0, 0.5, unit="m"))
        for k in score_keys:
            scores[k].append(gd[k].float(0.0, 1.0) if RATE_SCORE.match(k) else float(gd[k].int(0, 10**9)))
    return GraspSet(d["object_id"].str(choices=CATALOGUE), d["gripper"].str(choices=GRIPPERS), d["source"].str(choices=("proxy", "ycb")),
                    np.array(poses).reshape(-1, 4, 4), np.array(widths), d["seed"].int(0, 2**63 - 1),
                    {k: np.array(v) for k, v in scores.items()}, dict(meta.value), np.array(contacts).reshape(-1, 3), np.array(depths))

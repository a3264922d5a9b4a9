"""The scored grasp database: one grasp-set file per object and gripper, generated and scored
once, reused by the scene job, and tied to the geometry it was made from.

Files are ``<gripper>_gripper-<object>.json`` (``grasps.GraspSet``). A set is reused only if its
``meta["geometry_digest"]`` matches the object as loaded now (mesh, collision parts, stable
poses and their probabilities, mass) and its scores come from the current trial protocol (``trials.PROTOCOL``), so a user's own
YCB scans, edited proxies or a changed trial never pick up stale scores. Built-in sets for
the proxies and for the YCB google_16k scans live in ``assets/grasps/<source>/``
(``scripts/make_grasp_db.py``); anything else is generated into the job's output directory.

Besides the per-grasp trial scores (``trials.score_grasp_set``) each set records, per stable pose,
the success rate of SceneReplica's model-based top-down grasp (``meta["topdown_success_pose"]``)
and the stage-2 graspability verdict (``graspability.confirm_graspable``: a Wilson lower bound on
the best candidate's success, ``meta["graspability"]``). The scene sampler draws only graspable
poses.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from ..assets.gripper import GripperSpec, get_gripper
from ..assets.objects import ASSETS_DIR, ObjectModel
from ..common.errors import SrMjxError
from .grasp_set import GraspSet
from .sampling import generate_grasp_set
from .graspability import confirm_graspable, graspable_poses
from .trials import PROTOCOL, score_grasp_set, score_topdown

BUILTIN_DIR = ASSETS_DIR / "grasps"

__all__ = ["BUILTIN_DIR", "build_scored_set", "geometry_digest", "graspable_poses", "load_or_build", "matches", "pose_success", "score_set",
           "set_filename"]


DIGEST_VERSION = 2  # 2: the mass and the stable-pose probabilities are hashed too (1: geometry only)


def geometry_digest(model: ObjectModel) -> str:
    """A short hash of what the scores depend on: visual mesh, collision parts, stable poses (their
    transforms and probabilities: ``success_rate`` is weighted by them) and the mass (kg: the
    trials simulate it). Version 1 digests (geometry only) no longer match: re-stamp a set whose
    mass and probabilities are unchanged with ``scripts/restamp_grasp_digests.py``."""
    h = hashlib.sha256(f"{model.object_id}\0digest{DIGEST_VERSION}".encode())
    for a in [model.visual.vertices, model.visual.faces, *[p.vertices for p in model.collision_parts], model.stable_poses.transforms,
              model.stable_poses.probabilities, [model.mass]]:
        h.update(np.ascontiguousarray(np.round(np.asarray(a, float), 6)).tobytes())
    return h.hexdigest()[:16]


def set_filename(gripper: str, object_id: str) -> str:
    return f"{gripper}_gripper-{object_id}.json"


def score_set(gs: GraspSet, model: ObjectModel, gripper: GripperSpec, n_perturb: int = 10, seed: int = 0, backend: str = "native",
              threads: int | None = None) -> GraspSet:
    """Score ``gs`` in place: its grasps in every stable pose, the top-down grasp per pose, and
    the stage-2 graspability verdict per pose and the geometry digest (what ``matches`` checks).
    An empty set gets an empty scoring record (its poses can still be graspable top-down)."""
    if len(gs):
        score_grasp_set(gs, model, gripper, n_perturb=n_perturb, seed=seed, backend=backend, threads=threads)
    else:
        gs.meta["scoring"] = {"protocol": PROTOCOL, "backend": backend, "n_perturb": n_perturb, "trials": 0, "trials_simulated": 0}
    top = score_topdown(model, gripper, n_perturb=n_perturb, backend=backend, seed=seed, threads=threads)
    gs.meta["topdown_success_pose"] = [round(float(r), 3) for r in top]
    confirm_graspable(gs, model, gripper, seed=seed, backend=backend, threads=threads)
    gs.meta["geometry_digest"] = geometry_digest(model)
    return gs


def build_scored_set(model: ObjectModel, gripper: GripperSpec | str, count: int = 100, n_perturb: int = 10, seed: int = 0,
                     threads: int | None = None) -> GraspSet:
    """Generate ``count`` grasps and ``score_set`` them."""
    gripper = get_gripper(gripper) if isinstance(gripper, str) else gripper
    try:
        gs = generate_grasp_set(model, gripper, count=count, seed=seed)
    except SrMjxError as exc:  # e.g. the Panda's 8 cm hand on an 8.5 cm can that lies flat
        gs = GraspSet(model.object_id, gripper.name, model.source, np.zeros((0, 4, 4)), np.zeros(0), seed, {}, {"no_grasp": str(exc)})
    return score_set(gs, model, gripper, n_perturb, seed, threads=threads)


def matches(gs: GraspSet, model: ObjectModel, gripper: str, digest: str | None = None) -> bool:
    """Whether a stored set was scored for this object, gripper, geometry and trial protocol, with
    its unperturbed trials (``digest``: ``geometry_digest(model)`` if already computed)."""
    digest = geometry_digest(model) if digest is None else digest
    scoring = gs.meta.get("scoring", {})
    return (gs.object_id == model.object_id and gs.gripper == gripper and gs.meta.get("geometry_digest") == digest
            and scoring.get("protocol") == PROTOCOL and (len(gs) == 0 or "exact_trials" in scoring))


def load_or_build(model: ObjectModel, gripper: str, out_dir: str | Path, count: int = 100, n_perturb: int = 10, seed: int = 0,
                  search=(BUILTIN_DIR,)) -> tuple[GraspSet, Path]:
    """The scored set of ``model`` for ``gripper``: from ``out_dir`` or a built-in directory
    (``<dir>/<source>/``) when it ``matches``, else built and saved to ``out_dir``. ``count``,
    ``n_perturb`` and ``seed`` apply only to a set that has to be built: a matching stored set is
    reused whatever they are (its own seed and counts are in its file)."""
    name = set_filename(gripper, model.object_id)
    candidates = [Path(out_dir) / name] + [Path(d) / model.source / name for d in search]
    digest = geometry_digest(model)
    for path in candidates:
        if path.is_file():
            try:
                gs = GraspSet.load(path)
            except SrMjxError:
                continue
            if matches(gs, model, gripper, digest):
                if path != candidates[0]:
                    gs.save(candidates[0])
                return gs, candidates[0]
    gs = build_scored_set(model, gripper, count, n_perturb, seed)
    return gs, gs.save(candidates[0])


def pose_success(gs: GraspSet, pose: int) -> np.ndarray:
    """(N,) each grasp's success rate with the object in stable pose ``pose`` (zeros if unscored)."""
    return np.asarray(gs.scores.get(f"success_rate_pose{pose}", np.zeros(len(gs))), float)


def pose_exact_success(gs: GraspSet, pose: int) -> np.ndarray | None:
    """(N,) each grasp's unperturbed trial outcome (1.0 held) in stable pose ``pose``; None for a
    set scored before the exact trials were stored."""
    v = gs.scores.get(f"exact_success_pose{pose}")
    return None if v is None else np.asarray(v, float)

"""The grasps the scene job tries per object: the scored grasp sets (copied from the built-in
database when the geometry matches, else generated and scored once), their graspable-pose masks,
and SceneReplica's model-based top-down grasp in a composed world.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..assets.catalogue import object_ids
from ..assets.objects import load_object
from .config import JobConfig


def scene_grasps(world, body: str) -> np.ndarray:
    """SceneReplica's model-based top-down grasp of one object in a world (PCA of its full
    collision geometry), world frame, (0 or 1, 4, 4)."""
    from ..assets.gripper import get_gripper
    from ..grasps.topdown import topdown_grasp

    g = topdown_grasp(world.body_points(body), world.table.top_z, get_gripper(world.robot.name))
    return g.pose[None] if g.ok else np.zeros((0, 4, 4))


def ensure_grasp_sets(cfg: JobConfig, out: Path, count: int = 100, models=None) -> tuple[Path, dict]:
    """Scored grasp sets of every object for the robot's gripper in ``out/grasps``: copied from
    the built-in database when the geometry matches, else generated and scored once
    (``grasp_db``). Returns the directory and {object id: graspable-pose mask}."""
    from ..grasps.database import graspable_poses, load_or_build

    gdir = Path(out) / "grasps"
    gdir.mkdir(parents=True, exist_ok=True)
    masks = {}
    for i, oid in enumerate(object_ids()):
        model = models[i] if models is not None else load_object(oid, cfg.source, cfg.ycb_root)
        gs, _ = load_or_build(model, cfg.robot, gdir, count=count, seed=cfg.seed)
        masks[oid] = graspable_poses(gs, len(model.stable_poses))
    return gdir, masks


_GRASP_CACHE: dict = {}


def grasp_set_poses(gdir: str, robot: str, oid: str, stable_pose: int) -> tuple[np.ndarray, np.ndarray]:
    """(poses (N, 4, 4) object frame, success rate (N,) in ``stable_pose``) of a saved grasp set."""
    from ..grasps.database import pose_success, set_filename
    from ..grasps.grasp_set import GraspSet

    path = Path(gdir) / set_filename(robot, oid)
    key = (str(path), path.stat().st_mtime_ns)  # a rebuilt set is read again
    if key not in _GRASP_CACHE:
        _GRASP_CACHE[key] = GraspSet.load(path)
    gs = _GRASP_CACHE[key]
    return gs.poses, pose_success(gs, stable_pose)

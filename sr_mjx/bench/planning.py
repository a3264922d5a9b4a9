"""Planning one benchmark pick the way SceneReplica's model-based pipeline does, on a worker
process: the planning world holds what perception *believes* (every object still on the table at
its estimated pose; a missed object is absent), the target's offline grasps are placed at its
estimated pose and tried in SceneReplica's order through the whole pick (``plan.pick.plan_pick``),
then the PCA top-down grasp of the estimated model when none plans. World frame, metres, radians.

Every request reseeds OMPL's process-wide generator and the IK seeds from its own seed, so a
pick's plan does not depend on which worker planned it or what that worker planned before
(measured: the same query after a forced reseed returns the same path; a solve that reaches its
time limit can still differ with the machine's speed).
"""
from __future__ import annotations

import multiprocessing as mp
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..common.errors import SrMjxError
from ..common.poses import xyzquat_to_pose
from ..plan.description import WorldDescription
from ..plan.pick import PickConfig, PickResult, plan_pick
from .pipelines import TOPDOWN_EXCLUDED, Pipeline

PLANNER_OPTIONS = {"time_limit": 1.0}  # OMPL seconds per solve
TOPDOWN_MAX_WIDTH = {"fetch": 0.098, "panda": 0.078}  # m: SceneReplica's Fetch rule; the Panda's 2 mm under its opening


@dataclass
class PickRequest:
    """One pick to plan. ``estimates``: object id -> estimated pose ``[x y z qx qy qz qw]`` or None
    (missed), for the objects still on the table; ``grasp_dir`` holds the scored grasp sets."""

    name: str  # the episode's name, for messages
    target: str
    robot: str
    table: dict
    source: str
    estimates: dict
    pipeline: Pipeline
    grasp_dir: str
    seed: int
    ycb_root: str | None = None
    stable_pose: int | None = None  # the stable pose the target truly rests in (RESTING_TILT_DEG); None: none
    dropoff_pan_shift: float = 0.0  # rad added to the robot's drop-off pan angle (tests: a release outside the bin)
    boxes: dict | None = None  # model-free: object id -> half extents of its PCA box (``estimates`` hold the box poses)
    target_cloud: np.ndarray | None = None  # model-free: the target's partial cloud (N, 3), world frame
    file_grasps: np.ndarray | None = None  # a grasp file's grasps for the target (N, 4, 4) world ee poses, best score first


@dataclass
class PickPlan:
    """A planned (or failed) pick, picklable. ``grasp``: ``"offline:<index>"``, ``"topdown"`` or
    None; ``stages``: stage name -> ``Trajectory`` of the taken grasp (empty when none planned);
    ``grasps_tried`` counts grasps screened; ``reason`` / ``failed_stage`` say why none planned."""

    success: bool
    target: str
    grasp: str | None = None
    grasp_world: np.ndarray | None = None  # (4, 4) the grasp taken, world frame
    grasps_available: int = 0
    grasps_tried: int = 0
    failed_stage: str | None = None
    reason: str = ""
    stages: dict = field(default_factory=dict)
    seconds: float = 0.0
    estimated_missing: bool = False
    predicted_success: float | None = None  # the database's trial success of the grasp taken, in the target's stable pose
    predicted_exact: float | None = None  # its unperturbed trial outcome there (1.0 held): the oracle's prediction
    believed_stable_pose: int | None = None  # the stable pose matching the estimate (None: none within 20 deg)


MAX_POSE_TILT_DEG = 20.0  # an estimate tilted more than this from every stable pose matches none


RESTING_TILT_DEG = 5.0  # the true pose rests in a stable pose when tilted less than this from it


def matching_stable_pose(model, estimated_pose, max_tilt_deg: float = MAX_POSE_TILT_DEG) -> int | None:
    """The stable pose whose up direction (object frame) is nearest the estimate's, or None when
    the estimate is more than ``max_tilt_deg`` from all of them (an object leaning on another)."""
    up = xyzquat_to_pose(estimated_pose)[:3, :3].T @ [0.0, 0.0, 1.0]
    ups = np.einsum("nji,j->ni", model.stable_poses.transforms[:, :3, :3], [0.0, 0.0, 1.0])
    cos = ups @ up
    best = int(np.argmax(cos))
    return best if np.degrees(np.arccos(np.clip(cos[best], -1.0, 1.0))) <= max_tilt_deg else None


def offline_grasps(grasp_dir: str, robot: str, object_id: str, estimated_pose, stable_pose: int | None) -> tuple[np.ndarray, np.ndarray]:
    """The object's offline grasps placed at its estimated pose (world frame, (N, 4, 4)) and their
    indices in the set: those that held the object at least once in the trials of
    ``stable_pose`` (the whole set when it is None)."""
    from ..scenes.grasp_pool import grasp_set_poses

    poses, success = grasp_set_poses(str(grasp_dir), robot, object_id, 0 if stable_pose is None else int(stable_pose))
    keep = np.arange(len(poses)) if stable_pose is None else np.flatnonzero(success > 0)
    return np.einsum("ij,njk->nik", xyzquat_to_pose(estimated_pose), poses[keep]), keep


def plan_request(req: PickRequest, planner_options: dict | None = None) -> PickPlan:
    """Plan ``req`` (see the module docstring); never raises for an infeasible pick."""
    from ..grasps.topdown import topdown_grasp
    from ..plan.planner import WorldPlanner

    t0 = time.perf_counter()
    est = req.estimates.get(req.target)
    if est is None:
        return PickPlan(False, req.target, reason="target not recognised (no pose estimate)", estimated_missing=True)
    objects = [(oid, req.source, tuple(p)) for oid, p in req.estimates.items() if p is not None]
    desc = WorldDescription(req.robot, req.table, objects, req.ycb_root, boxes=dict(req.boxes or {}))
    planner = WorldPlanner.from_description(desc, **{**PLANNER_OPTIONS, **(planner_options or {})})
    planner.reseed(req.seed)
    config = PickConfig(standoff=req.pipeline.standoff, max_grasps=req.pipeline.max_grasps, dropoff_pan_shift=req.dropoff_pan_shift)
    if req.pipeline.grasp_file:
        return _plan_file_grasps(req, planner, config, t0)
    if req.pipeline.grasps == "model_free":
        return _plan_model_free(req, planner, config, t0)
    from ..assets.objects import load_object

    believed = matching_stable_pose(load_object(req.target, req.source, req.ycb_root), est)
    grasps, index = offline_grasps(req.grasp_dir, req.robot, req.target, est, believed)
    result = plan_pick(planner, req.target, grasps, config=config)
    tried = len(result.attempts)
    if result.success:
        result.grasp_index = int(index[result.grasp_index])
    grasp = f"offline:{result.grasp_index}" if result.success else None
    if not result.success and req.pipeline.topdown and req.target not in TOPDOWN_EXCLUDED:
        td = topdown_grasp(planner.world.body_points(req.target), planner.world.table.top_z, req.robot)
        if td.ok and td.width <= TOPDOWN_MAX_WIDTH.get(req.robot, np.inf):
            planner.reseed(req.seed + 1)
            top = plan_pick(planner, req.target, td.pose[None], config=config)
            tried += 1
            if top.success or len(grasps) == 0:
                result, grasp = top, ("topdown" if top.success else None)
    out = _summary(req, result, grasp, len(grasps), tried, time.perf_counter() - t0)
    out.believed_stable_pose = believed
    if grasp is not None and grasp.startswith("offline:") and req.stable_pose is not None:
        noisy, exact = _pose_predictions(req, req.stable_pose)
        out.predicted_success = float(noisy[result.grasp_index])
        out.predicted_exact = None if exact is None else float(exact[result.grasp_index])
    return out


def _plan_model_free(req: PickRequest, planner, config: PickConfig, t0: float) -> PickPlan:
    """Model-free: the PCA top-down grasp of the target's partial cloud, planned among the PCA
    boxes of everything seen (SceneReplica's top-down model-free pipeline, Table 2 method 8)."""
    from ..grasps.topdown import topdown_grasp

    if req.target in TOPDOWN_EXCLUDED:
        return PickPlan(False, req.target, failed_stage="standoff", reason=f"{req.target} is never grasped top-down (SceneReplica)",
                        seconds=time.perf_counter() - t0)
    td = topdown_grasp(req.target_cloud, planner.world.table.top_z, req.robot)
    if not td.ok or td.width > TOPDOWN_MAX_WIDTH.get(req.robot, np.inf):
        return PickPlan(False, req.target, failed_stage="standoff", grasps_available=0,
                        reason=f"no top-down grasp fits the partial cloud: {td.reason if not td.ok else f'width {td.width:.3f} m'}",
                        seconds=time.perf_counter() - t0)
    result = plan_pick(planner, req.target, td.pose[None], config=config)
    return _summary(req, result, "topdown" if result.success else None, 1, 1, time.perf_counter() - t0)


def _plan_file_grasps(req: PickRequest, planner, config: PickConfig, t0: float) -> PickPlan:
    """A grasp file's grasps for the target (the best ``MAX_FILE_GRASPS`` scores, tried in
    SceneReplica's order), planned among what perception gives (estimated poses or PCA boxes)."""
    from .pipelines import MAX_FILE_GRASPS

    grasps = np.zeros((0, 4, 4)) if req.file_grasps is None else np.asarray(req.file_grasps, float)[:MAX_FILE_GRASPS]
    if len(grasps) == 0:
        return PickPlan(False, req.target, failed_stage="standoff", reason="the grasp file has no grasp for the target at this step",
                        seconds=time.perf_counter() - t0)
    result = plan_pick(planner, req.target, grasps, config=config)
    return _summary(req, result, f"file:{result.grasp_index}" if result.success else None, len(grasps), len(result.attempts),
                    time.perf_counter() - t0)


def _pose_predictions(req: PickRequest, stable_pose: int) -> tuple[np.ndarray, np.ndarray | None]:
    """The target's saved set's per-grasp predictions in ``stable_pose``: the success rate under
    the trials' pose noise and the unperturbed trial's outcome (None for sets without it)."""
    from ..grasps.database import pose_exact_success, pose_success
    from ..scenes.grasp_pool import saved_grasp_set

    gs = saved_grasp_set(str(req.grasp_dir), req.robot, req.target)
    return pose_success(gs, int(stable_pose)), pose_exact_success(gs, int(stable_pose))


def _summary(req: PickRequest, result: PickResult, grasp, n_grasps: int, tried: int, seconds: float) -> PickPlan:
    out = PickPlan(result.success, req.target, grasp, result.grasp if result.success else None, n_grasps, tried,
                   None if result.success else (result.failed_stage or "standoff"), result.reason, seconds=seconds)
    if result.success:
        out.stages = dict(result.stages)
    return out


_OPTIONS: dict = {}


def _init(options: dict) -> None:
    os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")
    _OPTIONS.update(options)


def _run(req: PickRequest) -> PickPlan:
    return plan_request(req, _OPTIONS)


class PickPlanner:
    """Plans batches of ``PickRequest`` on ``workers`` processes (spawned once, kept for the whole
    run; ``workers=1`` plans in this process). Use as a context manager."""

    def __init__(self, workers: int | None = None, planner_options: dict | None = None):
        self.workers = max(1, int(workers if workers is not None else (os.cpu_count() or 1)))
        self.options = dict(planner_options or {})
        self._pool = None

    def __enter__(self) -> "PickPlanner":
        if self.workers > 1:
            self._pool = mp.get_context("spawn").Pool(self.workers, initializer=_init, initargs=(self.options,))
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None

    def plan(self, requests: list[PickRequest]) -> list[PickPlan]:
        """The plans of ``requests``, in order."""
        if self._pool is None:
            return [plan_request(r, self.options) for r in requests]
        return self._pool.map(_run, requests, chunksize=1)


def ensure_grasp_sets(scenes, grasp_dir: Path, require: bool, ycb_root=None) -> dict:
    """Every scene object's scored grasp set in ``grasp_dir`` and the trial protocol of each (to
    record). ``require``: every set must be there, scored for the object as loaded (a missing or
    stale one is an error naming it); else they are copied from the built-in database when the
    geometry matches, or generated and scored once."""
    from ..assets.objects import load_object
    from ..grasps.database import load_or_build, matches, set_filename
    from ..grasps.grasp_set import GraspSet

    versions = {}
    if not require:
        grasp_dir.mkdir(parents=True, exist_ok=True)
    for scene in scenes:
        for o in scene.objects:
            key = (o.object_id, scene.robot, scene.source)
            if key in versions:
                continue
            model = load_object(o.object_id, scene.source, ycb_root)
            if require:
                path = grasp_dir / set_filename(scene.robot, o.object_id)
                if not path.is_file():
                    raise SrMjxError(f"no grasp set for {o.object_id} ({scene.robot} gripper) in {grasp_dir}: expected {path.name}; "
                                     f"make it with `sr-mjx grasps generate --objects {o.object_id} --gripper {scene.robot}`")
                gs = GraspSet.load(path)
                if not matches(gs, model, scene.robot):
                    raise SrMjxError(f"{path} was scored for other geometry or another trial protocol than {o.object_id} "
                                     f"({scene.source}); regenerate it")
            else:
                gs, _ = load_or_build(model, scene.robot, grasp_dir)
            versions[key] = gs.meta.get("scoring", {}).get("protocol")
    return {f"{k[1]}/{k[2]}/{k[0]}": v for k, v in sorted(versions.items())}

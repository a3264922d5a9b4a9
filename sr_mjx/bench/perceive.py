"""The perception step of a pick: what the pipeline believes about every object still on the
table, and how wrong it is. Model-based pipelines draw pose estimates from their error model
(``perception.pose_noise``, optionally scaled by each object's visible fraction in the robot's
camera, ``perception.visibility``) with the episode's seed for this pick, or read them from a
pose estimate file (``perception.estimate_files``), and are scored by ADD / ADD-S
(``perception.metrics``; rotation errors ignore turns about a symmetry axis,
``perception.symmetry``); model-free ones see the scene through the robot's camera
(``perception.model_free``) and plan among PCA boxes, with no pose to be wrong (a missed object is
an infinite error). A grasp file gives the target's grasps for either. World frame, metres.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..perception.estimate_files import StepKey
from ..perception.metrics import estimate_metrics, model_points
from ..perception.pose_noise import estimate_poses
from ..perception.symmetry import symmetry_axis


@dataclass
class Perception:
    """What one pick's perception gives the planner and the record: ``estimates`` (id -> pose or
    None), ``metrics`` (id -> error record), ``errors`` (id -> ADD-S m, inf for a miss), model-free
    ``boxes`` (id -> half extents) and the target's ``cloud``, ``file_grasps`` (world ee poses
    (N, 4, 4), best score first) from a grasp file, and ``estimate_file`` (the record's note on the
    files used: whether the scene had diverged from the exported one)."""

    estimates: dict
    metrics: dict
    errors: dict
    boxes: dict | None = None
    cloud: np.ndarray | None = None
    file_grasps: np.ndarray | None = None
    estimate_file: dict | None = None


def perceive_pick(st, truth: dict, on_table: list[str], pipeline, ew, ycb_root=None, files: dict | None = None) -> Perception:
    """The perception of pick ``st.next_pick`` of episode ``st``; ``truth``: the true poses of the
    ``on_table`` objects; ``ew``: the scene's execution world; ``files``: ``"poses"`` / ``"grasps"``
    -> ``EstimateFile`` where the pipeline reads them."""
    files = files or {}
    key = StepKey(st.key.scene_id, st.key.order, st.key.seed, st.next_pick)
    if pipeline.grasps == "model_free":
        out = _model_free(st, truth, on_table, pipeline, ew)
    else:
        out = _model_based(st, truth, on_table, pipeline, ew, ycb_root, files.get("poses"), key)
    used = [f for f in (files.get("poses"), files.get("grasps")) if f is not None]
    if files.get("grasps") is not None:
        poses, _ = files["grasps"].grasps(key, st.target)
        out.file_grasps = poses
    if used:
        flags = [f.diverged(key, truth) for f in used]
        out.estimate_file = {"step": key.to_dict(), "diverged": None if all(v is None for v in flags) else any(bool(v) for v in flags)}
    return out


def _model_free(st, truth, on_table, pipeline, ew) -> Perception:
    from ..perception.model_free import perceive

    rng = np.random.default_rng(st.key.rng_seed(st.next_pick, 2))
    seen = perceive(ew, ew.table_qpos(truth), on_table, mask_noise_px=pipeline.mask_noise_px, rng=rng,
                    min_visible_fraction=pipeline.min_visible_fraction) if on_table else {}
    est = {o: None if v.missed else v.box_pose() for o, v in seen.items()}
    metrics = {o: {"missed": v.missed, "pixels": v.pixels, "add_m": None, "add_s_m": None, "rotation_deg": None, "translation_m": None,
                   **({} if v.visible_fraction is None else {"visible_fraction": round(v.visible_fraction, 4)})}
               for o, v in seen.items()}
    errors = {o: np.inf if m["missed"] else 0.0 for o, m in metrics.items()}
    boxes = {o: tuple(map(float, v.half)) for o, v in seen.items() if not v.missed}
    target = seen.get(st.target)
    return Perception(est, metrics, errors, boxes, None if target is None or target.missed else target.cloud)


def _model_based(st, truth, on_table, pipeline, ew, ycb_root, pose_file, key: StepKey) -> Perception:
    from ..assets.objects import load_object

    visible = None
    if pipeline.pose_file:
        est = pose_file.poses(key, on_table)
    else:
        if pipeline.perception.visibility_scaled and on_table:
            from ..perception.view import robot_view
            from ..perception.visibility import visible_fractions

            view = robot_view(ew, ew.table_qpos(truth), on_table)
            visible = visible_fractions(view, ew, on_table)
        rng = np.random.default_rng(st.key.rng_seed(st.next_pick, 0))
        draws = estimate_poses(np.stack([truth[o] for o in on_table]), pipeline.perception, rng,
                               None if visible is None else [visible[o] for o in on_table]) if on_table else []
        est = dict(zip(on_table, draws))
    models = {o: load_object(o, st.scene.source, ycb_root) for o in on_table}
    metrics = {o: estimate_metrics(model_points(models[o]), truth[o], est[o], symmetry_axis(models[o])) for o in on_table}
    if visible is not None:
        for o in on_table:
            metrics[o]["visible_fraction"] = round(visible[o], 4)
    errors = {o: np.inf if m["missed"] else m["add_s_m"] for o, m in metrics.items()}
    return Perception(est, metrics, errors)

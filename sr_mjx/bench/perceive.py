"""The perception step of a pick: what the pipeline believes about every object still on the
table, and how wrong it is. Model-based pipelines draw pose estimates from their error model
(``perception.pose_noise``) with the episode's seed for this pick and are scored by ADD / ADD-S
(``perception.metrics``; rotation errors ignore turns about a symmetry axis,
``perception.symmetry``); model-free ones see the scene through the head camera
(``perception.model_free``) and plan among PCA boxes, with no pose to be wrong (a missed object is
an infinite error). World frame, metres.
"""
from __future__ import annotations

import numpy as np

from ..perception.metrics import estimate_metrics, model_points
from ..perception.symmetry import symmetry_axis
from ..perception.pose_noise import estimate_poses


def perceive_pick(st, truth: dict, on_table: list[str], pipeline, ew, ycb_root=None):
    """(estimates: id -> pose or None, metrics: id -> record, errors: id -> ADD-S m, boxes: id ->
    half extents or None, target cloud or None) for the pick ``st.next_pick`` of episode ``st``;
    ``truth``: the true poses of the ``on_table`` objects; ``ew``: the scene's execution world."""
    from ..assets.objects import load_object

    if pipeline.grasps == "model_free":
        from ..perception.model_free import perceive

        removed = {o.object_id for o in st.scene.objects if o.object_id not in truth}
        rng = np.random.default_rng(st.key.rng_seed(st.next_pick, 2))
        seen = perceive(ew, ew.initial_qpos({**st.poses, **truth}, removed), on_table, mask_noise_px=pipeline.mask_noise_px,
                        rng=rng) if on_table else {}
        est = {o: None if v.missed else v.box_pose() for o, v in seen.items()}
        metrics = {o: {"missed": v.missed, "pixels": v.pixels, "add_m": None, "add_s_m": None, "rotation_deg": None, "translation_m": None}
                   for o, v in seen.items()}
        errors = {o: np.inf if m["missed"] else 0.0 for o, m in metrics.items()}
        boxes = {o: tuple(map(float, v.half)) for o, v in seen.items() if not v.missed}
        target = seen.get(st.target)
        return est, metrics, errors, boxes, None if target is None or target.missed else target.cloud
    rng = np.random.default_rng(st.key.rng_seed(st.next_pick, 0))
    est = dict(zip(on_table, estimate_poses(np.stack([truth[o] for o in on_table]), pipeline.perception, rng))) if on_table else {}
    models = {o: load_object(o, st.scene.source, ycb_root) for o in on_table}
    metrics = {o: estimate_metrics(model_points(models[o]), truth[o], est[o], symmetry_axis(models[o])) for o in on_table}
    errors = {o: np.inf if m["missed"] else m["add_s_m"] for o, m in metrics.items()}
    return est, metrics, errors, None, None

"""A benchmark pick's record: the facts read from the simulated truth, the verdict of the failure
taxonomy, and the ``picks.jsonl`` row (its fields, its parser). World frame, metres; the row's
``"execution"`` holds the pick's measured diagnostics (``diagnostics``: units there), None when
nothing was executed.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from .. import __version__
from ..assets.robots import get_robot
from ..common.validate import Field
from .diagnostics import EXECUTION_KEYS
from .taxonomy import TYPES, PickFacts, judge

ROW_FORMAT_VERSION = 1
ROUND = 6  # decimals of stored poses
OFF_TABLE_DROP = 0.05  # m below the top: an object this low has left the table


def round_pose(p) -> list[float]:
    return [round(float(v), ROUND) for v in p]


def parse_row(f: Field) -> dict:
    """A ``picks.jsonl`` record, every field checked for its type and range (a report or a resume
    reads them all); whether it fits its episode (its object, the scene's ids) is checked when a
    resumed run replays it (``episodes.EpisodeState.replay``)."""
    d = f.dict(required=ROW_KEYS, optional=OPTIONAL_ROW_KEYS)
    d["format_version"].int(ROW_FORMAT_VERSION, ROW_FORMAT_VERSION)
    for k in ("episode", "order", "pipeline", "object", "reason"):
        d[k].str()
    for k in ("phase", "grasp", "plan_failure"):
        d[k].optional("str")
    for k in ("scene_id", "seed", "grasps_available", "grasps_tried", "touching_fingers", "rng_seed"):
        d[k].int(0)
    d["order_index"].int(0, 64)
    d["believed_stable_pose"].optional("int", 0)
    d["outcome"].str(choices=OUTCOMES)
    d["type"].str(choices=TYPES)
    for k in ("grasp_success", "pick_place_success", "disturbed", "target_missed", "obstacle_missed"):
        d[k].bool()
    d["predicted_success"].optional("float", 0.0, 1.0)
    if "predicted_success_exact" in d:
        d["predicted_success_exact"].optional("float", 0.0, 1.0)
    for k in ("slip_after_lift_m", "slip_at_dropoff_m", "target_add_s_m", "worst_obstacle_add_s_m"):
        d[k].optional("float", 0.0, unit="m")
    d["rise_m"].optional("float", unit="m")
    d["plan_s"].float(0.0, unit="s")
    if d["release_xy_m"].value is not None:
        d["release_xy_m"].vector(2)
    for oid, m in d["estimates"].mapping().items():
        md = m.dict(required=("missed", "add_m", "add_s_m", "rotation_deg", "translation_m"), optional=("pixels", "visible_fraction"))
        md["missed"].bool()
        for k in ("add_m", "add_s_m", "rotation_deg", "translation_m"):
            md[k].optional("float", 0.0)
        if "pixels" in md:
            md["pixels"].int(0)
        if "visible_fraction" in md:
            md["visible_fraction"].optional("float", 0.0, 1.0)
    for v in d["displacement_m"].mapping().values():
        v.float(0.0, unit="m")
    for pose in d["poses_after"].mapping().values():
        pose.pose()
    for k in ("removed_after", "fell_off_table"):
        for v in d[k].list(max_len=64):
            v.str(max_len=128)
    if "execution" in d and d["execution"].value is not None:
        d["execution"].dict(optional=EXECUTION_KEYS)
    d["versions"].dict(required=("sr_mjx", "grasp_protocols"))
    return f.value


ROW_KEYS = ("format_version", "episode", "scene_id", "order", "pipeline", "seed", "object", "order_index", "outcome", "type", "phase",
            "reason", "grasp_success", "pick_place_success", "disturbed", "grasps_available", "grasps_tried", "grasp", "plan_failure",
            "predicted_success", "believed_stable_pose", "slip_after_lift_m", "slip_at_dropoff_m", "plan_s", "target_add_s_m", "target_missed", "worst_obstacle_add_s_m", "obstacle_missed",
            "estimates", "rise_m", "release_xy_m", "touching_fingers", "displacement_m", "fell_off_table", "poses_after", "removed_after", "rng_seed",
            "versions")
OPTIONAL_ROW_KEYS = ("execution", "estimate_file", "predicted_success_exact")  # added later: rows written before it still read
OUTCOMES = ("success", "failure", "error")


def execution_facts(trace, ew, target: str, truth: dict, robot: str) -> tuple[dict, dict]:
    """The ``PickFacts`` fields an executed pick's ``trace`` (``execution.PickTrace``, finite)
    gives, and each other object's displacement (m) by the end: the target's rise by the end of
    the lift, its slip in the hand (change of its distance to the ee site since the close) after
    the lift and at the drop-off, the fingers on it after the lift, whether it ended in the
    robot's bin, and how far the other objects moved. ``truth``: id -> pose at the pick's start."""
    p0 = {o: np.asarray(truth[o][:3]) for o in truth}
    others = [o for o in truth if o != target]
    pos = lambda q, o: ew.object_pose(q, o)[:3]  # noqa: E731
    lift_q = trace.at["lift"]
    displacement = {o: float(np.linalg.norm(pos(trace.final, o) - p0[o])) for o in others}
    lifted_by = {o: float(np.linalg.norm(pos(lift_q, o) - p0[o])) for o in others}
    to_hand = lambda mark: float(np.linalg.norm(pos(trace.at[mark], target) - trace.ee_at[mark]))  # noqa: E731
    facts = dict(rise=float(pos(lift_q, target)[2] - p0[target][2]), planned_lift=0.25,
                 slip_after_lift=abs(to_hand("lift") - to_hand("close")), touching_fingers=trace.touching_fingers,
                 slip_at_dropoff=abs(to_hand("dropoff") - to_hand("close")),
                 in_bin=bool(get_robot(robot).dropoff.contains(pos(trace.final, target))),
                 moved_before_lift=max(lifted_by.values(), default=0.0), moved_total=max(displacement.values(), default=0.0))
    return facts, displacement


def judge_pick(st, plan, ctx: dict, trace, ew, settings, versions: dict) -> dict:
    """Judge one pick from the simulated truth (``taxonomy``), build its record and advance the
    episode ``st``: the objects' poses where physics left them, the removed ones, the next pick.
    ``ctx``: the perception step's truth and ADD-S errors; ``trace``: the execution (None when
    nothing was planned); ``ew``: the scene's ``ExecutionWorld``."""
    scene, target = st.scene, st.target
    truth, errors = ctx["truth"], ctx["errors"]
    others = [o for o in truth if o != target]
    obstacle_error = max((errors[o] for o in others), default=0.0)
    gone = target not in truth  # knocked off the table by an earlier pick: perception finds no target
    target_error = np.inf if gone else errors[target]
    facts = dict(target_recognised=not plan.estimated_missing, planned=plan.success, failed_stage=plan.failed_stage,
                 target_error=target_error, obstacle_error=obstacle_error)
    displacement = {o: 0.0 for o in others}
    poses_after = {o: np.asarray(truth[o], float) for o in truth}
    removed = set(st.removed)
    fell, release = [], None
    if trace is not None and trace.error:
        facts["simulation_error"] = trace.error
    elif trace is not None:
        executed, displacement = execution_facts(trace, ew, target, truth, scene.robot)
        facts.update(executed)
        release = [round(float(v), 4) for v in trace.ee_at["open"][:2]]
        for o in truth:
            poses_after[o] = ew.object_pose(trace.final, o)
        top = scene.table.top_z
        for o in truth:
            p = poses_after[o]
            if o == target and facts["in_bin"]:
                removed.add(o)
            elif p[2] < top - OFF_TABLE_DROP or not scene.table.contains_xy(p[:2]):
                fell.append(o)
                if not settings.reset_between_picks:
                    removed.add(o)
    verdict = judge(PickFacts(**facts), settings.threshold)
    if gone:
        verdict = replace(verdict, reason="target_left_table_earlier")
    # Each object is attempted once: a failed target stays on the table where physics left it
    # (SceneReplica); with reset_between_picks it is taken away afterwards (GraspTrajOpt's replica).
    if verdict.type == "S" or settings.reset_between_picks:
        removed.add(target)
    kept = {o: round_pose(p) for o, p in poses_after.items() if o not in removed}
    fin = lambda v: None if v is None or not np.isfinite(v) else round(float(v), 6)  # noqa: E731
    row = {"format_version": ROW_FORMAT_VERSION, "episode": st.key.name, "scene_id": st.key.scene_id, "order": st.key.order,
           "pipeline": st.key.pipeline, "seed": st.key.seed, "object": target, "order_index": st.next_pick,
           "outcome": "success" if verdict.type == "S" else ("error" if verdict.type == "SIM" else "failure"),
           "type": verdict.type, "phase": verdict.phase, "reason": verdict.reason, "grasp_success": verdict.grasp_success,
           "pick_place_success": verdict.pick_place_success, "disturbed": verdict.disturbed,
           "grasps_available": plan.grasps_available, "grasps_tried": plan.grasps_tried, "grasp": plan.grasp,
           "predicted_success": plan.predicted_success, "predicted_success_exact": plan.predicted_exact,
           "believed_stable_pose": plan.believed_stable_pose,
           "slip_after_lift_m": fin(facts.get("slip_after_lift")), "slip_at_dropoff_m": fin(facts.get("slip_at_dropoff")), "plan_s": round(plan.seconds, 3), "plan_failure": plan.reason or None,
           "target_add_s_m": fin(target_error), "target_missed": bool(not np.isfinite(target_error)),
           "worst_obstacle_add_s_m": fin(obstacle_error), "obstacle_missed": bool(not np.isfinite(obstacle_error)),
           "estimates": ctx["metrics"], "rise_m": fin(facts.get("rise")), "release_xy_m": release, "touching_fingers": int(facts.get("touching_fingers", 0)),
           "displacement_m": {o: round(v, 5) for o, v in displacement.items()}, "fell_off_table": fell,
           "execution": trace.diagnostics.to_record() if trace is not None and trace.diagnostics is not None else None,
           "estimate_file": ctx.get("estimate_file"),
           "poses_after": kept, "removed_after": sorted(removed), "rng_seed": st.key.rng_seed(st.next_pick, 1),
           "versions": {"sr_mjx": __version__, "grasp_protocols": versions}}
    st.advance(kept, removed)
    return row

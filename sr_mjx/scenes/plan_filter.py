"""The scene job's OMPL filter: every object of a settled survivor needs a feasible grasp
(standoff plan and straight approach), checked in worker processes; verdicts appended to
``planned.jsonl`` as they come (resumable).
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from ..assets.catalogue import object_ids
from ..common.jsonl import append_jsonl, read_jsonl
from ..world.table import TableSpec
from .config import JobConfig
from .grasp_pool import ensure_grasp_sets, grasp_set_poses, scene_grasps
from .rows import parse_planned_row, parse_survivor_row

_PLAN_OPTIONS = {"time_limit": 0.5}


def scene_seed(row: dict) -> int:
    """A planning seed of its own for each survivor (chunk, index)."""
    return (int(row["chunk"]) * 1_000_003 + int(row["index"])) % (2**31 - 1)


def plan_survivor(args) -> dict:
    """Worker: every object of one scene must have a feasible grasp (first_feasible_grasp) among
    its top-down grasps and its offline grasp set (SceneReplica's order: too-low grasps dropped,
    nearest to the wrist first; at most ``max_grasps`` tried)."""
    row, robot, source, table, gdir, max_grasps, ycb_root = args
    from ..common.poses import xyzquat_to_pose
    from ..plan.description import WorldDescription
    from ..plan.ompl_space import seed_ompl
    from ..plan.pick import first_feasible_grasp, top_down_grasps
    from ..plan.planner import WorldPlanner

    t0 = time.perf_counter()
    desc = WorldDescription(robot, table, [(o, source, tuple(p)) for o, p in zip(row["objects"], row["poses"])], ycb_root)
    # OMPL's generator is process-wide: seed it per scene, so a verdict never depends on which
    # worker planned which scenes before (resumed and parallel runs give the same verdicts)
    seed_ompl(scene_seed(row), force=True)
    planner = WorldPlanner.from_description(desc, **_PLAN_OPTIONS)
    result = {"chunk": row["chunk"], "index": row["index"], "feasible": True, "objects": {}}
    for name in row["objects"]:
        k = row["objects"].index(name)
        T_obj = xyzquat_to_pose(row["poses"][k])
        poses, success = grasp_set_poses(gdir, robot, name, int(row["stable_poses"][k]))
        offline = np.einsum("ij,njk->nik", T_obj, poses[success > 0])  # grasps that never held it in this pose are skipped
        parts = [scene_grasps(planner.world, name), top_down_grasps(planner, name, n_yaw=6), offline]
        grasps = np.concatenate([p for p in parts if len(p)] or [np.zeros((0, 4, 4))])
        # a tabletop arm approaches from above or the side: drop upward approaches and standoffs
        # under the table before SceneReplica's distance ordering
        standoff_z = grasps[:, 2, 3] - 0.10 * grasps[:, 2, 0]
        grasps = grasps[(grasps[:, 2, 0] <= 0.1) & (standoff_z >= planner.world.table.top_z + 0.03)]
        if len(grasps) == 0:
            result["objects"][name] = {"feasible": False, "reason": "no grasp approaches from above or the side"}
            result["feasible"] = False
            break
        choice = first_feasible_grasp(planner, name, grasps, max_grasps=max_grasps)
        result["objects"][name] = {"feasible": bool(choice.success), "reason": choice.reason, "seconds": round(choice.seconds, 3)}
        if not choice.success:
            result["feasible"] = False
            break
    result["seconds"] = round(time.perf_counter() - t0, 3)
    return result


def plan_stage(cfg: JobConfig, out: str | Path, progress: bool = True) -> dict:
    """OMPL feasibility of every object in up to ``cfg.max_planned`` survivors, in worker
    processes (OMPL callbacks hold the GIL); verdicts appended to ``planned.jsonl`` as they come."""
    import multiprocessing as mp

    out = Path(out)
    path = out / "planned.jsonl"
    done = {(r["chunk"], r["index"]) for r in read_jsonl(path, parse_planned_row, repair=True)}
    rows = read_jsonl(out / "survivors.jsonl", parse_survivor_row)[: cfg.max_planned]
    todo = [r for r in rows if (r["chunk"], r["index"]) not in done]
    table = TableSpec().to_dict()
    workers = cfg.plan_workers or os.cpu_count() or 1
    from ..grasps.database import set_filename

    gdir = out / "grasps"  # made by the generate stage; rebuilt only if a set is missing
    if not all((gdir / set_filename(cfg.robot, o)).is_file() for o in object_ids()):
        gdir = ensure_grasp_sets(cfg, out)[0]
    gdir = str(gdir)
    args = [(r, cfg.robot, cfg.source, table, gdir, 24, cfg.ycb_root) for r in todo]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(rows), initial=len(rows) - len(todo), unit="scene", desc="ompl")
    t0 = time.perf_counter()
    if todo:
        if workers == 1:
            results = map(plan_survivor, args)
            pool = None
        else:
            pool = mp.get_context("spawn").Pool(workers)
            results = pool.imap(plan_survivor, args, chunksize=1)
        try:
            for res in results:
                append_jsonl(path, [res])
                if bar is not None:
                    bar.update(1)
        finally:
            if pool is not None:
                pool.close()
                pool.join()
    if bar is not None:
        bar.close()
    verdicts = read_jsonl(path, parse_planned_row)
    return {"planned": len(verdicts), "feasible": sum(v["feasible"] for v in verdicts), "seconds": round(time.perf_counter() - t0, 2)}

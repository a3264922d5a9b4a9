"""The scene job's OMPL filter: every object of a settled survivor needs a feasible grasp
(standoff plan and straight approach), checked in worker processes; verdicts appended to
``planned.jsonl`` as they come (resumable).
"""
from __future__ import annotations

import os
import time
from pathlib import Path

from ..assets.catalogue import object_ids
from ..common.jsonl import append_jsonl, read_jsonl
from ..world.table import TableSpec
from .config import JobConfig
from .grasp_pool import ensure_grasp_sets
from .pick_plan import PLAN_OPTIONS, plan_scene_object, scene_world
from .rows import parse_planned_row, parse_survivor_row


def plan_survivor(args) -> dict:
    """Worker: every object of one survivor scene must have a whole planned pick
    (``pick_plan.plan_scene_object``: standoff, approach, close, lift, wrist, drop-off, open,
    retreat and home, at most 24 grasps tried per object in SceneReplica's order), each object
    planned with all the others in place."""
    row, robot, source, table, gdir, ycb_root = args
    from ..plan.planner import WorldPlanner

    t0 = time.perf_counter()
    desc = scene_world(robot, table, zip(row["objects"], row["poses"]), source, ycb_root)
    planner = WorldPlanner.from_description(desc, **PLAN_OPTIONS)
    result = {"chunk": row["chunk"], "index": row["index"], "feasible": True, "objects": {}}
    for name, pose, stable in zip(row["objects"], row["poses"], row["stable_poses"]):
        pick = plan_scene_object(planner, (row["chunk"], row["index"]), name, pose, stable, gdir)
        result["objects"][name] = {"feasible": bool(pick.success), "reason": pick.reason, "seconds": round(pick.seconds.get("total", 0.0), 3)}
        if not pick.success:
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
    args = [(r, cfg.robot, cfg.source, table, gdir, cfg.ycb_root) for r in todo]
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
        except BaseException:
            # an interrupt (or a worker's error) leaves queued or killed tasks whose results never
            # come: close() + join() would wait for them forever; every finished verdict is already
            # appended, so the resume loses nothing
            if pool is not None:
                pool.terminate()
                pool.join()
            raise
        if pool is not None:
            pool.close()
            pool.join()
    if bar is not None:
        bar.close()
    verdicts = read_jsonl(path, parse_planned_row)
    return {"planned": len(verdicts), "feasible": sum(v["feasible"] for v in verdicts), "seconds": round(time.perf_counter() - t0, 2)}

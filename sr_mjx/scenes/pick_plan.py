"""Planning the pick of an object of a scene, the same way for the scene job's planning filter and
``sr-mjx plan``: the scene's world (its robot, table and objects from its own geometry source),
the candidate grasps of ``grasp_pool``, SceneReplica's whole pick (``plan.pick.plan_pick``), and
OMPL and the IK seeds reseeded per (scene, object), so a verdict never depends on what was
planned before it in the same process.
"""
from __future__ import annotations

import time
from pathlib import Path

from ..common.errors import PlanningError
from ..plan.description import WorldDescription
from ..plan.pick import PickConfig, PickResult, plan_pick
from ..plan.planner import WorldPlanner
from .grasp_pool import candidate_grasps

PLAN_OPTIONS = {"time_limit": 0.5}  # the filter's OMPL time limit per solve, s
PICK = PickConfig(max_grasps=24)  # grasps tried per object


def object_seed(scene_key: tuple[int, int], object_id: str, seed: int = 0) -> int:
    """A planning seed of its own for each (scene, object): ``scene_key`` is the survivor's
    (chunk, index); ``seed`` (``sr-mjx plan --seed``) moves every one of them, 0 keeping the scene
    job's own."""
    h = 0
    for ch in object_id:
        h = (h * 131 + ord(ch)) % (2**31 - 1)
    return (int(scene_key[0]) * 1_000_003 + int(scene_key[1]) * 7919 + h + int(seed) * 104_729) % (2**31 - 1)


def scene_world(robot: str, table: dict, objects, source: str, ycb_root=None) -> WorldDescription:
    """The planning world of a scene: ``objects`` are (object id, pose) pairs."""
    return WorldDescription(robot, table, [(o, source, tuple(p)) for o, p in objects], ycb_root)


def plan_scene_object(planner: WorldPlanner, scene_key: tuple[int, int], object_id: str, pose, stable_pose: int, gdir,
                      pick: PickConfig = PICK, seed: int = 0) -> PickResult:
    """The whole pick of ``object_id`` in ``planner``'s world (see the module docstring), after
    reseeding the planner with ``object_seed(scene_key, object_id, seed)``."""
    planner.reseed(object_seed(scene_key, object_id, seed))
    grasps = candidate_grasps(planner.world, object_id, pose, stable_pose, gdir)
    if len(grasps) == 0:
        return PickResult(False, "no grasp approaches from above or the side", "standoff", object_name=object_id)
    return plan_pick(planner, object_id, grasps, config=pick)


def plan_scene_file(scene_file: str | Path, scene_id: int, object_id: str, out_path: str | Path, grasp_dir=None, ycb_root=None,
                    **planner_options) -> dict:
    """``sr-mjx plan``: read a scene set (validated), plan the pick of ``object_id`` in scene
    ``scene_id`` as the scene job does, write the pick plan (every stage's trajectory) to
    ``out_path`` and return a summary. Grasp sets come from ``grasp_dir`` (default: the scene
    file's ``grasps/`` folder), built there from the built-in database when missing."""
    from ..assets.catalogue import resolve_object_id
    from ..assets.objects import load_object
    from ..grasps.database import load_or_build
    from .files import load_scenes

    scenes, _ = load_scenes(scene_file, ycb_root=ycb_root)
    by_id = {s.scene_id: s for s in scenes}
    if scene_id not in by_id:
        raise PlanningError(f"no scene {scene_id} in {str(scene_file)!r}; scene ids: {sorted(by_id)[:40]}")
    scene = by_id[scene_id]
    object_id = resolve_object_id(object_id)
    names = [o.object_id for o in scene.objects]
    if object_id not in names:
        raise PlanningError(f"object {object_id!r} is not in scene {scene_id} of {str(scene_file)!r}; objects: {', '.join(names)}")
    gdir = Path(grasp_dir) if grasp_dir is not None else Path(scene_file).parent / "grasps"
    obj = scene.objects[names.index(object_id)]
    load_or_build(load_object(object_id, scene.source, ycb_root), scene.robot, gdir)
    t0 = time.perf_counter()
    desc = scene_world(scene.robot, scene.table.to_dict(), [(o.object_id, o.pose) for o in scene.objects], scene.source, ycb_root)
    planner = WorldPlanner.from_description(desc, **{**PLAN_OPTIONS, **planner_options})
    key = (scene.meta.get("chunk", scene.scene_id), scene.meta.get("index", 0))
    seed = int(planner_options.get("seed", 0))
    result = plan_scene_object(planner, key, object_id, obj.pose, obj.stable_pose, gdir, seed=seed)
    path = result.save(out_path, planner.robot)
    return {"scene": str(scene_file), "scene_id": scene_id, "object": object_id, "robot": planner.robot.name,
            "success": result.success, "failed_stage": result.failed_stage, "reason": result.reason,
            "grasps_tried": len(result.attempts), "grasp_index": result.grasp_index, "stages": list(result.stages),
            "duration_s": round(sum(t.duration for t in result.stages.values()), 3), "lift_height_m": round(result.lift_height, 4),
            "planning_s": round(time.perf_counter() - t0, 3), "seed": seed, "out": str(path)}

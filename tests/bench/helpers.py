"""Small hand-made scenes for the benchmark tests (built-in proxies, Fetch, default table)."""
from __future__ import annotations

import numpy as np

from sr_mjx.assets.objects import load_object
from sr_mjx.scenes.files import Scene, SceneObject, near_to_far, random_order, save_scenes
from sr_mjx.world.compose import resting_pose
from sr_mjx.world.table import TableSpec

TABLE = TableSpec()


def make_scene(scene_id: int, placements, seed: int = 0) -> Scene:
    """A valid scene from ``placements``: (object id, stable pose, x, y, yaw) each."""
    x0, y0 = TABLE.centre_x - TABLE.size_x / 2 + 0.02, TABLE.centre_y - TABLE.size_y / 2 + 0.02
    objs = []
    for oid, pose_index, x, y, yaw in placements:
        pose = list(resting_pose(load_object(oid, "proxy"), pose_index, x, y, yaw, TABLE))
        objs.append(SceneObject(oid, pose, pose_index, [int(round((pose[0] - x0) / 0.01)), int(round((pose[1] - y0) / 0.01))]))
    ids = [o.object_id for o in objs]
    xy = np.array([o.pose[:2] for o in objs])
    return Scene(scene_id, "fetch", TABLE, objs, near_to_far(ids, xy), random_order(ids, seed), seed=seed)


def write_scenes(path, scenes) -> str:
    save_scenes(path, scenes)
    return str(path)


def standing(oid: str) -> int:
    """The stable pose with the highest centre (a box on its end, a can upright)."""
    model = load_object(oid, "proxy")
    return int(np.argmax([resting_pose(model, i, 0, 0, 0, TABLE)[2] for i in range(len(model.stable_poses))]))


def lying(oid: str) -> int:
    """The stable pose with the lowest centre."""
    model = load_object(oid, "proxy")
    return int(np.argmin([resting_pose(model, i, 0, 0, 0, TABLE)[2] for i in range(len(model.stable_poses))]))


def plan_grasps(scene: Scene, target: str, grasps_world, seed: int = 5, obstacles: dict | None = None):
    """``plan_pick`` of exactly ``grasps_world`` (N, 4, 4) on a planner built as the benchmark's
    ``plan_request`` builds it (oracle poses of every scene object, its OMPL options and seeding,
    the oracle pipeline's standoff); ``obstacles``: extra boxes, name -> (centre xyz, half extents)."""
    from sr_mjx.bench.pipelines import get_pipeline
    from sr_mjx.bench.planning import PLANNER_OPTIONS
    from sr_mjx.plan.description import WorldDescription
    from sr_mjx.plan.pick import PickConfig, plan_pick
    from sr_mjx.plan.planner import WorldPlanner

    obstacles = dict(obstacles or {})
    objects = [(o.object_id, scene.source, tuple(o.pose)) for o in scene.objects]
    objects += [(name, "proxy", (*centre, 0.0, 0.0, 0.0, 1.0)) for name, (centre, _) in obstacles.items()]
    desc = WorldDescription(scene.robot, scene.table.to_dict(), objects, boxes={n: half for n, (_, half) in obstacles.items()})
    planner = WorldPlanner.from_description(desc, **PLANNER_OPTIONS)
    planner.reseed(seed)
    return plan_pick(planner, target, np.asarray(grasps_world, float), config=PickConfig(standoff=get_pipeline("model_based_oracle").standoff))

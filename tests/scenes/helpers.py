"""The scene-job tests' small job settings and helpers."""
import shutil

import numpy as np

from sr_mjx.scenes.config import JobConfig

CFG = JobConfig(n_candidates=700, chunk=256, seed=3, reach_resolution=0.04)  # last chunk partly used


def job_dir(tmp_path, coarse_reach_dir, name):
    d = tmp_path / name
    d.mkdir()
    for f in coarse_reach_dir.iterdir():
        shutil.copy(f, d / f.name)
    return d


def scene_hulls(scene):
    """Exact XY convex hulls (CCW) of each object's collision geometry at its scene pose."""
    from scipy.spatial import ConvexHull

    from sr_mjx.assets.objects import load_object
    from sr_mjx.common.poses import xyzquat_to_pose

    hulls = []
    for o in scene.objects:
        T = xyzquat_to_pose(o.pose)
        pts = np.vstack([p.vertices for p in load_object(o.object_id, "proxy").collision_parts]) @ T[:3, :3].T + T[:3, 3]
        xy = pts[:, :2]
        hulls.append(xy[ConvexHull(xy).vertices])
    return hulls


def valid_scene(scene_id: int = 3):
    """A physically valid two-object scene: a cracker box and a tuna can resting in stable poses
    on the default table, their cells on the 1 cm reach grid, orders from their positions."""
    from sr_mjx.assets.objects import load_object
    from sr_mjx.scenes.files import Scene, SceneObject, near_to_far, random_order
    from sr_mjx.world.compose import resting_pose
    from sr_mjx.world.table import TableSpec

    table = TableSpec()
    x0, y0 = table.centre_x - table.size_x / 2 + 0.02, table.centre_y - table.size_y / 2 + 0.02
    objs = []
    for oid, pose_index, x, y, yaw in (("003_cracker_box", 0, 0.62, 0.12, 0.3), ("007_tuna_fish_can", 0, 0.55, -0.15, 1.0)):
        pose = list(resting_pose(load_object(oid, "proxy"), pose_index, x, y, yaw, table))
        objs.append(SceneObject(oid, pose, pose_index, [int(round((pose[0] - x0) / 0.01)), int(round((pose[1] - y0) / 0.01))]))
    ids = [o.object_id for o in objs]
    xy = np.array([o.pose[:2] for o in objs])
    return Scene(scene_id, "fetch", table, objs, near_to_far(ids, xy), random_order(ids, 0), seed=7)

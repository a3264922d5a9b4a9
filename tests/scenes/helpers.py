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

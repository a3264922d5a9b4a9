"""Model-free perception (SceneReplica supplement A): what the robot's camera sees of the scene as
it is now, and the boxes a model-free pipeline plans around.

The robot's camera (the Fetch's head camera framed on the objects on the table, the Panda's fixed
external camera; arm stowed) renders depth and segmentation of the simulated truth; each object's partial cloud is back-projected from its mask
(an object with fewer than ``MIN_PIXELS`` visible pixels is missed). Each cloud becomes a
PCA-oriented box (``grasps.topdown.pca_obstacle_box``: the XY principal axes, extruded from the
table to the cloud's top), which is all the planner knows of that object, and the target's cloud
gives the PCA top-down grasp. World frame, metres.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

MIN_PIXELS = 50  # fewer visible pixels than this: the object is not segmented


@dataclass(frozen=True)
class SeenObject:
    """One object as the camera saw it: its partial cloud (N, 3) and PCA box (centre (3,), half
    extents (3,), yaw rad), or ``missed``."""

    object_id: str
    pixels: int
    cloud: np.ndarray
    centre: np.ndarray | None = None
    half: np.ndarray | None = None
    yaw: float = 0.0

    @property
    def missed(self) -> bool:
        return self.centre is None

    def box_pose(self) -> tuple[float, ...]:
        """The box's pose ``[x y z qx qy qz qw]``."""
        h = self.yaw / 2.0
        return (*map(float, self.centre), 0.0, 0.0, float(np.sin(h)), float(np.cos(h)))


def perceive(ew, qpos: np.ndarray, on_table: list[str], width: int = 640, height: int = 480, hfov_deg: float = 60.0,
             min_pixels: int = MIN_PIXELS) -> dict[str, SeenObject]:
    """Render the execution world ``ew`` (``bench.execution.ExecutionWorld``) at ``qpos`` with the
    arm stowed, from the robot's camera (``camera.robot_camera``: the head framed on the
    ``on_table`` objects); one ``SeenObject`` each."""
    from ..assets.robots import default_qpos
    from ..grasps.topdown import pca_obstacle_box
    from ..world.camera import robot_camera
    from ..world.render import object_point_cloud, render

    world, model = ew.world, ew.world.model
    robot = world.robot
    data = mujoco.MjData(model)
    q = default_qpos(robot, model, arm_q=robot.stow)
    for oid, sl in ew.slices.items():
        q[sl] = qpos[sl]
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    pts = np.vstack([ew.object_pose(q, o)[:3][None] for o in on_table])
    cam, _ = robot_camera(world, data, pts, width, height, hfov_deg)
    res = render(world, data, cam, what=("depth", "segmentation"))
    out = {}
    for oid in on_table:
        i = world.object_bodies.index(oid)
        n = int(res.object_mask(i).sum())
        cloud = object_point_cloud(res, cam, i) if n else np.zeros((0, 3))
        if n < min_pixels or len(cloud) < 5:
            out[oid] = SeenObject(oid, n, cloud)
            continue
        centre, half, yaw = pca_obstacle_box(cloud, world.table.top_z)
        out[oid] = SeenObject(oid, n, cloud, centre, np.maximum(half, 0.005), yaw)
    return out

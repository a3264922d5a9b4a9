"""What the robot's camera sees of a benchmark scene state: the robot at its stowed posture, the
objects where they are, the camera of ``world.camera.robot_camera`` (the Fetch's head turned so
the image box of the objects on the table is centred; the Panda's fixed external camera). One
place for the view that model-free perception, the visibility of each object and the exported
images share. World frame, metres; images ``width`` x ``height`` with ``hfov_deg`` horizontal
field of view.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

WIDTH, HEIGHT, HFOV_DEG = 640, 480, 60.0


@dataclass
class RobotView:
    """``data``: the execution world's state as the camera sees it (arm stowed, head aimed);
    ``camera``: the ``CameraSpec``; ``head``: (pan, tilt) rad or None (no head)."""

    world: object  # world.compose.World
    data: mujoco.MjData
    camera: object  # world.camera.CameraSpec
    head: tuple[float, float] | None


def robot_view(ew, qpos: np.ndarray, on_table: list[str], width: int = WIDTH, height: int = HEIGHT,
               hfov_deg: float = HFOV_DEG) -> RobotView:
    """The view of the execution world ``ew`` (``bench.execution.ExecutionWorld``) with its
    objects as in ``qpos`` and the arm stowed, framed on the ``on_table`` objects (on an empty table, on its centre)."""
    from ..assets.robots import default_qpos
    from ..world.camera import robot_camera

    world, model = ew.world, ew.world.model
    data = mujoco.MjData(model)
    q = default_qpos(world.robot, model, arm_q=world.robot.stow)
    for sl in ew.slices.values():
        q[sl] = qpos[sl]
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    table = world.table
    pts = (np.vstack([ew.object_pose(q, o)[:3][None] for o in on_table]) if on_table
           else np.array([[table.centre_x, table.centre_y, table.top_z]]))  # an empty table: its centre
    cam, head = robot_camera(world, data, pts, width, height, hfov_deg)
    return RobotView(world, data, cam, head)

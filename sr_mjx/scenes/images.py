"""Reference images of a scene set: RGB, depth and segmentation PNGs per scene from the robot's head
camera (or any camera), a camera JSON per image and a contact sheet.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..assets.objects import load_object
from ..common.files import atomic_write_json


def render_stage(scene_file: str | Path, out_dir: str | Path, camera=None, width: int = 640, height: int = 480, hfov_deg: float = 60.0,
                 source: str = "proxy", ycb_root: str | None = None) -> list[str]:
    """RGB, depth and segmentation PNGs per scene from the robot's head camera (arm stowed, head
    turned to look at the objects' centroid), from its fixed external camera for a robot without
    a head (``RobotSpec.external_camera``: the Panda), or from ``camera`` (a ``CameraSpec``), a
    ``scene_<id>_camera.json`` with the intrinsics, the camera-to-world pose (OpenCV axes) and the
    head angles (to set the real robot's head the same), plus ``contact_sheet.png``, and a
    placement sheet per scene (``placement``: PNG and PDF at 1:5) with ``placement_sheets.png``."""
    from PIL import Image

    from ..assets.robots import default_qpos, get_robot
    from ..world.camera import CameraSpec, fetch_head_camera, frame_head
    from ..world.compose import PlacedObject, compose_world
    from ..world.render import render, save_pngs
    from .files import load_scenes

    scenes, _ = load_scenes(scene_file)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written, thumbs = [], []
    for s in scenes:
        robot = get_robot(s.robot)
        placed = [PlacedObject(load_object(o.object_id, s.source if s.source in ("proxy", "ycb") else source, ycb_root), o.pose) for o in s.objects]
        world = compose_world(robot, placed, s.table)
        data = world.initial_data()
        data.qpos[:] = default_qpos(robot, world.model, arm_q=robot.stow)
        import mujoco

        mujoco.mj_forward(world.model, data)
        head, unframed = None, []
        if camera is None and robot.head_camera:
            verts = {o.object_id: _object_vertices(p.model, o.pose) for p, o in zip(placed, s.objects)}
            *head, slack = frame_head(world, data, np.vstack(list(verts.values())), width, height, hfov_deg)
            if slack < 0:  # say which objects the view cannot hold
                cam0 = fetch_head_camera(world, data, width, height, hfov_deg)
                unframed = [oid for oid, v in verts.items() if not _inside(cam0, v, width, height)]
        if camera is not None:
            cam = camera
        elif robot.head_camera:
            cam = fetch_head_camera(world, data, width, height, hfov_deg)
        else:  # a fixed external camera (the Panda's), as a lab with that arm has
            eye, target = robot.external_camera
            cam = CameraSpec.look_at(eye, target, width=width, height=height, hfov_deg=hfov_deg)
        res = render(world, data, cam)
        paths = save_pngs(res, out_dir / f"scene_{s.scene_id:03d}")
        cam_file = out_dir / f"scene_{s.scene_id:03d}_camera.json"
        atomic_write_json(cam_file, {"width": cam.width, "height": cam.height, "fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy,
                                     "camera_to_world": np.round(cam.pose, 6).tolist(), "axes": "OpenCV (x right, y down, z forward)",
                                     "head_pan_tilt_rad": None if head is None else [round(head[0], 4), round(head[1], 4)],
                                     "objects_not_fully_in_view": unframed})
        if unframed:
            import warnings

            warnings.warn(f"scene {s.scene_id}: {', '.join(unframed)} not fully in the {width}x{height} view: the objects span more "
                          f"than the camera's {hfov_deg:g} deg field of view from where the head stands", stacklevel=2)
        written += [str(p) for p in paths.values()] + [str(cam_file)]
        thumbs.append(Image.fromarray(res.rgb).resize((320, 240)))
    if thumbs:
        cols = 5
        rows_n = -(-len(thumbs) // cols)
        sheet = Image.new("RGB", (cols * 320, rows_n * 240), (255, 255, 255))
        for i, t in enumerate(thumbs):
            sheet.paste(t, ((i % cols) * 320, (i // cols) * 240))
        sheet.save(out_dir / "contact_sheet.png")
        written.append(str(out_dir / "contact_sheet.png"))
    from .placement import placement_stage

    written += placement_stage(scenes, out_dir, ycb_root)
    return written


def _object_vertices(model, pose) -> np.ndarray:
    """World vertices (N, 3) of an object's visual mesh at ``pose``."""
    from ..common.poses import xyzquat_to_pose

    T = xyzquat_to_pose(pose)
    return np.asarray(model.visual.vertices) @ T[:3, :3].T + T[:3, 3]


def _inside(cam, points, width: int, height: int) -> bool:
    uv, z = cam.project(points)
    return bool(np.all((z > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < width) & (uv[:, 1] >= 0) & (uv[:, 1] < height)))

"""Reference images of a scene set: RGB (the scans with their own textures), depth and
segmentation PNGs per scene from the robot's head camera (or any camera), a camera JSON per
image, a contact sheet and placement sheets.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..assets.objects import load_object
from ..common.files import atomic_write_json, atomic_write_png


@dataclass
class SceneView:
    """One scene composed for rendering (textured scans, arm stowed) and the camera that sees it."""

    world: object  # world.compose.World
    data: object  # mujoco.MjData at the scene's poses, arm stowed, head aimed (Fetch)
    camera: object  # world.camera.CameraSpec
    head_pan_tilt: tuple[float, float] | None  # rad, where the Fetch's head was turned
    unframed: list[str]  # objects with a vertex outside the image


def scene_view(scene, camera=None, width: int = 640, height: int = 480, hfov_deg: float = 60.0, source: str = "proxy",
               ycb_root: str | None = None, intrinsics=None) -> SceneView:
    """Compose ``scene`` (a ``files.Scene``) for its reference image and choose the camera: the
    given ``camera`` (a ``CameraSpec``), else the Fetch's head camera turned so every object lies
    inside the frame with a margin (``camera.frame_head``), else the robot's fixed external camera
    (``RobotSpec.external_camera``: the Panda). ``intrinsics`` ``(width, height, fx, fy, cx, cy)``
    (pixels) replace the default 640x480 / 60 deg ones of the robot's own camera."""
    import mujoco

    from ..assets.robots import default_qpos, get_robot
    from ..world.camera import CameraSpec, robot_camera
    from ..world.compose import PlacedObject, compose_world

    robot = get_robot(scene.robot)
    placed = [PlacedObject(load_object(o.object_id, scene.source if scene.source in ("proxy", "ycb") else source, ycb_root), o.pose)
              for o in scene.objects]
    world = compose_world(robot, placed, scene.table, textured=True)  # the scans with their own textures
    data = world.initial_data()
    data.qpos[:] = default_qpos(robot, world.model, arm_q=robot.stow)
    mujoco.mj_forward(world.model, data)
    verts = {o.object_id: _object_vertices(p.model, o.pose) for p, o in zip(placed, scene.objects)}
    if intrinsics is not None and camera is None:
        width, height, fx = int(intrinsics[0]), int(intrinsics[1]), float(intrinsics[2])
        hfov_deg = float(np.degrees(2.0 * np.arctan(width / (2.0 * fx))))
    head = None
    if camera is None:
        camera, head = robot_camera(world, data, np.vstack(list(verts.values())), width, height, hfov_deg)
    if intrinsics is not None and camera is not None:
        camera = CameraSpec(*intrinsics, camera.pose)
    unframed = [oid for oid, v in verts.items() if not _inside(camera, v, camera.width, camera.height)]
    return SceneView(world, data, camera, head, unframed)


def render_stage(scene_file: str | Path, out_dir: str | Path, camera=None, width: int = 640, height: int = 480, hfov_deg: float = 60.0,
                 source: str = "proxy", ycb_root: str | None = None, intrinsics=None, sheet_workers: int = 2) -> list[str]:
    """RGB, depth and segmentation PNGs per scene from the camera ``scene_view`` chooses (or
    ``camera``, a ``CameraSpec``, or the robot's camera with other ``intrinsics``), a
    ``scene_<id>_camera.json`` with the intrinsics, the camera-to-world pose (OpenCV axes) and the
    head angles (to set the real robot's head the same; ``world.camera_file``), plus ``contact_sheet.png``, and a placement sheet per scene
    (``placement``: PNG and PDF at 1:5, drawn in ``sheet_workers`` processes while the images
    render) with ``placement_sheets.png``."""
    from PIL import Image

    from ..world.camera_file import camera_record
    from ..world.render import render, save_pngs
    from .files import load_scenes
    from .placement import collect_sheets, start_sheets

    scenes, _ = load_scenes(scene_file, ycb_root=ycb_root)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    sheets = start_sheets(scenes, out_dir, ycb_root, workers=sheet_workers)  # drawn meanwhile in other processes
    written, thumbs = [], []
    for s in scenes:
        view = scene_view(s, camera, width, height, hfov_deg, source, ycb_root, intrinsics)
        cam = view.camera
        res = render(view.world, view.data, cam)
        paths = save_pngs(res, out_dir / f"scene_{s.scene_id:03d}")
        cam_file = out_dir / f"scene_{s.scene_id:03d}_camera.json"
        extra = {"head_pan_tilt_rad": None if view.head_pan_tilt is None else [round(a, 4) for a in view.head_pan_tilt],
                 "objects_not_fully_in_view": view.unframed}
        if view.unframed:
            why = ("the objects span more than the camera's field of view from where the head stands" if view.head_pan_tilt
                   else "they lie outside this fixed camera's view")
            extra["warning"] = f"{', '.join(view.unframed)} not fully in the {cam.width}x{cam.height} view: {why}"
            import warnings

            warnings.warn(f"scene {s.scene_id}: {extra['warning']}", stacklevel=2)
        atomic_write_json(cam_file, camera_record(cam, **extra))
        written += [str(p) for p in paths.values()] + [str(cam_file)]
        thumbs.append(Image.fromarray(res.rgb).resize((320, 240)))
    if thumbs:
        cols = 5
        rows_n = -(-len(thumbs) // cols)
        sheet = Image.new("RGB", (cols * 320, rows_n * 240), (255, 255, 255))
        for i, t in enumerate(thumbs):
            sheet.paste(t, ((i % cols) * 320, (i // cols) * 240))
        atomic_write_png(out_dir / "contact_sheet.png", sheet)
        written.append(str(out_dir / "contact_sheet.png"))
    written += collect_sheets(sheets, out_dir)
    return written


def _object_vertices(model, pose) -> np.ndarray:
    """World vertices (N, 3) of an object's visual mesh at ``pose``."""
    from ..common.poses import xyzquat_to_pose

    T = xyzquat_to_pose(pose)
    return np.asarray(model.visual.vertices) @ T[:3, :3].T + T[:3, 3]


def _inside(cam, points, width: int, height: int) -> bool:
    uv, z = cam.project(points)
    return bool(np.all((z > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < width) & (uv[:, 1] >= 0) & (uv[:, 1] < height)))

"""``sr-mjx bench export``: the images a real system would see at every pick of a benchmark run,
for running real estimators (PoseCNN, GDRNPP, Contact-GraspNet, ...) elsewhere and bringing
their output back with ``bench run --poses`` / ``--grasp-file`` (``perception.estimate_files``).

For every record of a run directory the scene is rebuilt as that pick found it (the objects on
the table where physics had left them, or the scene's poses under ``--reset-between-picks``; the
robot at its stowed posture) and the robot's camera (``perception.view``) renders it. Written
under the export directory:

- ``index.json``: the run's settings, the robot and object source, and per step its key
  (``scene_id, order, seed, step``), target, the objects on the table, ``state_digest`` and the
  paths of its images;
- ``images/<episode>/step<k>_rgb.png`` (8-bit RGB), ``_depth.png`` (16-bit, millimetres along the
  optical axis, 0 = no depth) and ``_camera.json`` (intrinsics and ``camera_to_world``, OpenCV
  axes; ``world.camera_file``);
- ``truth/truth.json`` (kept apart so the images can be handed out without the answers): per
  step the objects' true poses in the world and camera frames, their visible fractions
  (``perception.visibility``) and ``truth/<episode>/step<k>_labels.png`` (8-bit: 0 background,
  i + 1 the i-th entry of ``label_objects``);
- ``poses_template.json`` and ``grasps_template.json``: estimate files in the camera frame with
  every step's key, camera and digest filled in and no estimate yet.

An export is rewritten whole by a rerun (images first, the index files last, each atomically).
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..common.errors import SrMjxError
from ..common.files import atomic_write_json, check_writable_dir, file_sha256
from ..common.jsonl import read_jsonl
from ..common.poses import pose_to_xyzquat, xyzquat_to_pose
from ..perception.estimate_files import FORMAT_VERSION, GRASPS_FORMAT, POSES_FORMAT, StepKey, state_digest
from .settings import read_run_settings

EXPORT_FORMAT, TRUTH_FORMAT, EXPORT_VERSION = "sr_mjx.bench_export", "sr_mjx.bench_export_truth", 1


def run_steps(run_dir: Path, scenes, reset_between_picks: bool):
    """(StepKey, scene, target, truth: id -> pose of the objects on the table) for every record of
    ``run_dir/picks.jsonl``, in the file's order, rebuilt from the records."""
    from .episodes import EpisodeKey, EpisodeState
    from .records import parse_row

    by_id = {s.scene_id: s for s in scenes}
    states: dict = {}
    for r in read_jsonl(run_dir / "picks.jsonl", parse_row):
        key = EpisodeKey(r["scene_id"], r["order"], r["pipeline"], r["seed"])
        if r["scene_id"] not in by_id:
            raise SrMjxError(f"{run_dir / 'picks.jsonl'}: a record of scene {r['scene_id']}, which the run's scene file does not hold")
        st = states.setdefault(key, EpisodeState.start(key, by_id[r["scene_id"]]))
        if r["order_index"] != st.next_pick:
            raise SrMjxError(f"{run_dir / 'picks.jsonl'}: episode {key.name} pick {r['order_index']} is out of order")
        yield StepKey(key.scene_id, key.order, key.seed, st.next_pick), st.scene, st.target, st.table_truth(reset_between_picks)
        st.advance(r["poses_after"], r["removed_after"])


def export_run(run_dir, out, ycb_root=None, progress: bool = True) -> dict:
    """Export every step of the run in ``run_dir`` to ``out`` (see the module docstring)."""
    from tqdm import tqdm

    from ..perception.view import robot_view
    from ..perception.visibility import visible_fractions
    from ..scenes.files import load_scenes
    from ..world.camera_file import camera_record
    from ..world.render import render, save_pngs
    from .execution import ExecutionWorld

    run_dir, out = Path(run_dir), Path(out)
    if not (run_dir / "run.json").is_file() or not (run_dir / "picks.jsonl").is_file():
        raise SrMjxError(f"{run_dir} is not a benchmark run directory (run.json and picks.jsonl expected)")
    settings = read_run_settings(run_dir)
    if not Path(settings["scenes"]).is_file() or file_sha256(settings["scenes"]) != settings["scenes_sha256"]:
        raise SrMjxError(f"{run_dir} was run on {settings['scenes']}, which is missing or has changed since (its sha256 differs "
                         "from the run's record); an export must show the scenes the picks were run on")
    scenes, _ = load_scenes(settings["scenes"], ycb_root=ycb_root)
    steps = list(run_steps(run_dir, scenes, bool(settings.get("reset_between_picks"))))
    check_writable_dir(out, "export directory (--out)")
    worlds: dict[int, ExecutionWorld] = {}
    index, truth_rows, pose_steps, grasp_steps = [], [], [], []
    t0 = time.perf_counter()
    for key, scene, target, truth in tqdm(steps, desc="export", unit="step", disable=not progress):
        if scene.scene_id not in worlds:
            worlds[scene.scene_id] = ExecutionWorld.build(scene.robot, scene.table.to_dict(),
                                                          [(o.object_id, scene.source, tuple(o.pose)) for o in scene.objects], ycb_root)
        ew = worlds[scene.scene_id]
        on_table = list(truth)
        view = robot_view(ew, ew.table_qpos(truth), on_table)
        res = render(view.world, view.data, view.camera)
        episode = f"scene{key.scene_id:03d}-{key.order}-seed{key.seed}"
        files = save_pngs(res, out / "images" / episode / f"step{key.step}")
        files.pop("seg").unlink()  # the labels go to the truth folder
        cam_file = out / "images" / episode / f"step{key.step}_camera.json"
        atomic_write_json(cam_file, camera_record(view.camera, source=f"sr-mjx bench export of {run_dir}"))
        labels = _write_labels(res, on_table, out / "truth" / episode / f"step{key.step}_labels.png")
        seen = {o: int(res.object_mask(view.world.object_bodies.index(o)).sum()) for o in on_table}
        fractions = visible_fractions(view, ew, on_table, seen)
        digest = state_digest(truth)
        rel = lambda p: str(Path(p).relative_to(out))  # noqa: E731
        cam = view.camera.pose  # full precision here and in the templates (the camera file rounds to 1e-6)
        index.append({**key.to_dict(), "target": target, "objects_on_table": on_table, "state_digest": digest,
                      "rgb": rel(files["rgb"]), "depth": rel(files["depth"]), "camera": rel(cam_file)})
        world_from_cam_inv = np.linalg.inv(cam)
        truth_rows.append({**key.to_dict(), "target": target, "poses_world": {o: [float(v) for v in p] for o, p in truth.items()},
                           "poses_camera": {o: pose_to_xyzquat(world_from_cam_inv @ xyzquat_to_pose(p)) for o, p in truth.items()},
                           "visible_fraction": {o: round(f, 4) for o, f in fractions.items()}, "labels": rel(labels),
                           "label_objects": on_table})
        common = {**key.to_dict(), "camera_to_world": cam.tolist(), "state_digest": digest,
                  "state_poses": {o: [float(v) for v in p] for o, p in truth.items()}}  # compared within a tolerance
        pose_steps.append({**common, "objects": {o: None for o in on_table}})
        grasp_steps.append({**common, "grasps": {target: []}})
    head = {"format_version": EXPORT_VERSION, "run": settings, "robot": scenes[0].robot if scenes else None,
            "source": scenes[0].source if scenes else None, "depth": "16-bit PNG, millimetres along the optical axis, 0 = no depth",
            "camera_axes": "OpenCV (x right, y down, z forward); camera_to_world maps camera to world (robot base frame, z up)"}
    atomic_write_json(out / "truth" / "truth.json", {"format": TRUTH_FORMAT, **head, "steps": truth_rows})
    atomic_write_json(out / "poses_template.json", {"format": POSES_FORMAT, "format_version": FORMAT_VERSION, "frame": "camera",
                                                    "steps": pose_steps})
    atomic_write_json(out / "grasps_template.json", {"format": GRASPS_FORMAT, "format_version": FORMAT_VERSION, "frame": "camera",
                                                     "steps": grasp_steps})
    atomic_write_json(out / "index.json", {"format": EXPORT_FORMAT, **head, "steps": index})
    return {"out": str(out), "steps": len(index), "seconds": round(time.perf_counter() - t0, 2)}


def _write_labels(res, on_table: list[str], path: Path) -> Path:
    from PIL import Image

    from ..common.files import atomic_write_png

    labels = np.zeros(res.segmentation.shape, np.uint8)
    for i, oid in enumerate(on_table):
        labels[res.object_mask(res.object_bodies.index(oid))] = i + 1
    return atomic_write_png(path, Image.fromarray(labels, mode="L"))

"""Exported steps of a run and the estimate files that come back: the images, the truth kept
apart, and the round trip of the truth through ``--poses`` / ``--grasps``."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sr_mjx.bench.export import export_run
from sr_mjx.common.poses import xyzquat_to_pose
from sr_mjx.world.camera_file import load_camera_file

from .conftest import GRASPS, rows_of, run_bench


@pytest.fixture(scope="module")
def exported(oracle_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("export")
    export_run(oracle_run, out, progress=False)
    return out


def _json(path):
    return json.loads(path.read_text())


def test_every_pick_of_the_run_is_an_exported_step(oracle_run, exported):
    index = _json(exported / "index.json")
    keys = sorted((s["order"], s["step"]) for s in index["steps"])
    assert keys == sorted((r["order"], r["order_index"]) for r in rows_of(oracle_run))
    s = index["steps"][0]
    assert np.asarray(Image.open(exported / s["rgb"])).shape == (480, 640, 3)
    depth = np.asarray(Image.open(exported / s["depth"]))
    assert depth.dtype == np.uint16 and (depth > 0).mean() > 0.5
    assert load_camera_file(exported / s["camera"]).width == 640


def test_the_images_hold_no_truth_and_the_truth_is_apart(exported):
    index = _json(exported / "index.json")
    assert not any("poses" in k or "label" in k for s in index["steps"] for k in s)
    truth = _json(exported / "truth" / "truth.json")
    assert len(truth["steps"]) == len(index["steps"])


def test_exported_depth_shows_the_target_where_its_true_pose_is(exported):
    """Independent of the truth file's poses: the target's labelled depth pixels, back-projected
    with the exported intrinsics and camera, lie around the scene file's object position."""
    from sr_mjx.world.camera import depth_to_points

    truth = _json(exported / "truth" / "truth.json")
    step = truth["steps"][0]
    index = next(s for s in _json(exported / "index.json")["steps"] if (s["order"], s["step"]) == (step["order"], step["step"]))
    cam = load_camera_file(exported / index["camera"])
    depth = np.asarray(Image.open(exported / index["depth"])).astype(float) / 1000.0
    labels = np.asarray(Image.open(exported / step["labels"]))
    k = step["label_objects"].index(step["target"]) + 1
    pts = depth_to_points(depth, cam, labels == k)
    centre = np.asarray(step["poses_world"][step["target"]][:3])
    assert len(pts) > 200
    assert np.linalg.norm(np.median(pts, axis=0)[:2] - centre[:2]) < 0.04


def test_camera_frame_truth_maps_back_to_the_world_pose(exported):
    truth = _json(exported / "truth" / "truth.json")
    index = {(s["order"], s["step"]): s for s in _json(exported / "index.json")["steps"]}
    for step in truth["steps"]:
        cam = load_camera_file(exported / index[(step["order"], step["step"])]["camera"]).pose
        for oid, pc in step["poses_camera"].items():
            np.testing.assert_allclose(cam @ xyzquat_to_pose(pc), xyzquat_to_pose(step["poses_world"][oid]), atol=1e-5)


def _poses_file(exported, path):
    """The pose template filled with the truth, in the camera frame (a perfect estimator)."""
    template = _json(exported / "poses_template.json")
    truth = {(s["order"], s["step"]): s for s in _json(exported / "truth" / "truth.json")["steps"]}
    for s in template["steps"]:
        s["objects"] = truth[(s["order"], s["step"])]["poses_camera"]
    path.write_text(json.dumps(template))
    return path


def test_exported_truth_through_poses_gives_the_oracle_results(open_file, oracle_run, exported, tmp_path):
    run = run_bench(open_file, tmp_path / "run", orders="nearest_first,random", pose_file=_poses_file(exported, tmp_path / "p.json"))
    assert run.pipeline.name == "model_based_oracle+poses"
    base = {(r["order"], r["order_index"]): r for r in rows_of(oracle_run)}
    rows = rows_of(tmp_path / "run")
    assert len(rows) == len(base)
    for r in rows:
        b = base[(r["order"], r["order_index"])]
        assert (r["object"], r["type"], r["grasp"], r["pick_place_success"]) == (b["object"], b["type"], b["grasp"], b["pick_place_success"])
        assert r["target_add_s_m"] < 1e-6 and r["estimate_file"]["diverged"] is False
        for oid, p in b["poses_after"].items():
            np.testing.assert_allclose(r["poses_after"][oid], p, atol=1e-4)


def test_a_pose_file_step_whose_scene_came_out_differently_is_marked_diverged(open_file, exported, tmp_path):
    path = _poses_file(exported, tmp_path / "p.json")
    data = _json(path)
    for s in data["steps"]:  # the exported scene, as the file says it was, 5 cm off what the run has
        s["state_poses"] = {o: [p[0] + 0.05, *p[1:]] for o, p in s["state_poses"].items()}
    path.write_text(json.dumps(data))
    rows = rows_of(run_bench(open_file, tmp_path / "run", orders="random", pose_file=path).out)
    assert all(r["estimate_file"]["diverged"] is True for r in rows)


def test_grasps_from_a_file_are_the_grasps_planned(open_file, oracle_run, exported, tmp_path):
    """The oracle's own first grasp, handed back in the camera frame, is planned and executed."""
    from sr_mjx.bench.planning import offline_grasps

    first = next(r for r in rows_of(oracle_run) if (r["order"], r["order_index"]) == ("nearest_first", 0))
    step = next(s for s in _json(exported / "truth" / "truth.json")["steps"] if (s["order"], s["step"]) == ("nearest_first", 0))
    world, index = offline_grasps(GRASPS, "fetch", first["object"], step["poses_world"][first["object"]], None)
    G = world[list(index).index(int(first["grasp"].split(":")[1]))]
    template = _json(exported / "grasps_template.json")
    for s in template["steps"]:
        if (s["order"], s["step"]) == ("nearest_first", 0):
            cam = np.asarray(s["camera_to_world"])
            from sr_mjx.common.poses import pose_to_xyzquat

            s["grasps"] = {first["object"]: [{"pose": pose_to_xyzquat(np.linalg.inv(cam) @ G), "score": 0.8}]}
    path = tmp_path / "g.json"
    path.write_text(json.dumps(template))
    rows = rows_of(run_bench(open_file, tmp_path / "run", orders="nearest_first", grasp_file=path).out)
    r = rows[0]
    assert (r["grasp"], r["type"]) == ("file:0", "S") and r["pipeline"] == "model_based_oracle+grasps"
    assert rows[1]["grasp"] is None and "no grasp" in rows[1]["plan_failure"]


def test_a_run_whose_scene_file_changed_since_is_not_exported(oracle_run, tmp_path):
    """The export renders the scenes the picks ran on, or refuses: a scene file edited after the run
    (its sha256 no longer the run's record) is an error, not images of other scenes."""
    import shutil

    from sr_mjx.common.errors import SrMjxError

    run_dir = tmp_path / "run"
    shutil.copytree(oracle_run, run_dir)
    settings = _json(run_dir / "run.json")
    changed = tmp_path / "scenes.json"
    changed.write_text(Path(settings["scenes"]).read_text().replace("0.6", "0.61", 1))
    (run_dir / "run.json").write_text(json.dumps({**settings, "scenes": str(changed)}))
    with pytest.raises(SrMjxError, match="has changed since"):
        export_run(run_dir, tmp_path / "export", progress=False)

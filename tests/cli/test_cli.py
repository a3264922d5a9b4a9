import json

import pytest

from sr_mjx.cli import main


def test_info_lists_objects_and_robots(capsys):
    """`sr-mjx info --json` lists 16 objects with source, extents, mass, poses, hulls, and 2 robots."""
    assert main(["info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert len(info["objects"]) == 16
    o = info["objects"][0]
    assert {"source", "extents_m", "mass_kg", "stable_poses", "hull_vertices"} <= set(o)
    assert [r["name"] for r in info["robots"]] == ["fetch", "panda"]


def test_world_command_steps_natively(capsys):
    """`sr-mjx world` composes Fetch + objects and steps a batch, reporting a finite state."""
    assert main(["world", "--batch", "2", "--steps", "50", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["finite"] and out["backend"] == "native" and len(out["objects"]) == 5


def test_bad_ycb_root_exits_with_message(capsys, tmp_path):
    """A missing YCB root makes the CLI exit 2 with a one-line error naming the path."""
    assert main(["info", "--ycb-root", str(tmp_path / "nope")]) == 2
    assert "nope" in capsys.readouterr().err


def test_grasps_generate_then_plot(capsys, tmp_path, monkeypatch):
    """`sr-mjx grasps generate` writes a set under OUT/<source>/ and `plot` draws its PNG; plotting
    a set that does not exist exits 2 naming the file. The default source is the proxies unless
    SR_MJX_YCB_ROOT is set (which the suite may be run with), so it is unset here."""
    monkeypatch.delenv("SR_MJX_YCB_ROOT", raising=False)
    args = ["--objects", "009_gelatin_box", "--out", str(tmp_path), "--json"]
    assert main(["grasps", "generate", *args, "--count", "5"]) == 0
    assert (tmp_path / "proxy" / "fetch_gripper-009_gelatin_box.json").is_file()
    assert main(["grasps", "plot", *args]) == 0
    assert (tmp_path / "proxy" / "fetch_gripper-009_gelatin_box.png").is_file()
    assert main(["grasps", "plot", "--objects", "025_mug", "--out", str(tmp_path), "--json"]) == 2
    assert "025_mug" in capsys.readouterr().err


def _run_bad(argv, capsys) -> str:
    """Run the CLI; return its stderr after asserting exit status 2, one line and no traceback."""
    import pytest as _pytest

    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, (argv, code, err)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, (argv, err)
    _pytest.importorskip("json")
    return lines[0]


BAD_INPUTS = {
    "unknown command": ["fly"],
    "unknown option": ["info", "--colour", "red"],
    "unknown robot": ["reach", "--robot", "ur5"],
    "huge resolution": ["reach", "--resolution", "5"],
    "negative resolution": ["reach", "--resolution", "-0.01"],
    "nan resolution": ["reach", "--resolution", "nan"],
    "text resolution": ["reach", "--resolution", "fine"],
    "zero yaws": ["reach", "--yaws", "0"],
    "unwritable reach out": ["reach", "--out", "{file}/sub/map"],
    "unwritable reach plot": ["reach", "--plot", "{file}/sub/map.png"],
    "missing scene": ["plan", "--scene", "{tmp}/none.json", "--scene-id", "0", "--object", "003"],
    "scene is a list": ["plan", "--scene", "{list}", "--scene-id", "0", "--object", "003"],
    "scene not json": ["plan", "--scene", "{garbage}", "--scene-id", "0", "--object", "003"],
    "zero time limit": ["plan", "--scene", "{list}", "--scene-id", "0", "--object", "003", "--time-limit", "0"],
    "unwritable plan out": ["plan", "--scene", "{list}", "--scene-id", "0", "--object", "003", "--out", "{file}/x/plan.json"],
    "no scene id": ["plan", "--scene", "{list}", "--object", "003"],
    "select without a job": ["scenes", "select", "--out", "{tmp}/nojob"],
    "plan without a job": ["scenes", "plan", "--out", "{tmp}/nojob"],
    "zero candidates": ["scenes", "generate", "--candidates", "0"],
    "zero chunk": ["scenes", "generate", "--chunk", "0"],
    "unwritable job dir": ["scenes", "generate", "--out", "{file}/job"],
    "fewer candidates than scenes": ["scenes", "run", "--candidates", "10", "--out", "{tmp}/run"],
    "fewer planned than scenes": ["scenes", "run", "--mode", "screening", "--max-planned", "5", "--out", "{tmp}/run"],
    "set mode without planning": ["scenes", "run", "--no-plan", "--out", "{tmp}/run"],
    "counts reversed": ["scenes", "run", "--min-count", "7", "--max-count", "5", "--out", "{tmp}/run"],
    "missing reference": ["scenes", "replica", "--reference", "{tmp}/none.json", "--out", "{tmp}/rep"],
    "bad reference": ["scenes", "replica", "--reference", "{list}", "--out", "{tmp}/rep"],
    "render a bad scene file": ["scenes", "render", "--scenes", "{garbage}", "--out", "{tmp}/r"],
    "two camera poses": ["scenes", "run", "--camera", "{list}", "--look-at", "1,0,1,0.8,0,0.75", "--out", "{tmp}/run"],
    "camera file is a list": ["scenes", "run", "--camera", "{list}", "--out", "{tmp}/run"],
    "short camera pose": ["scenes", "run", "--camera-pose", "1,2,3", "--out", "{tmp}/run"],
    "zero focal length": ["scenes", "render", "--intrinsics", "640,480,0,0,320,240", "--out", "{tmp}/r"],
    "fractional image size": ["scenes", "replica", "--intrinsics", "640.5,480,500,500,320,240", "--out", "{tmp}/rep"],
    "overlay of a missing scene file": ["scenes", "overlay", "--scene", "{tmp}/none.json", "--scene-id", "3", "--live", "{file}"],
    "overlay photo unreadable": ["scenes", "overlay", "--scene", "{scenes}", "--scene-id", "3", "--live", "{file}",
                                 "--out-image", "{tmp}/o.png"],
    "overlay of an absent scene id": ["scenes", "overlay", "--scene", "{scenes}", "--scene-id", "9", "--live", "{file}",
                                      "--out-image", "{tmp}/o.png"],
    "grasp plot without a set": ["grasps", "plot", "--objects", "025_mug", "--out", "{tmp}/g"],
    "unknown grasp object": ["grasps", "generate", "--objects", "999_ghost"],
    "zero grasp count": ["grasps", "generate", "--count", "0"],
    "missing ycb root": ["info", "--ycb-root", "{tmp}/no_ycb"],
    "unknown world object": ["world", "--objects", "999_ghost"],
    "zero batch": ["world", "--batch", "0"],
    "unknown pipeline": ["bench", "run", "--scenes", "{list}", "--pipeline", "magic", "--out", "{tmp}/b"],
    "unknown pick order": ["bench", "run", "--scenes", "{list}", "--orders", "nearest_first,spiral", "--out", "{tmp}/b"],
    "bench on a bad scene file": ["bench", "run", "--scenes", "{garbage}", "--out", "{tmp}/b"],
    "bench on a missing scene file": ["bench", "run", "--scenes", "{tmp}/none.json", "--out", "{tmp}/b"],
    "zero seeds": ["bench", "run", "--seeds", "0"],
    "mjx whole-robot execution": ["bench", "run", "--scenes", "{list}", "--backend", "mjx", "--out", "{tmp}/b"],
    "zero threshold": ["bench", "run", "--threshold", "0"],
    "report without a run": ["bench", "report", "{tmp}"],
    "pose report without a run": ["bench", "poses", "{tmp}"],
    "export without a run": ["bench", "export", "{tmp}", "--out", "{tmp}/e"],
    "grasp-set directory given as a grasp file": ["bench", "run", "--scenes", "{scenes}", "--grasps", "{tmp}", "--out", "{tmp}/b"],
    "missing pose file": ["bench", "run", "--scenes", "{scenes}", "--poses", "{tmp}/none.json", "--out", "{tmp}/b"],
    "malformed pose file": ["bench", "run", "--scenes", "{scenes}", "--poses", "{garbage}", "--out", "{tmp}/b"],
    "pose file for a model-free pipeline": ["bench", "run", "--scenes", "{scenes}", "--pipeline", "model_free_topdown", "--poses",
                                            "{file}", "--out", "{tmp}/b"],
}


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_input_is_one_line_and_exit_2(case, capsys, tmp_path):
    """Bad input of any kind gives exit status 2 and one line on stderr, before any long work."""
    (tmp_path / "file").write_text("not a directory")
    (tmp_path / "list.json").write_text("[1, 2]")
    (tmp_path / "garbage.json").write_bytes(b"\xff\x00{")
    subs = {"{tmp}": str(tmp_path), "{file}": str(tmp_path / "file"), "{list}": str(tmp_path / "list.json"),
            "{garbage}": str(tmp_path / "garbage.json"), "{scenes}": str(tmp_path / "scenes.json")}
    if "{scenes}" in " ".join(BAD_INPUTS[case]):
        from sr_mjx.scenes.files import save_scenes
        from tests.scenes.helpers import valid_scene

        save_scenes(tmp_path / "scenes.json", [valid_scene(3)])
    argv = [a for a in BAD_INPUTS[case]]
    for k, v in subs.items():
        argv = [a.replace(k, v) for a in argv]
    _run_bad(argv, capsys)


def test_overlay_of_a_render_with_its_own_photo_and_camera(capsys, tmp_path):
    """Render a scene, then overlay its own RGB as the "live" photo from its camera JSON: the
    overlay is written beside the photo with the render's size."""
    import numpy as np
    from PIL import Image

    from sr_mjx.scenes.files import save_scenes
    from tests.scenes.helpers import valid_scene

    save_scenes(tmp_path / "scenes.json", [valid_scene(3)])
    assert main(["scenes", "render", "--scenes", str(tmp_path / "scenes.json"), "--images", str(tmp_path / "img"),
                 "--out", str(tmp_path), "--json"]) == 0
    photo = tmp_path / "img" / "scene_003_rgb.png"
    assert main(["scenes", "overlay", "--scene", str(tmp_path / "scenes.json"), "--scene-id", "3", "--live", str(photo),
                 "--camera", str(tmp_path / "img" / "scene_003_camera.json"), "--json"]) == 0
    out = np.asarray(Image.open(tmp_path / "img" / "scene_003_rgb_overlay.png"))
    assert out.shape == np.asarray(Image.open(photo)).shape


def test_render_from_a_given_pose_and_intrinsics_writes_that_camera(capsys, tmp_path):
    import json

    from sr_mjx.scenes.files import save_scenes
    from tests.scenes.helpers import valid_scene

    save_scenes(tmp_path / "scenes.json", [valid_scene(3)])
    assert main(["scenes", "render", "--scenes", str(tmp_path / "scenes.json"), "--images", str(tmp_path / "img"),
                 "--out", str(tmp_path), "--look-at", "1.6,0.3,1.5,0.6,0,0.75", "--intrinsics", "320,240,300,310,160,120",
                 "--json"]) == 0
    cam = json.loads((tmp_path / "img" / "scene_003_camera.json").read_text())
    assert (cam["width"], cam["height"], cam["fx"], cam["fy"], cam["cx"], cam["cy"]) == (320, 240, 300, 310, 160, 120)
    assert cam["camera_to_world"][0][3] == 1.6 and cam["head_pan_tilt_rad"] is None


@pytest.mark.parametrize("argv, asked", [(["bench", "run", "--backend", "mjx"], True),
                                         (["bench", "run", "--backend=mjx"], True),
                                         (["bench", "run", "--back", "mjx"], True),
                                         (["world", "--backend", "mjx"], True),
                                         (["bench", "run"], False),
                                         (["reach", "--backend", "mjx"], False)])
def test_the_command_asks_for_a_device_per_core_only_for_mjx_physics(argv, asked, monkeypatch):
    """``sr-mjx`` (``cli.entry``) asks XLA for one host device per core before the command runs
    when its physics backend is MJX, and not otherwise (nor for the reach map's ``mjx``)."""
    import sr_mjx.cli as cli
    from sr_mjx.common import mjx_devices

    events = []
    monkeypatch.setattr(mjx_devices, "request_cpu_devices", lambda: events.append("asked"))
    monkeypatch.setattr(cli, "_run", lambda args: events.append(args.command) or 0)
    monkeypatch.setattr("sys.argv", ["sr-mjx"] + argv)
    assert cli.entry() == 0
    assert events == (["asked", argv[0]] if asked else [argv[0]])


def test_a_panda_reach_map_defaults_to_the_pandas_own_file(capsys, tmp_path, monkeypatch):
    """Without --out the map goes to out/reach_<robot> (it used to be out/reach_fetch for either
    robot): with a directory in the way of that file, the refusal names the Panda's path, before
    any work."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out" / "reach_panda.npz").mkdir(parents=True)
    assert main(["reach", "--robot", "panda"]) == 2
    err = capsys.readouterr().err
    assert "reach_panda" in err and "reach_fetch" not in err

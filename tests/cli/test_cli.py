import json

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


def test_grasps_generate_then_plot(capsys, tmp_path):
    """`sr-mjx grasps generate` writes a set under OUT/<source>/ and `plot` draws its PNG; plotting
    a set that does not exist exits 2 naming the file."""
    args = ["--objects", "009_gelatin_box", "--out", str(tmp_path), "--json"]
    assert main(["grasps", "generate", *args, "--count", "5"]) == 0
    assert (tmp_path / "proxy" / "fetch_gripper-009_gelatin_box.json").is_file()
    assert main(["grasps", "plot", *args]) == 0
    assert (tmp_path / "proxy" / "fetch_gripper-009_gelatin_box.png").is_file()
    assert main(["grasps", "plot", "--objects", "025_mug", "--out", str(tmp_path), "--json"]) == 2
    assert "025_mug" in capsys.readouterr().err

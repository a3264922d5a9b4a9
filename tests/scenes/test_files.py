"""Scene files: round trip, and every physically impossible or malformed scene rejected with a
``SceneFileError`` naming the file and the problem."""
import json

import numpy as np
import pytest

from sr_mjx.common.errors import SceneFileError
from sr_mjx.scenes.files import load_scenes, save_scenes

from .helpers import valid_scene


def _doc():
    return {"format": "sr_mjx.scenes", "format_version": 1, "scenes": [valid_scene().to_dict()]}


def _write(tmp_path, doc, name="b.json"):
    p = tmp_path / name
    p.write_text(json.dumps(doc) if not isinstance(doc, (bytes, str)) else doc if isinstance(doc, str) else "")
    if isinstance(doc, bytes):
        p.write_bytes(doc)
    return p


def test_round_trip(tmp_path):
    """A scene set saved and loaded gives back the same scenes."""
    path = save_scenes(tmp_path / "s.json", [valid_scene()])
    back, header = load_scenes(path)
    assert back[0].to_dict() == valid_scene().to_dict() and header["format"] == "sr_mjx.scenes"


def test_near_to_far_order():
    """Near-to-far orders by XY distance from the robot base."""
    assert valid_scene().order_near_to_far == ["007_tuna_fish_can", "003_cracker_box"]


def test_truncated_file_is_named(tmp_path):
    """A truncated scene file gives a SceneFileError naming the file, not a JSON traceback."""
    path = save_scenes(tmp_path / "s.json", [valid_scene()])
    path.write_text(path.read_text()[:100])
    with pytest.raises(SceneFileError, match="s.json"):
        load_scenes(path)


def _turned(pose, deg):
    from sr_mjx.common.poses import pose_to_xyzquat, xyzquat_to_pose

    T = xyzquat_to_pose(pose)
    a = np.radians(deg)
    R = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    T[:3, :3] = R @ T[:3, :3]
    return pose_to_xyzquat(T)


def _set(path, value):
    def mutate(d):
        obj = d
        for k in path[:-1]:
            obj = obj[k]
        obj[path[-1]] = value(obj[path[-1]]) if callable(value) else value
    return mutate


OBJ0 = ("scenes", 0, "objects", 0)
INVALID = {
    "floating 0.75 m up": (_set(OBJ0 + ("pose", 2), lambda z: z + 0.75), "does not rest on the table"),
    "sunk 25 cm": (_set(OBJ0 + ("pose", 2), lambda z: z - 0.25), "does not rest on the table"),
    "z = 1e308": (_set(OBJ0 + ("pose", 2), 1e308), "outside"),
    "not its stable pose": (_set(OBJ0 + ("pose",), lambda p: _turned(p, 30.0)), "from stable pose"),
    "footprint half off the table": (_set(OBJ0 + ("pose", 0), lambda x: 0.41), "leaves the table"),
    "same object twice": (lambda d: d["scenes"][0]["objects"].append(dict(d["scenes"][0]["objects"][0])), "more than once"),
    "overlapping objects": (lambda d: d["scenes"][0]["objects"][1]["pose"].__setitem__(slice(0, 2), d["scenes"][0]["objects"][0]["pose"][:2]),
                            "overlap"),
    "stable pose -1": (_set(OBJ0 + ("stable_pose",), -1), "stable_pose"),
    "stable pose 99": (_set(OBJ0 + ("stable_pose",), 99), "stable_pose"),
    "stable pose 1e12": (_set(OBJ0 + ("stable_pose",), 1e12), "stable_pose"),
    "another cell": (_set(OBJ0 + ("cell",), [0, 0]), "cell"),
    "reversed near-to-far": (lambda d: d["scenes"][0]["order_near_to_far"].reverse(), "order_near_to_far"),
    "unknown robot": (_set(("scenes", 0, "robot"), "ur5"), "robot"),
    "format_version 99": (_set(("format_version",), 99), "format_version"),
    "zero scenes": (_set(("scenes",), []), "scenes"),
    "zero objects": (lambda d: d["scenes"][0].update(objects=[], order_near_to_far=[], order_random=[]), "objects"),
    "duplicate scene ids": (lambda d: d["scenes"].append(json.loads(json.dumps(d["scenes"][0]))), "scene_id"),
    "missing table field": (lambda d: d["scenes"][0]["table"].pop("height"), "height"),
    "unknown key": (_set(("scenes", 0, "colour"), "red"), "unknown key"),
    "scenes is a number": (_set(("scenes",), 5), "scenes"),
    "non-string order entry": (lambda d: d["scenes"][0]["order_random"].append(3), "order_random"),
    "string table field": (_set(("scenes", 0, "table", "height"), "tall"), "height"),
    "unknown object": (_set(OBJ0 + ("object_id",), "999_x"), "object_id"),
    "table over the Fetch's base": (lambda d: _table_over_the_base(d["scenes"][0]), "base would stand under the table"),
    "table thicker than it is high": (_set(("scenes", 0, "table", "thickness"), 0.9), "thickness"),
    "meta chunk not an integer": (_set(("scenes", 0, "meta"), {"chunk": "seven", "index": 0}), "chunk"),
    "table and objects 4 m off the robot, claiming reach": (lambda d: _moved_off_the_robot(d["scenes"][0], 4.0), "reach-sphere"),
}


def _table_over_the_base(scene: dict) -> None:
    """A 1.8 m deep table centred 0.3 m ahead of the Fetch: its top reaches back over the base at
    the origin, while the objects stay where they rest on it."""
    scene["table"].update(centre_x=0.3, size_x=1.8)
    x0 = 0.3 - 0.9 + 0.02
    for o in scene["objects"]:
        o["cell"][0] = int(round((o["pose"][0] - x0) / 0.01))


def _moved_off_the_robot(scene: dict, dx: float) -> None:
    """The whole table with its objects moved ``dx`` m along x: valid on its own table, out of
    the arm's reach; the file claims the reach filter."""
    scene["table"]["centre_x"] += dx
    for o in scene["objects"]:
        o["pose"][0] += dx
    scene["filters_passed"] = ["footprint", "reach"]


@pytest.mark.parametrize("case", sorted(INVALID))
def test_impossible_or_malformed_scene_is_rejected(tmp_path, case):
    """Each impossible or malformed scene of the reliability issue is rejected, naming the problem."""
    mutate, message = INVALID[case]
    doc = _doc()
    mutate(doc)
    with pytest.raises(SceneFileError, match=message) as info:
        load_scenes(_write(tmp_path, doc))
    assert "b.json" in str(info.value)


@pytest.mark.parametrize("content", [b"\xff\xfe not utf-8", b"[1, 2]", b"[" * 5000, b"", b'{"format": "sr_mjx.scenes", "scenes": NaN}'],
                         ids=["non-utf8", "json-list", "deep-nesting", "empty", "nan"])
def test_unreadable_scene_files_are_named(tmp_path, content):
    """Bytes that are not a scene file (not UTF-8, a list, deep nesting, empty, NaN) are named errors."""
    (tmp_path / "b.json").write_bytes(content)
    with pytest.raises(SceneFileError, match="b.json"):
        load_scenes(tmp_path / "b.json")
    with pytest.raises(SceneFileError, match="does not exist"):
        load_scenes(tmp_path / "none.json")

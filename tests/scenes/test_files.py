import json

import pytest

from sr_mjx.common.errors import SceneFileError
from sr_mjx.scenes.files import (
    Scene,
    SceneObject,
    load_scenes,
    near_to_far,
    random_order,
    save_scenes,
)
from sr_mjx.world.table import TableSpec


def _scene():
    objs = [SceneObject("003_cracker_box", [0.6, 0.1, 0.8, 0, 0, 0, 1], 0, [10, 60]),
            SceneObject("007_tuna_fish_can", [0.5, -0.1, 0.77, 0, 0, 0, 1], 1, [5, 40])]
    ids = [o.object_id for o in objs]
    return Scene(3, "fetch", TableSpec(), objs, near_to_far(ids, [[0.6, 0.1], [0.5, -0.1]]), random_order(ids, 0), seed=7)


def test_round_trip(tmp_path):
    """A scene set saved and loaded gives back the same scenes."""
    path = save_scenes(tmp_path / "s.json", [_scene()])
    back, header = load_scenes(path)
    assert back[0].to_dict() == _scene().to_dict() and header["format"] == "sr_mjx.scenes"


def test_near_to_far_order():
    """Near-to-far orders by XY distance from the robot base."""
    assert _scene().order_near_to_far == ["007_tuna_fish_can", "003_cracker_box"]


def test_truncated_file_is_named(tmp_path):
    """A truncated scene file gives a SceneFileError naming the file, not a JSON traceback."""
    path = save_scenes(tmp_path / "s.json", [_scene()])
    path.write_text(path.read_text()[:100])
    with pytest.raises(SceneFileError, match="s.json"):
        load_scenes(path)


def test_malformed_scenes_are_rejected(tmp_path):
    """Unknown objects, off-table poses and orders that do not match the objects are rejected."""
    d = _scene().to_dict()
    for mutate, msg in ((lambda d: d["objects"][0].update(object_id="999_x"), "unknown object"),
                        (lambda d: d["objects"][0].update(pose=[3.0, 0, 0.8, 0, 0, 0, 1]), "off the table"),
                        (lambda d: d.update(order_random=["003_cracker_box"]), "order_random"),
                        (lambda d: d.pop("robot"), "malformed")):
        bad = json.loads(json.dumps(d))
        mutate(bad)
        (tmp_path / "b.json").write_text(json.dumps({"format": "sr_mjx.scenes", "scenes": [bad]}))
        with pytest.raises(SceneFileError, match=msg):
            load_scenes(tmp_path / "b.json")
    with pytest.raises(SceneFileError, match="does not exist"):
        load_scenes(tmp_path / "none.json")

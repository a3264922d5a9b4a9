"""Model-free perception: the head camera's partial clouds and their PCA boxes."""
from __future__ import annotations

import numpy as np
import pytest

from sr_mjx.bench.execution import ExecutionWorld
from sr_mjx.perception.model_free import perceive

from tests.bench.conftest import boxed_scene, open_scene


def _world(sc):
    objs = [(o.object_id, "proxy", tuple(o.pose)) for o in sc.objects]
    ew = ExecutionWorld.build(sc.robot, sc.table.to_dict(), objs)
    return ew, ew.initial_qpos({o.object_id: o.pose for o in sc.objects})


def test_visible_objects_get_a_box_around_their_true_position():
    sc = open_scene()
    ew, q = _world(sc)
    seen = perceive(ew, q, [o.object_id for o in sc.objects])
    for o in sc.objects:
        s = seen[o.object_id]
        assert not s.missed and s.pixels > 500
        assert np.linalg.norm(s.centre[:2] - np.asarray(o.pose[:2])) < 0.03
        assert s.centre[2] - s.half[2] == pytest.approx(sc.table.top_z, abs=1e-6)  # extruded from the table


def test_an_object_hidden_behind_others_is_missed():
    sc = boxed_scene()
    ew, q = _world(sc)
    seen = perceive(ew, q, [o.object_id for o in sc.objects])
    assert seen["007_tuna_fish_can"].missed and not seen["003_cracker_box"].missed


def test_panda_sees_the_objects_from_its_fixed_external_camera():
    """The Panda has no head: its model-free perception renders its fixed external camera."""
    sc = open_scene()
    sc.robot = "panda"
    ew, q = _world(sc)
    seen = perceive(ew, q, [o.object_id for o in sc.objects])
    for o in sc.objects:
        s = seen[o.object_id]
        assert not s.missed and s.pixels > 300
        assert np.linalg.norm(s.centre[:2] - np.asarray(o.pose[:2])) < 0.03

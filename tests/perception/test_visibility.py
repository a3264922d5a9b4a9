"""The visible fraction of each object in the robot's camera."""
from __future__ import annotations

import pytest

from sr_mjx.bench.execution import ExecutionWorld
from sr_mjx.perception.view import robot_view
from sr_mjx.perception.visibility import visible_fractions

from tests.bench.conftest import boxed_scene, open_scene


def _fractions(sc):
    ew = ExecutionWorld.build(sc.robot, sc.table.to_dict(), [(o.object_id, "proxy", tuple(o.pose)) for o in sc.objects])
    ids = [o.object_id for o in sc.objects]
    q = ew.initial_qpos({o.object_id: o.pose for o in sc.objects})
    return visible_fractions(robot_view(ew, q, ids), ew, ids)


def test_objects_well_apart_are_fully_visible():
    assert all(f == pytest.approx(1.0, abs=0.01) for f in _fractions(open_scene()).values())


def test_a_can_boxed_in_by_tall_objects_is_mostly_hidden():
    f = _fractions(boxed_scene())
    assert f["007_tuna_fish_can"] < 0.2 and f["003_cracker_box"] > 0.9  # the nearest box hides the can

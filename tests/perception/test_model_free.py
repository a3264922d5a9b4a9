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


def _seen(sc):
    ew, q = _world(sc)
    return perceive(ew, q, [o.object_id for o in sc.objects])


def _assert_boxed_near_truth(sc, seen, min_pixels):
    for o in sc.objects:
        s = seen[o.object_id]
        assert not s.missed and s.pixels > min_pixels
        assert np.linalg.norm(s.centre[:2] - np.asarray(o.pose[:2])) < 0.03


def test_visible_objects_get_a_box_around_their_true_position():
    sc = open_scene()
    seen = _seen(sc)
    _assert_boxed_near_truth(sc, seen, 500)
    for o in sc.objects:
        s = seen[o.object_id]
        assert s.centre[2] - s.half[2] == pytest.approx(sc.table.top_z, abs=1e-6)  # extruded from the table


def test_an_object_hidden_behind_others_is_missed():
    seen = _seen(boxed_scene())
    assert seen["007_tuna_fish_can"].missed and not seen["003_cracker_box"].missed


def test_panda_sees_the_objects_from_its_fixed_external_camera():
    """The Panda has no head: its model-free perception renders its fixed external camera."""
    sc = open_scene()
    sc.robot = "panda"
    _assert_boxed_near_truth(sc, _seen(sc), 300)


def test_mask_noise_erodes_or_dilates_by_at_most_the_bound():
    from sr_mjx.perception.model_free import noisy_mask

    mask = np.zeros((40, 40), bool)
    mask[10:30, 10:30] = True
    assert (noisy_mask(mask, 0, None) == mask).all()
    sizes = {int(noisy_mask(mask, 3, np.random.default_rng(s)).sum()) for s in range(40)}
    assert min(sizes) == 14 * 14 and max(sizes) >= 24 * 24 - 4 * 4 and 400 in sizes  # -3 .. +3 px, 0 included


def test_noisy_masks_change_the_clouds_reproducibly():
    sc = open_scene()
    ew, q = _world(sc)
    ids = [o.object_id for o in sc.objects]
    clean = perceive(ew, q, ids)
    a = perceive(ew, q, ids, mask_noise_px=3, rng=np.random.default_rng(4))
    b = perceive(ew, q, ids, mask_noise_px=3, rng=np.random.default_rng(4))
    assert all(a[o].pixels == b[o].pixels for o in ids)
    assert any(a[o].pixels != clean[o].pixels for o in ids)


def test_objects_seen_less_than_the_minimum_visible_fraction_are_missed():
    """Sugar box, bleach and mustard are 66-77 % visible behind the cracker box (measured)."""
    sc = boxed_scene()
    ew, q = _world(sc)
    seen = perceive(ew, q, [o.object_id for o in sc.objects], min_visible_fraction=0.72)
    assert seen["004_sugar_box"].missed and seen["021_bleach_cleanser"].missed and seen["004_sugar_box"].pixels > 1000
    assert not seen["006_mustard_bottle"].missed and seen["006_mustard_bottle"].visible_fraction == pytest.approx(0.77, abs=0.03)

import jax
import numpy as np
import pytest

from sr_mjx.assets.catalogue import object_ids
from sr_mjx.assets.objects import load_object
from sr_mjx.reach.map import ReachMap
from sr_mjx.scenes.footprints import polygons_overlap_np, transform_polygon
from sr_mjx.scenes.sampler import (
    N_OBJECTS,
    SamplerConfig,
    build_tables,
    sample_candidates,
)


@pytest.fixture(scope="module")
def setup(coarse_reach_dir):
    models = [load_object(o, "proxy") for o in object_ids()]
    rmap = ReachMap.load(coarse_reach_dir / "reach_fetch")
    cfg = SamplerConfig()
    return models, rmap, cfg, build_tables(models, rmap, cfg)


@pytest.fixture(scope="module")
def batch(setup):
    models, rmap, cfg, tables = setup
    return sample_candidates(tables, cfg, jax.random.PRNGKey(0), 512)


def test_valid_candidates_have_distinct_objects_and_clear_footprints(setup, batch):
    """Every valid candidate has 5 distinct objects whose footprints clear each other by 1 cm."""
    models, rmap, cfg, tables = setup
    v = np.flatnonzero(batch.valid)
    assert len(v) > 50
    for b in v[:60]:
        assert len(set(batch.objects[b])) == N_OBJECTS
        polys = [np.asarray(transform_polygon(tables.footprints[o, p], batch.xy[b, i], batch.yaws[b, i]))
                 for i, (o, p) in enumerate(zip(batch.objects[b], batch.poses[b]))]
        for i in range(N_OBJECTS):
            for j in range(i + 1, N_OBJECTS):
                assert not polygons_overlap_np(polys[i], polys[j], cfg.clearance - 1e-4)


def test_valid_candidates_are_on_table_and_reachable(setup, batch):
    """Every footprint lies inside the table margin and every object sits on a reachable cell."""
    models, rmap, cfg, tables = setup
    for b in np.flatnonzero(batch.valid)[:60]:
        assert np.all(rmap.lookup(batch.xy[b]) >= cfg.min_reach_fraction)
        assert np.all(rmap.table.contains_xy(batch.xy[b], margin=cfg.table_margin))


def test_same_key_same_candidates(setup, batch):
    """The same PRNG key gives identical candidates."""
    models, rmap, cfg, tables = setup
    again = sample_candidates(tables, cfg, jax.random.PRNGKey(0), 512)
    np.testing.assert_array_equal(again.xy, batch.xy)
    np.testing.assert_array_equal(again.objects, batch.objects)


def test_rejections_are_counted(batch):
    """Invalid candidates carry a footprint or reach reason."""
    assert set(np.unique(batch.reject[~batch.valid])) <= {1, 2}
    assert np.all(batch.reject[batch.valid] == 0)


def test_pose_masks_restrict_the_drawn_stable_poses(setup):
    """With a mask allowing only stable pose 1 of every object, every drawn pose is 1."""
    models, rmap, cfg, _ = setup
    masks = [np.arange(len(m.stable_poses)) == 1 for m in models]
    tables = build_tables(models, rmap, cfg, pose_masks=masks)
    c = sample_candidates(tables, cfg, jax.random.PRNGKey(3), 64)
    assert np.all(c.poses == 1)


def test_object_without_allowed_pose_is_never_chosen(setup):
    """An object whose mask allows no pose never appears; with fewer than 5 choosable objects
    building the tables is an error naming the excluded ones."""
    from sr_mjx.common.errors import SrMjxError

    models, rmap, cfg, _ = setup
    masks = [None] * len(models)
    masks[2] = np.zeros(len(models[2].stable_poses), bool)
    c = sample_candidates(build_tables(models, rmap, cfg, pose_masks=masks), cfg, jax.random.PRNGKey(4), 256)
    assert not np.any(c.objects == 2)
    masks = [np.zeros(len(m.stable_poses), bool) for m in models[:12]] + [None] * 4
    with pytest.raises(SrMjxError, match=models[0].object_id):
        build_tables(models, rmap, cfg, pose_masks=masks)

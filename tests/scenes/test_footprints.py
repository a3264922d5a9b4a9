import numpy as np

from sr_mjx.assets.objects import load_object
from sr_mjx.scenes.footprints import (
    MAX_VERTICES,
    footprint_polygon,
    polygons_overlap_np,
)


def _square(cx, cy, h=0.05):
    sq = np.array([[-h, -h], [h, -h], [h, h], [-h, h]]) + [cx, cy]
    return np.vstack([sq, np.repeat(sq[-1:], MAX_VERTICES - 4, 0)])


def test_sat_separates_and_overlaps():
    """Squares 12 cm apart are separated; 8 cm apart (10 cm wide) overlap; clearance counts."""
    assert not polygons_overlap_np(_square(0, 0), _square(0.12, 0))
    assert polygons_overlap_np(_square(0, 0), _square(0.08, 0))
    assert polygons_overlap_np(_square(0, 0), _square(0.105, 0), clearance=0.01)


def test_sat_rotated_diagonal_gap():
    """A square turned 45 degrees next to an axis-aligned one: the diagonal axis decides."""
    r = np.array([[np.cos(np.pi / 4), -np.sin(np.pi / 4)], [np.sin(np.pi / 4), np.cos(np.pi / 4)]])
    d = _square(0, 0) @ r.T
    assert not polygons_overlap_np(d + [0.13, 0], _square(0, 0))  # 0.05 + 0.0707 < 0.13
    assert polygons_overlap_np(d + [0.11, 0], _square(0, 0))


def test_footprint_matches_resting_extent():
    """The cracker box lying flat has a footprint of its two long sides."""
    m = load_object("003_cracker_box", "proxy")
    fp = footprint_polygon(m, 0)
    ext = np.sort(np.ptp(fp, axis=0))
    np.testing.assert_allclose(ext, [0.164, 0.2134], atol=0.002)


def _inside_convex(poly, pts, tol=1e-9):
    e = np.roll(poly, -1, axis=0) - poly
    rel = pts[:, None, :] - poly[None]
    return np.all(e[None, :, 0] * rel[..., 1] - e[None, :, 1] * rel[..., 0] >= -tol, axis=1)


def test_outer_polygon_contains_a_circle_and_stays_close():
    """A 64-gon circle of radius 8 cm reduced to 12 vertices contains every original vertex and
    sticks out by less than 4 % of the radius (1 / cos(15 deg) - 1 = 3.5 %)."""
    from sr_mjx.scenes.footprints import outer_polygon

    t = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    circle = 0.08 * np.stack([np.cos(t), np.sin(t)], axis=1)
    out = outer_polygon(circle, 12)
    assert len(out) == 12
    assert _inside_convex(out, circle).all()
    assert np.linalg.norm(out, axis=1).max() < 0.08 * 1.04


def test_footprints_contain_the_exact_hull_for_every_pose():
    """For every proxy object and stable pose the footprint contains the exact projected hull."""
    from sr_mjx.assets.catalogue import object_ids
    from sr_mjx.scenes.footprints import footprint_hull

    for oid in object_ids():
        m = load_object(oid, "proxy")
        for k in range(len(m.stable_poses)):
            assert _inside_convex(footprint_polygon(m, k), footprint_hull(m, k), tol=1e-7).all(), (oid, k)


def test_jax_and_numpy_overlap_agree_on_random_pairs():
    """The JAX SAT and its numpy twin give the same verdict on 200 random footprint pairs."""
    from sr_mjx.scenes.footprints import polygons_overlap, transform_polygon

    m = load_object("004_sugar_box", "proxy")
    fp = footprint_polygon(m, 0)
    rng = np.random.default_rng(0)
    for _ in range(200):
        xy, yaw = rng.uniform(-0.15, 0.15, 2), rng.uniform(0, 2 * np.pi)
        b = np.asarray(transform_polygon(fp, xy, yaw))
        assert bool(polygons_overlap(fp, b, 0.01)) == polygons_overlap_np(fp, b, 0.01)


def test_shared_translate_test_equals_the_pairwise_test():
    """``overlap_of_translates`` (projections shared between the shifts of one footprint) gives
    the numpy twin's verdict for every shift: 40 footprint pairs of different objects and poses,
    each with 64 shifts around the contact distance."""
    from sr_mjx.scenes.footprints import footprint_edges, overlap_of_translates, transform_polygon

    polys = [footprint_polygon(load_object(o, "proxy"), p) for o, p in (("004_sugar_box", 0), ("006_mustard_bottle", 1), ("025_mug", 0))]
    rng = np.random.default_rng(1)
    checked = hits = 0
    for _ in range(40):
        a0 = np.asarray(transform_polygon(polys[rng.integers(3)], np.zeros(2), rng.uniform(0, 2 * np.pi)))
        b = np.asarray(transform_polygon(polys[rng.integers(3)], rng.uniform(-0.05, 0.05, 2), rng.uniform(0, 2 * np.pi)))
        shifts = rng.uniform(-0.2, 0.2, (64, 2)).astype(np.float32)
        na, da, oka = footprint_edges(a0)
        nb, db, okb = footprint_edges(b)
        got = np.asarray(overlap_of_translates(a0, na, da, oka, shifts, b, nb, db, okb, 0.01))
        want = np.array([polygons_overlap_np(a0 + s, b, 0.01) for s in shifts])
        np.testing.assert_array_equal(got, want)
        checked, hits = checked + len(shifts), hits + int(want.sum())
    assert 0.2 * checked < hits < 0.8 * checked  # both verdicts well represented

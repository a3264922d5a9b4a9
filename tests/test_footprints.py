import numpy as np

from sr_mjx.footprints import MAX_VERTICES, footprint_polygon, polygons_overlap_np
from sr_mjx.objects import load_object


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

import numpy as np
import pytest

from sr_mjx.assets.convex import bounded_hull, farthest_point_indices
from sr_mjx.common.errors import MeshError, SrMjxError


def test_bounded_hull_respects_vertex_limit():
    """A hull of a dense sphere sample is thinned to the requested vertex count."""
    pts = np.random.default_rng(0).normal(size=(2000, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    hull = bounded_hull(pts * 0.05, 32)
    assert len(hull.vertices) <= 32
    assert hull.volume > 0.8 * (4 / 3 * np.pi * 0.05**3) * 0.6


def test_flat_points_raise_mesh_error():
    """Coplanar points have no 3-D hull: MeshError, not a qhull crash."""
    pts = np.c_[np.random.default_rng(1).random((50, 2)), np.zeros(50)]
    with pytest.raises(MeshError):
        bounded_hull(pts, 32)


def test_fps_spreads_more_than_random():
    """Farthest point sampling gives a larger minimum pairwise distance than random choice."""
    rng = np.random.default_rng(2)
    pts = rng.random((500, 3))

    def min_dist(p):
        d = np.linalg.norm(p[:, None] - p[None], axis=-1)
        return d[np.triu_indices(len(p), 1)].min()

    fps = pts[farthest_point_indices(pts, 20)]
    rand = pts[rng.choice(500, 20, replace=False)]
    assert min_dist(fps) > 2 * min_dist(rand)


def test_farthest_point_sampling_of_no_point_is_empty_and_a_negative_count_an_error():
    """count 0 gives no index (not an IndexError); a negative count names the problem."""
    pts = np.random.default_rng(0).random((10, 3))
    assert farthest_point_indices(pts, 0).shape == (0,)
    with pytest.raises(SrMjxError, match="count"):
        farthest_point_indices(pts, -1)

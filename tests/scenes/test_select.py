import numpy as np
import pytest

from sr_mjx.common.errors import SrMjxError
from sr_mjx.scenes.select import counts, pose_entropy_score, select_scenes

UNIVERSE = [f"o{i}" for i in range(8)]


def _pool(n=300, seed=0):
    rng = np.random.default_rng(seed)
    objs = [list(rng.choice(UNIVERSE, 5, replace=False)) for _ in range(n)]
    poses = [list(rng.integers(0, 4, 5)) for _ in range(n)]
    return objs, poses


def test_entropy_counts_distinct_poses():
    """Entropy rewards distinct pose ids, not large id values."""
    objs = [["a"], ["a"]]
    assert pose_entropy_score(objs, [[0], [1]], [0, 1]) == pytest.approx(np.log(2))
    assert pose_entropy_score(objs, [[5], [5]], [0, 1]) == 0.0


def test_selection_respects_counts_and_beats_random():
    """8 scenes of 5 from 8 objects: counts within 4-6 and a score above random valid draws."""
    objs, poses = _pool()
    sel = select_scenes(objs, poses, UNIVERSE, n=8, count_range=(4, 6), seed=0, random_draws=50)
    c = counts(objs, sel.chosen, UNIVERSE)
    assert np.all((c >= 4) & (c <= 6)) and len(sel.chosen) == 8
    assert sel.random_scores and sel.score >= max(sel.random_scores) and sel.score > np.mean(sel.random_scores)


def test_impossible_counts_raise():
    """An unreachable count range gives an error saying what to change."""
    objs, poses = _pool(30)
    with pytest.raises(SrMjxError, match="count"):
        select_scenes(objs, poses, UNIVERSE, n=8, count_range=(9, 10))

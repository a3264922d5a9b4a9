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


def test_vectorised_gains_equal_the_score_differences():
    """PoolIndex's score and its per-scene gains match the plain entropy score computed again."""
    from sr_mjx.scenes.select import PoolIndex

    objs, poses = _pool(120, seed=3)
    pool = PoolIndex(objs, poses, UNIVERSE)
    chosen = [3, 17, 42, 55, 90]
    base = pose_entropy_score(objs, poses, chosen)
    assert PoolIndex.score(pool.histogram(chosen)) == pytest.approx(base, abs=1e-12)
    gains = pool.gains(pool.histogram(chosen))
    for b in (0, 1, 60, 119):
        assert gains[b] == pytest.approx(pose_entropy_score(objs, poses, chosen + [b]) - base, abs=1e-12)


def test_best_swaps_keep_counts_and_rank_by_score():
    from sr_mjx.scenes.select import PoolIndex, best_swaps

    objs, poses = _pool(200, seed=4)
    sel = select_scenes(objs, poses, UNIVERSE, n=8, count_range=(4, 6), seed=1, random_draws=5)
    pool = PoolIndex(objs, poses, UNIVERSE)
    out = sel.chosen[0]
    cands = best_swaps(pool, sel.chosen, out, banned={1, 2}, count_range=(4, 6), k=3)
    rest = [x for x in sel.chosen if x != out]
    scores = [pose_entropy_score(objs, poses, rest + [b]) for b in cands]
    assert cands and not set(cands) & ({1, 2} | set(sel.chosen))
    assert all(a >= b - 1e-9 for a, b in zip(scores, scores[1:]))  # best first (ties by index)
    for b in cands:
        c = counts(objs, rest + [b], UNIVERSE)
        assert np.all((c >= 4) & (c <= 6))


def _small_pool(pool_seed):
    """3-of-60 selection problems (16 objects, 3 poses each) and their exhaustive optimum."""
    import itertools

    from sr_mjx.scenes.select import PoolIndex

    universe = [f"o{i}" for i in range(16)]
    rng = np.random.default_rng(pool_seed)
    objs = [list(rng.choice(universe, 5, replace=False)) for _ in range(60)]
    poses = [list(rng.integers(0, 3, 5)) for _ in range(60)]
    pool = PoolIndex(objs, poses, universe)
    best = max(PoolIndex.score(pool.histogram(c)) for c in itertools.combinations(range(60), 3)
               if pool.scene_counts[list(c)].sum(axis=0).max() <= 3)
    return objs, poses, universe, best


@pytest.mark.parametrize("pool_seed", [0, 1, 3])
def test_small_selections_reach_the_exhaustive_optimum(pool_seed):
    """3 of 60 random scenes: the selector's score (its default number of starts, a budget that
    gives a small pool 400) equals the best of all 34,220 triples that keep the counts in range."""
    objs, poses, universe, best = _small_pool(pool_seed)
    assert select_scenes(objs, poses, universe, 3, (0, 3), seed=0).score == pytest.approx(best, abs=1e-9)


@pytest.mark.parametrize("pool_seed", [0, 1])
def test_twenty_starts_stop_below_the_optimum_of_small_pools(pool_seed):
    """Why small pools get more starts: with the 20 starts every pool used to get, the selector
    stops below the exhaustive optimum on these pools."""
    objs, poses, universe, best = _small_pool(pool_seed)
    assert select_scenes(objs, poses, universe, 3, (0, 3), seed=0, restarts=20).score < best - 1e-6


def test_a_selection_without_random_valid_draws_writes_no_baseline(tmp_path):
    """No random valid draw (a narrow count range): the summary says None and can be written."""
    from sr_mjx.common.files import atomic_write_json, read_json
    from sr_mjx.scenes.select import Selection

    s = Selection([0, 1], 1.5, {"a": 1}, [], 10).summary()
    assert s["random_valid_draws"] == 0 and s["random_valid_mean"] is None and s["random_valid_max"] is None
    assert read_json(atomic_write_json(tmp_path / "s.json", s)) == s


def test_widened_ranges_move_each_bound_only_as_far_as_needed():
    """From (5, 7) for 20 scenes: the range itself, then one step down or up, the lower bound
    lowered first at each total widening; never below 0 or above 20."""
    from sr_mjx.scenes.select import widened_ranges

    ranges = list(widened_ranges((5, 7), 20))
    assert ranges[:4] == [(5, 7), (4, 7), (5, 8), (3, 7)]
    assert ranges[-1] == (0, 20) and len(ranges) == len(set(ranges)) == 6 * 14
    assert all(0 <= lo <= 5 and 7 <= hi <= 20 for lo, hi in ranges)


def test_a_pool_that_forces_one_object_above_the_range_keeps_the_lower_bound():
    """Every scene holds o0, so 20 scenes hold it 20 times: the upper bound must give way, the
    lower one need not (the relaxation used to lower it to 0 before raising the upper)."""
    from sr_mjx.scenes.select import select_relaxed

    rng = np.random.default_rng(0)
    universe = [f"o{i}" for i in range(16)]
    objs = [["o0", *rng.choice(universe[1:], 4, replace=False).tolist()] for _ in range(400)]
    sel, used, note = select_relaxed(objs, [[0] * 5 for _ in objs], universe, 20, (5, 7))
    assert used[0] == 5 and used[1] == 20 and "no selection found" in note
    assert min(sel.counts.values()) >= 5 and sel.counts["o0"] == 20


def test_a_range_in_use_widens_by_either_bound_first_not_the_lower_to_zero():
    """Set mode's replacement search widens the range it uses: from (5, 7) for 20 scenes it tries
    (4, 7) and then (5, 8), not (3, 7), (2, 7) ... first (it compared each range against the one it
    had just tried, and so never raised the upper bound before the lower reached 0)."""
    from sr_mjx.scenes.select import ranges_around

    tried = list(ranges_around((5, 7), 20, (5, 7)))
    assert tried[:3] == [(4, 7), (5, 8), (3, 7)] and (0, 20) in tried
    assert list(ranges_around((5, 7), 20, (4, 8)))[:2] == [(3, 8), (4, 9)]

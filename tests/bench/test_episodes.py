"""Episodes: keys, seeds, orders."""
from __future__ import annotations

import pytest

from sr_mjx.bench.episodes import EpisodeKey, EpisodeState, parse_orders
from sr_mjx.common.errors import SrMjxError

from .conftest import CAN, GELATIN, open_scene


def test_each_pick_and_purpose_gets_its_own_seed():
    k = EpisodeKey(3, "random", "p", 0)
    seeds = {k.rng_seed(i, s) for i in range(5) for s in range(2)}
    assert len(seeds) == 10 and k.rng_seed(1, 0) == EpisodeKey(3, "random", "p", 0).rng_seed(1, 0)
    assert k.rng_seed(0) != EpisodeKey(3, "random", "p", 1).rng_seed(0)


def test_unknown_order_is_refused():
    with pytest.raises(SrMjxError, match="unknown pick order"):
        parse_orders("nearest_first,spiral")


def test_episode_follows_the_scene_order():
    sc = open_scene()
    st = EpisodeState.start(EpisodeKey(0, "nearest_first", "p", 0), sc)
    assert st.order == sc.order_near_to_far == [CAN, GELATIN] and st.target == CAN and not st.done

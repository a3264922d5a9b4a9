import numpy as np
import pytest

from sr_mjx.common.errors import SrMjxError, UnknownRobotError
from sr_mjx.reach.map import ReachConfig, ReachMap, compute_reach_map, table_grid
from sr_mjx.world.table import TableSpec

CFG = ReachConfig(resolution=0.05, n_yaws=4, heights=(0.05, 0.15), restarts=4, iterations=40, chunk=512)


@pytest.fixture(scope="module")
def fetch_map():
    return compute_reach_map("fetch", TableSpec(), CFG)


def test_fetch_front_is_reachable_and_far_corners_fall_off(fetch_map):
    """Most of SceneReplica's usable area is reachable; the far corners are not."""
    frac = fetch_map.fraction()[..., 0]
    X, Y = np.meshgrid(fetch_map.xs, fetch_map.ys, indexing="ij")
    usable = (X >= 0.45) & (X <= 0.75) & (np.abs(Y) <= 0.25)
    assert frac[usable].mean() > 0.7
    far_corners = (X > 1.05) & (np.abs(Y) > 0.4)
    assert frac[far_corners].mean() < 0.2


def test_best_solutions_exist_where_reachable(fetch_map):
    """Cells with any reachable target have a finite best joint solution and (almost all) non-singular manipulability."""
    any_reach = fetch_map.reachable.any(axis=(-1, -2))
    assert np.all(np.isfinite(fetch_map.best_q[any_reach]))
    assert np.all(fetch_map.manipulability[any_reach] >= 0)
    assert np.mean(fetch_map.manipulability[any_reach] > 1e-4) > 0.9
    assert np.all(np.isnan(fetch_map.best_q[~any_reach]))


def test_map_round_trips(fetch_map, tmp_path):
    """save() then load() returns the same arrays, robot, table and thresholds."""
    fetch_map.save(tmp_path / "m")
    back = ReachMap.load(tmp_path / "m")
    np.testing.assert_array_equal(back.reachable, fetch_map.reachable)
    np.testing.assert_array_equal(back.best_q, fetch_map.best_q)
    assert back.robot == "fetch" and back.config == fetch_map.config and back.table == fetch_map.table


def test_plot_writes_png(fetch_map, tmp_path):
    """plot() writes a PNG heat map."""
    path = fetch_map.plot(tmp_path / "m.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_lookup_off_grid_is_zero(fetch_map):
    """A point off the table has zero reachability; a front-centre point is reachable."""
    assert fetch_map.lookup([3.0, 3.0]) == 0.0
    assert fetch_map.lookup([0.6, 0.0]) > 0.5


def test_bad_inputs_are_named(tmp_path):
    """Zero resolution, an unknown robot, a grid off the table and a corrupt file give clear errors."""
    with pytest.raises(SrMjxError, match="resolution"):
        table_grid(TableSpec(), 0.0)
    with pytest.raises(SrMjxError, match="off the table"):
        table_grid(TableSpec(), 0.01, region=(0.5, 2.0, -0.1, 0.1))
    with pytest.raises(UnknownRobotError, match="fetch"):
        compute_reach_map("ur5", TableSpec(), CFG)
    (tmp_path / "bad.json").write_text("{}")
    (tmp_path / "bad.npz").write_bytes(b"nope")
    with pytest.raises(SrMjxError, match="bad"):
        ReachMap.load(tmp_path / "bad")

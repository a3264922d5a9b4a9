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


def test_every_stored_solution_is_valid_for_the_planner(fetch_map):
    """Every stored best_q is accepted by the planner's own collision checker (one policy for both:
    the capsule model used to skip shoulder_pan / shoulder_lift against the base and torso, and
    the planner rejected 11 % of the stored solutions), and reaches its stored target within the
    IK tolerances."""
    from sr_mjx.assets.robots import FETCH
    from sr_mjx.plan.checker import CollisionChecker
    from sr_mjx.world.compose import compose_world

    checker = CollisionChecker(compose_world(FETCH, [], TableSpec()))
    cells = np.argwhere(fetch_map.best_height >= 0)
    assert len(cells) > 50
    for ix, iy in cells:
        q = fetch_map.best_q[ix, iy].astype(float)
        assert checker.valid(q), (ix, iy, checker.contacts(q))
        T, target = checker.ee_pose(q), fetch_map.best_target(ix, iy)
        assert np.linalg.norm(T[:3, 3] - target[:3, 3]) <= CFG.pos_tol + 1e-4
        assert np.degrees(np.arccos(np.clip((np.trace(T[:3, :3].T @ target[:3, :3]) - 1) / 2, -1, 1))) <= CFG.rot_tol_deg + 0.05


def test_items_whose_warm_chain_failed_entirely_get_restarts():
    """When every yaw of a (cell, height) item fails in the warm chain while a neighbour or
    another height converged, its yaws are re-solved from random restarts (before, only items
    with some converged yaw were)."""
    from sr_mjx.reach.map import _fallback_items

    ok = np.zeros((2 * 2 * 2, 3), bool)  # items (cell (0,0),(0,1),(1,0),(1,1)) x 2 heights, 3 yaws
    ok[0] = True  # cell (0, 0), height 0 converged everywhere
    picked = _fallback_items(ok, np.arange(8), (2, 2, 2)).reshape(2, 2, 2)
    assert picked[0, 0, 1]  # same cell, other height
    assert picked[0, 1, 0] and picked[1, 0, 0]  # 4-neighbours at this height
    assert not picked[1, 1, 0] and not picked[0, 0, 0]  # diagonal; fully converged


def test_the_map_stores_the_height_and_yaw_of_each_solution(fetch_map):
    """best_height / best_yaw mark exactly the reachable cells, at the lowest reachable height."""
    reach_any = fetch_map.reachable.any(axis=-1)  # (nx, ny, nh)
    cells = fetch_map.best_height >= 0
    assert np.array_equal(cells, reach_any.any(axis=-1))
    for ix, iy in np.argwhere(cells)[:40]:
        h, w = fetch_map.best_height[ix, iy], fetch_map.best_yaw[ix, iy]
        assert fetch_map.reachable[ix, iy, h, w] and not reach_any[ix, iy, :h].any()


def test_a_resolution_that_leaves_one_cell_is_refused():
    """``resolution`` 5 m used to make a one-cell map silently."""
    with pytest.raises(SrMjxError, match="resolution"):
        compute_reach_map("fetch", TableSpec(), ReachConfig(resolution=5.0))


def test_repair_rounds_give_the_verdicts_of_all_seeds_at_once(monkeypatch):
    """Trying the repair seeds two at a time (dropping targets that found a good solution) marks
    exactly the targets reachable that trying all of them at once does."""
    from sr_mjx.reach import map as reach_map

    cfg = ReachConfig(resolution=0.08, n_yaws=4, heights=(0.05,), restarts=2, iterations=10, warm_iterations=3, repair_restarts=6, chunk=256)
    rounds = compute_reach_map("fetch", TableSpec(), cfg)
    monkeypatch.setattr(reach_map, "REPAIR_SEEDS_PER_ROUND", cfg.repair_restarts)
    at_once = compute_reach_map("fetch", TableSpec(), cfg)
    assert rounds.meta["repaired_targets"] > 20
    np.testing.assert_array_equal(rounds.reachable, at_once.reachable)

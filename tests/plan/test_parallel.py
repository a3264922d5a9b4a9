"""Planning queries on worker processes give the serial answers."""
from __future__ import annotations

import numpy as np

from sr_mjx.plan.parallel import PlanQuery, plan_many
from sr_mjx.plan.poses import top_down_pose

from .helpers import BOX, TABLE, box_grasp, random_valid_goals


def test_parallel_runner_matches_serial(description, planner):
    """Two spawned workers return the same outcomes, in order, as the serial runner, down to the
    paths: every query is reseeded, so its answer does not depend on which worker took it."""
    goals = random_valid_goals(planner, 2, seed=7)
    queries = [PlanQuery("joint", goals[0]), PlanQuery("pose", top_down_pose([0.7, 0.0, TABLE.top_z - 0.05], 0.0)),
               PlanQuery("grasp", box_grasp()[None], object_name=BOX), PlanQuery("joint", goals[1])]
    serial = plan_many(description, queries, workers=1)
    parallel = plan_many(description, queries, workers=2)
    assert [o.success for o in serial] == [True, False, True, True]
    assert [o.success for o in parallel] == [o.success for o in serial]
    assert [o.grasp_index for o in parallel] == [o.grasp_index for o in serial]
    for o, q in zip(parallel, queries):
        if q.kind == "joint":
            np.testing.assert_allclose(o.path[-1], q.target, atol=1e-9)
    for o, s in zip(parallel, serial):
        assert (o.path is None) == (s.path is None)
        if s.path is not None:
            np.testing.assert_array_equal(o.path, s.path)


def test_query_seeds_of_adjacent_run_seeds_are_not_shifted_copies():
    """Query i of a run seeded s + 1 must not plan with the seed of query i + 1 of a run seeded s."""
    from sr_mjx.plan.parallel import query_seed

    a = [query_seed(0, i) for i in range(50)]
    b = [query_seed(1, i) for i in range(50)]
    assert len(set(a)) == 50 and not set(a) & set(b)

"""The planning tests' world (Fetch + table + a standing box and a can), planner and dense re-check."""
from __future__ import annotations

import pytest

from sr_mjx.plan.description import WorldDescription
from sr_mjx.plan.planner import WorldPlanner

from .helpers import BOX, BOX_XY, CAN, TABLE, DenseCheck, standing_pose


@pytest.fixture(scope="module")
def description() -> WorldDescription:
    return WorldDescription("fetch", TABLE.to_dict(), [(BOX, "proxy", standing_pose(BOX, *BOX_XY)),
                                                      (CAN, "proxy", standing_pose(CAN, 0.58, -0.28))])


@pytest.fixture(scope="module")
def world(description):
    return description.build()


@pytest.fixture(scope="module")
def planner(world) -> WorldPlanner:
    return WorldPlanner(world, time_limit=1.0, seed=0)


@pytest.fixture(scope="module")
def dense(world) -> DenseCheck:
    return DenseCheck(world)

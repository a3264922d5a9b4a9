"""The planning model's pair rules: only parent/child links and the fingers are excused, and the
home and stow postures of both robots are clear of the robot itself and the table."""
from __future__ import annotations

import pytest

from sr_mjx.assets.robots import FETCH, PANDA
from sr_mjx.world.collision_policy import (
    CLEARANCE,
    planning_model,
    robot_contacts,
    robot_pair_rules,
)
from sr_mjx.world.compose import compose_world


@pytest.mark.parametrize("robot", [FETCH, PANDA], ids=lambda r: r.name)
@pytest.mark.parametrize("posture", ["home", "stow"])
def test_home_and_stow_are_contact_free(robot, posture):
    """At home and stow no robot link comes within the planning clearance of another link or the
    table (the old Fetch home put upperarm_roll 4 mm into head_tilt, and stow 25 mm into the torso)."""
    world = compose_world(robot, [])
    model = planning_model(world, CLEARANCE, robot_pair_rules(world))
    assert robot_contacts(model, robot, getattr(robot, posture), CLEARANCE) == []


def test_the_old_fetch_home_touches_the_head():
    """The check above can fail: the previous Fetch home is reported in contact with the head."""
    world = compose_world(FETCH, [])
    model = planning_model(world, CLEARANCE, robot_pair_rules(world))
    old_home = (0.272, -1.215, -0.449, 1.672, 0.167, 1.151, -0.221)
    pairs = {frozenset((a, b)) for a, b, _ in robot_contacts(model, FETCH, old_home, CLEARANCE)}
    assert frozenset(("robot0:head_tilt_link", "robot0:upperarm_roll_link")) in pairs

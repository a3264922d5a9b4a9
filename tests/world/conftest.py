"""The rendering tests' scene: Fetch + table + a box and a can, composed once."""
from __future__ import annotations

import pytest

from sr_mjx.assets.objects import load_object
from sr_mjx.assets.robots import FETCH
from sr_mjx.world.compose import PlacedObject, compose_world, resting_pose
from sr_mjx.world.render import close_renderers

from .helpers import OBJECTS, PLACES


@pytest.fixture(scope="module")
def scene(table):
    models = [load_object(o, "proxy") for o in OBJECTS]
    placed = [PlacedObject(m, resting_pose(m, 0, x, y, yaw, table)) for m, (x, y, yaw) in zip(models, PLACES)]
    world = compose_world(FETCH, placed, table)
    data = world.initial_data()
    yield world, data, placed
    close_renderers()

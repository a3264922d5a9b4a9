"""Shared fixtures: the YCB directory beside the checkout, and compiled worlds (compiled once)."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
YCB_ROOT = Path(os.environ.get("SR_MJX_YCB_ROOT", REPO.parent / "shared" / "ycb"))
REFERENCE = REPO.parent / "shared" / "reference"


@pytest.fixture(scope="session")
def ycb_root() -> Path:
    if not (YCB_ROOT / "003_cracker_box").is_dir():
        pytest.skip(f"real YCB meshes not found at {YCB_ROOT} (set SR_MJX_YCB_ROOT)")
    return YCB_ROOT


@pytest.fixture(scope="session")
def table():
    from sr_mjx.world.table import TableSpec

    return TableSpec()


@pytest.fixture(scope="session")
def small_mjx_world(table):
    """Table + two objects (no robot), MJX-ready: small enough to compile in seconds."""
    from sr_mjx.assets.objects import load_object
    from sr_mjx.world.compose import PlacedObject, compose_world, resting_pose

    models = [load_object(o, "proxy") for o in ("003_cracker_box", "007_tuna_fish_can")]
    placed = [PlacedObject(m, resting_pose(m, 0, 0.7, -0.1 + 0.2 * i, 0.3, table, lift=0.003)) for i, m in enumerate(models)]
    return compose_world(None, placed, table, variant="mjx")


@pytest.fixture(scope="session")
def batch_states(small_mjx_world):
    world = small_mjx_world
    data = world.initial_data()
    batch = 4
    qpos = np.repeat(data.qpos[None], batch, axis=0)
    qpos[:, 2] += np.linspace(0.0, 0.01, batch)  # different drop heights per row
    return qpos, np.zeros((batch, world.model.nv)), np.zeros((batch, world.model.nu))


@pytest.fixture(scope="session")
def coarse_reach_dir(tmp_path_factory, table):
    """A 4 cm Fetch reach map saved where a pipeline job with reach_resolution=0.04 finds it."""
    from sr_mjx.reach.map import ReachConfig, compute_reach_map

    d = tmp_path_factory.mktemp("reach")
    compute_reach_map("fetch", table, ReachConfig(resolution=0.04)).save(d / "reach_fetch")
    return d

"""The benchmark tests' scenes and one shared oracle run (planned once, on this process)."""
from __future__ import annotations

import pytest

from .helpers import lying, make_scene, standing, write_scenes

CAN, GELATIN = "005_tomato_soup_can", "009_gelatin_box"
TUNA = "007_tuna_fish_can"
GRASPS = "assets/grasps/proxy"  # the built-in scored sets


def open_scene():
    """Two objects well apart: an upright soup can (picked first near-to-far) and a gelatin box."""
    return make_scene(0, [(CAN, standing(CAN), 0.60, -0.12, 0.0), (GELATIN, lying(GELATIN), 0.66, 0.16, 0.4)])


def boxed_scene():
    """A tuna can with a tall object close on each side; the random order starts with the can."""
    sc = make_scene(1, [(TUNA, standing(TUNA), 0.66, 0.0, 0.0),
                        ("003_cracker_box", standing("003_cracker_box"), 0.55, 0.0, 0.0),
                        ("004_sugar_box", standing("004_sugar_box"), 0.66, 0.1, 1.5708),
                        ("021_bleach_cleanser", standing("021_bleach_cleanser"), 0.66, -0.11, 1.5708),
                        ("006_mustard_bottle", standing("006_mustard_bottle"), 0.77, 0.0, 0.0)])
    sc.order_random = [TUNA] + [o for o in sc.order_random if o != TUNA]
    return sc


@pytest.fixture(scope="session")
def open_file(tmp_path_factory):
    return write_scenes(tmp_path_factory.mktemp("scenes") / "open.json", [open_scene()])


@pytest.fixture(scope="session")
def boxed_file(tmp_path_factory):
    return write_scenes(tmp_path_factory.mktemp("scenes") / "boxed.json", [boxed_scene()])


def run_bench(scene_file, out, pipeline="model_based_oracle", orders="nearest_first", **kw):
    from sr_mjx.bench.run import BenchmarkRun

    run = BenchmarkRun(scene_file, out, pipeline, orders=orders, grasp_dir=GRASPS, workers=1, **kw)
    run.run(progress=False)
    return run


def rows_of(out):
    from sr_mjx.bench.run import parse_row
    from sr_mjx.common.jsonl import read_jsonl

    return read_jsonl(out / "picks.jsonl", parse_row)


@pytest.fixture(scope="session")
def oracle_run(open_file, tmp_path_factory):
    """The open scene, oracle perception, both orders: 4 picks."""
    out = tmp_path_factory.mktemp("oracle")
    run_bench(open_file, out, orders="nearest_first,random")
    return out

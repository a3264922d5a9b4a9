"""One small scene job run shared by the scene-job tests."""
import pytest

from sr_mjx.scenes.job import generate

from .helpers import CFG, job_dir


@pytest.fixture(scope="module")
def full_run(tmp_path_factory, coarse_reach_dir):
    d = job_dir(tmp_path_factory.mktemp("job"), coarse_reach_dir, "full")
    counts = generate(CFG, d, progress=False)
    return d, counts


@pytest.fixture(scope="module")
def planned_selection(full_run):
    """The small job's OMPL filter on its first 20 survivors and a 2-scene selection among those that passed."""
    from dataclasses import replace

    from sr_mjx.scenes.job import select_stage
    from sr_mjx.scenes.plan_filter import plan_stage

    d, _ = full_run
    cfg = replace(CFG, max_planned=20, plan_workers=1)
    plan_stage(cfg, d, progress=False)
    select_stage(cfg, d, n=2, count_range=(0, 2), require_plan=True)
    return d, cfg

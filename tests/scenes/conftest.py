"""One small scene job run shared by the scene-job tests."""
import pytest

from sr_mjx.scenes.job import generate

from .helpers import CFG, job_dir


@pytest.fixture(scope="module")
def full_run(tmp_path_factory, coarse_reach_dir):
    d = job_dir(tmp_path_factory.mktemp("job"), coarse_reach_dir, "full")
    counts = generate(CFG, d, progress=False)
    return d, counts

"""MJX's convex-convex edge test, fixed by ``common.mjx_convex_fix``, against native MuJoCo on a
gripper pad pressed onto a scan-like hull (a box's surface sampled with 1 mm noise, 400 points:
many small, nearly coplanar facets, as a scanned object's hull has)."""
import numpy as np
import pytest
import trimesh

from sr_mjx.assets.gripper import FETCH_GRIPPER
from sr_mjx.common.mjx_collision_check import census, mjx_distances, sample_placements
from sr_mjx.common.errors import SrMjxError
from sr_mjx.common.mjx_convex_fix import ENV, installed, upstream_code, wanted


@pytest.fixture(scope="module")
def placements():
    rng = np.random.default_rng(0)
    points = trimesh.sample.sample_surface(trimesh.creation.box([0.06, 0.16, 0.21]), 400, seed=0)[0]
    hull = trimesh.convex.convex_hull(points + rng.normal(0.0, 0.001, points.shape))
    pad_half = FETCH_GRIPPER.boxes(FETCH_GRIPPER.max_opening)[0][1]
    return sample_placements(hull, pad_half, 384, seed=0)


def test_importing_mjx_installs_the_fix():
    from sr_mjx.common.mjx import mjx  # noqa: F401

    assert installed()


def test_an_unknown_convex_code_setting_is_refused_naming_the_variable(monkeypatch):
    monkeypatch.setenv(ENV, "sometimes")
    with pytest.raises(SrMjxError, match=ENV):
        wanted()


def test_fixed_mjx_never_reports_a_penetrating_pad_separated(placements):
    row = census(placements, mjx_distances(placements))
    assert row["penetrating"] > 300
    assert row["false_separation"] == 0
    assert row["depth_error_mm_p99"] < 1.0


def test_upstream_mjx_reports_some_penetrating_pads_separated(placements):
    """The same placements through MJX's own code: the defect the fix removes is present."""
    with upstream_code():
        row = census(placements, mjx_distances(placements))
    assert row["false_separation"] > 0

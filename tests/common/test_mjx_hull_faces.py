"""MJX's hull faces kept whole by ``common.mjx_hull_faces``, against MJX's own thinning, on a
24-sided cylinder (the proxies' cans have 24-vertex caps) resting its rim on a box."""
import numpy as np
import pytest
import trimesh

from sr_mjx.common.errors import SrMjxError
from sr_mjx.common.mjx_collision_check import box_hull_model, census, mjx_distances, support_placements
from sr_mjx.common.mjx_hull_faces import ENV, FACE_VERTEX_CAP, face_vertex_cap, upstream_faces, wanted

TABLE_HALF = np.array([0.3, 0.3, 0.02])


@pytest.fixture(scope="module")
def cylinder():
    return trimesh.creation.cylinder(radius=0.033, height=0.1, sections=24)


@pytest.fixture(scope="module")
def rim_placements(cylinder):
    return support_placements(cylinder, TABLE_HALF, 512, seed=0)


def _mjx_hull(model):
    from sr_mjx.common.mjx import mjx

    return mjx.put_model(model)._impl.mesh_convex[0]


def test_importing_mjx_keeps_faces_whole():
    from sr_mjx.common.mjx import mjx  # noqa: F401

    assert face_vertex_cap() == FACE_VERTEX_CAP


def test_an_unknown_face_setting_is_refused_naming_the_variable(monkeypatch):
    monkeypatch.setenv(ENV, "half")
    with pytest.raises(SrMjxError, match=ENV):
        wanted()


def test_whole_faces_keep_the_cylinders_rim_edges(cylinder):
    hull = _mjx_hull(box_hull_model(cylinder, TABLE_HALF))
    assert hull.face.shape[1] == 24  # each cap one 24-gon
    assert hull.edge.shape[0] == 3 * 24  # both rims and the 24 side edges


def test_mjx_thinning_drops_the_rims(cylinder):
    """The defect the module removes: with MJX's cap of 20 only the 24 side edges remain."""
    with upstream_faces():
        hull = _mjx_hull(box_hull_model(cylinder, TABLE_HALF))
    assert hull.edge.shape[0] == 24


def test_whole_faces_give_native_depths_for_a_rim_on_a_table(rim_placements):
    row = census(rim_placements, mjx_distances(rim_placements))
    assert row["penetrating"] > 400
    assert row["false_separation"] == 0 and row["depth_error_over_1mm"] == 0


def test_thinned_faces_misjudge_some_rim_contacts(rim_placements):
    with upstream_faces():
        row = census(rim_placements, mjx_distances(rim_placements))
    assert row["depth_error_over_1mm"] >= 5  # 11 of 480 on this CPU

"""MJX's separating-axis test with its edge stage as matrix products (``common.mjx_sat_matmul``)
against MJX's own gather code (with the convex fix), on a gripper pad pressed onto a box and onto
a scan-like hull, and a table tilted under a cylinder; and the two optional rules: "faces" on a pad
pressed flat, "segments" on a can standing on a table."""
import numpy as np
import pytest
import trimesh

from sr_mjx.assets.gripper import FETCH_GRIPPER
from sr_mjx.common import mjx_sat_matmul
from sr_mjx.common.errors import SrMjxError
from sr_mjx.common.mjx_collision_check import mjx_contacts, sample_placements, support_placements

PAD_HALF = FETCH_GRIPPER.boxes(FETCH_GRIPPER.max_opening)[0][1]
BOX = trimesh.creation.box([0.06, 0.16, 0.21])


def _scan_like_hull():
    rng = np.random.default_rng(0)
    points = trimesh.sample.sample_surface(BOX, 400, seed=0)[0]
    return trimesh.convex.convex_hull(points + rng.normal(0.0, 0.001, points.shape))


@pytest.fixture(scope="module")
def placement_sets():
    return {"pad on a box, 2 deg": sample_placements(BOX, PAD_HALF, 128, seed=0),
            "pad on a scan-like hull": sample_placements(_scan_like_hull(), PAD_HALF, 128, seed=1),
            "table under a 24-sided cylinder": support_placements(CAN, np.array([0.3, 0.3, 0.02]), 128, seed=0)}


@pytest.fixture(scope="module")
def flat_pads():
    return sample_placements(BOX, PAD_HALF, 128, seed=0, tilt_deg=0.0)


CAN = trimesh.creation.cylinder(radius=0.034, height=0.1, sections=24)


def _with(mode: str, placements):
    """``mjx_contacts`` traced with MJX's gather code ("gather") or this module's rules ("matmul",
    "faces", "segments") through ``rules_for_trace``."""
    from sr_mjx.common.mjx import mjx  # noqa: F401  (installs the fixes)

    if mode == "gather":
        with mjx_sat_matmul.gather_code():
            return mjx_contacts(placements)
    with mjx_sat_matmul.rules_for_trace(mode):
        return mjx_contacts(placements)


def test_importing_mjx_installs_the_matrix_product_edge_stage():
    from sr_mjx.common.mjx import mjx  # noqa: F401

    assert mjx_sat_matmul.installed()


def test_an_unknown_edge_stage_setting_is_refused_naming_the_variable(monkeypatch):
    monkeypatch.setenv(mjx_sat_matmul.ENV, "sometimes")
    with pytest.raises(SrMjxError, match=mjx_sat_matmul.ENV):
        mjx_sat_matmul.mode()


def test_an_unknown_edge_rule_is_refused_naming_it():
    with pytest.raises(SrMjxError, match="sometimes"):
        with mjx_sat_matmul.rules_for_trace("sometimes"):
            pass


def test_matrix_products_give_the_gather_codes_contacts(placement_sets):
    for name, placements in placement_sets.items():
        (d_gather, n_gather, _), (d_matmul, n_matmul, _) = _with("gather", placements), _with("matmul", placements)
        assert (placements.native_dist < -1e-4).sum() > 100, name
        assert np.abs(d_matmul - d_gather).max() < 1e-6, name  # m: float rounding only
        assert (n_matmul == n_gather).mean() >= 0.98, name  # a near-tie between edge and face may round the other way


def test_a_pad_pressed_flat_gets_a_face_manifold_not_one_edge_point(flat_pads):
    """MJX's code answers some flat pad-on-face contacts with one edge-edge point (the edge axis
    is the face normal); "faces" keeps the face manifold there, at the same depth."""
    pressed = flat_pads.native_dist < -1e-4
    (d_gather, n_gather, _), (d_faces, n_faces, _) = _with("gather", flat_pads), _with("faces", flat_pads)
    assert (n_gather[pressed] == 1).sum() > 5
    assert (n_faces[pressed] == 1).sum() == 0
    assert np.abs(d_faces - d_gather)[pressed].max() < 1e-6


def test_a_can_on_a_table_gets_no_contact_off_the_can_with_segments():
    """A can standing on a table tilted 0-0.5 deg: MJX's code puts some edge contacts (a rim edge
    against a far edge of the table top, the same vertical axis and depth) beyond the can;
    "segments" keeps every penetrating point on it (within its circumscribed sphere)."""
    standing = support_placements(CAN, np.array([0.3, 0.3, 0.02]), 256, seed=0, tilt_deg=(0.0, 0.5))
    pressed = standing.native_dist < -1e-4
    reach = float(np.linalg.norm(CAN.vertices, axis=1).max()) + 1e-3
    (_, _, far_gather), (d_segments, _, far_segments) = _with("gather", standing), _with("segments", standing)
    assert (far_gather[pressed] > reach).sum() > 0
    assert (far_segments[pressed] > reach).sum() == 0
    assert (d_segments[pressed] < 0).all()


def test_native_faces_gives_native_mujocos_contact_normal_on_a_scan_like_hull():
    """A pad pressed (tilted ~2 deg) onto a scan-like hull: native MuJoCo's multi-contact takes the
    hull's face as the normal wherever the pad's face and a hull face at the contact lie within
    ~5 deg, and follows an edge axis's faces where that axis penetrates least; MJX's own choice (the
    face axis of least overlap, then its edge test) gives another normal on over 30 % of the
    pressed placements, "native_faces" on under 20 % (a probe of 256: 43 % and 12 % beyond 0.5 deg)."""
    from sr_mjx.common.mjx_collision_check import mjx_deepest_normals

    placements = sample_placements(_scan_like_hull(), PAD_HALF, 128, seed=1)
    pressed = placements.native_dist < -1e-4

    def share_like_native(rule):
        with mjx_sat_matmul.rules_for_trace(rule):
            n = mjx_deepest_normals(placements)
        return float(((n * placements.native_normal).sum(1) > np.cos(np.radians(0.5)))[pressed].mean())

    assert pressed.sum() > 100
    assert share_like_native("faces") < 0.7
    assert share_like_native("native_faces") > 0.8


def test_native_manifold_gives_native_mujocos_point_count_for_a_tilted_pad():
    """A pad tilted ~10 deg on a box: natively an edge lying in the box's face (within ~5 deg)
    makes two contact points and a corner one; MJX clips the pad's whole face and reports every
    penetrating point, its count native's on under half of the pressed placements (a probe: a
    third at 8 and 20 deg), "native_manifold" on over 70 % (77-85 %) at the same depths."""
    placements = sample_placements(BOX, PAD_HALF, 128, seed=1, tilt_deg=10.0)
    pressed = placements.native_dist < -1e-4
    (d_faces, n_faces, _), (d_manifold, n_manifold, _) = _with("native_faces", placements), _with("native_manifold", placements)
    assert pressed.sum() > 100
    assert (n_faces == placements.native_count)[pressed].mean() < 0.5
    assert (n_manifold == placements.native_count)[pressed].mean() > 0.7
    assert np.abs(d_manifold - d_faces)[pressed].max() < 1e-6  # the deepest point stays

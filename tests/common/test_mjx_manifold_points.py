"""MJX's convex contact manifold with each point once (``common.mjx_manifold_points``) against
native MuJoCo: a 10 cm hull cube and a 10 cm box resting 0.5 mm into a box table, tilted
0.3 deg about two axes, so three corners touch."""
import mujoco
import numpy as np
import pytest

from sr_mjx.common import mjx_manifold_points
from sr_mjx.common.errors import SrMjxError

CUBE = "-.05 -.05 -.05 .05 -.05 -.05 -.05 .05 -.05 .05 .05 -.05 -.05 -.05 .05 .05 -.05 .05 -.05 .05 .05 .05 .05 .05"
WORLD = """<mujoco><asset><mesh name="cube" vertex="{cube}"/></asset><worldbody>
<geom name="table" type="box" size=".5 .5 .05" pos="0 0 -.05"/>
<body pos="0 0 .0495" euler="0.3 0.3 0"><freejoint/>{geom}</body></worldbody></mujoco>"""
SHAPES = {"hull": '<geom type="mesh" mesh="cube"/>', "box": '<geom type="box" size=".05 .05 .05"/>'}


def _native(m) -> tuple[np.ndarray, np.ndarray]:
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    c = d.contact[: d.ncon]
    return np.array([x.dist for x in c]), np.array([x.pos for x in c])


def _mjx(m) -> tuple[np.ndarray, np.ndarray]:
    """Penetrating contacts (depth, position) of one ``mjx.forward`` traced here."""
    import jax

    from sr_mjx.common.mjx import mjx

    mx = mjx.put_model(m)
    contact = jax.jit(lambda: mjx.forward(mx, mjx.make_data(mx))._impl.contact)()
    dist, pos = np.asarray(contact.dist, np.float64), np.asarray(contact.pos, np.float64)
    return dist[dist < 0], pos[dist < 0]


@pytest.fixture(scope="module", params=sorted(SHAPES))
def tilted(request):
    return request.param, mujoco.MjModel.from_xml_string(WORLD.format(cube=CUBE, geom=SHAPES[request.param]))


def test_importing_mjx_installs_the_fix():
    from sr_mjx.common.mjx import mjx  # noqa: F401

    assert mjx_manifold_points.installed()


def test_an_unknown_setting_is_refused_naming_the_variable(monkeypatch):
    monkeypatch.setenv(mjx_manifold_points.ENV, "twice")
    with pytest.raises(SrMjxError, match=mjx_manifold_points.ENV):
        mjx_manifold_points.wanted()


def test_mjx_reports_the_corners_native_mujoco_reports_each_once(tilted):
    """Three corners touch: native MuJoCo reports three contacts; MJX the same three corners
    (positions within 0.5 mm in the table plane, depths within 1 um), none twice."""
    _, m = tilted
    nat_dist, nat_pos = _native(m)
    dist, pos = _mjx(m)
    assert len(nat_dist) == 3 and len(dist) == 3
    order = lambda p: np.lexsort(np.round(p[:, :2], 3).T)  # noqa: E731
    np.testing.assert_allclose(pos[order(pos), :2], nat_pos[order(nat_pos), :2], atol=5e-4)
    np.testing.assert_allclose(np.sort(dist), np.sort(nat_dist), atol=1e-6)


def test_mjx_own_manifold_reports_a_corner_twice(tilted):
    """The defect the fix removes: MJX's own code gives four penetrating contacts, two at one point."""
    _, m = tilted
    with mjx_manifold_points.upstream_code():
        dist, pos = _mjx(m)
    assert len(dist) == 4 and len(np.unique(pos, axis=0)) == 3

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from sr_mjx.assets.robots import ROBOTS
from sr_mjx.common.errors import SrMjxError
from sr_mjx.reach.kinematics import ChainKinematics, build_chain
from sr_mjx.reach.map import ReachConfig, compute_reach_map
from sr_mjx.reach.mjx_kinematics import MjxKinematics
from sr_mjx.world.table import TableSpec


@pytest.mark.parametrize("name", list(ROBOTS))
def test_mjx_fk_and_jacobian_equal_the_chain(name):
    """MJX's site pose and 6 x n Jacobian on the robot model equal the pure-JAX chain's (1e-5) on
    random configurations, one vmapped call per backend."""
    robot = ROBOTS[name]
    chain = build_chain(robot)
    qs = jnp.asarray(np.random.default_rng(0).uniform(chain.lower, chain.upper, size=(4, len(chain.lower))), jnp.float32)
    ref = jax.jit(jax.vmap(ChainKinematics(chain).fk_jac))(qs)
    got = jax.jit(jax.vmap(MjxKinematics(robot).fk_jac))(qs)
    for a, b in zip(got, ref):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), atol=1e-5)


def test_a_small_region_has_the_same_verdicts_on_both_backends():
    """2 x 2 cells, one height, 4 yaws of the Fetch map: the MJX backend's reachable verdicts are
    the chain's (collision verdicts are the same checker's, so only IK could differ)."""
    cfg = ReachConfig(heights=(0.10,), n_yaws=4, chunk=64)
    region = (0.60, 0.61, -0.01, 0.0)
    a = compute_reach_map("fetch", TableSpec(), cfg, region=region)
    b = compute_reach_map("fetch", TableSpec(), ReachConfig(heights=(0.10,), n_yaws=4, chunk=64, backend="mjx"), region=region)
    assert a.reachable.shape == (2, 2, 1, 4) and a.reachable.any()
    np.testing.assert_array_equal(a.reachable, b.reachable)
    assert b.meta["backend"] == "mjx" and a.meta["backend"] == "jax"


def test_an_unknown_backend_is_refused():
    with pytest.raises(SrMjxError, match="backend"):
        ReachConfig(backend="warp").validate()

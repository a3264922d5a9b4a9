import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from sr_mjx.assets.robots import EE_SITE, ROBOTS, default_qpos, robot_model
from sr_mjx.reach.kinematics import (
    build_chain,
    forward_kinematics,
    jacobian,
    solve_ik,
    top_down_rotation,
)


@pytest.fixture(scope="module", params=list(ROBOTS))
def robot_chain(request):
    robot = ROBOTS[request.param]
    return robot, build_chain(robot)


@pytest.fixture(scope="module")
def batched_ik(robot_chain):
    robot, chain = robot_chain
    return jax.jit(jax.vmap(lambda p, y, s: solve_ik(chain, p, top_down_rotation(y), s)))


def _native_ee(robot, q):
    m = robot_model(robot.name)
    d = mujoco.MjData(m)
    d.qpos[:] = default_qpos(robot, m, arm_q=np.asarray(q, float))
    mujoco.mj_kinematics(m, d)
    return d.site(EE_SITE).xpos.copy(), d.site(EE_SITE).xmat.reshape(3, 3).copy()


def test_fk_matches_mujoco(robot_chain):
    """The JAX FK agrees with MuJoCo's mj_kinematics to 1e-5 m / 1e-5 on random configurations."""
    robot, chain = robot_chain
    rng = np.random.default_rng(0)
    fk = jax.jit(lambda q: forward_kinematics(chain, q))
    for q in rng.uniform(chain.lower, chain.upper, size=(5, 7)):
        res = fk(jnp.asarray(q))
        p, R = _native_ee(robot, q)
        np.testing.assert_allclose(res.ee_pos, p, atol=1e-5)
        np.testing.assert_allclose(res.ee_rot, R, atol=1e-5)


def test_jacobian_matches_mujoco(robot_chain):
    """The analytic Jacobian equals MuJoCo's mj_jacSite on the arm columns."""
    robot, chain = robot_chain
    q = np.random.default_rng(1).uniform(chain.lower, chain.upper)
    m = robot_model(robot.name)
    d = mujoco.MjData(m)
    d.qpos[:] = default_qpos(robot, m, arm_q=q)
    mujoco.mj_forward(m, d)
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jp, jr, m.site(EE_SITE).id)
    cols = [m.jnt_dofadr[m.joint(j).id] for j in robot.arm_joints]
    np.testing.assert_allclose(jacobian(chain, jnp.asarray(q)), np.vstack([jp[:, cols], jr[:, cols]]), atol=1e-5)


def test_ik_solutions_verified_by_native_fk(robot_chain, batched_ik):
    """Converged IK solutions reach their targets within the stated 2 mm / 2 deg by MuJoCo's own FK."""
    robot, chain = robot_chain
    rng = np.random.default_rng(2)
    top = 0.75
    targets = np.array([[0.6, -0.1, top + 0.1], [0.7, 0.15, top + 0.05], [0.55, 0.0, top + 0.2], [0.75, -0.2, top + 0.1]], np.float32)
    yaws = np.array([0.0, 0.5, 1.2, 2.0], np.float32)
    seeds = rng.uniform(chain.lower, chain.upper, size=(4, 6, 7)).astype(np.float32)
    res = batched_ik(targets, yaws, seeds)
    assert np.asarray(res.converged).sum() >= 3
    for i in np.flatnonzero(np.asarray(res.converged)):
        p, R = _native_ee(robot, res.q[i])
        assert np.linalg.norm(p - targets[i]) < 0.002 + 1e-4
        Rt = np.asarray(top_down_rotation(yaws[i]))
        angle = np.degrees(np.arccos(np.clip((np.trace(R.T @ Rt) - 1) / 2, -1, 1)))
        assert angle < 2.0 + 0.05
        assert np.all(res.q[i] >= chain.lower - 1e-6) and np.all(res.q[i] <= chain.upper + 1e-6)


def test_far_target_is_unreachable_not_an_error(robot_chain, batched_ik):
    """A target 2 m away returns converged=False with a large error, no exception or NaN."""
    robot, chain = robot_chain
    seeds = np.random.default_rng(3).uniform(chain.lower, chain.upper, size=(1, 6, 7)).astype(np.float32)
    res = batched_ik(np.array([[2.3, 0.0, 0.9]], np.float32), np.zeros(1, np.float32), seeds)
    assert not bool(res.converged[0])
    assert float(res.pos_err[0]) > 0.5 and np.all(np.isfinite(res.q))


def test_the_wrist_bound_holds_for_configurations_it_was_not_fitted_on(robot_chain):
    """The wrist body sits at the same ee-frame offset in any configuration, never farther than the
    bound's radius from the first arm joint (fresh random configurations, another seed)."""
    from sr_mjx.reach.kinematics import wrist_bound

    robot, chain = robot_chain
    bound = wrist_bound(chain, samples=4000)
    qs = np.random.default_rng(7).uniform(chain.lower, chain.upper, size=(2000, 7)).astype(np.float32)
    fk = jax.jit(jax.vmap(lambda q: forward_kinematics(chain, q)))(jnp.asarray(qs))
    wrist = np.asarray(fk.body_pos)[:, bound.body]
    predicted = np.asarray(fk.ee_pos) + np.einsum("nij,j->ni", np.asarray(fk.ee_rot), bound.offset)
    assert np.abs(wrist - predicted).max() < 1e-4
    assert np.linalg.norm(wrist - bound.centre, axis=1).max() <= bound.radius
    assert np.linalg.norm(bound.offset) > 0.15  # a wrist well behind the grasp point, not the ee itself


def test_the_top_down_wrist_test_keeps_every_target_ik_reaches(robot_chain, batched_ik):
    """Top-down targets spread over and past the arm's reach: every one IK reaches passes
    ``top_down_wrist_reachable``, and the test rejects the far ones."""
    from sr_mjx.reach.kinematics import top_down_wrist_reachable, wrist_bound

    robot, chain = robot_chain
    bound = wrist_bound(chain)
    rng = np.random.default_rng(3)
    n = 96
    targets = np.stack([rng.uniform(0.2, 1.3, n), rng.uniform(-0.8, 0.8, n), rng.uniform(0.75, 1.0, n)], axis=1).astype(np.float32)
    yaws = rng.uniform(0, np.pi, n).astype(np.float32)
    seeds = rng.uniform(chain.lower, chain.upper, size=(n, 6, 7)).astype(np.float32)
    seeds[:, 0] = robot.home
    reached = np.asarray(batched_ik(targets, yaws, seeds).converged)
    passes = top_down_wrist_reachable(bound, targets, 0.002, np.radians(2.0))
    assert reached.sum() >= 10
    assert np.all(passes[reached])
    assert (~passes).sum() >= 10

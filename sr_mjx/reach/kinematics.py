"""Pure-JAX forward kinematics, Jacobians and damped-least-squares IK for a robot arm.

The kinematic chain (body offsets, joint axes) is read once from the compiled MuJoCo model into a
``Chain`` of numpy constants; the functions below are pure and jit/vmap-able. Frames: world, the
robot's base on the floor (see ``robots``). Poses are positions in metres and 3x3 rotation
matrices; the end effector is the ``sr_mjx:ee`` site (x = approach, y = closing direction).
``tests/test_kinematics.py`` checks FK against MuJoCo's own ``mj_kinematics``.

``solve_ik`` and ``manipulability`` take a pluggable ``kinematics`` backend: any object with
``fk(q) -> (ee_pos (3,), ee_rot (3, 3))`` and ``fk_jac(q) -> (ee_pos, ee_rot, J (6, n))``, pure
and jit/vmap-able. The default is this module's chain (``ChainKinematics``); ``mjx_kinematics``
has MJX's on the robot model.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from ..assets.robots import EE_SITE, RobotSpec, robot_model


@dataclass(frozen=True)
class Chain:
    """Static description of the chain world -> end-effector site.

    For each body k on the chain (root first): ``body_pos[k]``, ``body_rot[k]`` relative to its
    parent, then at most one joint: ``joint_kind[k]`` (0 none, 1 hinge, 2 slide), its axis, and
    the source of its value: ``arm_index[k]`` (index into the arm q) or ``fixed_value[k]``.
    """

    names: tuple[str, ...]
    body_pos: np.ndarray  # (K, 3)
    body_rot: np.ndarray  # (K, 3, 3)
    joint_kind: np.ndarray  # (K,)
    joint_axis: np.ndarray  # (K, 3) body frame
    arm_index: np.ndarray  # (K,) -1 when the joint is not an arm joint
    fixed_value: np.ndarray  # (K,)
    site_pos: np.ndarray  # (3,) in the last body
    site_rot: np.ndarray  # (3, 3)
    lower: np.ndarray  # (n,) arm joint limits
    upper: np.ndarray


def build_chain(robot: RobotSpec, model: mujoco.MjModel | None = None) -> Chain:
    model = model if model is not None else robot_model(robot.name)
    site = model.site(EE_SITE)
    body = int(model.site_bodyid[site.id])
    chain = []
    while body != 0:
        chain.append(body)
        body = int(model.body_parentid[body])
    chain.reverse()
    arm = {model.joint(n).id: i for i, n in enumerate(robot.arm_joints)}
    fixed = {model.joint(n).id: v for n, v in robot.fixed_joints.items()}
    K = len(chain)
    pos, rot = np.zeros((K, 3)), np.zeros((K, 3, 3))
    kind, axis = np.zeros(K, np.int32), np.zeros((K, 3))
    arm_index, fixed_value = -np.ones(K, np.int32), np.zeros(K)
    for k, b in enumerate(chain):
        pos[k] = model.body_pos[b]
        m9 = np.zeros(9)
        mujoco.mju_quat2Mat(m9, model.body_quat[b])
        rot[k] = m9.reshape(3, 3)
        joints = [j for j in range(model.njnt) if model.jnt_bodyid[j] == b]
        if len(joints) > 1:
            raise ValueError(f"body {model.body(b).name} has {len(joints)} joints; the chain supports one")
        if joints:
            j = joints[0]
            if np.linalg.norm(model.jnt_pos[j]) > 1e-9:
                raise ValueError(f"joint {model.joint(j).name} is offset from its body origin")
            kind[k] = {int(mujoco.mjtJoint.mjJNT_HINGE): 1, int(mujoco.mjtJoint.mjJNT_SLIDE): 2}[int(model.jnt_type[j])]
            axis[k] = model.jnt_axis[j]
            if j in arm:
                arm_index[k] = arm[j]
            else:
                fixed_value[k] = fixed.get(j, 0.0)
    m9 = np.zeros(9)
    mujoco.mju_quat2Mat(m9, model.site_quat[site.id])
    limits = robot.joint_limits(model)
    return Chain(tuple(model.body(b).name for b in chain), pos, rot, kind, axis, arm_index, fixed_value,
                 model.site_pos[site.id].copy(), m9.reshape(3, 3), limits[:, 0], limits[:, 1])


def _mat_mul(A, B):
    """A @ B for small matrices as a broadcast product and sum (numpy when both are numpy). XLA
    on CPU runs a vmapped ``@`` of tiny matrices as one small dot per batch element; this form
    fuses with the elementwise code around it (about 4x faster per IK step, see ``solve_ik``)."""
    xp = np if isinstance(A, np.ndarray) and isinstance(B, np.ndarray) else jnp
    return xp.sum(A[:, :, None] * B[None, :, :], axis=1)


def _mat_vec(A, v):
    """A @ v as a broadcast product and sum (see ``_mat_mul``)."""
    xp = np if isinstance(A, np.ndarray) and isinstance(v, np.ndarray) else jnp
    return xp.sum(A * v[None, :], axis=1)


def _hinge_terms(body_rot, axis):
    """(C, S, P) with body_rot @ Rot(axis, t) = C cos t + S sin t + P (Rodrigues' formula)."""
    a = np.asarray(axis, float)
    cross = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    outer = np.outer(a, a)
    return body_rot @ (np.eye(3) - outer), body_rot @ cross, body_rot @ outer


class FkResult(NamedTuple):
    body_pos: jax.Array  # (K, 3) world position of each chain body frame
    body_rot: jax.Array  # (K, 3, 3)
    ee_pos: jax.Array  # (3,)
    ee_rot: jax.Array  # (3, 3)


def forward_kinematics(chain: Chain, q: jax.Array) -> FkResult:
    """World poses of the chain's bodies and of the end-effector site for arm joints ``q`` (n,).

    Each body is one 3x3 product, its fixed rotation folded into its joint's; bodies before the
    first arm joint stay numpy constants (folded at trace time)."""
    p, R = np.zeros(3), np.eye(3)
    ps, Rs = [], []
    for k in range(len(chain.names)):
        kind, arm = int(chain.joint_kind[k]), int(chain.arm_index[k])
        value = q[arm] if arm >= 0 else chain.fixed_value[k]
        p = p + _mat_vec(R, chain.body_pos[k])
        if kind == 1:
            C, S, P = _hinge_terms(chain.body_rot[k], chain.joint_axis[k])
            cos, sin = (jnp.cos, jnp.sin) if arm >= 0 else (np.cos, np.sin)
            R = _mat_mul(R, C * cos(value) + S * sin(value) + P)
        else:
            R = _mat_mul(R, chain.body_rot[k])
            if kind == 2:
                p = p + _mat_vec(R, chain.joint_axis[k]) * value
        ps.append(p)
        Rs.append(R)
    return FkResult(jnp.stack(ps), jnp.stack(Rs), jnp.asarray(p + _mat_vec(R, chain.site_pos)), jnp.asarray(_mat_mul(R, chain.site_rot)))


def jacobian(chain: Chain, q: jax.Array, fk: FkResult | None = None) -> jax.Array:
    """(6, n) geometric Jacobian of the end-effector site (linear rows first) for the arm joints."""
    fk = forward_kinematics(chain, q) if fk is None else fk
    n = len(chain.lower)
    cols = [None] * n
    for k in range(len(chain.names)):
        i = int(chain.arm_index[k])
        if i < 0:
            continue
        a = _mat_vec(fk.body_rot[k], chain.joint_axis[k])
        if chain.joint_kind[k] == 1:
            cols[i] = jnp.concatenate([jnp.cross(a, fk.ee_pos - fk.body_pos[k]), a])
        else:
            cols[i] = jnp.concatenate([a, jnp.zeros(3)])
    return jnp.stack(cols, axis=1)


@dataclass(frozen=True, eq=False)
class ChainKinematics:
    """The pure-JAX chain as a ``kinematics`` backend (the default of ``solve_ik``)."""

    chain: Chain

    def fk(self, q):
        fk = forward_kinematics(self.chain, q)
        return fk.ee_pos, fk.ee_rot

    def fk_jac(self, q):
        fk = forward_kinematics(self.chain, q)
        return fk.ee_pos, fk.ee_rot, jacobian(self.chain, q, fk)


def manipulability(chain: Chain, q: jax.Array, kinematics=None) -> jax.Array:
    """Yoshikawa manipulability sqrt(det(J J^T)) of the end effector at ``q`` (0 at singularities).
    ``kinematics``: the backend giving J (default: the chain's)."""
    J = jacobian(chain, q) if kinematics is None else kinematics.fk_jac(q)[2]
    return jnp.sqrt(jnp.maximum(jnp.linalg.det(_gram(J)), 0.0))


def _gram(J):
    """J @ J.T (6 x 6) as a broadcast product (see ``_mat_mul``)."""
    return jnp.sum(J[:, None, :] * J[None, :, :], axis=-1)


def _spd_solve(A, b):
    """x with A x = b for a small symmetric positive-definite A (m, m): Cholesky, then forward and
    back substitution, unrolled into elementwise operations (under vmap on CPU a whole IK step ran
    1.3-1.5x faster with it than with ``jax.scipy.linalg.cho_solve``, which runs one small LAPACK
    call per batch element)."""
    m = A.shape[0]
    L = [[None] * m for _ in range(m)]
    for j in range(m):
        d = jnp.sqrt(A[j, j] - sum((L[j][k] * L[j][k] for k in range(j)), 0.0))
        L[j][j] = d
        for i in range(j + 1, m):
            L[i][j] = (A[i, j] - sum((L[i][k] * L[j][k] for k in range(j)), 0.0)) / d
    y = [None] * m
    for i in range(m):
        y[i] = (b[i] - sum((L[i][k] * y[k] for k in range(i)), 0.0)) / L[i][i]
    x = [None] * m
    for i in reversed(range(m)):
        x[i] = (y[i] - sum((L[k][i] * x[k] for k in range(i + 1, m)), 0.0)) / L[i][i]
    return jnp.stack(x)


def pose_error(ee_pos, ee_rot, target_pos, target_rot):
    """6-vector (position error m, rotation error rad as an axis-angle-like vector)."""
    e_rot = 0.5 * (jnp.cross(ee_rot[:, 0], target_rot[:, 0]) + jnp.cross(ee_rot[:, 1], target_rot[:, 1]) + jnp.cross(ee_rot[:, 2], target_rot[:, 2]))
    return jnp.concatenate([target_pos - ee_pos, e_rot])


def rotation_angle(Ra, Rb):
    """Angle (rad) of the relative rotation Ra^T Rb."""
    c = (jnp.sum(Ra * Rb) - 1.0) / 2.0
    return jnp.arccos(jnp.clip(c, -1.0, 1.0))


class IkResult(NamedTuple):
    q: jax.Array  # (n,) best solution over restarts
    pos_err: jax.Array  # m
    rot_err: jax.Array  # rad
    converged: jax.Array  # bool


def solve_ik(chain: Chain, target_pos, target_rot, q_init, iterations: int = 60, damping: float = 0.02,
             max_step: float = 0.4, pos_tol: float = 0.002, rot_tol: float = np.radians(2.0), kinematics=None) -> IkResult:
    """Damped least squares from each row of ``q_init`` (R, n); joint limits (``chain``'s) by clipping.
    ``kinematics``: the FK / Jacobian backend (default ``ChainKinematics(chain)``).

    Returns the solution with the smallest error (pos_err / pos_tol + rot_err / rot_tol), a
    converged one when any seed converged; among converged seeds float noise can decide which.
    """
    lower, upper = jnp.asarray(chain.lower), jnp.asarray(chain.upper)
    kin = ChainKinematics(chain) if kinematics is None else kinematics

    def one(q0):
        def body(_, q):
            ee_pos, ee_rot, J = kin.fk_jac(q)
            e = pose_error(ee_pos, ee_rot, target_pos, target_rot)
            dq = jnp.sum(J * _spd_solve(_gram(J) + damping**2 * jnp.eye(6), e)[:, None], axis=0)
            dq = dq * jnp.minimum(1.0, max_step / (jnp.max(jnp.abs(dq)) + 1e-12))
            return jnp.clip(q + dq, lower, upper)

        q = jax.lax.fori_loop(0, iterations, body, q0)
        ee_pos, ee_rot = kin.fk(q)
        return q, jnp.linalg.norm(target_pos - ee_pos), rotation_angle(ee_rot, target_rot)

    qs, pe, re = jax.vmap(one)(q_init)
    ok = (pe <= pos_tol) & (re <= rot_tol)
    score = jnp.where(ok, 0.0, 1e3) + pe / pos_tol + re / rot_tol
    best = jnp.argmin(score)
    return IkResult(qs[best], pe[best], re[best], ok[best])


def top_down_rotation(yaw):
    """End-effector rotation for a top-down grasp: approach -z, closing direction at ``yaw``."""
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    x = jnp.array([0.0, 0.0, -1.0])
    y = jnp.array([c, s, 0.0])
    return jnp.stack([x, y, jnp.cross(x, y)], axis=1)


def sampled_fk(chain: Chain, samples: int = 20000, seed: int = 0) -> FkResult:
    """``forward_kinematics`` of ``samples`` uniformly random configurations within the joint
    limits (numpy arrays with a leading samples axis): what ``reach_sphere`` and ``wrist_bound``
    measure their radii on."""
    qs = np.random.default_rng(seed).uniform(chain.lower, chain.upper, size=(samples, len(chain.lower)))
    fk = jax.jit(jax.vmap(lambda q: forward_kinematics(chain, q)))(jnp.asarray(qs, jnp.float32))
    return FkResult(*(np.asarray(x) for x in fk))


def _first_arm_body(chain: Chain) -> int:
    return min(k for k in range(len(chain.names)) if chain.arm_index[k] >= 0)


def reach_sphere(chain: Chain, samples: int = 20000, seed: int = 0, fk: FkResult | None = None) -> tuple[np.ndarray, float]:
    """(centre, radius): the first arm joint's world position and the largest distance from it to
    the end effector over random configurations (+1 cm). Targets outside cannot be reached.
    ``fk``: ``sampled_fk`` already computed (else sampled here)."""
    fk = sampled_fk(chain, samples, seed) if fk is None else fk
    centre = fk.body_pos[0, _first_arm_body(chain)]
    return centre, float(np.max(np.linalg.norm(fk.ee_pos - centre, axis=1))) + 0.01


class WristBound(NamedTuple):
    """A necessary condition for reaching an end-effector pose, tighter than ``reach_sphere``.

    ``offset`` (3,) is the position of chain body ``body`` (the wrist) in the end-effector frame,
    the same in every configuration: the wrist is wherever the target pose puts it. ``centre`` is
    the first arm joint's world position and ``radius`` m the most the wrist can be from it."""

    body: int
    offset: np.ndarray  # (3,) m, in the ee frame
    centre: np.ndarray  # (3,) m, world
    radius: float  # m


def wrist_bound(chain: Chain, samples: int = 20000, seed: int = 0, fk: FkResult | None = None) -> WristBound:
    """The chain body farthest from the end effector whose origin is fixed in the ee frame (spread
    under 0.1 mm over random configurations), and how far it can be from the first arm joint: the
    largest distance seen over the same configurations + 1 cm, never more than the sum of the link
    offsets between them when only hinges lie between (the straight-arm bound, which no
    configuration exceeds), plus the offset's float32 spread over the samples (an infinite radius
    when the first arm joint is a slide, whose travel moves the centre). ``fk``: ``sampled_fk``
    already computed (else sampled here)."""
    first = _first_arm_body(chain)
    fk = sampled_fk(chain, samples, seed) if fk is None else fk
    body_pos, ee_pos, ee_rot = fk.body_pos, fk.ee_pos, fk.ee_rot
    offsets = np.einsum("nji,nkj->nki", ee_rot, body_pos - ee_pos[:, None])  # (samples, K, 3) in the ee frame
    k = next(k for k in range(first, len(chain.names)) if offsets[:, k].std(axis=0).max() < 1e-4)
    offset = offsets[:, k].mean(axis=0)
    spread = float(np.max(np.linalg.norm(offsets[:, k] - offset, axis=1)))  # float32 noise: added to the radius
    centre = body_pos[0, first]
    if chain.joint_kind[first] == 2:  # a slide first joint moves the centre: no bound
        return WristBound(k, offset, centre, float("inf"))
    seen = float(np.max(np.linalg.norm(body_pos[:, k] - centre, axis=1)))
    radius = seen + 0.01
    if not any(chain.joint_kind[j] == 2 for j in range(first, k + 1)):  # the link sum bounds a chain of hinges only
        radius = min(radius, float(sum(np.linalg.norm(chain.body_pos[j]) for j in range(first + 1, k + 1))))
    return WristBound(k, offset, centre, radius + spread)


def top_down_wrist_reachable(bound: WristBound, target_pos: np.ndarray, pos_tol: float, rot_tol: float) -> np.ndarray:
    """(N,) False where no yaw of a top-down target at ``target_pos`` (N, 3) m can be reached within
    ``pos_tol`` m and ``rot_tol`` rad: its wrist (on a horizontal circle of the offset's
    yaw-dependent part around the point the approach part puts it) is beyond ``bound.radius``.
    The tolerances widen the bound by what they let the wrist move (pos_tol + |offset| rot_tol)."""
    along = bound.offset[0]  # along the approach axis, which is -z for a top-down pose
    across = float(np.linalg.norm(bound.offset[1:]))
    axis_point = np.asarray(target_pos, float) + np.array([0.0, 0.0, -along])
    slack = pos_tol + float(np.linalg.norm(bound.offset)) * rot_tol
    return np.linalg.norm(axis_point - bound.centre, axis=-1) - across <= bound.radius + slack

"""A capsule model of the arm evaluated in pure JAX: table and self-collision for IK solutions.

Capsules are fitted to the links' collision meshes (``capsules``), so the model is conservative:
it may call a configuration colliding that the meshes clear by a few millimetres. The reverse can
happen only where the fingers are left out (they are the object's business at a grasp) and within
the 9-point sampling of each capsule axis against the table box; on 400 random Fetch
configurations it did not (``benchmarks/results/reach.json``). Moving
capsules ride on the FK chain; the other robot capsules (base, torso, head) are static in the
world. Checked: every moving capsule against the table box (``margin`` m of clearance), and every
moving capsule against every static one and every other moving one more than two links away,
minus the pairs that already touch at the home configuration (adjacent by construction).
"""
from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from ..assets.capsules import link_capsules
from ..assets.robots import RobotSpec, default_qpos, robot_model
from ..world.table import TableSpec
from .kinematics import Chain, forward_kinematics


@dataclass(frozen=True)
class ArmCapsules:
    chain_index: np.ndarray  # (M,) body index on the chain of each moving capsule
    local_p0: np.ndarray  # (M, 3)
    local_p1: np.ndarray
    radius: np.ndarray  # (M,)
    static_p0: np.ndarray  # (S, 3) world
    static_p1: np.ndarray
    static_radius: np.ndarray
    self_pairs: np.ndarray  # (P, 2) moving-moving pairs to check
    static_pairs: np.ndarray  # (Q, 2) (moving, static) pairs to check
    names: tuple[str, ...]


def build_arm_capsules(robot: RobotSpec, chain: Chain) -> ArmCapsules:
    model = robot_model(robot.name)
    data = mujoco.MjData(model)
    data.qpos[:] = default_qpos(robot, model)
    mujoco.mj_kinematics(model, data)
    moving, static = [], []
    first_arm_body = min(k for k in range(len(chain.names)) if chain.arm_index[k] >= 0)
    for cap in link_capsules(robot.name):
        if cap.body in chain.names and chain.names.index(cap.body) >= first_arm_body:
            moving.append((chain.names.index(cap.body), cap))
        elif cap.body not in robot.hand_bodies or cap.body not in chain.names:
            b = model.body(cap.body).id
            R, p = data.xmat[b].reshape(3, 3), data.xpos[b]
            static.append((R @ cap.p0 + p, R @ cap.p1 + p, cap.radius, cap.body))
    ci = np.array([k for k, _ in moving])
    arm = ArmCapsules(ci, np.array([c.p0 for _, c in moving]), np.array([c.p1 for _, c in moving]),
                      np.array([c.radius for _, c in moving]),
                      np.array([s[0] for s in static]).reshape(-1, 3), np.array([s[1] for s in static]).reshape(-1, 3),
                      np.array([s[2] for s in static]), np.zeros((0, 2), int), np.zeros((0, 2), int),
                      tuple(c.body for _, c in moving))
    # candidate pairs, minus those touching at home
    home = jnp.asarray(robot.home)
    fk = forward_kinematics(chain, home)
    p0, p1 = world_capsules(arm, fk)
    self_pairs = [(i, j) for i in range(len(ci)) for j in range(i + 1, len(ci)) if abs(ci[i] - ci[j]) > 2]
    static_pairs = [(i, s) for i in range(len(ci)) for s in range(len(static)) if ci[i] > first_arm_body + 1]
    keep_self = [pr for pr in self_pairs if float(segment_distance(p0[pr[0]], p1[pr[0]], p0[pr[1]], p1[pr[1]])) > arm.radius[pr[0]] + arm.radius[pr[1]]]
    keep_static = [pr for pr in static_pairs if float(segment_distance(p0[pr[0]], p1[pr[0]], arm.static_p0[pr[1]], arm.static_p1[pr[1]])) > arm.radius[pr[0]] + arm.static_radius[pr[1]]]
    return ArmCapsules(arm.chain_index, arm.local_p0, arm.local_p1, arm.radius, arm.static_p0, arm.static_p1, arm.static_radius,
                       np.array(keep_self, int).reshape(-1, 2), np.array(keep_static, int).reshape(-1, 2), arm.names)


def world_capsules(arm: ArmCapsules, fk):
    R = fk.body_rot[arm.chain_index]
    p = fk.body_pos[arm.chain_index]
    return jnp.einsum("mij,mj->mi", R, arm.local_p0) + p, jnp.einsum("mij,mj->mi", R, arm.local_p1) + p


def segment_distance(a0, a1, b0, b1):
    """Distance between segments [a0, a1] and [b0, b1] (clamped closest points)."""
    d1, d2, r = a1 - a0, b1 - b0, a0 - b0
    a, e, f = d1 @ d1, d2 @ d2, d2 @ r
    c, b = d1 @ r, d1 @ d2
    denom = a * e - b * b
    s = jnp.clip(jnp.where(denom > 1e-12, (b * f - c * e) / jnp.maximum(denom, 1e-12), 0.0), 0.0, 1.0)
    t = jnp.clip((b * s + f) / jnp.maximum(e, 1e-12), 0.0, 1.0)
    s = jnp.clip((b * t - c) / jnp.maximum(a, 1e-12), 0.0, 1.0)
    return jnp.linalg.norm((a0 + d1 * s) - (b0 + d2 * t))


def _segment_box_distance(p0, p1, box_lo, box_hi, samples: int = 9):
    """Approximate distance from a segment to an axis-aligned box (sampled along the segment)."""
    t = jnp.linspace(0.0, 1.0, samples)[:, None]
    pts = p0 + t * (p1 - p0)
    d = jnp.maximum(jnp.maximum(box_lo - pts, pts - box_hi), 0.0)
    return jnp.min(jnp.linalg.norm(d, axis=1))


def collision_margin(arm: ArmCapsules, chain: Chain, table: TableSpec, q):
    """Smallest clearance (m; negative = penetration) of the arm to the table and to itself."""
    fk = forward_kinematics(chain, q)
    p0, p1 = world_capsules(arm, fk)
    lo = jnp.array([table.centre_x - table.size_x / 2, table.centre_y - table.size_y / 2, 0.0])
    hi = jnp.array([table.centre_x + table.size_x / 2, table.centre_y + table.size_y / 2, table.top_z])
    d_table = jax.vmap(lambda a, b: _segment_box_distance(a, b, lo, hi))(p0, p1) - arm.radius
    out = jnp.min(d_table)
    if len(arm.self_pairs):
        i, j = arm.self_pairs[:, 0], arm.self_pairs[:, 1]
        d = jax.vmap(segment_distance)(p0[i], p1[i], p0[j], p1[j]) - arm.radius[i] - arm.radius[j]
        out = jnp.minimum(out, jnp.min(d))
    if len(arm.static_pairs):
        i, s = arm.static_pairs[:, 0], arm.static_pairs[:, 1]
        d = jax.vmap(segment_distance)(p0[i], p1[i], arm.static_p0[s], arm.static_p1[s]) - arm.radius[i] - arm.static_radius[s]
        out = jnp.minimum(out, jnp.min(d))
    return out

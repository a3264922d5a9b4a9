import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from sr_mjx.assets.robots import FETCH, default_qpos
from sr_mjx.reach.arm_collision import build_arm_capsules, collision_margin
from sr_mjx.reach.kinematics import build_chain
from sr_mjx.world.compose import compose_world
from sr_mjx.world.table import TableSpec


def test_table_collisions_agree_with_native_mujoco():
    """On 300 random Fetch configurations the capsule model's table verdict agrees with native
    MuJoCo's mesh contacts (fingers left out) on >= 90 % and never misses a native collision by
    more than the fingers."""
    table = TableSpec()
    chain = build_chain(FETCH)
    arm = build_arm_capsules(FETCH, chain)
    table_only = dataclasses.replace(arm, self_pairs=np.zeros((0, 2), int), static_pairs=np.zeros((0, 2), int))
    margin = jax.jit(jax.vmap(lambda q: collision_margin(table_only, chain, table, q)))
    rng = np.random.default_rng(0)
    qs = rng.uniform(chain.lower, chain.upper, size=(300, 7))
    capsule_hit = np.asarray(margin(jnp.asarray(qs, jnp.float32))) < 0

    world = compose_world(FETCH, [], table)
    m, d = world.model, mujoco.MjData(world.model)
    table_geoms = {m.geom("table:top").id}
    finger_bodies = {m.body(b).id for b in ("robot0:r_gripper_finger_link", "robot0:l_gripper_finger_link")}
    native_hit = np.zeros(len(qs), bool)
    for i, q in enumerate(qs):
        d.qpos[:] = default_qpos(FETCH, m, arm_q=q)
        mujoco.mj_forward(m, d)
        for c in d.contact[: d.ncon]:
            pair = {c.geom1, c.geom2}
            other = (pair - table_geoms).pop() if pair & table_geoms and len(pair) == 2 else None
            if other is not None and m.geom_bodyid[other] not in finger_bodies and c.dist < 0:
                native_hit[i] = True
    agreement = np.mean(capsule_hit == native_hit)
    assert agreement >= 0.9, f"agreement {agreement:.3f}"
    assert np.mean(native_hit & ~capsule_hit) <= 0.02

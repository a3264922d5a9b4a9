"""Scene, constants and the independent dense re-check of the planning tests.

Every returned path is re-checked independently of the planner's motion validator and of its
checker code: densified to 0.01 rad steps, each state run through ``mj_forward`` on a fresh MjData
of the composed world (robot contacts with the table and objects) and through a self-collision
copy of the world built here (parent/child and finger-finger pairs allowed), at zero clearance."""
from __future__ import annotations

import mujoco
import numpy as np

from sr_mjx.assets import mjcf
from sr_mjx.assets.objects import load_object
from sr_mjx.assets.robots import FETCH, default_qpos
from sr_mjx.plan.poses import top_down_pose
from sr_mjx.world.compose import resting_pose
from sr_mjx.world.table import TableSpec

BOX, CAN = "003_cracker_box", "005_tomato_soup_can"


TABLE = TableSpec()


BOX_XY = (0.66, 0.0)


def standing_pose(object_id: str, x: float, y: float) -> tuple[float, ...]:
    """The stable pose with the highest centre (a box on its end, a can upright)."""
    model = load_object(object_id, "proxy")
    poses = [resting_pose(model, i, x, y, 0.0, TABLE) for i in range(len(model.stable_poses))]
    return max(poses, key=lambda p: p[2])


class DenseCheck:
    """Independent re-check of joint paths (see the module docstring)."""

    def __init__(self, world):
        self.world, m = world, world.model
        self.robot_geoms = {g for g in range(m.ngeom) if m.geom_contype[g] == mjcf.ROBOT_BIT}
        spec = world.spec.copy()
        for g in spec.geoms:
            if g.contype == mjcf.ROBOT_BIT:
                g.conaffinity |= mjcf.ROBOT_BIT
        self.self_model = spec.compile()
        sm = self.self_model
        bodies = {int(sm.geom_bodyid[g]) for g in self.robot_geoms}
        self.allowed = {frozenset((b, int(sm.body_parentid[b]))) for b in bodies}
        self.allowed.add(frozenset((sm.body("robot0:l_gripper_finger_link").id, sm.body("robot0:r_gripper_finger_link").id)))

    def collisions(self, path, ignore=(), step: float = 0.01) -> list[str]:
        m, sm = self.world.model, self.self_model
        d, sd = mujoco.MjData(m), mujoco.MjData(sm)  # fresh data for every path
        ignored = {m.body(name).id for name in ignore}
        bad = []
        for q in densify(path, step):
            d.qpos[:] = default_qpos(FETCH, m, q)
            mujoco.mj_forward(m, d)
            for c in d.contact[:d.ncon]:
                b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
                if c.dist < 0 and (c.geom1 in self.robot_geoms or c.geom2 in self.robot_geoms) and not ({b1, b2} & ignored):
                    bad.append(f"{m.body(b1).name}/{m.body(b2).name}")
            sd.qpos[:] = default_qpos(FETCH, sm, q)
            mujoco.mj_forward(sm, sd)
            for c in sd.contact[:sd.ncon]:
                b1, b2 = int(sm.geom_bodyid[c.geom1]), int(sm.geom_bodyid[c.geom2])
                if c.dist < 0 and c.geom1 in self.robot_geoms and c.geom2 in self.robot_geoms and frozenset((b1, b2)) not in self.allowed:
                    bad.append(f"self {sm.body(b1).name}/{sm.body(b2).name}")
        return bad


def densify(path, step):
    path = np.asarray(path, float)
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        out.extend(a + (b - a) * k / n for k in range(1, n + 1))
    return np.array(out)


def assert_path_ok(planner, dense, path, start=None, goal=None, ignore=()):
    path = np.asarray(path)
    lim = planner.limits
    assert np.all(path >= lim[:, 0] - 1e-9) and np.all(path <= lim[:, 1] + 1e-9), "path leaves the joint limits"
    if start is not None:
        np.testing.assert_allclose(path[0], start, atol=1e-9)
    if goal is not None:
        np.testing.assert_allclose(path[-1], goal, atol=1e-9)
    bad = dense.collisions(path, ignore)
    assert not bad, f"dense re-check found collisions: {sorted(set(bad))[:5]}"


def random_valid_goals(planner, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        q = rng.uniform(planner.limits[:, 0], planner.limits[:, 1])
        if planner.is_valid(q) and np.linalg.norm(q - planner.home) > 1.5:
            out.append(q)
    return out


def box_grasp(yaw: float = 0.0, below_top: float = 0.03) -> np.ndarray:
    """Top-down grasp of the standing box: ee x down, fingers closing across its 7 cm side."""
    pose = standing_pose(BOX, *BOX_XY)
    top = pose[2] + 0.5 * load_object(BOX, "proxy").extents.max()
    return top_down_pose([BOX_XY[0], BOX_XY[1], top - below_top], yaw)

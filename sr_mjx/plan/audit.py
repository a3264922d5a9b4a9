"""An independent audit of a planned pick: every stage's joint path densified to ``STEP`` rad (L2),
each state run through ``mj_forward`` on a fresh copy of the composed ``native`` world (the
mesh robot, the objects' collision parts, table, floor and bin) at zero clearance, the carried
object moved with the hand and the released one taken away. It shares no code with the planner's
checker (``checker``, ``world.collision_policy``): it is what tests and ``scripts/recheck_plans.py``
hold the planner to.

Allowed contacts: a robot link with its parent or child, finger with finger; the hand
(``robot.hand_bodies``) with the target from the approach to the drop-off; the carried target with
what it rested on (table, touching objects) during the lift. Everything else that penetrates is
a violation, with its depth.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from ..assets import mjcf
from ..assets.robots import EE_SITE, default_qpos
from ..world.compose import World

STEP = 0.005  # rad between audited states
HAND_STAGES = ("approach", "close", "lift", "wrist", "dropoff")
CARRIED = ("lift", "wrist", "dropoff")
RELEASED = ("open", "retreat", "home")
AWAY = np.array([50.0, 50.0, -50.0])  # where a released object is put


@dataclass
class Audit:
    """States checked, the deepest unallowed penetration (m, 0 if none) and the violations:
    (stage, state index, body, body, depth m)."""

    states: int = 0
    worst: float = 0.0
    violations: list = field(default_factory=list)

    def add(self, other: "Audit") -> None:
        self.states += other.states
        self.worst = max(self.worst, other.worst)
        self.violations += other.violations


def densify(path: np.ndarray, step: float = STEP) -> np.ndarray:
    path = np.asarray(path, float)
    out = [path[:1]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.concatenate(out)


def audit_model(world: World) -> mujoco.MjModel:
    """The world with robot self-collision switched on (its own collision bits filter it out)."""
    spec = world.spec.copy()
    for g in spec.geoms:
        if g.contype == mjcf.ROBOT_BIT:
            g.conaffinity |= mjcf.ROBOT_BIT
    return spec.compile()


def audit_pick(world: World, pick, target: str, step: float = STEP, model: mujoco.MjModel | None = None) -> Audit:
    """Audit every stage of ``pick`` (a ``pick.PickResult``) of object ``target`` in ``world``
    (``model``: its ``audit_model``, when already built)."""
    m, robot = (model if model is not None else audit_model(world)), world.robot
    data = mujoco.MjData(m)
    rest = default_qpos(robot, m)
    arm = [int(m.jnt_qposadr[m.joint(j).id]) for j in robot.arm_joints]
    grip = [int(m.jnt_qposadr[m.joint(j).id]) for j in robot.gripper_joints]
    site = m.site(EE_SITE).id
    tb = m.body(target).id
    tadr = int(m.jnt_qposadr[m.body_jntadr[tb]])
    robot_bodies = {int(m.geom_bodyid[g]) for g in range(m.ngeom) if m.geom_contype[g] == mjcf.ROBOT_BIT}
    family = {frozenset((b, int(m.body_parentid[b]))) for b in robot_bodies}
    fingers = [m.body(b).id for b in robot.hand_bodies if "finger" in b]
    family.add(frozenset(fingers))
    hand = {m.body(b).id for b in robot.hand_bodies}
    resting = _resting(m, data, rest, tb)
    out = Audit()
    for stage, traj in pick.stages.items():
        gq = traj.gripper_q if traj.gripper_q is not None else robot.gripper_open_q
        for k, q in enumerate(densify(traj.q, step)):
            data.qpos[:] = rest
            data.qpos[arm] = q
            data.qpos[grip] = gq
            if stage in CARRIED and pick.ee_T_object is not None:
                mujoco.mj_kinematics(m, data)
                T = np.eye(4)
                T[:3, :3], T[:3, 3] = data.site_xmat[site].reshape(3, 3), data.site_xpos[site]
                T = T @ pick.ee_T_object
                data.qpos[tadr:tadr + 3] = T[:3, 3]
                quat = np.empty(4)
                mujoco.mju_mat2Quat(quat, T[:3, :3].ravel())
                data.qpos[tadr + 3:tadr + 7] = quat
            elif stage in RELEASED:
                data.qpos[tadr:tadr + 3] = AWAY
            mujoco.mj_forward(m, data)
            out.states += 1
            for c in data.contact[:data.ncon]:
                if c.dist >= 0:
                    continue
                b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
                pair = frozenset((b1, b2))
                involved = b1 in robot_bodies or b2 in robot_bodies or (tb in pair and stage in CARRIED)
                if not involved or pair in family:
                    continue
                if tb in pair and stage in HAND_STAGES and (pair - {tb}) <= hand:
                    continue
                if tb in pair and stage == "lift" and (pair - {tb}) <= resting:
                    continue
                out.worst = max(out.worst, -float(c.dist))
                out.violations.append((stage, k, m.body(b1).name, m.body(b2).name, -float(c.dist)))
    return out


def _resting(m: mujoco.MjModel, data, rest, target_body: int) -> set[int]:
    """Bodies the target touches (within 2 mm) as composed: what it may drag along at the lift."""
    data.qpos[:] = rest
    mujoco.mj_forward(m, data)
    out = set()
    for c in data.contact[:data.ncon]:
        b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
        if target_body in (b1, b2) and c.dist < 0.002:
            out.add(b2 if b1 == target_body else b1)
    return out

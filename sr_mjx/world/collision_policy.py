"""sr_mjx's one collision policy, used by the planner's checker (``plan.checker``) and the reach
map's verdicts (``reach.map``) alike:

- geometry: the robot's mesh collision geoms, the objects' convex collision parts, table, floor
  and drop-off bin, in a planning copy of a ``native`` world (``planning_model``);
- clearance: a contact closer than ``CLEARANCE`` (5 mm) is a collision;
- pairs: every robot link against every other, except parent/child bodies and the two fingers
  (``robot_pair_rules``), and every robot link against the table, floor, bin and objects;
  objects and static geometry are not checked against each other (objects rest on the table).

``ArmBatch`` checks many arm configurations of a world without objects at once on MuJoCo's C++
thread pool (``mujoco.batch``). Metres, radians."""
from __future__ import annotations

import mujoco
import numpy as np

from ..assets import mjcf
from ..assets.robots import RobotSpec, default_qpos
from ..common.errors import PlanningError
from .compose import World

CLEARANCE = 0.005  # m: contacts closer than this count as collisions while planning
# Robot body pairs never checked against each other, besides parent/child bodies.
ALWAYS_ALLOWED = {
    "fetch": (("robot0:r_gripper_finger_link", "robot0:l_gripper_finger_link"),),
    "panda": (("panda0_leftfinger", "panda0_rightfinger"),),
}


def robot_pair_rules(world: World) -> tuple[tuple[str, str], ...]:
    """Robot body pairs never checked against each other: parent/child bodies (also below a body
    welded to the world, which MuJoCo's own parent filter skips) and ``ALWAYS_ALLOWED`` (the two
    fingers). Every other pair of robot links is checked, everywhere: the home and stow postures
    are chosen clear of the robot itself (``tests/world/test_collision_policy.py``)."""
    m0, robot = world.model, world.robot
    robot_bodies = {int(m0.geom_bodyid[g]) for g in range(m0.ngeom) if m0.geom_contype[g] == mjcf.ROBOT_BIT}
    family = {tuple(sorted((m0.body(b).name, m0.body(int(m0.body_parentid[b])).name)))
              for b in robot_bodies if int(m0.body_parentid[b]) in robot_bodies}
    always = {tuple(sorted(p)) for p in ALWAYS_ALLOWED.get(robot.name, ())}
    return tuple(sorted(family | always))


def planning_model(world: World, clearance: float, exclude=()) -> mujoco.MjModel:
    """The planning copy of ``world``: robot geoms also collide with each other, objects and static
    geometry only with the robot, every collision geom has margin ``clearance / 2`` (MuJoCo adds
    the two margins of a pair, so contacts closer than ``clearance`` are reported); ``exclude``
    body pairs are never checked."""
    spec = world.spec.copy()
    for g in spec.geoms:
        if g.contype == mjcf.ROBOT_BIT:
            g.conaffinity = mjcf.ROBOT_BIT | mjcf.OBJECT_BIT | mjcf.STATIC_BIT
        elif g.contype in (mjcf.OBJECT_BIT, mjcf.STATIC_BIT):
            g.conaffinity = mjcf.ROBOT_BIT
        else:
            continue
        g.margin = 0.5 * clearance
        g.gap = 0.0
    for a, b in exclude:
        ex = spec.add_exclude()
        ex.bodyname1, ex.bodyname2 = a, b
    try:
        return spec.compile()
    except Exception as exc:  # pragma: no cover - the world compiled before
        raise PlanningError(f"MuJoCo could not compile the planning copy of the world: {exc}") from exc


def robot_contacts(model: mujoco.MjModel, robot: RobotSpec, arm_q, clearance: float) -> list[tuple[str, str, float]]:
    """Robot contacts closer than ``clearance`` (m) at arm configuration ``arm_q`` in a planning
    model: (body, body, distance m), self-contacts and contacts with static geometry."""
    data = mujoco.MjData(model)
    data.qpos[:] = default_qpos(robot, model, arm_q)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_collision(model, data)
    out = []
    for c in data.contact[:data.ncon]:
        if c.dist < clearance and mjcf.ROBOT_BIT in (model.geom_contype[c.geom1], model.geom_contype[c.geom2]):
            out.append((model.body(model.geom_bodyid[c.geom1]).name, model.body(model.geom_bodyid[c.geom2]).name, float(c.dist)))
    return out


class ArmBatch:
    """Validity (no contact closer than ``clearance``) of many arm configurations of ``world``'s
    robot in a planning copy of ``world`` (robot, table, bin; objects, if any, stay at their
    poses) on ``threads`` threads. Same verdicts as ``plan.checker.CollisionChecker.valid`` in a
    world without objects (where every reported contact is a collision)."""

    def __init__(self, world: World, clearance: float = CLEARANCE, threads: int = 0, batch: int = 4096):
        import mujoco.batch

        self.robot, self.batch = world.robot, int(batch)
        self.model = planning_model(world, clearance, robot_pair_rules(world))
        self._rest = default_qpos(self.robot, self.model)
        self._arm = [int(self.model.jnt_qposadr[self.model.joint(j).id]) for j in self.robot.arm_joints]
        self._b = mujoco.batch.Batch(self.model, self.batch, threads)
        self._ncon = self._b.bind("ncon")  # bound before the first call: outputs are copied only once bound

    def valid(self, qs) -> np.ndarray:
        """(K,) bool for arm configurations (K, n) rad."""
        qs = np.asarray(qs, float).reshape(-1, len(self._arm))
        out = np.zeros(len(qs), bool)
        for s in range(0, len(qs), self.batch):
            chunk = qs[s:s + self.batch]
            qpos = np.repeat(self._rest[None], self.batch, 0)
            qpos[:len(chunk)][:, self._arm] = chunk
            self._b.qpos = qpos
            self._b.forward(stage=mujoco.mjtStage.mjSTAGE_POS)
            out[s:s + len(chunk)] = np.asarray(self._ncon).reshape(-1)[:len(chunk)] == 0
        return out

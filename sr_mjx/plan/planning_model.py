"""The planning copy of a world and the robot's self-collision pair rules, shared by the planner's
collision checker. Metres."""
from __future__ import annotations

import mujoco

from ..assets import mjcf
from ..assets.robots import RobotSpec, default_qpos
from ..common.errors import PlanningError
from ..world.compose import World

CLEARANCE = 0.005  # m: contacts closer than this count as collisions while planning
# Robot body pairs that are never checked against each other, besides those touching at home.
ALWAYS_ALLOWED = {
    "fetch": (("robot0:r_gripper_finger_link", "robot0:l_gripper_finger_link"),),
    "panda": (("panda0_leftfinger", "panda0_rightfinger"),),
}


def robot_pair_rules(world: World, clearance: float) -> tuple[tuple[tuple[str, str], ...], tuple[tuple[str, str], ...]]:
    """(excluded, zero-margin) robot body pairs: parent/child bodies, ``ALWAYS_ALLOWED`` and pairs
    penetrating at home are excluded; pairs closer than ``clearance`` at home without penetrating
    are checked for penetration only."""
    m0, robot = world.model, world.robot
    robot_bodies = {int(m0.geom_bodyid[g]) for g in range(m0.ngeom) if m0.geom_contype[g] == mjcf.ROBOT_BIT}
    family = {tuple(sorted((m0.body(b).name, m0.body(int(m0.body_parentid[b])).name)))
              for b in robot_bodies if int(m0.body_parentid[b]) in robot_bodies}
    always = {tuple(sorted(p)) for p in ALWAYS_ALLOWED.get(robot.name, ())}
    penetrating, near = home_contacts(planning_model(world, clearance), robot, clearance)
    excluded = tuple(sorted(family | always | penetrating))
    return excluded, tuple(sorted(near - set(excluded)))


def planning_model(world: World, clearance: float, exclude=(), zero_margin=()) -> mujoco.MjModel:
    """The planning copy of ``world``: robot geoms also collide with each other, objects and static
    geometry only with the robot, every collision geom has margin ``clearance / 2``; ``exclude``
    body pairs are not checked, ``zero_margin`` pairs only for penetration."""
    spec = world.spec.copy()
    robot_geoms: dict[str, list[str]] = {}
    for i, g in enumerate(spec.geoms):
        if g.contype == mjcf.ROBOT_BIT:
            g.conaffinity = mjcf.ROBOT_BIT | mjcf.OBJECT_BIT | mjcf.STATIC_BIT
            g.name = g.name or f"sr_mjx:plan_geom{i}"
            robot_geoms.setdefault(g.parent.name, []).append(g.name)
        elif g.contype in (mjcf.OBJECT_BIT, mjcf.STATIC_BIT):
            g.conaffinity = mjcf.ROBOT_BIT
        else:
            continue
        g.margin = 0.5 * clearance  # MuJoCo adds the two geoms' margins of a pair
        g.gap = 0.0
    for a, b in list(exclude) + list(zero_margin):
        ex = spec.add_exclude()
        ex.bodyname1, ex.bodyname2 = a, b
    for a, b in zero_margin:
        for ga in robot_geoms.get(a, ()):
            for gb in robot_geoms.get(b, ()):
                pair = spec.add_pair()
                pair.geomname1, pair.geomname2 = ga, gb
                pair.margin = 0.0
    try:
        return spec.compile()
    except Exception as exc:  # pragma: no cover - the world compiled before
        raise PlanningError(f"MuJoCo could not compile the planning copy of the world: {exc}") from exc

def home_contacts(model: mujoco.MjModel, robot: RobotSpec, clearance: float) -> tuple[set, set]:
    """Robot body pairs (names) penetrating, and closer than ``clearance``, at home."""
    data = mujoco.MjData(model)
    data.qpos[:] = default_qpos(robot, model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_collision(model, data)
    penetrating, near = set(), set()
    for c in data.contact[:data.ncon]:
        if model.geom_contype[c.geom1] == mjcf.ROBOT_BIT and model.geom_contype[c.geom2] == mjcf.ROBOT_BIT and c.dist < clearance:
            pair = tuple(sorted((model.body(model.geom_bodyid[c.geom1]).name, model.body(model.geom_bodyid[c.geom2]).name)))
            (penetrating if c.dist < 0 else near).add(pair)
    return penetrating, near - penetrating

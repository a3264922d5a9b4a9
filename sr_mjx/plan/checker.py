"""Native MuJoCo collision checking of arm configurations for planning: a planning copy of a
``native`` world in which the robot also collides with itself, the allowed-contact rules, and per-stage
configuration (ignored objects, a carried object). Metres, radians.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import mujoco
import numpy as np

from ..assets import mjcf
from ..assets.robots import EE_SITE, default_qpos
from ..common.errors import PlanningError
from ..common.poses import pose_matrix, quat_wxyz_from_matrix
from ..world.collision_policy import CLEARANCE, planning_model, robot_pair_rules
from ..world.compose import World


@dataclass(frozen=True)
class Attachment:
    """An object carried by the hand: its pose relative to the ee site (4x4) and body pairs
    (by name) whose contacts are allowed while it is carried (besides object-hand)."""

    body: str
    ee_T_object: np.ndarray
    extra_allowed: tuple[tuple[str, str], ...] = ()


class CollisionChecker:
    """Validity of arm configurations in a planning copy of a ``native`` world, under sr_mjx's one
    collision policy (``world.collision_policy``: mesh robot, 5 mm clearance, every link pair but
    parent/child and the fingers; objects and static geometry not against each other).

    Per stage (``configure``): ``ignored`` objects are removed from checking (contype and
    conaffinity 0, for their geoms and their body; the target during the approach and grasp, and
    after release); an ``Attachment`` makes one object follow the ee site and collide with
    everything (geom and body affinities both raised: MuJoCo filters whole bodies by
    ``body_conaffinity`` first), its contacts with ``robot.hand_bodies`` and ``extra_allowed``
    pairs allowed. ``method="kinematics"`` checks with ``mj_kinematics`` + ``mj_collision``;
    ``"forward"`` is the naive baseline (``mj_forward`` per state).
    """

    def __init__(self, world: World, clearance: float = CLEARANCE, method: str = "kinematics"):
        if world.robot is None:
            raise PlanningError("planning needs a world with a robot")
        if world.variant != "native":
            raise PlanningError(f"plan in a 'native' world (mesh robot); got variant {world.variant!r}")
        if method not in ("kinematics", "forward"):
            raise PlanningError(f"checker method must be 'kinematics' or 'forward', got {method!r}")
        if not (np.isfinite(clearance) and clearance >= 0):
            raise PlanningError(f"clearance must be >= 0 m, got {clearance!r}")
        self.world, self.robot, self.clearance, self.method = world, world.robot, float(clearance), method
        self.excluded_pairs = robot_pair_rules(world)
        self.model = planning_model(world, self.clearance, self.excluded_pairs)
        m = self.model
        self.data = mujoco.MjData(m)
        self.data.qpos[:] = default_qpos(self.robot, m)
        self._qpos_rest = self.data.qpos.copy()
        adr = np.array([m.jnt_qposadr[m.joint(j).id] for j in self.robot.arm_joints])
        self._arm = slice(adr[0], adr[-1] + 1) if np.all(np.diff(adr) == 1) else adr
        self._site = m.site(EE_SITE).id
        self._index = tuple(range(len(self.robot.arm_joints)))
        self._contype0, self._conaff0 = m.geom_contype.copy(), m.geom_conaffinity.copy()
        self._body_contype0, self._body_conaff0 = m.body_contype.copy(), m.body_conaffinity.copy()
        self.object_geoms = {name: self._body_geoms(name) for name in world.object_bodies}
        self.n_checks = 0
        self._allowed: set[int] = set()
        self._attached = None
        self.ignored: tuple[str, ...] = ()
        self.attachment: Attachment | None = None
        self._fk = mujoco.MjData(m)

    # -- per-stage configuration -------------------------------------------------------------
    def configure(self, ignored: Iterable[str] = (), attachment: Attachment | None = None) -> None:
        """Set the objects removed from checking and the carried object (see class doc)."""
        m = self.model
        m.geom_contype[:] = self._contype0
        m.geom_conaffinity[:] = self._conaff0
        m.body_contype[:] = self._body_contype0
        m.body_conaffinity[:] = self._body_conaff0
        self.data.qpos[:] = self._qpos_rest
        self._allowed, self._attached = set(), None
        ignored = tuple(ignored)
        for name in ignored + ((attachment.body,) if attachment else ()):
            if name not in self.object_geoms:
                raise PlanningError(f"unknown object {name!r} in this world; objects: {', '.join(self.object_geoms) or 'none'}")
        for name in ignored:
            m.geom_contype[self.object_geoms[name]] = 0
            m.geom_conaffinity[self.object_geoms[name]] = 0
            m.body_contype[m.body(name).id] = m.body_conaffinity[m.body(name).id] = 0
        if attachment is not None:
            geoms = self.object_geoms[attachment.body]
            everything = mjcf.ROBOT_BIT | mjcf.OBJECT_BIT | mjcf.STATIC_BIT
            m.geom_conaffinity[geoms] = everything
            m.body_conaffinity[m.body(attachment.body).id] = everything
            pairs = [(attachment.body, h) for h in self.robot.hand_bodies] + list(attachment.extra_allowed)
            for a, b in pairs:
                for ga in self._body_geoms(a):
                    for gb in self._body_geoms(b):
                        self._allowed.add(self._key(ga, gb))
            T = np.asarray(attachment.ee_T_object, float)
            q_rel = quat_wxyz_from_matrix(T[:3, :3])
            adr = m.jnt_qposadr[m.body_jntadr[m.body(attachment.body).id]]
            self._attached = (adr, T[:3, 3].copy(), q_rel)
        self.ignored, self.attachment = ignored, attachment

    def _body_geoms(self, body: str) -> list[int]:
        """Collision geoms of a body (by name; "world" = table and floor)."""
        m = self.model
        b = m.body(body).id
        return [g for g in range(m.ngeom) if m.geom_bodyid[g] == b and (self._contype0[g] or self._conaff0[g])]

    def _key(self, a: int, b: int) -> int:
        return min(a, b) * self.model.ngeom + max(a, b)

    # -- checks ------------------------------------------------------------------------------
    def _collide(self, q) -> int:
        """Place the arm at ``q`` and run collision detection; returns the contact count."""
        m, d = self.model, self.data
        d.qpos[self._arm] = q
        step = mujoco.mj_kinematics if self.method == "kinematics" else mujoco.mj_forward
        if self._attached is not None:
            mujoco.mj_kinematics(m, d)
            adr, t_rel, q_rel = self._attached
            q_ee = np.empty(4)
            mujoco.mju_mat2Quat(q_ee, d.site_xmat[self._site])
            d.qpos[adr:adr + 3] = d.site_xpos[self._site] + d.site_xmat[self._site].reshape(3, 3) @ t_rel
            quat = np.empty(4)
            mujoco.mju_mulQuat(quat, q_ee, q_rel)
            d.qpos[adr + 3:adr + 7] = quat
        step(m, d)
        if self.method == "kinematics":
            mujoco.mj_collision(m, d)
        return d.ncon

    def valid(self, q) -> bool:
        """Whether arm configuration ``q`` (n,) rad is collision-free (no bounds check)."""
        self.n_checks += 1
        n = self._collide(q)
        if n == 0:
            return True
        c = self.data.contact
        hit = c.dist[:n] < self.clearance
        if not hit.any():
            return True
        if not self._allowed:
            return False
        g1, g2 = c.geom1[:n][hit], c.geom2[:n][hit]
        keys = np.minimum(g1, g2) * self.model.ngeom + np.maximum(g1, g2)
        return all(int(k) in self._allowed for k in keys)

    def valid_state(self, state) -> bool:
        """OMPL validity callback: ``state`` is a RealVector state of the arm joints."""
        return self.valid([state[i] for i in self._index])

    def contacts(self, q) -> list[tuple[str, str, float]]:
        """Disallowed contacts at ``q``: (body 1, body 2, distance m), for failure reasons."""
        n = self._collide(q)
        m, out = self.model, []
        for c in self.data.contact[:n]:
            if c.dist < self.clearance and self._key(c.geom1, c.geom2) not in self._allowed:
                out.append((m.body(m.geom_bodyid[c.geom1]).name, m.body(m.geom_bodyid[c.geom2]).name, float(c.dist)))
        return out

    def ee_pose(self, q) -> np.ndarray:
        """World pose (4x4) of the ee site at arm configuration ``q``."""
        d = self._fk
        d.qpos[:] = self._qpos_rest
        d.qpos[self._arm] = q
        mujoco.mj_kinematics(self.model, d)
        return pose_matrix(d.site_xpos[self._site], d.site_xmat[self._site].reshape(3, 3))

    def body_pose(self, name: str) -> np.ndarray:
        """World pose (4x4) of a body at the rest configuration (objects at their composed poses)."""
        d = self._fk
        d.qpos[:] = self._qpos_rest
        mujoco.mj_kinematics(self.model, d)
        b = self.model.body(name).id
        return pose_matrix(d.xpos[b], d.xmat[b].reshape(3, 3))


def resting_contacts(world: World, body: str) -> tuple[tuple[str, str], ...]:
    """Body pairs (``body``, other) in contact in the composed world, or closer than the planner's
    clearance (the table under it, touching objects; robot links excluded)."""
    m = world.model
    d = world.initial_data()
    b = m.body(body).id
    out = set()
    for c in d.contact[:d.ncon]:
        b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
        robot = m.geom_contype[c.geom1] == mjcf.ROBOT_BIT or m.geom_contype[c.geom2] == mjcf.ROBOT_BIT
        if b in (b1, b2) and c.dist < 0.002 and not robot:
            other = b2 if b1 == b else b1
            out.add((body, m.body(other).name))
    # Objects collide neither with each other nor with static geometry in the composed world
    # (collision policy), so what the target touches is found by distance: everything within the
    # planner's clearance at the start (the checker would call it a collision from the first
    # waypoint on; over-approximated model-free boxes can also overlap their neighbours).
    collide = lambda g: bool(m.geom_contype[g] or m.geom_conaffinity[g]) and m.geom_contype[g] != mjcf.ROBOT_BIT  # noqa: E731
    mine = [g for g in range(m.ngeom) if m.geom_bodyid[g] == b and collide(g)]
    fromto = np.zeros(6)
    for other in ["world", *world.object_bodies]:
        ob = m.body(other).id
        if ob == b:
            continue
        theirs = [g for g in range(m.ngeom) if m.geom_bodyid[g] == ob and collide(g) and m.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE]
        if any(mujoco.mj_geomDistance(m, d, g1, g2, CLEARANCE, fromto) < CLEARANCE for g1 in mine for g2 in theirs):
            out.add((body, other))
    return tuple(sorted(out))


def describe_contacts(contacts) -> str:
    if not contacts:
        return "no contact reported"
    pairs = sorted({f"{a} / {b}" for a, b, _ in contacts})
    return ", ".join(pairs[:3]) + (f" (+{len(pairs) - 3} more)" if len(pairs) > 3 else "")

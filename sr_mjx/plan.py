"""Motion planning with OMPL, using native MuJoCo as the collision checker.

Frames and units: world = robot base frame on the floor (x forward, z up); metres, radians,
seconds. End-effector poses are 4x4 homogeneous matrices of the ``sr_mjx:ee`` site (grasp
centre; x = approach direction, y = finger closing direction).

Layers (top to bottom):

- SceneReplica's pick sequence: ``plan_pick`` (standoff, approach, close, lift, drop-off, open,
  retreat), ``first_feasible_grasp`` (the screening test) and ``order_grasps``.
- ``WorldPlanner``: OMPL over the arm's joint space (RRTConnect by default or any planner of
  ``PLANNERS`` by name), joint or pose goals (several IK solutions as a ``GoalStates`` region),
  straight-line Cartesian moves, path simplification and time parameterisation.
- ``CollisionChecker``: a planning copy of a ``native`` world in which the robot also collides
  with itself; one check = ``mj_kinematics`` + ``mj_collision`` (``method="forward"`` is the
  naive ``mj_forward`` baseline used by the benchmark). The allowed-contact rules are listed in
  the class docstring.
- Pure JAX: ``ik_candidates`` and ``cartesian_ik`` (jit/vmap-able, no OMPL or MuJoCo state).
- ``plan_many``: many queries on worker processes (OMPL's Python callbacks hold the GIL), each
  worker building its world once from a picklable ``WorldDescription``.

Limits: the Fetch roll joints are planned within [-pi, pi] (not as continuous joints); PRM and
PRMstar get only the goal state nearest to the start (their second thread would otherwise call
the Python validity checker while ``solve`` holds the GIL, a deadlock in these bindings).
"""
from __future__ import annotations

import json
import math
import multiprocessing as mp
import os
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import lru_cache, partial
from pathlib import Path
from typing import Iterable, Sequence

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from . import mjcf
from .errors import SrMjxError
from .kinematics import IkResult, build_chain, solve_ik
from .robots import EE_SITE, RobotSpec, default_qpos, get_robot
from .world import PlacedObject, TableSpec, World, compose_world

try:  # OMPL is a dependency, but keep the import error readable
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou
except ImportError as exc:  # pragma: no cover
    raise ImportError("sr_mjx.plan needs OMPL's Python bindings: pip install ompl==2.0.1") from exc


class PlanningError(SrMjxError, ValueError):
    """A planning request that cannot be run as given (unknown planner or object, bad shapes)."""


# --------------------------------------------------------------------------------------------
# Defaults (all stated in SI units)
# --------------------------------------------------------------------------------------------

RESOLUTION = 0.02  # rad: L2 joint-space distance between states checked along a motion
CLEARANCE = 0.005  # m: contacts closer than this count as collisions while planning
MAX_VELOCITY = 1.0  # rad/s per joint (trajectory timing)
MAX_ACCELERATION = 2.0  # rad/s^2 per joint
TRAJECTORY_DT = 0.02  # s between trajectory samples
STANDOFF = 0.10  # m back from the grasp along its approach axis
CARTESIAN_STEP = 0.01  # m between IK waypoints of straight-line moves
MIN_FRACTION = 0.9  # a straight-line move is accepted when >= 90 % of its steps are feasible
MAX_JOINT_JUMP = 0.25  # rad: largest joint change allowed between two 1 cm waypoints
LIFT = 0.25  # m straight up after closing
RETREAT = 0.10  # m back along the approach axis after opening
MIN_GRASP_HEIGHT = 0.02  # m: grasps whose position is lower above the table top are dropped
GRIPPER_TIME = 1.0  # s held for closing / opening the gripper
IK_CHUNK = 4  # poses per batched IK call when screening several grasps

# Name -> OMPL geometric planner class (every one exposed by the installed bindings).
PLANNERS = {name: getattr(og, name) for name in (
    "RRTConnect", "RRT", "RRTstar", "InformedRRTstar", "SORRTstar", "PRM", "PRMstar", "KPIECE1",
    "BKPIECE1", "LBKPIECE1", "BITstar", "FMT", "BFMT", "AORRTC") if hasattr(og, name)}
# Planners that add goal states from a second thread: they get one goal state (see module doc).
SINGLE_GOAL_PLANNERS = frozenset({"PRM", "PRMstar"})

# Robot body pairs that are never checked against each other, besides those touching at home.
ALWAYS_ALLOWED = {
    "fetch": (("robot0:r_gripper_finger_link", "robot0:l_gripper_finger_link"),),
    "panda": (("panda0_leftfinger", "panda0_rightfinger"),),
}


def planner_class(name: str):
    """The OMPL geometric planner class called ``name`` (case-insensitive)."""
    for key, cls in PLANNERS.items():
        if key.lower() == str(name).lower():
            return key, cls
    raise PlanningError(f"unknown planner {name!r}; expected one of: {', '.join(PLANNERS)}")


# --------------------------------------------------------------------------------------------
# Pure JAX: IK candidates and straight-line IK (no OMPL, no MuJoCo state)
# --------------------------------------------------------------------------------------------

def ik_candidates(chain, target_pos, target_rot, seeds, iterations: int = 60) -> IkResult:
    """One damped-least-squares IK solution per seed (no best-of selection).

    ``target_pos`` (3,) m and ``target_rot`` (3, 3) are the end-effector site pose in the world
    frame; ``seeds`` (S, n) rad. Returns an ``IkResult`` whose fields have a leading S axis.
    """
    return jax.vmap(lambda s: solve_ik(chain, target_pos, target_rot, s[None], iterations=iterations))(seeds)


def cartesian_ik(chain, positions, target_rot, q_start, iterations: int = 20) -> IkResult:
    """IK along waypoints ``positions`` (W, 3) m at constant orientation ``target_rot`` (3, 3),
    each solve seeded from the previous solution (the first from ``q_start`` (n,) rad).
    Returns an ``IkResult`` with a leading W axis."""
    def step(q, p):
        r = solve_ik(chain, p, target_rot, q[None], iterations=iterations)
        return r.q, r

    _, out = jax.lax.scan(step, jnp.asarray(q_start, jnp.float32), positions)
    return out


@lru_cache(maxsize=8)
def _jit_ik(robot_name: str, iterations: int):
    """jit(vmap over goals) of ``ik_candidates``: (G, 3), (G, 3, 3), (G, S, n) -> (G, S, ...)."""
    from .cache import enable_jax_compilation_cache

    enable_jax_compilation_cache()
    chain = build_chain(get_robot(robot_name))
    return jax.jit(jax.vmap(partial(ik_candidates, chain, iterations=iterations)))


@lru_cache(maxsize=8)
def _jit_cartesian(robot_name: str, iterations: int):
    """jit(vmap over start configurations) of ``cartesian_ik``."""
    from .cache import enable_jax_compilation_cache

    enable_jax_compilation_cache()
    chain = build_chain(get_robot(robot_name))
    return jax.jit(jax.vmap(partial(cartesian_ik, chain, iterations=iterations), in_axes=(None, None, 0)))


# --------------------------------------------------------------------------------------------
# Poses, grasps, trajectories (numpy)
# --------------------------------------------------------------------------------------------

def pose_matrix(pos, rot=None) -> np.ndarray:
    """4x4 pose from a position (3,) m and a rotation (3, 3) (identity by default)."""
    T = np.eye(4)
    T[:3, 3] = pos
    if rot is not None:
        T[:3, :3] = rot
    return T


def top_down_pose(pos, yaw: float = 0.0) -> np.ndarray:
    """End-effector pose at ``pos`` pointing straight down (x = -z), closing direction at ``yaw``."""
    c, s = math.cos(yaw), math.sin(yaw)
    x, y = np.array([0.0, 0.0, -1.0]), np.array([c, s, 0.0])
    return pose_matrix(pos, np.stack([x, y, np.cross(x, y)], axis=1))


def standoff_pose(grasp: np.ndarray, distance: float = STANDOFF) -> np.ndarray:
    """The grasp pose moved ``distance`` m back along its approach axis (ee x)."""
    T = np.array(grasp, dtype=float)
    T[:3, 3] -= distance * T[:3, 0]
    return T


def order_grasps(grasps_world: np.ndarray, ee_pos, table_top: float, min_height: float = MIN_GRASP_HEIGHT) -> np.ndarray:
    """SceneReplica's grasp order: indices of the grasps whose position (the approach's end
    point) is at least ``min_height`` m above the table top, nearest to ``ee_pos`` first."""
    g = _as_grasps(grasps_world)
    keep = np.nonzero(g[:, 2, 3] >= table_top + min_height)[0]
    dist = np.linalg.norm(g[keep, :3, 3] - np.asarray(ee_pos, float), axis=1)
    return keep[np.argsort(dist, kind="stable")]


def _as_grasps(grasps_world) -> np.ndarray:
    g = np.asarray(grasps_world, dtype=float)
    if g.ndim == 2:
        g = g[None]
    if g.ndim != 3 or g.shape[1:] != (4, 4) or not np.all(np.isfinite(g)):
        raise PlanningError(f"grasps must be finite (N, 4, 4) world poses, got shape {g.shape}")
    return g


@dataclass
class Trajectory:
    """A time-parameterised joint trajectory: ``q[k]`` (rad) at ``times[k]`` (s, from 0).

    ``gripper_q`` is the finger joint target (m, per finger) held during the trajectory (the
    value reached at its end for the close/open stages)."""

    times: np.ndarray  # (T,)
    q: np.ndarray  # (T, n)
    joint_names: tuple[str, ...] = ()
    gripper_q: float | None = None

    @property
    def duration(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0

    def to_dict(self) -> dict:
        return {"format": "sr_mjx.trajectory", "format_version": 1, "units": {"times": "s", "q": "rad", "gripper_q": "m"},
                "joint_names": list(self.joint_names), "gripper_q": self.gripper_q,
                "times": np.round(self.times, 6).tolist(), "q": np.round(self.q, 6).tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "Trajectory":
        return cls(np.asarray(d["times"], float), np.asarray(d["q"], float).reshape(len(d["times"]), -1),
                   tuple(d.get("joint_names", ())), d.get("gripper_q"))

    def save(self, path: str | Path) -> Path:
        """Write the trajectory as JSON (see ``to_dict``)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict()))
        return path

    @classmethod
    def load(cls, path: str | Path) -> "Trajectory":
        return cls.from_dict(json.loads(Path(path).read_text()))


def _trapezoid(length: float, vmax: float, amax: float):
    """Duration (s) and s(t) of a rest-to-rest trapezoidal (or triangular) profile over ``length``."""
    if length <= vmax * vmax / amax:
        ta = math.sqrt(length / amax)
        vp = amax * ta
    else:
        ta, vp = vmax / amax, vmax
    T = 2 * ta + (length - amax * ta * ta) / vp

    def s(t):
        t = np.clip(t, 0.0, T)
        return np.where(t < ta, 0.5 * amax * t * t,
                        np.where(t <= T - ta, 0.5 * amax * ta * ta + vp * (t - ta), length - 0.5 * amax * (T - t) ** 2))

    return T, s


def time_parameterize(path, max_velocity: float = MAX_VELOCITY, max_acceleration: float = MAX_ACCELERATION,
                      dt: float = TRAJECTORY_DT, stop_at_waypoints: bool = True, joint_names=(), gripper_q=None) -> Trajectory:
    """Time a joint path (K, n) rad with per-joint velocity and acceleration limits.

    The path parameter s is the arc length in the joint max-norm, so |dq_j/dt| <= ds/dt on every
    joint. ``stop_at_waypoints``: each segment is its own rest-to-rest trapezoidal profile (the
    limits hold exactly on every joint; used for OMPL paths with corners). Otherwise the whole
    polyline gets one trapezoidal profile (velocity limit exact; the acceleration limit holds along
    the path, not through the small corners of a Cartesian waypoint path). Samples every ``dt`` s
    plus the end of every profile.
    """
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or len(path) == 0:
        raise PlanningError(f"path must be (K, n) joint values, got shape {path.shape}")
    runs = [path[k:k + 2] for k in range(len(path) - 1)] if stop_at_waypoints else [path]
    times, qs, t0 = [np.zeros(1)], [path[:1]], 0.0
    for run in runs:
        seg = np.abs(np.diff(run, axis=0)).max(axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        if arc[-1] < 1e-12:
            continue
        T, s = _trapezoid(arc[-1], max_velocity, max_acceleration)
        t = np.append(np.arange(dt, T, dt), T)
        q = np.stack([np.interp(s(t), arc, run[:, j]) for j in range(run.shape[1])], axis=1)
        times.append(t0 + t)
        qs.append(q)
        t0 += T
    return Trajectory(np.concatenate(times), np.concatenate(qs), tuple(joint_names), gripper_q)


def hold(q, duration: float, joint_names=(), gripper_q=None) -> Trajectory:
    """Stay at ``q`` for ``duration`` s (gripper close/open stages)."""
    q = np.asarray(q, float)
    return Trajectory(np.array([0.0, duration]), np.stack([q, q]), tuple(joint_names), gripper_q)


def interpolate_path(path, step: float) -> np.ndarray:
    """Joint path (K, n) resampled so consecutive states are at most ``step`` rad apart (L2)."""
    path = np.asarray(path, float)
    out = [path[:1]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, int(math.ceil(np.linalg.norm(b - a) / step)))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.concatenate(out)


# --------------------------------------------------------------------------------------------
# Picklable world descriptions
# --------------------------------------------------------------------------------------------

@dataclass
class WorldDescription:
    """A world by name, picklable for worker processes: robot name, ``TableSpec`` fields and
    ``(object_id, source, pose [x y z qx qy qz qw])`` per object. Same as the scene JSON form
    ``{"robot": ..., "table": {...}, "objects": [{"object_id", "source", "pose"}]}``."""

    robot: str
    table: dict = field(default_factory=dict)
    objects: list[tuple[str, str, tuple[float, ...]]] = field(default_factory=list)
    ycb_root: str | None = None  # for objects of source "ycb" (default: $SR_MJX_YCB_ROOT)

    def build(self) -> World:
        """Compose the ``native`` world (objects loaded through the geometry cache)."""
        from .objects import load_object

        try:
            table = TableSpec(**self.table)
        except TypeError as exc:
            raise PlanningError(f"table fields must be among {list(TableSpec().to_dict())}; got {sorted(self.table)}") from exc
        placed = [PlacedObject(load_object(oid, source, self.ycb_root), tuple(float(v) for v in pose)) for oid, source, pose in self.objects]
        return compose_world(get_robot(self.robot), placed, table, variant="native")

    def to_dict(self) -> dict:
        return {"robot": self.robot, "table": dict(self.table),
                "objects": [{"object_id": o, "source": s, "pose": list(map(float, p))} for o, s, p in self.objects]}

    @classmethod
    def from_dict(cls, d: dict) -> "WorldDescription":
        try:
            objects = [(o["object_id"], o.get("source", "auto"), tuple(float(v) for v in o["pose"])) for o in d.get("objects", [])]
            return cls(str(d["robot"]), dict(d.get("table", {})), objects)
        except (KeyError, TypeError, ValueError) as exc:
            raise PlanningError(f"scene must have 'robot' and objects with 'object_id' and 'pose'; {exc!r}") from exc

    @classmethod
    def load(cls, path: str | Path) -> "WorldDescription":
        try:
            return cls.from_dict(json.loads(Path(path).read_text()))
        except (OSError, json.JSONDecodeError) as exc:
            raise PlanningError(f"cannot read scene file {str(path)!r}: {exc}") from exc


# --------------------------------------------------------------------------------------------
# Native MuJoCo collision checking
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Attachment:
    """An object carried by the hand: its pose relative to the ee site (4x4) and body pairs
    (by name) whose contacts are allowed while it is carried (besides object-hand)."""

    body: str
    ee_T_object: np.ndarray
    extra_allowed: tuple[tuple[str, str], ...] = ()


class CollisionChecker:
    """Validity of arm configurations in a planning copy of a ``native`` world.

    The copy differs from the world in collision bits, margins, exclusions and explicit pairs
    only. A contact counts as a collision when it is closer than ``clearance`` m (every collision
    geom gets ``margin = clearance / 2``: MuJoCo adds the margins of a pair). Allowed-contact
    rules:

    1. Robot self-collision is on (robot geoms get the ROBOT bit in their conaffinity). Robot body
       pairs never checked (compiled as MuJoCo ``exclude`` pairs, listed in ``excluded_pairs``):
       parent/child bodies (also below a body welded to the world, which MuJoCo's own parent
       filter skips), ``ALWAYS_ALLOWED`` (the two fingers) and pairs whose convex hulls already
       penetrate at ``robot.home``. Bodies welded together (the fixed base parts) never collide
       in MuJoCo. Pairs closer than ``clearance`` at home without penetrating (listed in
       ``zero_margin_pairs``) are checked for penetration only (explicit pairs, margin 0).
    2. Objects and static geometry (table, floor) are not checked against each other (objects rest
       on the table): only contacts that involve the robot, or a carried object, count.
    3. Per stage (``configure``): ``ignored`` objects are removed from checking (contype and
       conaffinity 0; the target during the approach and grasp, and after release); an
       ``Attachment`` makes one object follow the ee site and collide with everything, its
       contacts with ``robot.hand_bodies`` and ``extra_allowed`` pairs allowed.

    ``method="kinematics"`` checks with ``mj_kinematics`` + ``mj_collision``; ``"forward"`` is
    the naive baseline (``mj_forward`` per state).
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
        m0 = world.model
        robot_bodies = {int(m0.geom_bodyid[g]) for g in range(m0.ngeom) if m0.geom_contype[g] == mjcf.ROBOT_BIT}
        family = {tuple(sorted((m0.body(b).name, m0.body(int(m0.body_parentid[b])).name)))
                  for b in robot_bodies if int(m0.body_parentid[b]) in robot_bodies}
        always = {tuple(sorted(p)) for p in ALWAYS_ALLOWED.get(self.robot.name, ())}
        penetrating, near = self._home_contacts(self._planning_model(world, (), ()))
        self.excluded_pairs: tuple[tuple[str, str], ...] = tuple(sorted(family | always | penetrating))
        self.zero_margin_pairs: tuple[tuple[str, str], ...] = tuple(sorted(near - set(self.excluded_pairs)))
        self.model = self._planning_model(world, self.excluded_pairs, self.zero_margin_pairs)
        m = self.model
        self.data = mujoco.MjData(m)
        self.data.qpos[:] = default_qpos(self.robot, m)
        self._qpos_rest = self.data.qpos.copy()
        adr = np.array([m.jnt_qposadr[m.joint(j).id] for j in self.robot.arm_joints])
        self._arm = slice(adr[0], adr[-1] + 1) if np.all(np.diff(adr) == 1) else adr
        self._site = m.site(EE_SITE).id
        self._index = tuple(range(len(self.robot.arm_joints)))
        self._contype0, self._conaff0 = m.geom_contype.copy(), m.geom_conaffinity.copy()
        self.object_geoms = {name: self._body_geoms(name) for name in world.object_bodies}
        self.n_checks = 0
        self._allowed: set[int] = set()
        self._attached = None
        self.ignored: tuple[str, ...] = ()
        self.attachment: Attachment | None = None
        self._fk = mujoco.MjData(m)

    # -- model construction ------------------------------------------------------------------
    def _planning_model(self, world: World, exclude, zero_margin) -> mujoco.MjModel:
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
            g.margin = 0.5 * self.clearance  # MuJoCo adds the two geoms' margins of a pair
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

    def _home_contacts(self, model) -> tuple[set, set]:
        """Robot body pairs (names) penetrating, and closer than ``clearance``, at home."""
        data = mujoco.MjData(model)
        data.qpos[:] = default_qpos(self.robot, model)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        penetrating, near = set(), set()
        for c in data.contact[:data.ncon]:
            if model.geom_contype[c.geom1] == mjcf.ROBOT_BIT and model.geom_contype[c.geom2] == mjcf.ROBOT_BIT and c.dist < self.clearance:
                pair = tuple(sorted((model.body(model.geom_bodyid[c.geom1]).name, model.body(model.geom_bodyid[c.geom2]).name)))
                (penetrating if c.dist < 0 else near).add(pair)
        return penetrating, near - penetrating

    # -- per-stage configuration -------------------------------------------------------------
    def configure(self, ignored: Iterable[str] = (), attachment: Attachment | None = None) -> None:
        """Set the objects removed from checking and the carried object (see class doc)."""
        m = self.model
        m.geom_contype[:] = self._contype0
        m.geom_conaffinity[:] = self._conaff0
        self.data.qpos[:] = self._qpos_rest
        self._allowed, self._attached = set(), None
        ignored = tuple(ignored)
        for name in ignored + ((attachment.body,) if attachment else ()):
            if name not in self.object_geoms:
                raise PlanningError(f"unknown object {name!r} in this world; objects: {', '.join(self.object_geoms) or 'none'}")
        for name in ignored:
            m.geom_contype[self.object_geoms[name]] = 0
            m.geom_conaffinity[self.object_geoms[name]] = 0
        if attachment is not None:
            geoms = self.object_geoms[attachment.body]
            m.geom_conaffinity[geoms] = mjcf.ROBOT_BIT | mjcf.OBJECT_BIT | mjcf.STATIC_BIT
            pairs = [(attachment.body, h) for h in self.robot.hand_bodies] + list(attachment.extra_allowed)
            for a, b in pairs:
                for ga in self._body_geoms(a):
                    for gb in self._body_geoms(b):
                        self._allowed.add(self._key(ga, gb))
            T = np.asarray(attachment.ee_T_object, float)
            q_rel = mjcf.quat_wxyz_from_matrix(T[:3, :3])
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
    """Body pairs (``body``, other) within 2 mm in the composed world (the table under it,
    touching objects; robot links excluded)."""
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
    return tuple(sorted(out))


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------

@dataclass
class PlanResult:
    """Outcome of one joint-space plan. ``path`` (K, n) rad: the (simplified) OMPL path from the
    start to ``goal``; ``reason`` says why when ``success`` is False (never an exception)."""

    success: bool
    reason: str = ""
    path: np.ndarray | None = None
    trajectory: Trajectory | None = None
    goal: np.ndarray | None = None
    planner: str = ""
    status: str = "not run"
    ik_time: float = 0.0  # s
    planning_time: float = 0.0  # s in OMPL solve
    simplify_time: float = 0.0  # s
    total_time: float = 0.0  # s, everything
    n_checks: int = 0
    n_goals: int = 0


@dataclass
class CartesianResult:
    """A straight-line end-effector move: the feasible prefix of its IK waypoints.

    ``fraction`` = feasible steps / steps (MoveIt's convention: the path stops at the first
    infeasible waypoint); ``success`` when ``fraction >= min_fraction``."""

    success: bool
    fraction: float
    path: np.ndarray  # (M, n) rad, starting at the start configuration
    reason: str = ""
    trajectory: Trajectory | None = None


# --------------------------------------------------------------------------------------------
# The planner
# --------------------------------------------------------------------------------------------

_OMPL_SEEDED = False
SIMPLIFY_MODES = ("shortcut", "full", "none")


def _simplify_mode(mode) -> str:
    mode = {True: "shortcut", False: "none", None: "none"}.get(mode, mode)
    if mode not in SIMPLIFY_MODES:
        raise PlanningError(f"simplify must be one of {SIMPLIFY_MODES}, got {mode!r}")
    return mode


class WorldPlanner:
    """OMPL planning for the arm of ``world.robot`` in ``world`` (a ``native`` world).

    State space: the arm joints within ``robot.joint_limits`` (Fetch's torso and head fixed at
    ``robot.fixed_joints``). Motions are checked by OMPL's discrete motion validator every
    ``resolution`` rad (L2 joint distance). ``time_limit`` s bounds each OMPL solve. Trajectories
    are timed with ``max_velocity`` rad/s and ``max_acceleration`` rad/s^2 per joint.
    ``simplify``: ``"shortcut"`` (default: OMPL's reduceVertices, partialShortcutPath and
    reduceVertices again, about 1 ms), ``"full"`` (``SimpleSetup.simplifySolution`` for
    ``simplify_time`` s, adding B-spline smoothing; about 10 ms more here) or ``"none"``.
    Pose goals use the JAX IK with ``ik_seeds`` seeds (home, the start, then random), keeping the
    distinct collision-free solutions as a goal region.
    """

    def __init__(self, world: World, planner: str = "RRTConnect", time_limit: float = 1.0,
                 resolution: float = RESOLUTION, clearance: float = CLEARANCE, simplify: str = "shortcut",
                 simplify_time: float = 0.05, max_velocity: float = MAX_VELOCITY,
                 max_acceleration: float = MAX_ACCELERATION, dt: float = TRAJECTORY_DT, ik_seeds: int = 8,
                 ik_iterations: int = 60, seed: int = 0, checker: str = "kinematics"):
        global _OMPL_SEEDED
        self.planner_name, _ = planner_class(planner)
        if not (time_limit > 0 and resolution > 0 and max_velocity > 0 and max_acceleration > 0 and ik_seeds >= 2):
            raise PlanningError("time_limit, resolution, max_velocity and max_acceleration must be > 0 and ik_seeds >= 2")
        self.world = world
        self.checker = CollisionChecker(world, clearance, checker)
        self.robot: RobotSpec = world.robot
        self.n = len(self.robot.arm_joints)
        self.limits = self.robot.joint_limits(world.model)
        self.home = np.asarray(self.robot.home, float)
        self.time_limit, self.resolution, self.simplify_time = float(time_limit), float(resolution), simplify_time
        self.simplify = _simplify_mode(simplify)
        self.max_velocity, self.max_acceleration, self.dt = max_velocity, max_acceleration, dt
        self.ik_seeds, self.ik_iterations = int(ik_seeds), int(ik_iterations)
        self.rng = np.random.default_rng(seed)
        ou.setLogLevel(ou.LOG_WARN)
        if not _OMPL_SEEDED:
            ou.RNG.setSeed(int(seed) + 1)
            _OMPL_SEEDED = True
        self.space = ob.RealVectorStateSpace(self.n)
        bounds = ob.RealVectorBounds(self.n)
        for i, (lo, hi) in enumerate(self.limits):
            bounds.setLow(i, float(lo))
            bounds.setHigh(i, float(hi))
        self.space.setBounds(bounds)
        self.si = ob.SpaceInformation(self.space)
        self.si.setStateValidityChecker(self.checker.valid_state)
        self.si.setStateValidityCheckingResolution(self.resolution / self.si.getMaximumExtent())
        self.si.setup()
        self._a, self._b = self.space.allocState(), self.space.allocState()

    @classmethod
    def from_description(cls, description: WorldDescription, **options) -> "WorldPlanner":
        return cls(description.build(), **options)

    # -- helpers -------------------------------------------------------------------------------
    def _set(self, state, q) -> None:
        for i in range(self.n):
            state[i] = float(q[i])

    def _get(self, state) -> np.ndarray:
        return np.array([state[i] for i in range(self.n)])

    def within_limits(self, q, tol: float = 1e-9) -> bool:
        q = np.asarray(q, float)
        return bool(np.all(q >= self.limits[:, 0] - tol) and np.all(q <= self.limits[:, 1] + tol))

    def is_valid(self, q) -> bool:
        """Within joint limits and collision-free in the current collision scene."""
        return self.within_limits(q) and self.checker.valid(np.asarray(q, float))

    def check_motion(self, qa, qb) -> bool:
        """OMPL's discrete motion validator on the straight joint-space segment qa -> qb."""
        self._set(self._a, qa)
        self._set(self._b, qb)
        return bool(self.si.checkMotion(self._a, self._b))

    def ee_pose(self, q) -> np.ndarray:
        return self.checker.ee_pose(q)

    def timed(self, path, stop_at_waypoints: bool = True, gripper_q=None) -> Trajectory:
        return time_parameterize(path, self.max_velocity, self.max_acceleration, self.dt, stop_at_waypoints,
                                 self.robot.arm_joints, self.robot.gripper_open_q if gripper_q is None else gripper_q)

    @contextmanager
    def scene(self, ignored: Iterable[str] = (), attachment: Attachment | None = None):
        """Collision scene for a block of calls (see ``CollisionChecker``); restored on exit."""
        before = (self.checker.ignored, self.checker.attachment)
        self.checker.configure(ignored, attachment)
        try:
            yield self
        finally:
            self.checker.configure(*before)

    def _seeds(self, start_q) -> np.ndarray:
        seeds = self.rng.uniform(self.limits[:, 0], self.limits[:, 1], size=(self.ik_seeds, self.n))
        seeds[0] = self.home
        if start_q is not None:
            seeds[1] = start_q
        return seeds.astype(np.float32)

    # -- IK ------------------------------------------------------------------------------------
    def ik(self, pose, start_q=None, distinct: float = 0.05) -> tuple[np.ndarray, int]:
        """Collision-free IK solutions (K, n) rad of an ee ``pose`` (4x4), nearest to ``start_q``
        first, at least ``distinct`` rad (L2) apart; also returns how many seeds converged."""
        return self.ik_batch(np.asarray(pose, float)[None], start_q, distinct)[0]

    def ik_batch(self, poses, start_q=None, distinct: float = 0.05) -> list[tuple[np.ndarray, int]]:
        """``ik`` for several poses (G, 4, 4) in one jit(vmap) call per ``IK_CHUNK`` poses."""
        T = np.asarray(poses, float)
        if T.ndim != 3 or T.shape[1:] != (4, 4) or not np.all(np.isfinite(T)):
            raise PlanningError(f"pose goals must be finite 4x4 matrices, got shape {T.shape}")
        G = len(T)
        size = 1 if G == 1 else IK_CHUNK * math.ceil(G / IK_CHUNK)
        T = np.concatenate([T, np.repeat(T[-1:], size - G, 0)])
        f = _jit_ik(self.robot.name, self.ik_iterations)
        seeds = np.stack([self._seeds(start_q) for _ in range(size)])
        ref = self.home if start_q is None else np.asarray(start_q, float)
        out = []
        for c in range(0, size, max(size, 1) if size == 1 else IK_CHUNK):
            sl = slice(c, c + (1 if size == 1 else IK_CHUNK))
            res = f(jnp.asarray(T[sl, :3, 3], jnp.float32), jnp.asarray(T[sl, :3, :3], jnp.float32), seeds[sl])
            oks, qss = np.asarray(res.converged), np.asarray(res.q, float)
            for ok, qs in zip(oks, qss):
                qs = np.clip(qs[ok], self.limits[:, 0], self.limits[:, 1])
                qs = qs[np.argsort(np.linalg.norm(qs - ref, axis=1), kind="stable")]
                keep = []
                for q in qs:
                    if all(np.linalg.norm(q - p) > distinct for p in keep) and self.checker.valid(q):
                        keep.append(q)
                out.append((np.array(keep).reshape(-1, self.n), int(ok.sum())))
        return out[:G]

    # -- joint-space planning ------------------------------------------------------------------
    def plan(self, goal, start_q=None, planner: str | None = None, time_limit: float | None = None,
             simplify: str | None = None) -> PlanResult:
        """Plan from ``start_q`` (default home) to ``goal``: a joint configuration (n,), several
        (K, n) (any one may be reached), or an ee pose (4, 4) (its IK solutions). Returns a
        ``PlanResult``; failures (invalid start, goal in collision or unreachable, no plan within
        the time limit) come back with a reason, not an exception."""
        t_start = time.perf_counter()
        name, cls = planner_class(planner or self.planner_name)
        limit = float(time_limit or self.time_limit)
        checks0 = self.checker.n_checks
        result = PlanResult(False, planner=name)

        def done(r: PlanResult) -> PlanResult:
            r.total_time = time.perf_counter() - t_start
            r.n_checks = self.checker.n_checks - checks0
            return r

        start = self.home.copy() if start_q is None else np.asarray(start_q, float).reshape(-1)
        if start.shape != (self.n,) or not np.all(np.isfinite(start)):
            raise PlanningError(f"start must be {self.n} finite joint values, got shape {start.shape}")
        if not self.within_limits(start):
            result.reason = f"start configuration is outside the joint limits: {np.round(start, 3).tolist()}"
            return done(result)
        if not self.checker.valid(start):
            result.reason = f"start configuration is in collision: {_describe(self.checker.contacts(start))}"
            return done(result)
        g = np.asarray(goal, float)
        if g.shape == (4, 4):
            t0 = time.perf_counter()
            goals, n_conv = self.ik(g, start)
            result.ik_time = time.perf_counter() - t0
            if len(goals) == 0:
                what = "no IK solution" if n_conv == 0 else f"{n_conv} IK solutions, all in collision"
                result.reason = f"goal pose unreachable: {what} (pose {np.round(g[:3, 3], 3).tolist()} m)"
                return done(result)
        else:
            goals = g.reshape(-1, self.n) if (g.ndim == 1 and g.size == self.n) or (g.ndim == 2 and g.shape[1] == self.n) else None
            if goals is None or not np.all(np.isfinite(goals)):
                raise PlanningError(f"goal must be (n,), (K, n) joint values or a 4x4 pose, got shape {g.shape}")
            inside = [q for q in goals if self.within_limits(q)]
            if not inside:
                result.reason = "goal configuration is outside the joint limits"
                return done(result)
            free = [q for q in inside if self.checker.valid(q)]
            if not free:
                result.reason = f"goal configuration is in collision: {_describe(self.checker.contacts(inside[0]))}"
                return done(result)
            goals = np.array(free)
        result.n_goals = len(goals)
        near = np.linalg.norm(goals - start, axis=1)
        if near.min() < 1e-9:
            result.success, result.status = True, "start is a goal"
            result.path = np.stack([start, goals[near.argmin()]])
            result.goal = result.path[-1].copy()
            result.trajectory = self.timed(result.path)
            return done(result)
        if name in SINGLE_GOAL_PLANNERS:
            goals = goals[[int(near.argmin())]]
        ss = og.SimpleSetup(self.si)
        self._set(self._a, start)
        ss.setStartState(self._a)
        region = ob.GoalStates(self.si)
        for q in goals:
            self._set(self._b, q)
            region.addState(self._b)
        ss.setGoal(region)
        ss.setPlanner(cls(self.si))
        t0 = time.perf_counter()
        status = ss.solve(limit)
        result.planning_time = time.perf_counter() - t0
        result.status = str(status.asString()) if hasattr(status, "asString") else str(status)
        if not ss.haveExactSolutionPath():
            result.reason = f"no plan found within {limit:.2f} s ({name}: {result.status})"
            return done(result)
        mode = self.simplify if simplify is None else _simplify_mode(simplify)
        t0 = time.perf_counter()
        if mode == "full":
            ss.simplifySolution(self.simplify_time)
        p = ss.getSolutionPath()
        if mode == "shortcut":
            ps = og.PathSimplifier(self.si)
            ps.reduceVertices(p)
            ps.partialShortcutPath(p)
            ps.reduceVertices(p)
        result.simplify_time = time.perf_counter() - t0
        path = np.array([self._get(p.getState(k)) for k in range(p.getStateCount())])
        k = int(np.argmin(np.linalg.norm(goals - path[-1], axis=1)))
        path[0], path[-1] = start, goals[k]  # exact (OMPL copies them; remove float noise)
        result.success, result.path, result.goal = True, path, goals[k].copy()
        result.trajectory = self.timed(path)
        return done(result)

    # -- straight-line Cartesian moves --------------------------------------------------------
    def straight_lines(self, starts, positions, rot, min_fraction: float = MIN_FRACTION,
                       max_jump: float = MAX_JOINT_JUMP) -> list[CartesianResult]:
        """Straight ee moves through waypoint ``positions`` (W, 3) m at orientation ``rot`` (3,3),
        one per start configuration in ``starts`` (S, n), IK seeded from the previous waypoint
        (one batched JAX call). A waypoint is feasible when its IK converged, it is collision-free,
        no joint moves more than ``max_jump`` rad and the motion to it passes the motion validator."""
        starts = np.asarray(starts, float).reshape(-1, self.n)
        positions = np.asarray(positions, float).reshape(-1, 3)
        S, W = len(starts), len(positions)
        pad = max(S, self.ik_seeds)
        batch = np.concatenate([starts, np.repeat(starts[:1], pad - S, 0)]).astype(np.float32)
        f = _jit_cartesian(self.robot.name, 20)
        res = f(jnp.asarray(positions, jnp.float32), jnp.asarray(rot, jnp.float32), batch)
        qs, ok = np.asarray(res.q, float)[:S], np.asarray(res.converged)[:S]
        out = []
        for s in range(S):
            path, reason = [starts[s]], ""
            for w in range(W):
                q = np.clip(qs[s, w], self.limits[:, 0], self.limits[:, 1])
                if not ok[s, w]:
                    reason = f"IK did not converge at waypoint {w + 1}/{W}"
                elif np.abs(q - path[-1]).max() > max_jump:
                    reason = f"joint jump of {np.abs(q - path[-1]).max():.2f} rad at waypoint {w + 1}/{W}"
                elif not self.checker.valid(q):
                    reason = f"waypoint {w + 1}/{W} in collision: {_describe(self.checker.contacts(q))}"
                elif not self.check_motion(path[-1], q):
                    reason = f"motion to waypoint {w + 1}/{W} in collision"
                if reason:
                    break
                path.append(q)
            frac = (len(path) - 1) / max(W, 1)
            success = frac >= min_fraction - 1e-9
            path = np.array(path)
            traj = self.timed(path, stop_at_waypoints=False) if success else None
            out.append(CartesianResult(success, frac, path, f"{frac:.0%} of the line feasible; {reason}" if reason else "", traj))
        return out

    def straight_line(self, start_q, direction, distance: float, step: float = CARTESIAN_STEP,
                      min_fraction: float = MIN_FRACTION) -> CartesianResult:
        """Move the ee ``distance`` m along world ``direction`` (3,) from its pose at ``start_q``,
        keeping its orientation, with IK waypoints every ``step`` m."""
        T0 = self.ee_pose(start_q)
        return self.straight_lines(start_q, line_waypoints(T0[:3, 3], direction, distance, step), T0[:3, :3], min_fraction)[0]


def line_waypoints(p0, direction, distance: float, step: float = CARTESIAN_STEP) -> np.ndarray:
    """Waypoints (W, 3) every ``step`` m (at most) from ``p0`` (excluded) to ``p0 + distance * u``."""
    u = np.asarray(direction, float)
    u = u / np.linalg.norm(u)
    n = max(1, int(math.ceil(distance / step - 1e-9)))
    return np.asarray(p0, float) + np.outer(np.arange(1, n + 1) / n * distance, u)


def _describe(contacts) -> str:
    if not contacts:
        return "no contact reported"
    pairs = sorted({f"{a} / {b}" for a, b, _ in contacts})
    return ", ".join(pairs[:3]) + (f" (+{len(pairs) - 3} more)" if len(pairs) > 3 else "")


# --------------------------------------------------------------------------------------------
# SceneReplica's grasp screening and pick sequence
# --------------------------------------------------------------------------------------------

@dataclass
class GraspChoice:
    """Result of ``first_feasible_grasp``: the chosen grasp (index into the input), its plan to
    the standoff pose and its straight approach, or the reason none was feasible."""

    success: bool
    reason: str = ""
    index: int | None = None
    grasp: np.ndarray | None = None
    plan: PlanResult | None = None
    approach: CartesianResult | None = None
    order: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    tried: int = 0
    failures: dict = field(default_factory=dict)  # grasp index -> reason
    furthest_stage: str = "standoff"  # "standoff" or "approach": where the best grasp failed
    seconds: float = 0.0


def _check_object(planner: WorldPlanner, name: str) -> None:
    if name not in planner.world.object_bodies:
        raise PlanningError(f"unknown object {name!r} in this world; objects: {', '.join(planner.world.object_bodies) or 'none'}")


def first_feasible_grasp(planner: WorldPlanner, object_name: str | None, grasps_world, start_q=None, standoff: float = STANDOFF,
                         max_grasps: int | None = None, step: float = CARTESIAN_STEP) -> GraspChoice:
    """SceneReplica's feasibility test for one object.

    Grasps (N, 4, 4) world ee poses are ordered by ``order_grasps`` (too-low grasps dropped,
    nearest to the ee at ``start_q`` first). For each: collision-free IK solutions of the
    standoff pose (``standoff`` m back along the approach axis, target object in collision), the
    straight approach from each to the grasp (target object ignored, >= 90 % feasible), then an
    OMPL plan from ``start_q`` to the standoff solutions that passed. The first grasp with a plan
    wins. Standoff IK runs batched over ``IK_CHUNK`` grasps at a time. ``object_name=None``: no
    target object (pure reachability screening)."""
    t_start = time.perf_counter()
    if object_name is not None:
        _check_object(planner, object_name)
    grasps = _as_grasps(grasps_world)
    start = planner.home if start_q is None else np.asarray(start_q, float)
    order = order_grasps(grasps, planner.ee_pose(start)[:3, 3], planner.world.table.top_z)
    if max_grasps is not None:
        order = order[:max_grasps]
    choice = GraspChoice(False, order=order)
    if len(order) == 0:
        choice.reason = f"no grasp of {len(grasps)} ends at least {MIN_GRASP_HEIGHT * 100:.0f} cm above the table top"
        return choice
    ignored = tuple(set(planner.checker.ignored) | ({object_name} if object_name else set()))
    solutions: dict[int, tuple[np.ndarray, int]] = {}
    for pos, i in enumerate(order.tolist()):
        choice.tried += 1
        G = grasps[i]
        S = standoff_pose(G, standoff)
        if i not in solutions:  # standoff IK for the next IK_CHUNK grasps in one batched call
            chunk = order[pos:pos + IK_CHUNK].tolist()
            solved = planner.ik_batch(np.stack([standoff_pose(grasps[j], standoff) for j in chunk]), start)
            solutions.update(zip(chunk, solved))
        cands, n_conv = solutions[i]
        if len(cands) == 0:
            choice.failures[i] = "standoff pose: " + ("no IK solution" if n_conv == 0 else "IK solutions in collision")
            continue
        with planner.scene(ignored, planner.checker.attachment):
            lines = planner.straight_lines(cands, line_waypoints(S[:3, 3], G[:3, 0], standoff, step), G[:3, :3])
        good = [k for k, ln in enumerate(lines) if ln.success]
        if not good:
            choice.failures[i] = f"approach: {max(lines, key=lambda ln: ln.fraction).reason}"
            continue
        plan = planner.plan(cands[good], start)
        if not plan.success:
            choice.failures[i] = f"standoff plan: {plan.reason}"
            continue
        k = good[int(np.argmin(np.linalg.norm(cands[good] - plan.goal, axis=1)))]
        choice.success, choice.index, choice.grasp, choice.plan, choice.approach = True, i, G, plan, lines[k]
        break
    reasons = list(choice.failures.values())
    if not choice.success and not any(r.startswith("standoff plan") for r in reasons) and any(r.startswith("approach") for r in reasons):
        choice.furthest_stage = "approach"
    if not choice.success:
        counts: dict[str, int] = {}
        for r in choice.failures.values():
            key = r.split(":")[0]
            counts[key] = counts.get(key, 0) + 1
        summary = ", ".join(f"{v} failed at {k}" for k, v in counts.items())
        first = next(iter(choice.failures.values()))
        choice.reason = f"none of {choice.tried} grasps is feasible ({summary}); nearest: {first}"
    choice.seconds = time.perf_counter() - t_start
    return choice


def default_dropoff(robot: RobotSpec, table: TableSpec) -> np.ndarray:
    """Drop-off ee pose on the robot's right (-y): pointing down with the fingers closing along y,
    0.30 m above the table top, 0.05 m in from its near edge and 0.15 m in from its right edge
    (Fetch reaches it and the 0.10 m retreat above it)."""
    x = table.centre_x - table.size_x / 2 + 0.05
    y = table.centre_y - table.size_y / 2 + 0.15
    return top_down_pose([x, y, table.top_z + 0.30], np.pi / 2)


STAGES = ("standoff", "approach", "close", "lift", "dropoff", "open", "retreat")


@dataclass
class PickResult:
    """SceneReplica's pick sequence. ``stages`` maps stage name -> ``Trajectory`` in execution
    order (only the stages planned); ``failed_stage`` is one of ``STAGES`` when ``success`` is
    False, with ``reason``."""

    success: bool
    reason: str = ""
    failed_stage: str | None = None
    stages: dict = field(default_factory=dict)
    object_name: str = ""
    grasp_index: int | None = None
    grasp: np.ndarray | None = None
    lift_height: float = 0.0  # m, ee z gain over the lift stage
    seconds: dict = field(default_factory=dict)  # s per stage

    def to_dict(self, robot: RobotSpec | None = None) -> dict:
        return {"format": "sr_mjx.pick_plan", "format_version": 1, "robot": robot.name if robot else None,
                "object": self.object_name, "success": self.success, "reason": self.reason, "failed_stage": self.failed_stage,
                "grasp_index": self.grasp_index, "grasp_world": None if self.grasp is None else np.round(self.grasp, 6).tolist(),
                "lift_height_m": round(self.lift_height, 4), "seconds": {k: round(v, 4) for k, v in self.seconds.items()},
                "stages": [{"name": k, **v.to_dict()} for k, v in self.stages.items()]}

    def save(self, path: str | Path, robot: RobotSpec | None = None) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(robot)))
        return path


def plan_pick(planner: WorldPlanner, object_name: str, grasps_world, start_q=None, dropoff=None,
              standoff: float = STANDOFF, lift: float = LIFT, retreat: float = RETREAT) -> PickResult:
    """Plan SceneReplica's pick sequence for ``object_name`` as one call.

    Stages: ``standoff`` (OMPL to ``standoff`` m behind the first feasible grasp, see
    ``first_feasible_grasp``; target in collision), ``approach`` (straight line to the grasp;
    target ignored), ``close``, ``lift`` (``lift`` m straight up; the target carried, its resting
    contacts allowed), ``dropoff`` (OMPL to ``dropoff``: a 4x4 ee pose, an (n,) configuration, or
    ``default_dropoff``; the target carried), ``open``, ``retreat`` (``retreat`` m back along the
    approach axis; the target released and ignored)."""
    _check_object(planner, object_name)
    out = PickResult(False, object_name=object_name)
    robot = planner.robot
    t = time.perf_counter()
    choice = first_feasible_grasp(planner, object_name, grasps_world, start_q, standoff)
    out.seconds["standoff+approach"] = time.perf_counter() - t
    if not choice.success:
        out.failed_stage, out.reason = choice.furthest_stage, choice.reason
        return out
    out.grasp_index, out.grasp = choice.index, choice.grasp
    out.stages["standoff"] = choice.plan.trajectory
    out.stages["approach"] = choice.approach.trajectory
    q_grasp = choice.approach.path[-1]
    out.stages["close"] = hold(q_grasp, GRIPPER_TIME, robot.arm_joints, robot.gripper_closed_q)
    ee_T_obj = np.linalg.inv(planner.ee_pose(q_grasp)) @ planner.checker.body_pose(object_name)
    carry = Attachment(object_name, ee_T_obj)
    up = _timed_stage(out, "lift", planner.scene(attachment=Attachment(object_name, ee_T_obj, resting_contacts(planner.world, object_name))),
                      lambda: planner.straight_line(q_grasp, [0.0, 0.0, 1.0], lift), robot.gripper_closed_q)
    if up is None:
        return out
    q_lift = up.path[-1]
    out.lift_height = float(planner.ee_pose(q_lift)[2, 3] - planner.ee_pose(q_grasp)[2, 3])
    goal = default_dropoff(robot, planner.world.table) if dropoff is None else np.asarray(dropoff, float)
    drop = _timed_stage(out, "dropoff", planner.scene(attachment=carry), lambda: planner.plan(goal, q_lift), robot.gripper_closed_q)
    if drop is None:
        return out
    q_drop = drop.path[-1]
    out.stages["open"] = hold(q_drop, GRIPPER_TIME, robot.arm_joints, robot.gripper_open_q)
    back = _timed_stage(out, "retreat", planner.scene(ignored=(object_name,)),
                        lambda: planner.straight_line(q_drop, -planner.ee_pose(q_drop)[:3, 0], retreat))
    if back is None:
        return out
    out.success = True
    return out


def _timed_stage(out: "PickResult", name: str, scene, motion, gripper_q: float | None = None):
    """Run ``motion()`` inside the planner ``scene`` context, record its time in ``out.seconds``;
    on success store its trajectory (holding ``gripper_q`` if given) and return the result, on
    failure set ``out.failed_stage``/``out.reason`` and return None."""
    t = time.perf_counter()
    with scene:
        res = motion()
    out.seconds[name] = time.perf_counter() - t
    if not res.success:
        out.failed_stage, out.reason = name, f"{name}: {res.reason}"
        return None
    out.stages[name] = res.trajectory
    if gripper_q is not None:
        out.stages[name].gripper_q = gripper_q
    return res


def top_down_grasps(planner: WorldPlanner, object_name: str, n_yaw: int = 12, depth: float = 0.03,
                    width_margin: float = 0.01) -> np.ndarray:
    """Simple top-down grasp candidates (N, 4, 4) for an object (until a grasp module exists):
    above the centre of its collision geometry's bounding box, ``depth`` m below its top (at most
    half its height), closing directions at ``n_yaw`` yaws over [0, pi) whose width across the
    object fits the gripper (``gripper_max_opening - width_margin``)."""
    _check_object(planner, object_name)
    pts = planner.world.body_points(object_name)
    lo, hi = pts.min(0), pts.max(0)
    centre = 0.5 * (lo + hi)
    z = hi[2] - min(depth, 0.5 * (hi[2] - lo[2]))
    out = []
    for k in range(n_yaw):
        yaw = k * np.pi / n_yaw
        u = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        width = np.ptp(pts @ u)
        if width <= planner.robot.gripper_max_opening - width_margin:
            out.append(top_down_pose([centre[0], centre[1], z], yaw))
    return np.array(out).reshape(-1, 4, 4)


def plan_scene_object(scene_path: str | Path, object_id: str, out_path: str | Path, robot: str | None = None,
                      **planner_options) -> dict:
    """``sr-mjx plan``: load a scene JSON (``WorldDescription`` form), plan the pick of
    ``object_id`` with ``top_down_grasps`` and ``plan_pick``, write the pick plan (every stage's
    trajectory) as JSON to ``out_path`` and return a summary dict. ``robot``, when given, must
    match the scene's robot; ``planner_options`` go to ``WorldPlanner``. A pick that cannot be
    planned is written and returned with ``success: false`` and its reason, not raised."""
    desc = WorldDescription.load(scene_path)
    if robot is not None and get_robot(robot).name != get_robot(desc.robot).name:
        raise PlanningError(f"scene {str(scene_path)!r} is for robot {desc.robot!r}, not {robot!r}")
    t0 = time.perf_counter()
    planner = WorldPlanner.from_description(desc, **planner_options)
    if object_id not in planner.world.object_bodies:
        raise PlanningError(f"object {object_id!r} is not in scene {str(scene_path)!r}; objects: {', '.join(planner.world.object_bodies) or 'none'}")
    grasps = top_down_grasps(planner, object_id)
    result = plan_pick(planner, object_id, grasps)
    path = result.save(out_path, planner.robot)
    return {"scene": str(scene_path), "object": object_id, "robot": planner.robot.name, "success": result.success,
            "failed_stage": result.failed_stage, "reason": result.reason, "grasps": len(grasps), "grasp_index": result.grasp_index,
            "stages": list(result.stages), "duration_s": round(sum(t.duration for t in result.stages.values()), 3),
            "lift_height_m": round(result.lift_height, 4), "planning_s": round(time.perf_counter() - t0, 3), "out": str(path)}


# --------------------------------------------------------------------------------------------
# Many queries, in parallel processes
# --------------------------------------------------------------------------------------------

@dataclass
class PlanQuery:
    """One query for ``plan_many``. ``kind``: ``"joint"`` (target (n,) rad), ``"pose"`` (target
    4x4 ee pose) or ``"grasp"`` (target (N, 4, 4) grasps of ``object_name``, None for no target
    object: the standoff feasibility test ``first_feasible_grasp``). ``start`` defaults to home."""

    kind: str
    target: np.ndarray
    start: np.ndarray | None = None
    object_name: str | None = None


@dataclass
class QueryOutcome:
    """Picklable summary of one query's result (``path`` (K, n) rad, None when it failed)."""

    success: bool
    reason: str
    seconds: float
    path: np.ndarray | None = None
    grasp_index: int | None = None
    n_checks: int = 0
    planning_time: float = 0.0


def run_query(planner: WorldPlanner, query: PlanQuery) -> QueryOutcome:
    """Answer one ``PlanQuery`` with ``planner`` (serial building block of ``plan_many``)."""
    t0 = time.perf_counter()
    c0 = planner.checker.n_checks
    if query.kind in ("joint", "pose"):
        r = planner.plan(query.target, query.start)
        return QueryOutcome(r.success, r.reason, time.perf_counter() - t0, r.path, None, planner.checker.n_checks - c0, r.planning_time)
    if query.kind == "grasp":
        c = first_feasible_grasp(planner, query.object_name, query.target, query.start)
        return QueryOutcome(c.success, c.reason, time.perf_counter() - t0, c.plan.path if c.success else None, c.index,
                            planner.checker.n_checks - c0, c.plan.planning_time if c.plan else 0.0)
    raise PlanningError(f"query kind must be 'joint', 'pose' or 'grasp', got {query.kind!r}")


_WORKER: WorldPlanner | None = None


def _worker_init(description: WorldDescription, options: dict) -> None:
    global _WORKER, _OMPL_SEEDED
    # One XLA thread per worker: the workers already use every core.
    os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")
    identity = mp.current_process()._identity
    ou.RNG.setSeed(int(options.get("seed", 0)) + 1 + (identity[0] if identity else 0))
    _OMPL_SEEDED = True
    _WORKER = WorldPlanner.from_description(description, **options)


def _worker_run(query: PlanQuery) -> QueryOutcome:
    return run_query(_WORKER, query)


def plan_many(description: WorldDescription, queries: Sequence[PlanQuery], workers: int | None = None,
              planner_options: dict | None = None, start_method: str = "spawn") -> list[QueryOutcome]:
    """Answer ``queries`` in order on ``workers`` processes (default: one per core); each worker
    builds the world and planner once. ``workers=1`` runs serially in this process. Processes,
    not threads: OMPL's Python callbacks hold the GIL. ``start_method``: "spawn" or "forkserver"."""
    options = dict(planner_options or {})
    queries = list(queries)
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    workers = max(1, min(workers, len(queries)))
    if workers == 1:
        planner = WorldPlanner.from_description(description, **options)
        return [run_query(planner, q) for q in queries]
    if start_method not in ("spawn", "forkserver"):
        raise PlanningError(f"start_method must be 'spawn' or 'forkserver' (JAX and OMPL are not fork-safe), got {start_method!r}")
    ctx = mp.get_context(start_method)
    with ctx.Pool(workers, initializer=_worker_init, initargs=(description, options)) as pool:
        return pool.map(_worker_run, queries, chunksize=1)

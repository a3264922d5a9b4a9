"""Compose table + robot + objects into one MuJoCo model (MjSpec), natively or MJX-ready.

Frames: world = robot base frame on the floor (x forward, z up). Object poses are given as
``[x, y, z, qx, qy, qz, qw]`` (SceneReplica's file order; converted to MuJoCo's w-first order
here) of the object's centred frame (see ``objects``).

Variants:
- ``native``: robot links with their mesh collision, visual meshes, for planning and rendering.
- ``mjx``: MJX-ready. Robot links are capsules fitted to their meshes (fingers keep their
  primitive pads), no visual geometry at all (so ``mjx.put_model`` has only small convex meshes to
  prepare), objects are their vertex-bounded convex parts, the table is a box and the floor a
  plane. No cylinders anywhere (MJX has no cylinder-box collision). Robot self-contacts are
  filtered by the collision bits (``mjcf``); MJX then keeps every candidate contact (no
  ``max_contact_points`` cap unless ``contact_cap`` is given), so no real contact is dropped.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import mujoco
import numpy as np

from ..assets import mjcf
from ..assets.capsules import hand_boxes, link_capsules
from ..assets.objects import ObjectModel
from ..assets.robots import RobotSpec
from ..assets.textures import object_texture
from ..common.errors import WorldError
from ..common.poses import quat_wxyz_from_matrix
from .appearance import FLOOR_RGBA, apply_neutral_look
from .table import TableSpec, add_table

VARIANTS = ("native", "mjx")
MJX_HANDS = ("capsules", "boxes")  # the MJX robot's hand: fitted capsules (reach, settle) or bounding boxes (execution twin)


@dataclass(frozen=True)
class PlacedObject:
    """An object and its pose ``[x, y, z, qx, qy, qz, qw]`` in the world frame."""

    model: ObjectModel
    pose: tuple[float, ...]

    def __post_init__(self):
        pose = np.asarray(self.pose, dtype=np.float64)
        if pose.shape != (7,) or not np.all(np.isfinite(pose)):
            raise WorldError(f"pose of {self.model.object_id} must be 7 finite numbers [x y z qx qy qz qw], got {self.pose!r}")
        if abs(np.linalg.norm(pose[3:]) - 1.0) > 1e-3:
            raise WorldError(f"quaternion of {self.model.object_id} is not unit length: {pose[3:].tolist()}")

    @property
    def quat_wxyz(self) -> np.ndarray:
        q = np.asarray(self.pose[3:], dtype=np.float64)
        return np.array([q[3], q[0], q[1], q[2]]) / np.linalg.norm(q)


@dataclass
class World:
    """A composed world: its spec, compiled model and the names needed to read it."""

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    variant: str
    robot: RobotSpec | None
    table: TableSpec
    object_bodies: list[str] = field(default_factory=list)
    object_sources: list[str] = field(default_factory=list)

    def object_qpos_slices(self) -> list[slice]:
        """qpos slices (7 each: x y z w qx qy qz) of the objects' free joints."""
        out = []
        for name in self.object_bodies:
            adr = self.model.jnt_qposadr[self.model.joint(f"{name}:free").id]
            out.append(slice(adr, adr + 7))
        return out

    def body_points(self, body: str) -> np.ndarray:
        """World-frame vertices (N, 3) of a body's collision meshes at the composed poses."""
        data = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, data)
        b = self.model.body(body).id
        pts = []
        for g in np.flatnonzero(self.model.geom_bodyid == b):
            if self.model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and (self.model.geom_contype[g] or self.model.geom_conaffinity[g]):
                mid = self.model.geom_dataid[g]
                v = self.model.mesh_vert[self.model.mesh_vertadr[mid] : self.model.mesh_vertadr[mid] + self.model.mesh_vertnum[mid]]
                pts.append(v @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g])
        return np.concatenate(pts) if pts else data.xpos[b][None].copy()

    def initial_data(self) -> mujoco.MjData:
        """MjData at the composed poses, robot at home, actuators holding it there."""
        from ..assets.robots import default_ctrl, default_qpos

        data = mujoco.MjData(self.model)
        if self.robot is not None:
            data.qpos[:] = default_qpos(self.robot, self.model)
            data.ctrl[:] = default_ctrl(self.robot, self.model)
        mujoco.mj_forward(self.model, data)
        return data


def add_floor(spec: mujoco.MjSpec) -> None:
    floor = spec.worldbody.add_geom()
    floor.name = "floor"
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = np.array([3.0, 3.0, 0.1])
    floor.rgba = np.array(FLOOR_RGBA)
    mjcf.set_static_collision(floor)


def add_dropoff_bin(spec: mujoco.MjSpec, bin) -> None:
    """The robot's drop-off bin (``robots.DropoffBin``): a floor plate and four 1 cm walls, static."""
    t = 0.01
    hx, hy, h = bin.size_x / 2, bin.size_y / 2, bin.wall_height
    boxes = [((0, 0, t / 2), (hx, hy, t / 2))]
    boxes += [((sx * (hx - t / 2), 0, h / 2), (t / 2, hy, h / 2)) for sx in (-1, 1)]
    boxes += [((0, sy * (hy - t / 2), h / 2), (hx, t / 2, h / 2)) for sy in (-1, 1)]
    for k, (pos, half) in enumerate(boxes):
        g = spec.worldbody.add_geom()
        g.name = f"dropoff:{k}"
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.pos = np.array([bin.centre_x + pos[0], bin.centre_y + pos[1], pos[2]])
        g.size = np.array(half)
        g.rgba = np.array([0.25, 0.35, 0.55, 1.0])
        mjcf.set_static_collision(g)


def _massless_geom(spec: mujoco.MjSpec, body: str, kind: str):
    """A new geom ``<body>:<kind>`` on ``body`` that adds no mass (the link keeps its inertia)."""
    g = spec.body(body).add_geom()
    g.name = f"{body}:{kind}"
    g.mass = 0.0
    g.density = 0.0
    return g


def _freeze_mesh_inertia(spec: mujoco.MjSpec) -> None:
    """Give every body whose mass MuJoCo infers from its geoms (no ``<inertial>``: the gym Panda's
    links, whose mass and inertia come from their meshes) the explicit mass, centre of mass and
    principal inertia the compiled model has, so deleting its meshes leaves its dynamics as they
    were (a moving massless body does not compile). Bodies with an explicit inertial (every
    moving Fetch link) and massless ones are left alone."""
    model = spec.compile()
    for body in spec.bodies:
        if body.explicitinertial or not body.name:
            continue
        i = model.body(body.name).id
        if model.body_mass[i] <= 0.0:
            continue
        body.explicitinertial = True
        body.mass = float(model.body_mass[i])
        body.ipos = model.body_ipos[i].copy()
        body.iquat = model.body_iquat[i].copy()
        body.inertia = model.body_inertia[i].copy()


def _capsulise_robot(spec: mujoco.MjSpec, robot: RobotSpec, hand: str = "capsules") -> None:
    """Replace every mesh geom of the robot by the capsule fitted to its body's meshes; with
    ``hand="boxes"`` the hand bodies' meshes by their oriented bounding boxes instead."""
    if hand not in MJX_HANDS:
        raise WorldError(f"mjx_hand must be one of {MJX_HANDS}, got {hand!r}")
    _freeze_mesh_inertia(spec)
    for g in list(spec.geoms):
        if g.type == mujoco.mjtGeom.mjGEOM_MESH:
            spec.delete(g)
    for mesh in list(spec.meshes):
        spec.delete(mesh)
    boxed: list[str] = []  # the body of each box added, in order
    if hand == "boxes":
        for box in hand_boxes(robot.name):  # one per mesh: "<body>:box", then "<body>:box1", ...
            n = boxed.count(box.body)
            g = _massless_geom(spec, box.body, f"box{n}" if n else "box")
            g.type = mujoco.mjtGeom.mjGEOM_BOX
            g.pos, g.quat, g.size = box.pos, box.quat_wxyz, box.half_size
            mjcf.set_robot_collision(g)
            boxed.append(box.body)
    for cap in link_capsules(robot.name):
        if cap.body in boxed:
            continue
        g = _massless_geom(spec, cap.body, "capsule")
        if np.linalg.norm(cap.p1 - cap.p0) < 1e-4:
            g.type = mujoco.mjtGeom.mjGEOM_SPHERE
            g.pos = 0.5 * (cap.p0 + cap.p1)
        else:
            g.type = mujoco.mjtGeom.mjGEOM_CAPSULE
            g.fromto = np.concatenate([cap.p0, cap.p1])
        g.size = np.array([cap.radius, 0.0, 0.0])
        if cap.body in robot.hand_bodies:
            mjcf.set_robot_collision(g)
        else:
            mjcf.set_arm_collision(g)


def _drop_visuals(spec: mujoco.MjSpec) -> None:
    """Delete visual-only geoms and zero every margin/gap (MJX has none on mesh pairs)."""
    for g in list(spec.geoms):
        if g.contype == 0 and g.conaffinity == 0:
            spec.delete(g)
        else:
            g.margin = 0.0
            g.gap = 0.0


def compose_world(
    robot: RobotSpec | None,
    objects: Sequence[PlacedObject] = (),
    table: TableSpec = TableSpec(),
    variant: str = "native",
    timestep: float = 0.002,
    contact_cap: int | None = None,
    mjx_object_geometry: str = "hull",
    mjx_hull_vertices: int = 32,
    impratio: float = 1.0,
    integrator: str = "euler",
    textured: bool = False,
    mjx_hand: str = "capsules",
) -> World:
    """Table + robot (or none) + objects at their poses, compiled.

    In MJX worlds each object is by default one convex hull of ``mjx_hull_vertices`` vertices
    (``mjx_object_geometry="hull"``): MJX compiles one collision function per pair of distinct
    meshes, so a 5-object world with decomposed objects takes many minutes to compile on a CPU.
    ``"parts"`` keeps the convex decomposition (native worlds always do).

    ``impratio`` (MuJoCo's frictional-to-normal constraint stiffness ratio) and ``integrator``
    (``"euler"`` or ``"implicitfast"``): the defaults suit scene settling; pick-and-place execution
    uses the grasp-trial world's 10 and implicitfast (``bench.execution``).

    ``textured`` (native only): draw scanned objects with their own textures
    (``assets.textures``; reference renders), proxies keep their flat palette colours. It loads
    one texture image per object, so planning and physics worlds leave it off.

    ``mjx_hand`` (MJX only): the hand bodies' meshes as fitted capsules (``"capsules"``, as every
    other link and the reach map's collision model) or as their oriented bounding boxes
    (``"boxes"``: the execution twin, whose palm meets objects; ``assets.capsules.hand_boxes``).

    ``contact_cap`` (MJX only) sets ``max_contact_points``: MJX then keeps only that many deepest
    contacts per condim group; leave it None to keep all.
    """
    if variant not in VARIANTS:
        raise WorldError(f"unknown world variant {variant!r}; expected one of {VARIANTS}")
    if textured and variant != "native":
        raise WorldError("textured worlds are native only (MJX worlds carry no visual geometry)")
    spec = robot.spec() if robot is not None else mujoco.MjSpec()
    spec.modelname = f"sr_mjx_{robot.name if robot else 'table'}_{variant}"
    spec.option.timestep = timestep
    spec.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    spec.option.impratio = float(impratio)
    if integrator not in ("euler", "implicitfast"):
        raise WorldError(f"integrator must be 'euler' or 'implicitfast', got {integrator!r}")
    if integrator == "implicitfast":
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    if variant == "mjx" and robot is not None:
        _capsulise_robot(spec, robot, mjx_hand)
    if variant == "mjx":
        _drop_visuals(spec)
    apply_neutral_look(spec)
    spec.visual.global_.offwidth = 1920
    spec.visual.global_.offheight = 1440
    add_floor(spec)
    add_table(spec, table, legs=variant == "native")
    if robot is not None and robot.dropoff is not None:
        add_dropoff_bin(spec, robot.dropoff)
    names, sources = [], []
    seen: dict[str, int] = {}
    palette = np.array([[0.9, 0.3, 0.2], [0.2, 0.6, 0.9], [0.3, 0.8, 0.3], [0.9, 0.8, 0.2], [0.7, 0.4, 0.9], [0.9, 0.5, 0.1]])
    for i, placed in enumerate(objects):
        oid = placed.model.object_id
        k = seen.get(oid, 0)
        seen[oid] = k + 1
        name = oid if k == 0 else f"{oid}#{k}"
        rgba = (*palette[i % len(palette)], 1.0)
        visual = placed.model.visual if variant == "native" else None
        texture = object_texture(placed.model) if textured and variant == "native" else None
        parts = list(placed.model.collision_parts)
        if variant == "mjx" and mjx_object_geometry == "hull":
            parts = [placed.model.hull(mjx_hull_vertices)]
        elif variant == "mjx" and mjx_object_geometry != "parts":
            raise WorldError(f"mjx_object_geometry must be 'hull' or 'parts', got {mjx_object_geometry!r}")
        mjcf.add_object_body(spec, name, parts, placed.model.mass, placed.pose[:3], placed.quat_wxyz, visual=visual, rgba=rgba,
                             texture=texture)
        names.append(name)
        sources.append(placed.model.source)
    if variant == "mjx":
        _drop_visuals(spec)  # again: the objects' geoms were added after the robot's
    if variant == "mjx" and contact_cap is not None:
        num = spec.add_numeric()
        num.name = "max_contact_points"
        num.data = np.array([float(contact_cap)])
    try:
        model = spec.compile()
    except Exception as exc:
        raise WorldError(f"MuJoCo could not compile the world: {exc}") from exc
    return World(spec, model, variant, robot, table, names, sources)


def put_mjx(world: World, settings=None):
    """``mjx.put_model`` with a clear error when the world is not MJX-ready; ``settings``
    (``common.mjx_settings.MjxSettings``) sets the MJX copy's solver caps."""
    from ..common.mjx import mjx

    try:
        return mjx.put_model(settings.apply(world.model) if settings is not None else world.model)
    except NotImplementedError as exc:
        raise WorldError(f"world is not MJX-ready ({exc}); compose it with variant='mjx'") from exc


def resting_pose(model: ObjectModel, pose_index: int, x: float, y: float, yaw: float, table: TableSpec, lift: float = 0.0) -> tuple[float, ...]:
    """Pose ``[x, y, z, qx, qy, qz, qw]`` of ``model`` resting on the table top in stable pose
    ``pose_index``, turned by ``yaw`` (rad) about the world z axis, ``lift`` m above contact."""
    if not 0 <= pose_index < len(model.stable_poses):
        raise WorldError(f"{model.object_id} has {len(model.stable_poses)} stable poses; index {pose_index} is out of range")
    T = model.stable_poses.transforms[pose_index]
    c, s = np.cos(yaw), np.sin(yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    rot = rz @ T[:3, :3]
    offset = rz @ T[:3, 3]
    pos = np.array([x + offset[0], y + offset[1], table.top_z + T[2, 3] + lift])
    q = quat_wxyz_from_matrix(rot)
    return (*pos.tolist(), q[1], q[2], q[3], q[0])

"""Small MjSpec building blocks shared by world composition and the stable-pose drop test.

Collision filtering is done with bits (MuJoCo collides a pair when
``contype_a & conaffinity_b or contype_b & conaffinity_a``):

- ``OBJECT``: objects collide with objects, the robot's hand and static geometry.
- ``STATIC``: table and floor collide with objects and every robot link.
- ``ROBOT``: robot links collide with objects and static geometry, never with each other, so
  robot self-contacts cost nothing in physics (self-collision is checked kinematically by the
  planner and the reach map instead).
- ``ARM`` (MJX worlds only): arm links other than the hand touch static geometry only; in MJX
  every (link, object mesh) pair is a separately compiled collision function, and arm-object
  contact is the planner's job, not the physics'.
Visual geoms have contype = conaffinity = 0 and group 2 (collision geoms group 3).
"""
from __future__ import annotations

import mujoco
import numpy as np
import trimesh

OBJECT_BIT = 1


ROBOT_BIT = 2


STATIC_BIT = 4


ARM_BIT = 8


VISUAL_GROUP = 2


COLLISION_GROUP = 3


OBJECT_FRICTION = (1.0, 0.005, 0.0001)  # sliding, torsional, rolling


def set_object_collision(geom) -> None:
    geom.contype = OBJECT_BIT
    geom.conaffinity = OBJECT_BIT | ROBOT_BIT | STATIC_BIT
    geom.group = COLLISION_GROUP


def set_static_collision(geom) -> None:
    geom.contype = STATIC_BIT
    geom.conaffinity = OBJECT_BIT | ROBOT_BIT | ARM_BIT
    geom.group = 0


def set_robot_collision(geom) -> None:
    geom.contype = ROBOT_BIT
    geom.conaffinity = OBJECT_BIT | STATIC_BIT
    geom.group = COLLISION_GROUP


def set_arm_collision(geom) -> None:
    """An arm link that touches only static geometry (MJX worlds)."""
    geom.contype = ARM_BIT
    geom.conaffinity = STATIC_BIT
    geom.group = COLLISION_GROUP


def set_visual_only(geom) -> None:
    geom.contype = 0
    geom.conaffinity = 0
    geom.group = VISUAL_GROUP
    geom.mass = 0.0
    geom.density = 0.0


def add_mesh_asset(spec: mujoco.MjSpec, name: str, mesh: trimesh.Trimesh) -> str:
    """Register ``mesh`` (vertices in metres) as an MjSpec mesh asset named ``name``."""
    asset = spec.add_mesh()
    asset.name = name
    asset.uservert = np.asarray(mesh.vertices, dtype=np.float64).ravel().tolist()
    asset.userface = np.asarray(mesh.faces, dtype=np.int32).ravel().tolist()
    return name


def add_object_body(
    spec: mujoco.MjSpec,
    name: str,
    parts: list[trimesh.Trimesh],
    mass: float,
    pos,
    quat_wxyz,
    visual: trimesh.Trimesh | None = None,
    rgba=(0.8, 0.6, 0.3, 1.0),
    free: bool = True,
    texture=None,
):
    """Add a free-floating object body made of convex collision ``parts`` (object frame).

    ``mass`` (kg) is spread over the parts in proportion to their volume, so MuJoCo computes the
    inertia of a uniform-density object from the parts. ``quat_wxyz`` is MuJoCo's w-first order.
    ``texture`` (a ``textures.ObjectTexture``) replaces the flat-coloured ``visual`` by the scan's
    textured mesh.
    """
    body = spec.worldbody.add_body()
    body.name = name
    body.pos = np.asarray(pos, dtype=np.float64)
    body.quat = np.asarray(quat_wxyz, dtype=np.float64)
    if free:
        joint = body.add_freejoint()
        joint.name = f"{name}:free"
    volumes = np.array([max(p.volume, 1e-12) for p in parts])
    for i, part in enumerate(parts):
        mesh_name = add_mesh_asset(spec, f"{name}:col{i}", part)
        g = body.add_geom()
        g.name = f"{name}:col{i}"
        g.type = mujoco.mjtGeom.mjGEOM_MESH
        g.meshname = mesh_name
        g.mass = float(mass * volumes[i] / volumes.sum())
        g.friction = np.array(OBJECT_FRICTION)
        g.condim = 4
        g.rgba = np.array(rgba, dtype=np.float64)
        set_object_collision(g)
    if texture is not None:
        g = body.add_geom()
        g.name = f"{name}:vis"
        g.type = mujoco.mjtGeom.mjGEOM_MESH
        g.meshname = add_textured_mesh(spec, f"{name}:vis", texture)
        g.material = f"{name}:vis"
        g.rgba = np.ones(4)
        set_visual_only(g)
    elif visual is not None:
        mesh_name = add_mesh_asset(spec, f"{name}:vis", visual)
        g = body.add_geom()
        g.name = f"{name}:vis"
        g.type = mujoco.mjtGeom.mjGEOM_MESH
        g.meshname = mesh_name
        g.rgba = np.array(rgba, dtype=np.float64)
        set_visual_only(g)
    return body


def add_textured_mesh(spec: mujoco.MjSpec, name: str, texture) -> str:
    """Register a ``textures.ObjectTexture`` as a mesh with texture coordinates, its image as a
    2-D texture and a material ``name`` using it; returns the mesh name."""
    asset = spec.add_mesh()
    asset.name = name
    asset.uservert = np.asarray(texture.vertices, dtype=np.float64).ravel().tolist()
    asset.userface = np.asarray(texture.faces, dtype=np.int32).ravel().tolist()
    asset.usertexcoord = np.asarray(texture.texcoords, dtype=np.float64).ravel().tolist()
    tex = spec.add_texture()
    tex.name = name
    tex.type = mujoco.mjtTexture.mjTEXTURE_2D
    tex.file = str(texture.image_path)
    mat = spec.add_material()
    mat.name = name
    textures = list(mat.textures)
    textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = name
    mat.textures = textures
    mat.specular = 0.2
    mat.shininess = 0.2
    return name


def add_position_actuator(spec: mujoco.MjSpec, joint: str, kp: float, ctrlrange, forcerange=None, kv: float = 0.0) -> None:
    """A position servo on ``joint`` named ``act:<joint>`` (gain ``kp`` N/m or Nm/rad, damping
    ``kv``), limited to ``ctrlrange`` and, when given, ``forcerange``."""
    act = spec.add_actuator()
    act.name = f"act:{joint}"
    act.target = joint
    act.trntype = mujoco.mjtTrn.mjTRN_JOINT
    act.set_to_position(kp=kp, kv=kv)
    act.ctrlrange = np.asarray(ctrlrange, dtype=np.float64)
    act.ctrllimited = 1
    if forcerange is not None:
        act.forcerange = np.asarray(forcerange, dtype=np.float64)
        act.forcelimited = 1

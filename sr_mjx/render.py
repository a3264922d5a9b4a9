"""Offscreen RGB, depth and object segmentation from any pinhole camera in a composed world.

Camera convention (``CameraSpec``): OpenCV. ``pose`` is the 4x4 camera-to-world transform; the
camera frame has x to the right of the image, y down the image and z forward along the optical
axis. Pixel ``(u, v)`` is (column, row) with the centre of the top-left pixel at ``(0, 0)``; a
point ``(x, y, z)`` in the camera frame projects to ``u = fx x / z + cx``, ``v = fy y / z + cy``.
Intrinsics are exact: non-square pixels (``fx != fy``) and off-centre principal points are
rendered as given.

Outputs (``RenderResult``):
- ``rgb`` (H, W, 3) uint8;
- ``depth`` (H, W) float32, metres along the optical axis (z-depth, not ray length), **0 where
  nothing is hit**;
- ``segmentation`` (H, W) int32: index into ``world.object_bodies`` (0..n-1) for pixels of an
  object, -1 for table, floor, robot and background; ``geom_ids`` (H, W) int32 the MuJoCo geom id
  seen at each pixel (-1: nothing).

What is drawn: visual geoms (groups 0 and 2), collision geoms (group 3) hidden. A body that has
no visual geom at all is drawn with its collision geoms instead: the robots' links carry only
(mesh) collision geoms in sr_mjx, and ``mjx`` worlds carry no visual geoms at all, so without
this the robot (and, in ``mjx`` worlds, the objects) would be invisible. RGB, depth and
segmentation see the same geoms, and depth and segmentation come from the same (flat,
single-sample) render pass, so each object pixel has that object's depth. Every geom of an
object body (visual or collision) maps to that object in the segmentation; with
``seg_collision=True`` the objects' collision geoms are also drawn in the segmentation pass (the
union of both silhouettes; the extra pixels then carry the depth of whatever lies behind).

Implementation: one offscreen OpenGL context per (model, image size), cached and reused (set-up
costs about 0.5 s on a CPU); the scene is built by ``mjv_updateScene`` from the caller's
``MjData`` and its camera is then replaced by the requested one with an explicit off-axis
frustum (``glFrustum`` bounds from fx, fy, cx, cy), so any camera renders without recompiling
the model. RGB comes from a normal (lit, multisampled) pass; depth and segmentation from one
segmentation-mode pass (``mjRND_SEGMENT``: flat id colours, one sample per pixel, no skybox). The kinematics in ``data`` (``xpos``/``xmat``, as after ``mj_forward``) are
rendered as they are.

Machine requirements: headless OpenGL through EGL (``MUJOCO_GL=egl``, the default here; Mesa's
``libegl1``/``libegl-mesa0``/``libgl1-mesa-dri`` render on the CPU with llvmpipe, a GPU driver's
EGL on a GPU) or OSMesa (``MUJOCO_GL=osmesa``, Debian ``libosmesa6``). If this module is imported
before ``mujoco``, ``MUJOCO_GL`` is set to ``egl`` when unset. Either way the GL backend for
these renders is chosen here (``$MUJOCO_GL`` if it names egl, osmesa or glfw, then egl, then
osmesa), independently of the one ``mujoco.Renderer`` picked when ``mujoco`` was first imported
(GLFW when ``MUJOCO_GL`` was unset, which fails without a display). PyOpenGL binds one platform
per process, so the first backend that works is kept. Render calls are serialised by a lock.
"""
from __future__ import annotations

import atexit
import collections
import copy
import importlib
import os
import sys
import threading
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

if "mujoco" not in sys.modules:  # mujoco reads MUJOCO_GL once, when it is first imported
    os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from .errors import SrMjxError  # noqa: E402

WHAT = ("rgb", "depth", "segmentation")
MAX_IMAGE_SIDE = 8192
_HIDDEN_GROUP = 4  # collision geoms of bodies that have visual geoms (never drawn)
_FALLBACK_GROUP = 1  # collision geoms of bodies without any visual geom (drawn)
_OBJECT_COLLISION_GROUP = 3  # objects' collision geoms when their body has visuals (seg_collision)


class RenderError(SrMjxError, ValueError):
    """A camera, image size or render request that cannot be rendered (names the bad value)."""


class RenderBackendError(SrMjxError, RuntimeError):
    """No offscreen OpenGL backend (EGL or OSMesa) could be started on this machine."""


# --------------------------------------------------------------------------------------------
# Cameras


def _finite_float(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise RenderError(f"camera {name} must be a number, got {value!r}") from None
    if not np.isfinite(v):
        raise RenderError(f"camera {name} must be finite, got {value!r}")
    return v


def _check_size(width, height) -> tuple[int, int]:
    out = []
    for name, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) and not (isinstance(v, float) and v.is_integer()):
            raise RenderError(f"image {name} must be a whole number of pixels, got {v!r}")
        if not 1 <= int(v) <= MAX_IMAGE_SIDE:
            raise RenderError(f"image {name} must be between 1 and {MAX_IMAGE_SIDE} pixels, got {v!r}")
        out.append(int(v))
    return out[0], out[1]


def _check_pose(pose) -> np.ndarray:
    try:
        T = np.array(pose, dtype=np.float64)
    except (TypeError, ValueError):
        raise RenderError(f"camera pose must be a 4x4 camera-to-world matrix, got {pose!r}") from None
    if T.shape != (4, 4):
        raise RenderError(f"camera pose must be a 4x4 camera-to-world matrix, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise RenderError(f"camera pose has non-finite entries (NaN or inf): {T.tolist()}")
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], atol=1e-9):
        raise RenderError(f"camera pose's last row must be [0 0 0 1], got {T[3].tolist()}")
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise RenderError(f"camera pose's rotation is not a proper rotation (orthonormal, det +1): {R.tolist()}")
    T.setflags(write=False)
    return T


@dataclass(frozen=True, eq=False)
class CameraSpec:
    """A pinhole camera: intrinsics in pixels and a camera-to-world pose (OpenCV axes).

    ``pose`` (4, 4): camera-to-world; camera x right, y down, z forward (optical axis).
    ``fx, fy``: focal lengths in pixels; ``cx, cy``: principal point in pixels, with the centre
    of the top-left pixel at (0, 0) (so a centred principal point is ``((W-1)/2, (H-1)/2)``).
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    pose: np.ndarray = field(repr=False)

    def __post_init__(self):
        w, h = _check_size(self.width, self.height)
        object.__setattr__(self, "width", w)
        object.__setattr__(self, "height", h)
        for name in ("fx", "fy"):
            v = _finite_float(name, getattr(self, name))
            if v <= 0:
                raise RenderError(f"camera {name} must be a positive focal length in pixels, got {v!r}")
            object.__setattr__(self, name, v)
        for name in ("cx", "cy"):
            object.__setattr__(self, name, _finite_float(name, getattr(self, name)))
        object.__setattr__(self, "pose", _check_pose(self.pose))

    # constructors ---------------------------------------------------------------------------
    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float, pose) -> "CameraSpec":
        """Square pixels, centred principal point, ``hfov_deg`` the full horizontal field of view
        (across the full image width)."""
        w, h = _check_size(width, height)
        hfov = _finite_float("hfov_deg", hfov_deg)
        if not 0.0 < hfov < 180.0:
            raise RenderError(f"camera hfov_deg must be strictly between 0 and 180 degrees, got {hfov_deg!r}")
        f = (w / 2.0) / np.tan(np.radians(hfov) / 2.0)
        return cls(w, h, f, f, (w - 1) / 2.0, (h - 1) / 2.0, pose)

    @classmethod
    def look_at(cls, eye, target, up=(0.0, 0.0, 1.0), width: int = 640, height: int = 480, hfov_deg: float = 60.0) -> "CameraSpec":
        """Camera at ``eye`` looking at ``target``, ``up`` (world) pointing up the image."""
        return cls.from_fov(width, height, hfov_deg, look_at_pose(eye, target, up))

    def with_pose(self, pose) -> "CameraSpec":
        return CameraSpec(self.width, self.height, self.fx, self.fy, self.cx, self.cy, pose)

    # properties -----------------------------------------------------------------------------
    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def position(self) -> np.ndarray:
        return self.pose[:3, 3].copy()

    @property
    def rotation(self) -> np.ndarray:
        """Columns: the camera's x (right), y (down), z (forward) axes in the world."""
        return self.pose[:3, :3].copy()

    @property
    def hfov_deg(self) -> float:
        return float(np.degrees(2.0 * np.arctan(self.width / (2.0 * self.fx))))

    @property
    def vfov_deg(self) -> float:
        return float(np.degrees(2.0 * np.arctan(self.height / (2.0 * self.fy))))

    def project(self, points_world) -> tuple[np.ndarray, np.ndarray]:
        """World points (N, 3) -> pixel coordinates (N, 2) as (u, v) and z-depth (N,) in metres."""
        p = np.atleast_2d(np.asarray(points_world, dtype=np.float64))
        pc = (p - self.pose[:3, 3]) @ self.pose[:3, :3]
        z = pc[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = np.stack([self.fx * pc[:, 0] / z + self.cx, self.fy * pc[:, 1] / z + self.cy], axis=1)
        return uv, z

    def to_dict(self) -> dict:
        return {"width": self.width, "height": self.height, "fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy,
                "pose": self.pose.tolist(), "convention": "opencv camera-to-world (x right, y down, z forward)"}


def look_at_pose(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Camera-to-world pose (OpenCV axes) of a camera at ``eye`` looking at ``target``."""
    vals = []
    for name, v in (("eye", eye), ("target", target), ("up", up)):
        a = np.asarray(v, dtype=np.float64)
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise RenderError(f"look_at {name} must be 3 finite numbers, got {v!r}")
        vals.append(a)
    eye, target, up = vals
    z = target - eye
    if np.linalg.norm(z) < 1e-9:
        raise RenderError(f"look_at eye and target coincide: {eye.tolist()}")
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-6 * max(np.linalg.norm(up), 1e-12):
        raise RenderError(f"look_at up {up.tolist()} is parallel to the viewing direction {z.tolist()}; pick another up")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


# MuJoCo cameras look along their -z with y up; OpenCV looks along +z with y down.
_MJ_TO_CV = np.diag([1.0, -1.0, -1.0])


def mujoco_camera_pose(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    """Camera-to-world pose (OpenCV axes) of the MuJoCo camera ``name`` in ``data``."""
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
    if cid < 0:
        raise RenderError(f"the model has no camera named {name!r}")
    T = np.eye(4)
    T[:3, :3] = np.asarray(data.cam_xmat[cid], dtype=np.float64).reshape(3, 3) @ _MJ_TO_CV
    T[:3, 3] = data.cam_xpos[cid]
    if not np.all(np.isfinite(T)) or abs(np.linalg.det(T[:3, :3]) - 1.0) > 1e-6:
        raise RenderError(f"camera {name!r} has no valid pose in data (run mujoco.mj_forward first): {T.tolist()}")
    return T


def fetch_head_camera(world, data: mujoco.MjData, width: int = 640, height: int = 480, hfov_deg: float = 60.0) -> CameraSpec:
    """The robot's head camera at its current pose in ``data``, with SceneReplica's intrinsics
    (640x480, 60 deg horizontal field of view, square pixels, centred principal point).

    The MuJoCo model's own camera has a 50 deg vertical fov; only its pose is used here.
    """
    robot = getattr(world, "robot", None)
    if robot is None or not getattr(robot, "head_camera", None):
        name = getattr(robot, "name", None)
        raise RenderError(f"world has no robot with a head camera (robot: {name!r}); build it with robots.FETCH")
    return CameraSpec.from_fov(width, height, hfov_deg, mujoco_camera_pose(world.model, data, robot.head_camera))


def aim_head(world, data: mujoco.MjData, target, pan_joint: str = "robot0:head_pan_joint", tilt_joint: str = "robot0:head_tilt_joint",
             iterations: int = 6) -> tuple[float, float]:
    """Turn the robot's head (pan, tilt joints, within their ranges) so the head camera's optical
    axis points at ``target`` (world, m); updates ``data`` in place and returns (pan, tilt) in rad.
    Gauss-Newton on the camera's (azimuth, elevation) with a finite-difference Jacobian."""
    m = world.model
    robot = getattr(world, "robot", None)
    if robot is None or not getattr(robot, "head_camera", None):
        raise RenderError("aim_head needs a world with a robot that has a head camera")
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in (pan_joint, tilt_joint)]
    if min(ids) < 0:
        raise RenderError(f"the model has no joints {pan_joint!r} / {tilt_joint!r}")
    adr = [int(m.jnt_qposadr[j]) for j in ids]
    lo, hi = m.jnt_range[ids, 0], m.jnt_range[ids, 1]
    target = np.asarray(target, float)

    def angles(q):
        data.qpos[adr] = q
        mujoco.mj_forward(m, data)
        T = mujoco_camera_pose(m, data, robot.head_camera)
        f, d = T[:3, 2], target - T[:3, 3]
        el = lambda v: np.arctan2(v[2], np.hypot(v[0], v[1]))  # noqa: E731
        daz = np.arctan2(d[1], d[0]) - np.arctan2(f[1], f[0])
        return np.array([np.arctan2(np.sin(daz), np.cos(daz)), el(d) - el(f)])

    q = data.qpos[adr].astype(float)
    for _ in range(iterations):
        e = angles(q)
        if np.abs(e).max() < 1e-4:
            break
        J = np.stack([(angles(q + dq) - e) / 1e-4 for dq in np.eye(2) * 1e-4], axis=1)
        q = np.clip(q + np.linalg.lstsq(J, e, rcond=None)[0] * -1.0, lo, hi)
    angles(q)
    return float(q[0]), float(q[1])


# --------------------------------------------------------------------------------------------
# OpenGL backends

_GL_LOCK = threading.RLock()
_GL_CLASS = None
GL_BACKEND: str | None = None  # "egl" or "osmesa" once a context was made


def _backend_order() -> list[str]:
    wanted = os.environ.get("MUJOCO_GL", "").lower().strip()
    order = [wanted] if wanted in ("egl", "osmesa", "glfw") else []
    return order + [b for b in ("egl", "osmesa") if b not in order]


def _try_backend(cls, model: mujoco.MjModel, width: int, height: int):
    """A GL context of ``cls`` made current and a MuJoCo render context in it, or an exception."""
    gl = cls(width, height)
    try:
        if not getattr(gl, "_context", True):  # e.g. GLFW without a display: no window, no context
            raise RuntimeError("no OpenGL context was created (no display?)")
        gl.make_current()
        ctx = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
    except BaseException:
        try:
            gl.free()
        except Exception:  # noqa: BLE001
            pass
        raise
    return gl, ctx


def _new_contexts(model: mujoco.MjModel, width: int, height: int):
    """(GL context, MjrContext) for ``model``; the first backend that works is kept for the
    process (PyOpenGL binds one platform per process)."""
    global _GL_CLASS, GL_BACKEND
    if _GL_CLASS is not None:
        try:
            return _try_backend(_GL_CLASS, model, width, height)
        except Exception as exc:  # noqa: BLE001
            raise RenderBackendError(f"MuJoCo could not create a {width}x{height} offscreen render context with {GL_BACKEND}: {exc}") from exc
    errors = []
    for name in _backend_order():
        saved = os.environ.get("PYOPENGL_PLATFORM")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                cls = importlib.import_module(f"mujoco.{name}").GLContext
                out = _try_backend(cls, model, width, height)
        except Exception as exc:  # noqa: BLE001 - each backend fails in its own way
            errors.append(f"{name}: {type(exc).__name__}: {exc}".strip())
            if "OpenGL.platform" not in sys.modules:  # let the next backend choose PyOpenGL's platform
                if saved is None:
                    os.environ.pop("PYOPENGL_PLATFORM", None)
                else:
                    os.environ["PYOPENGL_PLATFORM"] = saved
            continue
        _GL_CLASS, GL_BACKEND = cls, name
        return out
    raise RenderBackendError(
        "no offscreen OpenGL backend works on this machine; rendering needs EGL (Mesa: Debian packages libegl1 "
        "libegl-mesa0 libgl1-mesa-dri, or a GPU driver's EGL; MUJOCO_GL=egl) or OSMesa (Debian libosmesa6; "
        "MUJOCO_GL=osmesa). Tried " + "; ".join(errors))


# --------------------------------------------------------------------------------------------
# Renderer (one per model and image size)


def _render_model(model: mujoco.MjModel, object_bodies: Sequence[str], width: int, height: int):
    """A copy of ``model`` whose geom groups say what is drawn (see the module docstring), its
    offscreen buffer sized to the image, and the geom -> object index map."""
    m = copy.copy(model)
    m.vis.global_.offwidth = width
    m.vis.global_.offheight = height
    geom_obj = np.full(model.ngeom, -1, dtype=np.int32)
    for i, name in enumerate(object_bodies):
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if bid < 0:
            raise RenderError(f"object body {name!r} is not in the model")
        geom_obj[model.body_rootid[model.geom_bodyid] == bid] = i
        geom_obj[model.geom_bodyid == bid] = i
    group = np.asarray(model.geom_group)
    visual = group == 2
    has_visual = np.zeros(model.nbody, dtype=bool)
    has_visual[model.geom_bodyid[visual]] = True
    collision = group == 3
    own = has_visual[model.geom_bodyid]
    new_group = group.copy()
    new_group[collision & ~own] = _FALLBACK_GROUP
    new_group[collision & own & (geom_obj < 0)] = _HIDDEN_GROUP
    new_group[collision & own & (geom_obj >= 0)] = _OBJECT_COLLISION_GROUP
    m.geom_group[:] = new_group
    return m, geom_obj


class _Offscreen:
    """An offscreen GL context + MuJoCo render context for one model and image size."""

    def __init__(self, model: mujoco.MjModel, object_bodies: Sequence[str], width: int, height: int):
        self.source_model = model  # held so the cache key (its id) stays unique
        self.width, self.height = width, height
        self.model, self.geom_obj = _render_model(model, object_bodies, width, height)
        self.gl = None
        self.ctx = None
        t0 = time.perf_counter()
        self.gl, self.ctx = _new_contexts(self.model, width, height)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self.ctx)
        self.ctx.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        if self.ctx.offWidth < width or self.ctx.offHeight < height:
            got = (self.ctx.offWidth, self.ctx.offHeight)
            self.close()
            raise RenderError(f"image {width}x{height} is larger than the offscreen buffer this GL gives ({got[0]}x{got[1]})")
        self.scene = mujoco.MjvScene(self.model, maxgeom=max(1000, 2 * model.ngeom + 100))
        self.option = mujoco.MjvOption()
        self.option.sitegroup[:] = 0
        self.option.jointgroup[:] = 0
        self.option.tendongroup[:] = 0
        self.option.actuatorgroup[:] = 0
        self.option.flexgroup[:] = 0
        self.option.skingroup[:] = 1
        self.free_cam = mujoco.MjvCamera()
        mujoco.mjv_defaultFreeCamera(self.model, self.free_cam)
        self.rect = mujoco.MjrRect(0, 0, width, height)
        self.setup_s = time.perf_counter() - t0

    def close(self) -> None:
        if self.ctx is not None and self.gl is not None:
            try:
                self.gl.make_current()
                self.ctx.free()
            except Exception:  # noqa: BLE001 - best effort at exit
                pass
        self.ctx = None
        if self.gl is not None:
            try:
                self.gl.free()
            except Exception:  # noqa: BLE001
                pass
        self.gl = None

    # --------------------------------------------------------------------------------------
    def _update(self, data: mujoco.MjData, camera: CameraSpec, groups: Sequence[int]) -> None:
        self.option.geomgroup[:] = 0
        for g in groups:
            self.option.geomgroup[g] = 1
        mujoco.mjv_updateScene(self.model, data, self.option, None, self.free_cam, mujoco.mjtCatBit.mjCAT_ALL.value, self.scene)
        R, t = camera.pose[:3, :3], camera.pose[:3, 3]
        forward, up = R[:, 2], -R[:, 1]
        near = float(self.scene.camera[0].frustum_near)
        W, H = camera.width, camera.height
        # Frustum at the near plane: image edges are at u = -0.5 and u = W - 0.5 (pixel centres
        # at integers); GL's y is up, the image's v is down.
        left = near * (-0.5 - camera.cx) / camera.fx
        right = near * (W - 0.5 - camera.cx) / camera.fx
        top = near * (camera.cy + 0.5) / camera.fy
        bottom = near * (camera.cy + 0.5 - H) / camera.fy
        for k in range(2):  # both eyes (mono rendering averages them)
            c = self.scene.camera[k]
            c.pos[:] = t
            c.forward[:] = forward
            c.up[:] = up
            c.frustum_center = 0.5 * (left + right)
            c.frustum_width = 0.5 * (right - left)
            c.frustum_bottom = bottom
            c.frustum_top = top
            c.orthographic = 0
        for i in range(self.scene.nlight):
            light = self.scene.lights[i]
            if light.headlight:
                light.pos[:] = t
                light.dir[:] = forward

    def _depth_from_buffer(self, raw: np.ndarray) -> np.ndarray:
        near = np.float32(self.scene.camera[0].frustum_near)
        far = np.float32(self.scene.camera[0].frustum_far)
        # reversed Z (mjDEPTH_ZEROFAR): window depth 1 at the near plane, 0 at the far plane
        c = -(far + near) / (far - near)
        d = -(np.float32(2) * far * near) / (far - near)
        c = np.float32(-0.5) * c - np.float32(0.5)
        d = np.float32(-0.5) * d
        raw64 = raw.astype(np.float64)
        with np.errstate(divide="ignore"):
            z = d / (raw64 + c)
        z[raw <= 0.0] = 0.0  # cleared to the far plane: nothing hit
        return z.astype(np.float32)

    def _pass(self, data, camera: CameraSpec, groups: Sequence[int], segment: bool, rgb, raw) -> None:
        self._update(data, camera, groups)
        flags = self.scene.flags.copy()
        if segment:  # flat id colours, no lighting, no multisampling, no skybox
            self.scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = 1
            self.scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 1
        try:
            mujoco.mjr_render(self.rect, self.scene, self.ctx)
        finally:
            np.copyto(self.scene.flags, flags)
        mujoco.mjr_readPixels(rgb, raw, self.rect, self.ctx)

    def _decode_ids(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ids = np.flipud(ids).astype(np.int64)
        segid = ids[..., 0] + (ids[..., 1] << 8) + (ids[..., 2] << 16)
        n = self.scene.ngeom
        lut_geom = np.full(n + 2, -1, dtype=np.int32)  # segid 0: background
        for k in range(n):
            g = self.scene.geoms[k]
            if g.segid >= 0 and g.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                lut_geom[g.segid + 1] = g.objid
        geom_ids = lut_geom[np.clip(segid, 0, n + 1)]
        obj_lut = np.append(self.geom_obj, np.int32(-1))  # geom id -1 (nothing) -> -1
        return geom_ids, obj_lut[geom_ids]

    def render(self, data, camera: CameraSpec, what: Sequence[str], seg_collision: bool) -> dict:
        """RGB from a normal (lit, multisampled) pass; depth and segmentation from one flat
        segmentation-mode pass, so each pixel's depth and object id come from the same surface.
        With ``seg_collision`` the segmentation gets a pass of its own."""
        out, timings = {}, {}
        H, W = self.height, self.width
        visual = (0, _FALLBACK_GROUP, 2)
        want_depth, want_seg = "depth" in what, "segmentation" in what
        self.gl.make_current()
        if "rgb" in what:
            t0 = time.perf_counter()
            rgb = np.empty((H, W, 3), dtype=np.uint8)
            self._pass(data, camera, visual, False, rgb, None)
            out["rgb"] = np.ascontiguousarray(np.flipud(rgb))
            timings["rgb"] = time.perf_counter() - t0
        if want_depth or (want_seg and not seg_collision):
            t0 = time.perf_counter()
            ids = np.empty((H, W, 3), dtype=np.uint8) if want_seg and not seg_collision else None
            raw = np.empty((H, W), dtype=np.float32) if want_depth else None
            self._pass(data, camera, visual, True, ids, raw)
            if raw is not None:
                out["depth"] = np.ascontiguousarray(np.flipud(self._depth_from_buffer(raw)))
            if ids is not None:
                out["geom_ids"], out["segmentation"] = self._decode_ids(ids)
            timings["+".join(k for k in ("depth", "segmentation") if k in out)] = time.perf_counter() - t0
        if want_seg and seg_collision:
            t0 = time.perf_counter()
            ids = np.empty((H, W, 3), dtype=np.uint8)
            self._pass(data, camera, visual + (_OBJECT_COLLISION_GROUP,), True, ids, None)
            out["geom_ids"], out["segmentation"] = self._decode_ids(ids)
            timings["segmentation"] = time.perf_counter() - t0
        out["timings"] = timings
        return out


_CACHE: "collections.OrderedDict[tuple, _Offscreen]" = collections.OrderedDict()
MAX_CACHED_RENDERERS = 4


def _renderer(world, width: int, height: int) -> _Offscreen:
    key = (id(world.model), tuple(world.object_bodies), width, height)
    r = _CACHE.get(key)
    if r is not None and r.source_model is world.model:
        _CACHE.move_to_end(key)
        return r
    r = _Offscreen(world.model, world.object_bodies, width, height)
    _CACHE[key] = r
    while len(_CACHE) > MAX_CACHED_RENDERERS:
        _, old = _CACHE.popitem(last=False)
        old.close()
    return r


def close_renderers() -> None:
    """Free every cached render context (also run at interpreter exit)."""
    with _GL_LOCK:
        while _CACHE:
            _, r = _CACHE.popitem()
            r.close()


atexit.register(close_renderers)


# --------------------------------------------------------------------------------------------
# Public rendering API


@dataclass(eq=False)
class RenderResult:
    """Images of one render. Arrays not requested are None. See the module docstring."""

    camera: CameraSpec
    object_bodies: list[str]
    rgb: np.ndarray | None = None  # (H, W, 3) uint8
    depth: np.ndarray | None = None  # (H, W) float32 z-depth in m, 0 = nothing hit
    segmentation: np.ndarray | None = None  # (H, W) int32 object index, -1 = not an object
    geom_ids: np.ndarray | None = None  # (H, W) int32 MuJoCo geom id, -1 = nothing
    timings_s: dict = field(default_factory=dict)

    def object_mask(self, object_index: int) -> np.ndarray:
        seg = _need(self, "segmentation")
        _check_index(object_index, len(self.object_bodies))
        return seg == object_index


def _need(result: RenderResult, name: str) -> np.ndarray:
    arr = getattr(result, name)
    if arr is None:
        raise RenderError(f"this RenderResult has no {name}; render it with what including {name!r}")
    return arr


def _check_index(object_index, n: int) -> None:
    if isinstance(object_index, bool) or not isinstance(object_index, (int, np.integer)) or not 0 <= object_index < n:
        raise RenderError(f"object_index must be an integer in 0..{n - 1} (the world has {n} objects), got {object_index!r}")


def render(world, data: mujoco.MjData, camera: CameraSpec, what: Sequence[str] = WHAT, seg_collision: bool = False) -> RenderResult:
    """Render ``camera`` in ``world`` at the state in ``data``.

    ``what``: any of ``"rgb"``, ``"depth"``, ``"segmentation"``. ``seg_collision``: also draw the
    objects' collision geoms in the segmentation (see the module docstring).
    """
    if not isinstance(camera, CameraSpec):
        raise RenderError(f"camera must be a CameraSpec, got {type(camera).__name__}")
    if isinstance(what, str):
        what = (what,)
    what = tuple(what)
    bad = [w for w in what if w not in WHAT]
    if bad or not what:
        raise RenderError(f"what must name one or more of {WHAT}, got {what!r}")
    model = getattr(world, "model", None)
    if not isinstance(model, mujoco.MjModel):
        raise RenderError(f"world must be a composed World (with .model), got {type(world).__name__}")
    if not isinstance(data, mujoco.MjData) or data.qpos.shape != (model.nq,) or data.geom_xpos.shape != (model.ngeom, 3):
        raise RenderError("data is not an MjData of this world's model (use world.initial_data() or mujoco.MjData(world.model))")
    if not (np.all(np.isfinite(data.geom_xpos)) and np.all(np.isfinite(data.geom_xmat))):
        raise RenderError("data has non-finite geom poses (NaN state?); nothing can be rendered")
    with _GL_LOCK:
        r = _renderer(world, camera.width, camera.height)
        out = r.render(data, camera, what, seg_collision)
    return RenderResult(camera, list(world.object_bodies), out.get("rgb"), out.get("depth"), out.get("segmentation"),
                        out.get("geom_ids"), out["timings"])


def depth_to_points(depth: np.ndarray, camera: CameraSpec, mask: np.ndarray | None = None) -> np.ndarray:
    """World points (N, 3) of the pixels with a valid depth (> 0 and finite), row-major order;
    ``mask`` (H, W) bool restricts them further."""
    depth = np.asarray(depth)
    if depth.shape != (camera.height, camera.width):
        raise RenderError(f"depth has shape {depth.shape}; the camera's image is {(camera.height, camera.width)}")
    valid = np.isfinite(depth) & (depth > 0)
    if mask is not None:
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != depth.shape:
            raise RenderError(f"mask has shape {mask.shape}; depth has {depth.shape}")
        valid &= mask
    v, u = np.nonzero(valid)
    z = depth[v, u].astype(np.float64)
    pc = np.stack([(u - camera.cx) / camera.fx * z, (v - camera.cy) / camera.fy * z, z], axis=1)
    return pc @ camera.pose[:3, :3].T + camera.pose[:3, 3]


def object_point_cloud(result: RenderResult, camera: CameraSpec | None, object_index: int) -> np.ndarray:
    """World points (N, 3) of the pixels showing object ``object_index`` (the partial cloud the
    camera sees). ``camera`` None: the camera ``result`` was rendered with."""
    camera = result.camera if camera is None else camera
    depth = _need(result, "depth")
    return depth_to_points(depth, camera, result.object_mask(object_index))


def segmentation_colours(n_objects: int) -> np.ndarray:
    """(n_objects + 1, 3) uint8 colours: row i for object i, the last row (index -1) black."""
    import colorsys

    rows = [colorsys.hsv_to_rgb((i * 0.618033988749895) % 1.0, 0.75, 0.95) for i in range(n_objects)]
    table = np.round(np.array(rows, dtype=np.float64).reshape(-1, 3) * 255).astype(np.uint8)
    return np.vstack([table, np.zeros((1, 3), np.uint8)])


def save_pngs(result: RenderResult, stem) -> dict[str, Path]:
    """Write ``<stem>_rgb.png``, ``<stem>_depth.png`` (16-bit, millimetres, 0 = no depth) and
    ``<stem>_seg.png`` (objects in distinct colours, everything else black) for the images the
    result holds; returns {"rgb"|"depth"|"seg": path}."""
    from PIL import Image

    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    if result.rgb is not None:
        p = stem.parent / f"{stem.name}_rgb.png"
        Image.fromarray(result.rgb, mode="RGB").save(p)
        paths["rgb"] = p
    if result.depth is not None:
        p = stem.parent / f"{stem.name}_depth.png"
        mm = np.where(np.isfinite(result.depth), result.depth, 0.0) * 1000.0
        mm = np.clip(np.round(mm), 0, 65535).astype(np.uint16)
        Image.fromarray(mm).save(p)  # mode I;16
        paths["depth"] = p
    if result.segmentation is not None:
        p = stem.parent / f"{stem.name}_seg.png"
        colours = segmentation_colours(len(result.object_bodies))
        Image.fromarray(colours[result.segmentation], mode="RGB").save(p)
        paths["seg"] = p
    if not paths:
        raise RenderError("the RenderResult holds no image to save")
    return paths

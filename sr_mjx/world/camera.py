"""Pinhole cameras in OpenCV axes, the robot's head camera and head aiming.

``CameraSpec.pose`` is the 4x4 camera-to-world transform; the camera frame has x to the right of the
image, y down the image and z forward along the optical axis. Pixel ``(u, v)`` is (column, row)
with the centre of the top-left pixel at ``(0, 0)``; a point ``(x, y, z)`` in the camera frame
projects to ``u = fx x / z + cx``, ``v = fy y / z + cy``. Lengths in metres, angles in degrees
where the name says ``_deg``, else radians.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from ..common.errors import RenderError

MAX_IMAGE_SIDE = 8192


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


def frame_head(world, data: mujoco.MjData, points, width: int = 640, height: int = 480, hfov_deg: float = 60.0,
               margin_px: float = 16.0, iterations: int = 5) -> tuple[float, float, float]:
    """Aim the head so the image box of ``points`` (world, (N, 3)) is centred in a ``width`` x
    ``height`` view: first at their centroid, then at the world point behind the box's centre, a
    few times. Updates ``data``; returns (pan, tilt, slack): ``slack`` is the smallest distance of a
    projected point to the image border minus ``margin_px`` (px), negative when some point is
    outside the frame or within the margin of its edge."""
    pts = np.asarray(points, float)
    target = pts.mean(axis=0)
    pan, tilt = aim_head(world, data, target)
    for _ in range(iterations):
        cam = fetch_head_camera(world, data, width, height, hfov_deg)
        uv, z = cam.project(pts)
        centre = 0.5 * (uv.min(axis=0) + uv.max(axis=0))
        depth = float(np.median(z))
        ray = np.linalg.solve(cam.K, np.array([centre[0], centre[1], 1.0])) * depth
        target = cam.pose[:3, :3] @ ray + cam.pose[:3, 3]
        pan, tilt = aim_head(world, data, target)
    cam = fetch_head_camera(world, data, width, height, hfov_deg)
    uv, z = cam.project(pts)
    border = np.minimum.reduce([uv[:, 0], width - 1 - uv[:, 0], uv[:, 1], height - 1 - uv[:, 1]])
    worst = float(np.min(np.where(z > 0, border, -np.inf))) - margin_px
    return pan, tilt, worst


def robot_camera(world, data: mujoco.MjData, points, width: int = 640, height: int = 480,
                 hfov_deg: float = 60.0) -> tuple[CameraSpec, tuple[float, float] | None]:
    """The robot's own camera on the world points ``points`` (N, 3): the head camera turned so
    their image box is centred (``frame_head``; ``data`` is updated, (pan, tilt) rad returned),
    or, for a robot without a head, its fixed external camera (``RobotSpec.external_camera``,
    head angles None). Both ``width`` x ``height`` with ``hfov_deg`` horizontal field of view."""
    robot = getattr(world, "robot", None)
    if robot is None:
        raise RenderError("a world without a robot has no robot camera; give a camera")
    if robot.head_camera:
        pan, tilt, _ = frame_head(world, data, points, width, height, hfov_deg)
        return fetch_head_camera(world, data, width, height, hfov_deg), (pan, tilt)
    if robot.external_camera is None:
        raise RenderError(f"robot {robot.name!r} has neither a head camera nor an external camera; give a camera")
    eye, target = robot.external_camera
    return CameraSpec.look_at(eye, target, width=width, height=height, hfov_deg=hfov_deg), None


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

"""Offscreen RGB, depth and object segmentation of a composed world from any pinhole camera
(``camera.CameraSpec``, OpenCV axes; intrinsics honoured exactly, non-square pixels and off-centre
principal points included).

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

Implementation: one offscreen OpenGL context (``gl``) per (model, image size), cached and reused
(set-up costs about 0.5 s on a CPU); the scene is built by ``mjv_updateScene`` from the caller's
``MjData`` and its camera is then replaced by the requested one with an explicit off-axis
frustum (``glFrustum`` bounds from fx, fy, cx, cy), so any camera renders without recompiling
the model. RGB comes from a normal (lit, multisampled) pass; depth and segmentation from one
segmentation-mode pass (``mjRND_SEGMENT``: flat id colours, one sample per pixel, no skybox). The
kinematics in ``data`` (``xpos``/``xmat``, as after ``mj_forward``) are rendered as they are.
"""
from __future__ import annotations

import atexit
import collections
import copy
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np

from ..common.errors import RenderError
from .camera import CameraSpec, depth_to_points
from .gl import GL_LOCK, free_shared, is_shared, new_contexts

WHAT = ("rgb", "depth", "segmentation")


_HIDDEN_GROUP = 4  # collision geoms of bodies that have visual geoms (never drawn)


_FALLBACK_GROUP = 1  # collision geoms of bodies without any visual geom (drawn)


_OBJECT_COLLISION_GROUP = 3  # objects' collision geoms when their body has visuals (seg_collision)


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
        self.gl, self.ctx = new_contexts(self.model, width, height)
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
        if self.gl is not None and not is_shared(self.gl):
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
        # worlds of one image size share a GL context but each has its own offscreen buffer: select
        # this world's, or the first pass after another world rendered draws into that world's
        # buffer and reads back this one's previous image
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self.ctx)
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
    with GL_LOCK:
        while _CACHE:
            _, r = _CACHE.popitem()
            r.close()


def _close_all() -> None:
    close_renderers()
    with GL_LOCK:
        free_shared()


atexit.register(_close_all)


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
    with GL_LOCK:
        r = _renderer(world, camera.width, camera.height)
        out = r.render(data, camera, what, seg_collision)
    return RenderResult(camera, list(world.object_bodies), out.get("rgb"), out.get("depth"), out.get("segmentation"),
                        out.get("geom_ids"), out["timings"])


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

    from ..common.files import atomic_write_png

    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    if result.rgb is not None:
        p = stem.parent / f"{stem.name}_rgb.png"
        atomic_write_png(p, Image.fromarray(result.rgb, mode="RGB"))
        paths["rgb"] = p
    if result.depth is not None:
        p = stem.parent / f"{stem.name}_depth.png"
        mm = np.where(np.isfinite(result.depth), result.depth, 0.0) * 1000.0
        mm = np.clip(np.round(mm), 0, 65535).astype(np.uint16)
        atomic_write_png(p, Image.fromarray(mm))  # mode I;16
        paths["depth"] = p
    if result.segmentation is not None:
        p = stem.parent / f"{stem.name}_seg.png"
        colours = segmentation_colours(len(result.object_bodies))
        atomic_write_png(p, Image.fromarray(colours[result.segmentation], mode="RGB"))
        paths["seg"] = p
    if not paths:
        raise RenderError("the RenderResult holds no image to save")
    return paths

"""Grasp-set figures without OpenGL or matplotlib: numpy + Pillow only.

One image per object: its mesh (flat-shaded triangles, painter's algorithm) seen in orthographic
views, with every grasp drawn as a line from its pre-grasp point to the grasp and a "U" glyph of
the opened fingers, coloured by a score (red 0 -> yellow -> green 1; grey = no score). Either in
the object's frame (``draw_grasp_set``) or one panel per stable pose on the table, coloured by
the success in that pose with the best few solid (``draw_pose_panels``).

Frames and units: everything is in the object's centred frame (``objects``), metres. Grasp poses
are end-effector poses (``grasps``): origin = grasp centre between the fingers, +x = approach,
+y = closing direction. The "iso" view looks from azimuth 45 deg, elevation 30 deg; "top" looks
down -z with +x to the right and +y up the image.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from ..assets.gripper import get_gripper
from ..common.errors import SrMjxError
from ..common.files import atomic_write_png

VIEWS = {"iso": (45.0, 30.0), "top": (-90.0, 90.0)}  # name -> (azimuth, elevation), degrees


MAX_FACES = 20000


_STOPS = np.array([[205, 35, 35], [240, 205, 40], [35, 165, 60]], float)  # red, yellow, green


def score_colours(v) -> np.ndarray:
    """Scores in [0, 1] (clipped) -> RGB uint8 (N, 3), red -> yellow -> green; NaN -> grey."""
    v = np.asarray(v, float)
    t = np.clip(np.nan_to_num(v, nan=0.0), 0, 1) * (len(_STOPS) - 1)
    i = np.minimum(t.astype(int), len(_STOPS) - 2)
    rgb = _STOPS[i] * (1 - (t - i)[..., None]) + _STOPS[i + 1] * (t - i)[..., None]
    rgb[~np.isfinite(v)] = 140
    return rgb.astype(np.uint8)


def view_rotation(azimuth: float, elevation: float) -> np.ndarray:
    """3x3 rotation whose rows are the screen right, screen up and towards-camera axes (object frame)."""
    az, el = np.radians(azimuth), np.radians(elevation)
    c = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    r = np.array([-np.sin(az), np.cos(az), 0.0])
    return np.stack([r, np.cross(c, r), c])


def decimate(vertices: np.ndarray, faces: np.ndarray, max_faces: int = MAX_FACES):
    """Vertex-clustering decimation (grid merge, drop collapsed/duplicate faces) to <= max_faces."""
    v, f = np.asarray(vertices, float), np.asarray(faces, np.int64)
    n = 200
    while len(f) > max_faces and n >= 4:
        key = np.floor((v - v.min(0)) / (np.ptp(v, 0).max() / n)).astype(np.int64)
        _, inv = np.unique(key, axis=0, return_inverse=True)
        inv = inv.ravel()
        nv = np.zeros((inv.max() + 1, 3))
        np.add.at(nv, inv, v)
        ff = inv[f]
        ff = ff[(ff[:, 0] != ff[:, 1]) & (ff[:, 1] != ff[:, 2]) & (ff[:, 0] != ff[:, 2])]
        _, first = np.unique(np.sort(ff, axis=1), axis=0, return_index=True)
        v, f = nv / np.bincount(inv)[:, None], ff[np.sort(first)]
        n = int(n * 0.7)
    return v, f


def _grasp_segments(grasp_set, standoff: float) -> np.ndarray:
    """(N, 5, 2, 3) line segments per grasp in the object frame (m): pre-grasp -> grasp, the two
    fingers (along +x at y = +-width/2), the palm bar joining them, and a stem palm -> grasp centre."""
    g = get_gripper(grasp_set.gripper)
    x0, x1 = g.finger_offset - g.finger_length / 2, g.fingertip_x
    out = []
    for T, w in zip(grasp_set.poses, grasp_set.widths):
        h = float(w) / 2
        local = np.array([[[-standoff, 0, 0], [0, 0, 0]], [[x0, h, 0], [x1, h, 0]], [[x0, -h, 0], [x1, -h, 0]],
                          [[x0, -h, 0], [x0, h, 0]], [[x0, 0, 0], [0, 0, 0]]])
        out.append(local @ T[:3, :3].T + T[:3, 3])
    return np.array(out)


def _font(draw, text: str, px: int, max_width: float):
    """Pillow's default font at ``px`` px, shrunk until ``text`` fits ``max_width`` (bitmap font on old Pillow)."""
    try:
        while px > 8 and draw.textlength(text, font=ImageFont.load_default(size=px)) > max_width:
            px -= 1
        return ImageFont.load_default(size=px)
    except TypeError:  # Pillow < 10.1 has no sized default font
        return ImageFont.load_default()


def _check(obj_model, grasp_set, size: int) -> None:
    if len(grasp_set) == 0:
        raise SrMjxError(f"grasp set of {grasp_set.object_id!r} has no grasps to draw")
    if grasp_set.object_id != obj_model.object_id:
        raise SrMjxError(f"grasp set is for {grasp_set.object_id!r} but the object model is {obj_model.object_id!r}")
    if np.shape(grasp_set.widths) != (len(grasp_set),):
        raise SrMjxError(f"grasp set of {grasp_set.object_id!r}: {len(grasp_set)} poses but widths of shape {np.shape(grasp_set.widths)}")
    if size < 64:
        raise SrMjxError(f"figure size must be >= 64 px, got {size}")


def _score_values(grasp_set, score: str) -> np.ndarray:
    if grasp_set.scores and score not in grasp_set.scores:
        raise SrMjxError(f"grasp set of {grasp_set.object_id!r} has no score {score!r}; available: {', '.join(sorted(grasp_set.scores))}")
    vals = np.asarray(grasp_set.scores.get(score, np.full(len(grasp_set), np.nan)), float)
    if vals.shape != (len(grasp_set),):
        raise SrMjxError(f"grasp set of {grasp_set.object_id!r}: {len(grasp_set)} poses but score {score!r} of shape {vals.shape}")
    return vals


def _draw_panel(canvas: Image.Image, x0: int, S: int, verts, faces, segs, colours, order, R, lw: int, table_z: float | None = None) -> None:
    """One orthographic panel at pixel column ``x0`` of ``canvas`` (``S`` px square): the table top
    (a slab at ``table_z`` if given), grasps behind the object, the translucent mesh, then the
    grasps in front, each set in ``order`` (drawn first = underneath)."""
    tri = verts[faces]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    pts = np.concatenate([verts, segs.reshape(-1, 3)]) @ R.T
    lo, hi = pts[:, :2].min(0), pts[:, :2].max(0)
    scale, mid = 0.88 * S / max(float((hi - lo).max()), 1e-6), (lo + hi) / 2

    def px(p):  # frame points (..., 3) -> pixel xy (..., 2) in the full canvas
        q = p @ R[:2].T - mid
        return np.stack([x0 + S / 2 + q[..., 0] * scale, S / 2 - q[..., 1] * scale], -1)

    draw = ImageDraw.Draw(canvas)
    if table_z is not None:
        c, half = verts[:, :2].mean(0), 0.8 * float(np.ptp(verts[:, :2], 0).max()) + 0.02  # m
        quad = np.array([[c[0] - half, c[1] - half, table_z], [c[0] + half, c[1] - half, table_z],
                         [c[0] + half, c[1] + half, table_z], [c[0] - half, c[1] + half, table_z]])
        draw.polygon([tuple(p) for p in px(quad)], fill=(222, 206, 180), outline=(170, 150, 120))
    centre_depth = float((verts @ R[2]).mean())
    behind = segs[:, 0, 0] @ R[2] < centre_depth  # pre-grasp point behind the object's centre

    def draw_grasps(mask):
        for i in order[mask[order]]:
            fill, p = tuple(int(c) for c in colours[i]), px(segs[i])
            for a, b in p:
                draw.line([tuple(a), tuple(b)], fill=fill, width=lw)
            draw.ellipse([*(p[0, 0] - 1.5 * lw), *(p[0, 0] + 1.5 * lw)], fill=fill)  # pre-grasp point

    draw_grasps(behind)
    mesh = Image.new("RGBA", canvas.size, (0, 0, 0, 0))
    mdraw = ImageDraw.Draw(mesh)
    light = R.T @ np.array([-0.4, 0.5, 0.77])  # upper-left, towards the camera
    shade = 0.45 + 0.55 * np.abs(normals @ light / np.linalg.norm(light))
    grey = (205 * shade).astype(int)
    tri_px = px(tri)
    for i in np.argsort((tri @ R[2]).mean(1)):  # far to near
        mdraw.polygon([tuple(p) for p in tri_px[i]], fill=(grey[i], grey[i], grey[i] + 8, 235))
    canvas.paste(Image.alpha_composite(canvas.convert("RGBA"), mesh).convert("RGB"))
    draw = ImageDraw.Draw(canvas)
    draw_grasps(~behind)


def _legend(draw, font, strip: int, size: int, label: str) -> None:
    bar_w, bar_h, y0 = min(240, size // 2), max(8, strip // 5), strip // 2 + 2
    l, t, r, b = draw.textbbox((0, 0), "0", font=font)
    ty, bx = y0 + bar_h / 2 - (t + b) / 2, 8 + r + 6  # text top aligned to the bar's middle; bar's left edge
    draw.text((8, ty), "0", fill=(0, 0, 0), font=font)
    for j, c in enumerate(score_colours(np.linspace(0, 1, bar_w))):
        draw.line([(bx + j, y0), (bx + j, y0 + bar_h)], fill=tuple(int(v) for v in c))
    draw.text((bx + bar_w + 6, ty), f"1   {label}", fill=(0, 0, 0), font=font)


def _compose(panels_canvas: Image.Image, n: int, size: int, strip: int, title: str, labels, legend: str) -> Image.Image:
    img = Image.new("RGB", (size * n, size + strip), (255, 255, 255))
    img.paste(panels_canvas.resize((size * n, size), Image.LANCZOS), (0, strip))
    draw = ImageDraw.Draw(img)
    font = _font(draw, title, max(11, strip // 3), img.width - 16)
    draw.text((8, 4), title, fill=(0, 0, 0), font=font)
    for k, name in enumerate(labels):
        small = _font(draw, name, max(10, strip // 3), size - 16)
        draw.text((k * size + 8, strip + 6), name, fill=(60, 60, 60), font=small)
        if k:
            draw.line([(k * size, strip), (k * size, size + strip)], fill=(200, 200, 200))
    _legend(draw, font, strip, size, legend)
    return img


def draw_grasp_set(obj_model, grasp_set, score: str = "success_rate", size: int = 800, views=("iso", "top"),
                   standoff: float = 0.06) -> Image.Image:
    """RGB image: a title/legend strip above ``len(views)`` orthographic panels of ``size`` x ``size`` px,
    in the object's own frame.

    ``standoff`` (m) is how far back along the approach (-x of each ee pose) the pre-grasp point is.
    Grasps are drawn worst first; grasps approaching from behind the object (as seen) are drawn
    before the (slightly translucent) mesh. A set with no scores at all is drawn grey."""
    _check(obj_model, grasp_set, size)
    bad = [v for v in views if v not in VIEWS]
    if bad or not views:
        raise SrMjxError(f"views must be a non-empty subset of {list(VIEWS)}, got views={list(views)}")
    vals = _score_values(grasp_set, score)
    colours, order = score_colours(vals), np.argsort(np.nan_to_num(vals, nan=-1.0), kind="stable")
    verts, faces = decimate(obj_model.visual.vertices, obj_model.visual.faces)
    segs = _grasp_segments(grasp_set, standoff)
    ss, strip = 2, max(40, size // 12)  # supersampling factor, title strip height (px)
    S, lw = size * ss, max(2, size // 300) * ss
    canvas = Image.new("RGB", (S * len(views), S), (255, 255, 255))
    for k, name in enumerate(views):
        _draw_panel(canvas, k * S, S, verts, faces, segs, colours, order, view_rotation(*VIEWS[name]), lw)
    finite = vals[np.isfinite(vals)]
    mean = f"{finite.mean():.2f}" if len(finite) else "n/a"
    title = f"{grasp_set.object_id}   gripper {grasp_set.gripper}   source {grasp_set.source}   {len(grasp_set)} grasps   mean {score} {mean}"
    return _compose(canvas, len(views), size, strip, title, views, f"{score}  (grey = no score)")


FAINT = 0.22  # share of a faint grasp's colour left after blending towards white


def draw_pose_panels(obj_model, grasp_set, size: int = 420, best: int = 5, standoff: float = 0.06) -> Image.Image:
    """One iso panel per stable pose of the object, resting on the drawn table top (support frame
    of ``stable_poses``: z = 0 is the table): each grasp coloured by its success in that pose
    (``success_rate_pose<k>``), the ``best`` best grasps of the pose (success > 0) solid and the
    rest faint, so one sees which grasps work in which pose; grasps reaching through the table in
    a pose are left out of its panel. Panel labels give the pose's
    probability, its best success and the stage-2 graspability verdict when the set has one."""
    _check(obj_model, grasp_set, size)
    n = len(obj_model.stable_poses)
    verts0, faces = decimate(obj_model.visual.vertices, obj_model.visual.faces)
    segs0 = _grasp_segments(grasp_set, standoff)
    ss, strip = 2, max(40, size // 12)
    S, lw = size * ss, max(2, size // 300) * ss
    canvas = Image.new("RGB", (S * n, S), (255, 255, 255))
    verdicts = [p.get("graspable") for p in grasp_set.meta.get("graspability", {}).get("poses", [])]
    labels = []
    for k in range(n):
        T = obj_model.stable_poses.transforms[k]
        verts, segs = verts0 @ T[:3, :3].T + T[:3, 3], segs0 @ T[:3, :3].T + T[:3, 3]
        vals = np.asarray(grasp_set.scores.get(f"success_rate_pose{k}", np.full(len(grasp_set), np.nan)), float)
        order = np.argsort(np.nan_to_num(vals, nan=-1.0), kind="stable")
        solid = np.zeros(len(vals), bool)
        solid[[i for i in order[::-1][:best] if np.nan_to_num(vals[i]) > 0]] = True
        colours = score_colours(vals).astype(float)
        colours[~solid] = 255 - FAINT * (255 - colours[~solid])
        order = np.r_[order[~solid[order]], order[solid[order]]]  # faint underneath
        order = order[segs[order].reshape(len(order), -1, 3)[:, :, 2].min(axis=1) > -0.005]  # not through the table
        _draw_panel(canvas, k * S, S, verts, faces, segs, colours.astype(np.uint8), order, view_rotation(*VIEWS["iso"]), lw, table_z=0.0)
        best_rate = f"{np.nanmax(vals):.2f}" if np.isfinite(vals).any() else "n/a"
        verdict = "" if k >= len(verdicts) else ("  graspable" if verdicts[k] else "  not graspable")
        labels.append(f"pose {k}  p={obj_model.stable_poses.probabilities[k]:.2f}  best {best_rate}{verdict}")
    title = f"{grasp_set.object_id}   gripper {grasp_set.gripper}   source {grasp_set.source}   {len(grasp_set)} grasps, best {best} per pose solid"
    return _compose(canvas, n, size, strip, title, labels, "success in the pose")


def save_grasp_figure(obj_model, grasp_set, path, palette: bool = True, per_pose: bool = False, **kw) -> Path:
    """Draw with :func:`draw_grasp_set` (or, with ``per_pose``, :func:`draw_pose_panels`; ``kw``
    passed on) and save as PNG at ``path`` (with ``palette``, reduced to 128 colours: a few times
    smaller); returns the path."""
    img = (draw_pose_panels if per_pose else draw_grasp_set)(obj_model, grasp_set, **kw)
    return atomic_write_png(path, img.convert("RGB").quantize(colors=128) if palette else img, optimize=True)

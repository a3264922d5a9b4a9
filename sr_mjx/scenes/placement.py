"""Placement sheets: what a person needs to set a scene up on a real table with a tape measure.

One sheet per scene: an orthographic top view of the table top, printed at 1:5 (PDF at 100 %),
with a 5 cm grid measured from the table's *front-left corner* (front = the edge nearest the
robot; left = the robot's left, +y), each object's outline (the exact XY hull of its collision
geometry at its pose), its name, the position of its centre as (along the front edge to the right,
away from the robot) in cm from that corner, its yaw, and a small side view of its stable pose.
PNG and PDF per scene and a contact sheet of all (matplotlib).

Yaw: the turn about the vertical (deg, counter-clockwise seen from above) from the object's stable
pose as ``world.compose.resting_pose`` builds it (yaw 0) to its pose in the scene.
"""
from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..common.charts import pyplot, save_figure
from ..common.files import atomic_write_bytes
from ..common.poses import xyzquat_to_pose

SCALE = 5.0  # the sheet shows the table at 1:SCALE
GRID = 0.05  # m


@dataclass(frozen=True)
class Placement:
    """One object as the sheet prints it: centre from the front-left corner (m, ``right`` along the
    front edge, ``away`` from the robot), yaw (deg), stable pose, outline (K, 2) in the same frame."""

    object_id: str
    right: float
    away: float
    yaw_deg: float
    stable_pose: int
    outline: np.ndarray


def corner_frame(table) -> tuple[np.ndarray, np.ndarray]:
    """World XY of the front-left corner and the 2x2 map from world XY offsets to (right, away)."""
    corner = np.array([table.centre_x - table.size_x / 2, table.centre_y + table.size_y / 2])
    return corner, np.array([[0.0, -1.0], [1.0, 0.0]])


def scene_yaw(model, stable_pose: int, pose) -> float:
    """The yaw (rad) about the vertical from stable pose ``stable_pose`` at yaw 0 to ``pose``."""
    R = xyzquat_to_pose(pose)[:3, :3] @ model.stable_poses.transforms[stable_pose][:3, :3].T
    return float(np.arctan2(R[1, 0], R[0, 0]))


def placements(scene, ycb_root=None) -> list[Placement]:
    """Every object of ``scene`` in the sheet's frame (see the module docstring)."""
    from scipy.spatial import ConvexHull

    from ..assets.objects import load_object

    corner, M = corner_frame(scene.table)
    out = []
    for o in scene.objects:
        model = load_object(o.object_id, scene.source, ycb_root)
        T = xyzquat_to_pose(o.pose)
        pts = model.collision_points(T)
        hull = pts[:, :2][ConvexHull(pts[:, :2]).vertices]
        right, away = M @ (np.asarray(o.pose[:2]) - corner)
        out.append(Placement(o.object_id, float(right), float(away), float(np.degrees(scene_yaw(model, o.stable_pose, o.pose))),
                             int(o.stable_pose), (hull - corner) @ M.T))
    return out


def _side_view(ax, model, stable_pose: int, at, size: float) -> None:
    """A small silhouette of the object resting in its stable pose (seen from the front)."""
    from scipy.spatial import ConvexHull

    T = model.stable_poses.transforms[stable_pose]
    pts = model.collision_points(T)
    xz = pts[:, [1, 2]] * np.array([-1.0, 1.0])
    hull = xz[ConvexHull(xz).vertices]
    span = max(np.ptp(hull[:, 0]), np.ptp(hull[:, 1]), 1e-6)
    hull = (hull - [hull[:, 0].mean(), hull[:, 1].min()]) * (size / span) + at
    ax.fill(hull[:, 0] * 100, hull[:, 1] * 100, color="0.55", lw=0)
    ax.plot([(at[0] - size / 2) * 100, (at[0] + size / 2) * 100], [at[1] * 100] * 2, color="0.3", lw=0.6)


def draw_sheet(scene, ycb_root=None):
    """The matplotlib figure of one scene's placement sheet (1:SCALE at 100 %)."""
    from ..assets.objects import load_object

    plt = pyplot()

    t = scene.table
    inch = 0.0254
    margin = 0.30
    fig = plt.figure(figsize=((t.size_y + margin) / SCALE / inch, (t.size_x + margin) / SCALE / inch))
    ax = fig.add_axes([margin / 2 / (t.size_y + margin), margin / 2 / (t.size_x + margin), t.size_y / (t.size_y + margin),
                       t.size_x / (t.size_x + margin)])
    ax.set_xlim(0, t.size_y * 100)
    ax.set_ylim(0, t.size_x * 100)
    ax.set_aspect("equal")
    ax.set_xticks(np.arange(0, t.size_y * 100 + 1e-6, GRID * 100))
    ax.set_yticks(np.arange(0, t.size_x * 100 + 1e-6, GRID * 100))
    ax.tick_params(labelsize=5, length=2)
    ax.grid(color="0.85", lw=0.4)
    ax.set_xlabel("cm to the right of the front-left corner (along the edge nearest the robot)", fontsize=6)
    ax.set_ylabel("cm away from the robot", fontsize=6)
    for p in placements(scene, ycb_root):
        ring = np.vstack([p.outline, p.outline[:1]]) * 100
        ax.fill(ring[:, 0], ring[:, 1], color="#6a9fd4", alpha=0.35, lw=0)
        ax.plot(ring[:, 0], ring[:, 1], color="#1f4e79", lw=0.8)
        ax.plot(p.right * 100, p.away * 100, "+", color="#c00000", ms=5, mew=0.8)
        heading = np.radians(p.yaw_deg)
        ax.plot([p.right * 100, (p.right + 0.03 * np.cos(heading + np.pi / 2)) * 100],
                [p.away * 100, (p.away + 0.03 * np.sin(heading + np.pi / 2)) * 100], color="#c00000", lw=0.6)
        label = f"{p.object_id}\n({p.right * 100:.1f}, {p.away * 100:.1f}) cm\nyaw {p.yaw_deg:.0f} deg, pose {p.stable_pose}"
        top = ring[:, 1].max() / 100
        ax.text(p.right * 100, top * 100 + 1.0, label, fontsize=4.5, ha="center", va="bottom")
        _side_view(ax, load_object(p.object_id, scene.source, ycb_root), p.stable_pose, np.array([ring[:, 0].max() / 100 + 0.035,
                                                                                                  ring[:, 1].min() / 100]), 0.04)
    ax.set_title(f"scene {scene.scene_id} ({scene.robot}, {scene.source}) at 1:{SCALE:g} when printed at 100 %; "
                 f"table {t.size_y * 100:.0f} x {t.size_x * 100:.0f} cm, top at {t.height * 100:.1f} cm; robot below the bottom edge",
                 fontsize=5.5)
    return fig


def save_sheet(scene, out_dir: str | Path, ycb_root=None) -> list[str]:
    """``scene_<id>_placement.png`` (200 dpi) and ``.pdf`` in ``out_dir``; returns their paths."""
    out_dir = Path(out_dir)
    fig = draw_sheet(scene, ycb_root)
    paths = [str(save_figure(fig, out_dir / f"scene_{scene.scene_id:03d}_placement.{ext}", ext, close=False, **kw))
             for ext, kw in (("png", {"dpi": 200, "pil_kwargs": {"compress_level": 1}}), ("pdf", {}))]
    pyplot().close(fig)
    return paths


def placement_stage(scenes, out_dir: str | Path, ycb_root=None, workers: int = 0) -> list[str]:
    """Sheets of every scene and ``placement_sheets.png``, a contact sheet of them all.
    ``workers`` > 1 draws the sheets in that many processes (matplotlib holds the GIL)."""
    return collect_sheets(start_sheets(scenes, out_dir, ycb_root, workers), out_dir)


def start_sheets(scenes, out_dir: str | Path, ycb_root=None, workers: int = 0):
    """Begin drawing the sheets: in worker processes when ``workers`` > 1 (so the caller can do
    other work meanwhile), else at once. Hand the result to ``collect_sheets``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scenes = list(scenes)
    if workers > 1 and len(scenes) > 2:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        pool = ProcessPoolExecutor(min(workers, len(scenes)), mp_context=mp.get_context("spawn"))
        return pool, [pool.submit(save_sheet, s, out_dir, ycb_root) for s in scenes]
    return None, [save_sheet(s, out_dir, ycb_root) for s in scenes]


def collect_sheets(started, out_dir: str | Path) -> list[str]:
    """Wait for ``start_sheets``'s sheets and write ``placement_sheets.png``; returns every path."""
    from PIL import Image

    pool, jobs = started
    try:
        per_scene = [j.result() for j in jobs] if pool is not None else jobs
    finally:
        if pool is not None:
            pool.shutdown()
    out_dir = Path(out_dir)
    written, thumbs = [], []
    for paths in per_scene:
        written += paths
        im = Image.open(paths[0]).convert("RGB")
        thumbs.append(im.resize((400, int(400 * im.height / im.width))))
    if thumbs:
        cols, w, h = 5, thumbs[0].width, max(t.height for t in thumbs)
        sheet = Image.new("RGB", (cols * w, -(-len(thumbs) // cols) * h), (255, 255, 255))
        for i, t in enumerate(thumbs):
            sheet.paste(t, ((i % cols) * w, (i // cols) * h))
        buf = io.BytesIO()
        sheet.save(buf, format="PNG")
        written.append(str(atomic_write_bytes(out_dir / "placement_sheets.png", buf.getvalue())))
    return written

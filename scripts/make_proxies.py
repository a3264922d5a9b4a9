#!/usr/bin/env python
"""Generate the built-in object proxies ``assets/objects/<id>.obj`` from the real objects' sizes.

Each proxy is a union of convex parts (boxes, cylinders, revolved profiles, composite shapes) in
the axes of the YCB scan, centred on its bounding box, so that ``sr_mjx`` runs with no YCB
download. The sizes below were measured once from the google_16k scans (axis-aligned and
yaw-aligned bounding boxes); no scan data is copied. Run: ``python scripts/make_proxies.py``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

OUT = Path(__file__).resolve().parent.parent / "assets" / "objects"
SECTIONS = 24


def hull(points) -> trimesh.Trimesh:
    return trimesh.convex.convex_hull(np.asarray(points, dtype=float))


def box(lo, hi) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(extents=hi - lo, transform=trimesh.transformations.translation_matrix((lo + hi) / 2))


def ring(rx, ry, z, n=SECTIONS, centre=(0.0, 0.0)):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([centre[0] + rx * np.cos(t), centre[1] + ry * np.sin(t), np.full(n, z)], axis=1)


def cylinder_z(r, z0, z1, centre=(0.0, 0.0)):
    return hull(np.vstack([ring(r, r, z0, centre=centre), ring(r, r, z1, centre=centre)]))


def cylinder_along(axis: int, r: float, length: float, centre=(0.0, 0.0, 0.0)):
    c = trimesh.creation.cylinder(radius=r, height=length, sections=SECTIONS)
    if axis == 0:
        c.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    elif axis == 1:
        c.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    c.apply_translation(centre)
    return c


def revolved(profile, sx=1.0, sy=1.0):
    """Convex solid from (radius, z) profile samples, scaled to an ellipse in x/y."""
    return hull(np.vstack([ring(r * sx, r * sy, z) for r, z in profile]))


def shell_sectors(profile_out, profile_in, sectors, bottom_z=None, bottom_r=None):
    """A thin-walled revolved vessel as ``sectors`` convex wall wedges plus a bottom disc."""
    parts = []
    edges = np.linspace(0, 2 * np.pi, sectors + 1)
    for a0, a1 in zip(edges[:-1], edges[1:]):
        t = np.linspace(a0, a1, 4)
        pts = []
        for prof in (profile_out, profile_in):
            for r, z in prof:
                pts += [[r * np.cos(a), r * np.sin(a), z] for a in t]
        parts.append(hull(pts))
    if bottom_z is not None:
        parts.append(cylinder_z(bottom_r, bottom_z[0], bottom_z[1]))
    return parts


def banana():
    chord, sag, r = 0.18, 0.035, 0.0175
    rad = (chord**2 / 4 + sag**2) / (2 * sag)
    half = np.arcsin(chord / 2 / rad)
    angles = np.linspace(-half, half, 6)
    centres = np.stack([rad * np.sin(angles), rad * np.cos(angles) - rad + sag / 2], axis=1)
    parts = []
    for (x0, y0), (x1, y1) in zip(centres[:-1], centres[1:]):
        pts = []
        for x, y in ((x0, y0), (x1, y1)):
            t = np.linspace(0, 2 * np.pi, 12, endpoint=False)
            pts += [[x + r * np.cos(a) * 0.0, y + r * np.cos(a), r * np.sin(a)] for a in t]
            pts += [[x + 0.5 * r * (1 if x1 > x0 else -1), y, 0.0]]
        parts.append(hull(pts))
    return parts


def proxies() -> dict[str, tuple[list[trimesh.Trimesh], float]]:
    """Parts and the yaw (degrees, about z) that aligns each proxy with the scan's axes."""
    bowl_out = [(0.035, 0.0), (0.0805, 0.055)]
    bowl_in = [(0.031, 0.005), (0.0765, 0.055)]
    mug_out = [(0.0465, 0.004), (0.0465, 0.081)]
    mug_in = [(0.0425, 0.004), (0.0425, 0.081)]
    return {
        "003_cracker_box": ([box([-0.036, -0.082, -0.1067], [0.036, 0.082, 0.1067])], 0.0),
        "004_sugar_box": ([box([-0.0247, -0.0471, -0.088], [0.0247, 0.0471, 0.088])], 0.0),
        "005_tomato_soup_can": ([cylinder_z(0.034, 0.0, 0.1019)], 0.0),
        "006_mustard_bottle": (
            [revolved([(1.0, 0.0), (1.0, 0.145), (0.55, 0.168)], sx=0.029, sy=0.048), cylinder_z(0.013, 0.16, 0.1913)],
            65.5,
        ),
        "007_tuna_fish_can": ([cylinder_z(0.0428, 0.0, 0.0335)], 0.0),
        "008_pudding_box": ([box([-0.0565, -0.045, -0.0195], [0.0565, 0.045, 0.0195])], 27.5),
        "009_gelatin_box": ([box([-0.0365, -0.0445, -0.015], [0.0365, 0.0445, 0.015])], 13.0),
        "010_potted_meat_can": ([box([-0.051, -0.0285, -0.0418], [0.051, 0.0285, 0.0418])], 0.0),
        "011_banana": (banana(), 65.5),
        "021_bleach_cleanser": (
            [revolved([(1.0, 0.0), (1.0, 0.19), (0.6, 0.218)], sx=0.051, sy=0.034), cylinder_z(0.016, 0.21, 0.2506)],
            0.0,
        ),
        "024_bowl": (shell_sectors(bowl_out, bowl_in, 6, bottom_z=(0.0, 0.005), bottom_r=0.035), 0.0),
        "025_mug": (
            shell_sectors(mug_out, mug_in, 6, bottom_z=(0.0, 0.006), bottom_r=0.0465)
            + [box([0.0435, -0.006, 0.015], [0.0705, 0.006, 0.066])],
            0.0,
        ),
        "035_power_drill": (
            [
                cylinder_along(0, 0.0285, 0.184, centre=(0.0, 0.065, 0.0)),
                box([-0.035, -0.062, -0.02], [0.005, 0.04, 0.02]),
                box([-0.065, -0.0935, -0.0285], [0.03, -0.06, 0.0285]),
            ],
            1.0,
        ),
        "037_scissors": (
            [
                hull([[0.0, -0.012, -0.004], [0.0, 0.012, -0.004], [0.0, -0.012, 0.004], [0.0, 0.012, 0.004],
                      [0.099, -0.002, -0.002], [0.099, 0.002, 0.002], [0.099, 0.002, -0.002], [0.099, -0.002, 0.002]]),
                box([-0.099, 0.004, -0.0078], [0.0, 0.044, 0.0078]),
                box([-0.099, -0.044, -0.0078], [0.0, -0.004, 0.0078]),
            ],
            90.0,
        ),
        "040_large_marker": ([cylinder_along(1, 0.0097, 0.121)], 0.0),
        "052_extra_large_clamp": (
            [
                box([-0.101, -0.0825, -0.018], [-0.07, 0.0825, 0.018]),
                box([-0.07, 0.05, -0.018], [0.101, 0.0825, 0.018]),
                box([-0.07, -0.01, -0.014], [0.06, 0.02, 0.014]),
                box([0.0, -0.0825, -0.016], [0.101, -0.045, 0.016]),
            ],
            0.0,
        ),
    }


def build(parts: list[trimesh.Trimesh], yaw_deg: float) -> trimesh.Trimesh:
    rot = trimesh.transformations.rotation_matrix(np.radians(yaw_deg), [0, 0, 1])
    moved = []
    for p in parts:
        q = p.copy()
        q.apply_transform(rot)
        moved.append(hull(q.vertices))
    mesh = trimesh.util.concatenate(moved)
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    return mesh


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for object_id, (parts, yaw) in proxies().items():
        mesh = build(parts, yaw)
        header = f"# sr_mjx built-in proxy for {object_id}: {len(parts)} convex parts, generated by scripts/make_proxies.py\n"
        text = trimesh.exchange.obj.export_obj(mesh, include_normals=False, include_texture=False, include_color=False)
        (OUT / f"{object_id}.obj").write_text(header + text)
        print(f"{object_id}: {len(parts)} parts, extents {np.round(mesh.extents, 4).tolist()}")


if __name__ == "__main__":
    main()

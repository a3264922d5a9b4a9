"""Framing of the reference images: for each scene of each given set, whether every object's
projected mesh (its image bounding box) lies inside the frame of the camera the render stage
chooses (the Fetch head framed on the objects, the Panda's fixed camera), and by how many pixels
at the worst vertex. Results to benchmarks/results/reference_framing.json.

    python benchmarks/check_reference_framing.py out/main/scenes_selected.json out/ycb_replica/scenes_replica.json --ycb-root ../shared/ycb
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    from sr_mjx.common.files import atomic_write_json
    from sr_mjx.scenes.files import load_scenes
    from sr_mjx.scenes.images import _object_vertices, scene_view

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene_files", nargs="+")
    ap.add_argument("--ycb-root", default=None)
    args = ap.parse_args()
    out = {"benchmark": "check_reference_framing", "sets": {}}
    for f in args.scene_files:
        scenes, _ = load_scenes(f, ycb_root=args.ycb_root)
        rows = []
        for s in scenes:
            view = scene_view(s, source=s.source, ycb_root=args.ycb_root)
            cam = view.camera
            worst = {}
            for o, body in zip(s.objects, view.world.object_bodies):
                from sr_mjx.assets.objects import load_object

                uv, z = cam.project(_object_vertices(load_object(o.object_id, s.source, args.ycb_root), o.pose))
                border = np.minimum.reduce([uv[:, 0] + 0.5, cam.width - 0.5 - uv[:, 0], uv[:, 1] + 0.5, cam.height - 0.5 - uv[:, 1]])
                worst[o.object_id] = round(float(border.min()), 1) if np.all(z > 0) else -1e9
            rows.append({"scene_id": s.scene_id, "min_margin_px": min(worst.values()), "margins_px": worst, "unframed": view.unframed})
        inside = sum(r["min_margin_px"] >= 0 for r in rows)
        out["sets"][f] = {"scenes": len(rows), "every_object_inside": inside, "worst_margin_px": min(r["min_margin_px"] for r in rows),
                          "rows": rows}
        print(f"{f}: {inside} of {len(rows)} scenes with every object inside the frame; worst margin "
              f"{out['sets'][f]['worst_margin_px']} px; unframed: {[(r['scene_id'], r['unframed']) for r in rows if r['unframed']]}")
    atomic_write_json(ROOT / "benchmarks" / "results" / "reference_framing.json", out)


if __name__ == "__main__":
    main()

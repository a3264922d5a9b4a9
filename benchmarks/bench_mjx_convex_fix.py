#!/usr/bin/env python
"""MJX's box-hull collision distances against native MuJoCo's, with and without sr_mjx's fix of
MJX's convex edge test (``sr_mjx.common.mjx_convex_fix``), per object.

For each object (proxies; the real scans with ``--ycb-root``) and each of its ``--parts`` largest
collision parts, the Fetch's finger pad is pressed 0-1 mm into the part at ``--placements``
random points of its surface (``common.mjx_collision_check``: the pad's closing axis along the
inward normal, a random spin about it, 2 deg of tilt). Native MuJoCo's deepest distance is the
reference; for MJX's upstream code and for the fixed code: placements reported separated
although native sees more than 0.1 mm of penetration (``false_separation``; such a pad gets no
contact force and sinks into the object), and the depth error. Forward kinematics and
collision only; no dynamics.

    python benchmarks/bench_mjx_convex_fix.py [--ycb-root ../shared/ycb] [--placements 512]

Writes benchmarks/results/mjx_convex_fix_<source>.json (after every object; a rerun resumes).
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from sr_mjx.assets.catalogue import object_ids
from sr_mjx.assets.gripper import FETCH_GRIPPER
from sr_mjx.assets.objects import load_object
from sr_mjx.common.files import atomic_write_json, read_json
from sr_mjx.common.mjx import mjx  # noqa: F401  (importing it installs the fix)
from sr_mjx.common.mjx_collision_check import census, mjx_distances, sample_placements
from sr_mjx.common.mjx_convex_fix import installed, upstream_code
from sr_mjx.common.mjx_sat_matmul import gather_code

RESULTS = Path(__file__).resolve().parent / "results"


def _total(rows: list[dict], key: str) -> int:
    return int(sum(r[key] for r in rows))


def object_census(model, n_placements: int, max_parts: int, seed: int = 0) -> dict:
    """Both codes' census summed over the object's largest ``max_parts`` collision parts."""
    pad_half = FETCH_GRIPPER.boxes(FETCH_GRIPPER.max_opening)[0][1]
    parts = sorted(model.collision_parts, key=lambda p: -p.area)[:max_parts]
    rows = {"fixed": [], "upstream": []}
    for i, part in enumerate(parts):
        placements = sample_placements(part, pad_half, n_placements, seed=seed + i)
        with gather_code():  # both arms MJX's gather code, so only the fix differs (not the matmul edge stage too)
            rows["fixed"].append(census(placements, mjx_distances(placements)))
            with upstream_code():
                rows["upstream"].append(census(placements, mjx_distances(placements)))
    out = {"parts": len(model.collision_parts), "parts_checked": len(parts), "hull_vertices": [int(len(p.vertices)) for p in parts]}
    for code, rs in rows.items():
        pen = _total(rs, "penetrating")
        out[code] = {"penetrating": pen, "false_separation": _total(rs, "false_separation"),
                     "false_separation_share": round(_total(rs, "false_separation") / max(1, pen), 4),
                     "depth_error_over_1mm": _total(rs, "depth_error_over_1mm"),
                     "depth_error_mm_p99_worst_part": max(r["depth_error_mm_p99"] or 0.0 for r in rs)}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ycb-root", default=None)
    ap.add_argument("--placements", type=int, default=512)
    ap.add_argument("--parts", type=int, default=4, help="the largest parts checked per object")
    ap.add_argument("--objects", nargs="*", default=object_ids())
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    if not installed():
        raise SystemExit("the MJX convex fix is not installed (SR_MJX_MJX_CONVEX=upstream?): this benchmark compares both codes")
    source = "ycb" if args.ycb_root else "proxy"
    out_path = Path(args.out or RESULTS / f"mjx_convex_fix_{source}.json")
    out = read_json(out_path) if out_path.is_file() else {}
    if out.get("placements_per_part") != args.placements or out.get("parts_per_object") != args.parts:
        out = {"benchmark": "bench_mjx_convex_fix", "source": source, "placements_per_part": args.placements, "parts_per_object": args.parts,
               "pad_half_size_m": FETCH_GRIPPER.boxes(FETCH_GRIPPER.max_opening)[0][1].tolist(), "max_depth_m": 0.001,
               "false_separation": "MJX distance > 0 where native MuJoCo's < -0.1 mm", "objects": {}}
    for oid in args.objects:
        if oid in out["objects"]:
            continue
        t0 = time.perf_counter()
        row = object_census(load_object(oid, source, args.ycb_root), args.placements, args.parts)
        out["objects"][oid] = row | {"seconds": round(time.perf_counter() - t0, 1), "date": time.strftime("%Y-%m-%d")}
        print(oid, {k: row[k] for k in ("parts_checked", "fixed", "upstream")}, flush=True)
        for code in ("fixed", "upstream"):
            rows = [r[code] for r in out["objects"].values()]
            pen = _total(rows, "penetrating")
            out[f"total_{code}"] = {"penetrating": pen, "false_separation": _total(rows, "false_separation"),
                                    "false_separation_share": round(_total(rows, "false_separation") / max(1, pen), 4),
                                    "depth_error_over_1mm": _total(rows, "depth_error_over_1mm")}
        atomic_write_json(out_path, out)
    print("total", {k: out.get(f"total_{k}") for k in ("fixed", "upstream")})


if __name__ == "__main__":
    main()

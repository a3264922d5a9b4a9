#!/usr/bin/env python
"""Does MJX settle scene candidates as native MuJoCo does (issue 17: "MJX settle agreement")?

One settle world (``scenes.settle.SettleWorld``, variant ``mjx``: the model both backends run) of
``--objects`` (default five single-part objects; the scene job's world of all 16 scans did not
compile on MJX within 19 minutes on this CPU, README), candidates from the scene job's own sampler
with footprints allowed to overlap by ``--clearance`` (default -0.015 m: objects push each other,
tip and slide, so verdicts are not all "ok"), settled for the full 0.5 s on both backends
(native's early exit off, so both run the same horizon), judged by ``settle_candidates``'s rules.
Reports the verdict agreement, the rejection reasons, how far MJX's final object positions lie
from native's, and for each candidate the backends judge differently how far each object moved
and turned on each. Native MuJoCo on the native settle world (the scene job's) is reported beside
it.

    python benchmarks/bench_mjx_settle_agreement.py [--ycb-root ../shared/ycb] [--candidates 64]

Writes ``benchmarks/results/mjx_settle_agreement_<source>[_parts][_<tag>][_upstream_faces].json``
(``_parts`` with ``--mjx-geometry parts``, the default: the objects' convex parts in the MJX world
too; none with ``hull``;
``--tag`` names another object set; ``_<rules>``, the MJX step's edge-contact rules
(``--edge-rules``, default the settle's ``segments``; none for MJX's gather code); ``_upstream_faces`` when ``SR_MJX_MJX_FACES=upstream`` keeps
MJX's thinning of hull faces past 20 vertices, ``common.mjx_hull_faces``).
"""
from __future__ import annotations

import argparse
import tempfile
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np
from bench_scenes import stressed_candidates  # this directory is on sys.path when run as a script

from sr_mjx.assets.objects import load_object
from sr_mjx.common.files import atomic_write_json
from sr_mjx.common.mjx import amendments  # importing it installs sr_mjx's MJX fixes unless the environment says otherwise
from sr_mjx.common.mjx_devices import device_count
from sr_mjx.common.mjx_hull_faces import face_vertex_cap
from sr_mjx.common.mjx_sat_matmul import RULES, edge_stage
from sr_mjx.common.mjx_settings import SETTLE, MjxSettings
from sr_mjx.common.poses import quat_angle_deg
from sr_mjx.scenes.sampler import SamplerConfig
from sr_mjx.scenes.settle import SettleConfig, SettleWorld, settle_candidates
from sr_mjx.world.table import TableSpec

RESULTS = Path(__file__).resolve().parent / "results"
SINGLE_PART = ("003_cracker_box", "004_sugar_box", "005_tomato_soup_can", "007_tuna_fish_can", "009_gelatin_box")


def verdicts(sw, c, rows, cfg) -> tuple[np.ndarray, np.ndarray, list[str], float]:
    t0 = time.perf_counter()
    ok, final, why = settle_candidates(sw, c.objects[rows], c.poses[rows], c.yaws[rows], c.xy[rows], cfg)
    return ok, final, [str(r).split(" ")[0] if r != "ok" else "ok" for r in why], time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ycb-root", default=None, help="real scans (default: the proxies)")
    ap.add_argument("--objects", nargs="+", default=list(SINGLE_PART))
    ap.add_argument("--candidates", type=int, default=64)
    ap.add_argument("--clearance", type=float, default=-0.015, help="m between footprints (negative: they may overlap)")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--mjx-geometry", choices=("hull", "parts"), default="parts",
                    help="the MJX settle world's objects: their convex parts (SettleWorld's MJX default, as native has them) or one simplified hull each")
    ap.add_argument("--tag", default="", help="added to the result file's name (another object set, or another MJX amendment the name does not show)")
    ap.add_argument("--mjx-solver", type=int, nargs=2, default=None, metavar=("ITERATIONS", "LS_ITERATIONS"),
                    help="MJX's Newton caps (default: the model's, MuJoCo's 100 / 50); the file name gets _newton<I>_<L>")
    ap.add_argument("--edge-rules", choices=RULES, default=SETTLE.edge_rules,
                    help="the MJX step's edge-contact rules (common.mjx_sat_matmul; default: the settle's, common.mjx_settings.SETTLE); "
                         "the file name gets _<rules> (none for MJX's gather code, SR_MJX_MJX_SAT=upstream)")
    args = ap.parse_args()
    from sr_mjx.scenes.job import load_or_compute_reach

    source = "ycb" if args.ycb_root else "proxy"
    models = [load_object(o, source, args.ycb_root) for o in args.objects]
    table = TableSpec()
    with tempfile.TemporaryDirectory() as tmp:  # the job's reach map (from the user cache when there)
        rmap = load_or_compute_reach(Path(tmp), "fetch", table, 0.01)
    c, rows = stressed_candidates(models, rmap, SamplerConfig(), args.candidates, args.clearance, args.seed)
    full = replace(SettleConfig(), check_every_s=0.0)
    sw_mjx, sw_native = SettleWorld(models, table, "mjx", args.mjx_geometry), SettleWorld(models, table, variant="native")
    ok_n, fin_n, why_n, t_n = verdicts(sw_mjx, c, rows, full)
    ok_job, _, why_job, t_job = verdicts(sw_native, c, rows, full)
    t0 = time.perf_counter()
    settings = MjxSettings(*(args.mjx_solver or (None, None)), edge_rules=args.edge_rules)
    verdicts(sw_mjx, c, rows, replace(full, backend="mjx", seconds=0.004, mjx_settings=settings))  # compile (the same batch size)
    t_compile = time.perf_counter() - t0
    ok_m, fin_m, why_m, t_m = verdicts(sw_mjx, c, rows, replace(full, backend="mjx", mjx_settings=settings))
    stage = edge_stage(settings.edge_rules)
    shift = np.linalg.norm(fin_m[..., :3] - fin_n[..., :3], axis=-1)  # (B, N) m between the backends' final positions
    targets = np.array([sw_mjx.candidate_qpos(c.objects[r], c.poses[r], c.yaws[r], c.xy[r])[1] for r in rows])  # (B, N, 7) resting poses
    moved = {k: (np.linalg.norm(f[..., :3] - targets[..., :3], axis=-1), quat_angle_deg(f[..., [6, 3, 4, 5]], targets[..., [6, 3, 4, 5]]))
             for k, f in (("native", fin_n), ("mjx", fin_m))}  # per object: m from its resting pose, deg turned
    out = {"benchmark": "bench_mjx_settle_agreement", "date": time.strftime("%Y-%m-%d"), "source": source, "objects": args.objects,
           "mjx_object_geometry": args.mjx_geometry,
           "mjx_code": amendments(settings.edge_rules),
           "mjx_solver": {"iterations": args.mjx_solver[0], "ls_iterations": args.mjx_solver[1]} if args.mjx_solver else "the model's (Newton 100 / 50)", "candidates": int(len(rows)), "clearance_m": args.clearance, "seconds": full.seconds, "mjx_devices": device_count(),
           "model": "the settle world's MJX variant on both backends; native also on the native settle world (the scene job's)",
           "verdict_agreement_mjx_vs_native": float(np.mean(ok_m == ok_n)),
           "reason_agreement_mjx_vs_native": float(np.mean(np.array(why_m) == np.array(why_n))),
           "passed": {"native": int(ok_n.sum()), "mjx": int(ok_m.sum()), "native_on_the_job_world": int(ok_job.sum())},
           "native_vs_job_world_verdict_agreement": float(np.mean(ok_n == ok_job)),
           "reasons": {k: dict(sorted(Counter(v).items())) for k, v in (("native", why_n), ("mjx", why_m), ("native_on_the_job_world", why_job))},
           "final_position_gap_m": {"median": float(np.median(shift)), "p95": float(np.percentile(shift, 95)), "max": float(shift.max()),
                                    "median_where_both_passed": float(np.median(shift[ok_m & ok_n])) if np.any(ok_m & ok_n) else None},
           "verdict_disagreements": [
               {"candidate": int(b), "native": why_n[b], "mjx": why_m[b],
                "objects": [{"object": args.objects[o], "pose": int(c.poses[rows[b]][i]),
                             "moved_cm": {k: round(float(moved[k][0][b, i]) * 100, 2) for k in moved},
                             "turned_deg": {k: round(float(moved[k][1][b, i]), 1) for k in moved}}
                            for i, o in enumerate(c.objects[rows[b]])]}
               for b in np.flatnonzero(ok_m != ok_n)],
           "seconds_wall": {"native": round(t_n, 2), "native_job_world": round(t_job, 2), "mjx_compile": round(t_compile, 1), "mjx": round(t_m, 1)}}
    print({k: v for k, v in out.items() if k not in ("objects", "model", "verdict_disagreements")})
    name = f"mjx_settle_agreement_{source}{'' if args.mjx_geometry == 'hull' else '_parts'}{'_' + args.tag if args.tag else ''}"
    name += f"_newton{args.mjx_solver[0]}_{args.mjx_solver[1]}" if args.mjx_solver else ""
    name += f"_{stage}" if stage != "upstream" else ""
    atomic_write_json(RESULTS / f"{name}{'_upstream_faces' if face_vertex_cap() <= 20 else ''}.json", out)


if __name__ == "__main__":
    main()

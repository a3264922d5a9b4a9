#!/usr/bin/env python
"""Two benchmark run directories of the same scenes and pipeline side by side, pick by pick: per
order the pick-and-place and grasping successes, the outcome types (S / PEF / PLF / EF / SIM), the
ADD-S area of every estimate, and each pick whose verdict (type, phase, reason) or grasp changed,
matched by (episode, order index), or that only one of the runs holds (other fields, such as the
poses after a pick or the grasps tried, are not compared). For re-made reports after a change of code: what moved.

    python benchmarks/compare_runs.py --pair OLD_DIR NEW_DIR [--pair ...] [--out FILE.json]
"""
from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

from sr_mjx.bench.poses import estimate_errors, estimates_by_object
from sr_mjx.bench.report import load_run
from sr_mjx.bench.taxonomy import TYPES
from sr_mjx.common.files import atomic_write_json
from sr_mjx.perception.curves import auc


def summary(rows: list[dict]) -> dict:
    by_order = {}
    for order in sorted({r["order"] for r in rows}):
        rs = [r for r in rows if r["order"] == order]
        by_order[order] = {"picks": len(rs), "pick_and_place": sum(r["pick_place_success"] for r in rs),
                           "grasping": sum(r["grasp_success"] for r in rs)}
    types = Counter(r["type"] for r in rows)
    errors = estimate_errors([m for ms in estimates_by_object(rows).values() for m in ms], "add_s_m")  # as ``bench poses`` counts them
    return {"orders": by_order, "types": {t: types.get(t, 0) for t in TYPES},
            "add_s_auc": round(auc(errors), 3) if any(e != float("inf") for e in errors) else None,  # None: no pose estimated (model-free)
            "estimates": len(errors)}


def compare(old_dir: Path, new_dir: Path) -> dict:
    (old_settings, old), (new_settings, new) = load_run(old_dir), load_run(new_dir)
    if old_settings["scenes_sha256"] != new_settings["scenes_sha256"] or old_settings["pipeline"]["name"] != new_settings["pipeline"]["name"]:
        raise SystemExit(f"{old_dir} and {new_dir} are not runs of the same scenes and pipeline")
    key = lambda r: (r["episode"], r["order_index"])  # noqa: E731
    before = {key(r): r for r in old}
    changed = []
    for r in new:
        o = before.get(key(r))
        if o is None:
            changed.append({"episode": r["episode"], "order_index": r["order_index"], "object": r["object"], "only_in": "new"})
            continue
        verdict = lambda x: (x["type"], x["phase"], x["reason"], x["grasp"])  # noqa: E731
        if verdict(o) != verdict(r) or o["object"] != r["object"]:
            changed.append({"episode": r["episode"], "order_index": r["order_index"], "object": r["object"],
                            "old": dict(zip(("type", "phase", "reason", "grasp"), verdict(o))),
                            "new": dict(zip(("type", "phase", "reason", "grasp"), verdict(r))),
                            "target_add_s_m": [o.get("target_add_s_m"), r.get("target_add_s_m")]})
    after = {key(r) for r in new}
    changed += [{"episode": k[0], "order_index": k[1], "object": o["object"], "only_in": "old"} for k, o in before.items() if k not in after]
    return {"old": str(old_dir), "new": str(new_dir), "pipeline": new_settings["pipeline"]["name"],
            "before": summary(old), "after": summary(new), "picks_changed": len(changed), "changes": changed}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pair", nargs=2, action="append", required=True, metavar=("OLD", "NEW"))
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    out = {}
    for old, new in args.pair:
        c = compare(Path(old), Path(new))
        out[Path(new).name] = c
        b, a = c["before"], c["after"]
        fmt = lambda s: " ".join(f"{o}: {v['pick_and_place']}/{v['grasping']}" for o, v in s["orders"].items())  # noqa: E731
        print(f"{Path(new).name}: {fmt(b)} -> {fmt(a)}; types {b['types']} -> {a['types']}; ADD-S AUC {b['add_s_auc']} -> "
              f"{a['add_s_auc']}; {c['picks_changed']} picks changed", flush=True)
    if args.out:
        atomic_write_json(Path(args.out), out)


if __name__ == "__main__":
    main()

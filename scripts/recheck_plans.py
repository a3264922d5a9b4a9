"""Plan every object of every scene of a scene set as `sr-mjx plan` does (the scene job's planner,
grasps and scene reader) and audit every stage trajectory independently
(`sr_mjx.plan.audit`: 0.005 rad steps, mj_forward on the mesh world at zero clearance, the carried
object moved with the hand).

    python scripts/recheck_plans.py --scenes out/scenes/scenes_selected.json [--ycb-root DIR] \
        [--out benchmarks/results/recheck_plans.json]

Prints and writes: picks planned and feasible, states audited, the worst unallowed penetration,
every violation (stage, bodies, depth) and the failure reasons of picks that did not plan.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from sr_mjx.common.files import atomic_write_json
from sr_mjx.plan.audit import Audit, audit_model, audit_pick
from sr_mjx.plan.planner import WorldPlanner
from sr_mjx.scenes.files import load_scenes
from sr_mjx.scenes.pick_plan import PLAN_OPTIONS, plan_scene_object, scene_world

RESULTS = Path(__file__).resolve().parent.parent / "benchmarks" / "results"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", required=True, help="scene-set file")
    ap.add_argument("--grasps", default=None, help="grasp-set directory (default: beside the scene file)")
    ap.add_argument("--ycb-root", default=None)
    ap.add_argument("--out", default=str(RESULTS / "recheck_plans.json"))
    args = ap.parse_args()
    scenes, _ = load_scenes(args.scenes, ycb_root=args.ycb_root)
    gdir = Path(args.grasps) if args.grasps else Path(args.scenes).parent / "grasps"
    total, picks, failed, t0 = Audit(), 0, [], time.perf_counter()
    for s in scenes:
        desc = scene_world(s.robot, s.table.to_dict(), [(o.object_id, o.pose) for o in s.objects], s.source, args.ycb_root)
        planner = WorldPlanner.from_description(desc, **PLAN_OPTIONS)
        model = audit_model(planner.world)
        key = (s.meta.get("chunk", s.scene_id), s.meta.get("index", 0))
        for o in s.objects:
            pick = plan_scene_object(planner, key, o.object_id, o.pose, o.stable_pose, gdir)
            picks += 1
            if not pick.success:
                failed.append({"scene_id": s.scene_id, "object": o.object_id, "stage": pick.failed_stage, "reason": pick.reason[:300]})
                continue
            a = audit_pick(planner.world, pick, o.object_id, model=model)
            total.add(a)
            for v in a.violations:
                print(f"scene {s.scene_id} {o.object_id}: {v[0]} state {v[1]}: {v[2]} / {v[3]} {v[4] * 1000:.1f} mm")
    summary = {"scene_file": str(args.scenes), "picks": picks, "planned": picks - len(failed), "states_audited": total.states,
               "audit_step_rad": 0.005, "worst_penetration_mm": round(total.worst * 1000, 2),
               "violations": [{"stage": v[0], "state": v[1], "bodies": [v[2], v[3]], "depth_mm": round(v[4] * 1000, 2)} for v in total.violations],
               "not_planned": failed, "seconds": round(time.perf_counter() - t0, 1)}
    atomic_write_json(args.out, summary)
    print(json.dumps({k: v for k, v in summary.items() if k not in ("violations", "not_planned")}, indent=1))
    print(f"{len(total.violations)} violating states; {len(failed)} picks not planned")


if __name__ == "__main__":
    main()

#!/usr/bin/env python
"""Supplement D.1 for the Panda: plan (OMPL, `first_feasible_grasp` with no target object) to a
top-down pose 5 cm above each cell of a coarse grid, next to the IK reach map; writes
benchmarks/results/panda_d1_plan.png, panda_d1_ik.png and panda_d1.json (agreement of the two)."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from sr_mjx.assets.robots import get_robot
from sr_mjx.common.plotting import heatmap_png
from sr_mjx.plan.description import WorldDescription
from sr_mjx.plan.parallel import PlanQuery, plan_many
from sr_mjx.plan.poses import top_down_pose
from sr_mjx.reach.map import ReachConfig, compute_reach_map
from sr_mjx.world.table import TableSpec

RESULTS = Path(__file__).resolve().parent.parent / "benchmarks" / "results"

if __name__ == "__main__":
    res = float(sys.argv[1]) if len(sys.argv) > 1 else 0.05
    table = TableSpec()
    rmap = compute_reach_map("panda", table, ReachConfig(resolution=res))
    X, Y = np.meshgrid(rmap.xs, rmap.ys, indexing="ij")
    queries = [PlanQuery("grasp", top_down_pose([x, y, table.top_z + 0.05], 0.0)[None], None, None) for x, y in zip(X.ravel(), Y.ravel())]
    t0 = time.perf_counter()
    out = plan_many(WorldDescription("panda", table.to_dict(), []), queries, workers=2)
    seconds = time.perf_counter() - t0
    planned = np.array([o.success for o in out]).reshape(X.shape)
    ik = rmap.reachable[:, :, 0, 0]  # same height (5 cm) and yaw (0)
    base = get_robot("panda").base_pos[:2]
    heatmap_png(RESULTS / "panda_d1_plan.png", rmap.xs, rmap.ys, planned.astype(float), table, base, title="panda: OMPL plan to 5 cm top-down, yaw 0")
    heatmap_png(RESULTS / "panda_d1_ik.png", rmap.xs, rmap.ys, ik.astype(float), table, base, title="panda: IK + capsule collision, 5 cm, yaw 0")
    summary = {"cells": int(planned.size), "resolution_m": res, "planned": int(planned.sum()), "ik_reachable": int(ik.sum()),
               "agreement": float(np.mean(planned == ik)), "plan_only": int((planned & ~ik).sum()), "ik_only": int((ik & ~planned).sum()),
               "planning_s_2_workers": round(seconds, 1)}
    (RESULTS / "panda_d1.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary, indent=1))

#!/usr/bin/env python
"""How the grasp trials' slipped / missed boundary moves MJX-native agreement: the same trials as
``bench_mjx_agreement.py`` (same ``--grasps``, ``--trials``, ``--seed``), both backends, and at
the close mark of every failed trial the fingers' summed opening (m, from their closed stop at
0) and the nearest finger-object distance (m, native ``mj_geomDistance`` on the collision parts,
capped at 2 cm), so alternative rules for "missed" can be judged on the same states:

- ``touch`` (the trial protocol's rule, ``grasps.trials.classify``): no finger-object contact
  (penetration) at the close mark;
- ``within_<d>mm``: no finger within d mm of the object at the close mark;
- ``opening_<d>mm``: the fingers' summed opening at the close mark under d mm (nothing between
  them).

Successes, unstable and table-collision trials keep their class under every rule, so success
agreement is the same for all of them. Per object and rule: the agreement, and native's and MJX's
missed counts (a rule that calls every failure "slipped" agrees trivially and says nothing).

    python benchmarks/study_outcome_rules.py --ycb-root ../shared/ycb --objects 010_potted_meat_can [...] [--trials 160 --grasps 64 --seed 1]

Writes ``benchmarks/results/outcome_rules_<source>_seed<S>.json`` after every object (a rerun
resumes).
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco
import numpy as np
from bench_mjx_agreement import pose_batches  # this directory is on sys.path when run as a script

from sr_mjx.assets.objects import load_object
from sr_mjx.common.files import atomic_write_json, read_json
from sr_mjx.grasps.trials import OUTCOMES, PROTOCOL, classify, run_mjx, run_native

RESULTS = Path(__file__).resolve().parent / "results"
DIST_CAP_M = 0.02
WITHIN_MM = (1, 2, 3, 5)
OPENING_MM = (0.5, 1, 2, 4)
FAILED = (OUTCOMES.index("slipped"), OUTCOMES.index("missed"))


def close_measures(tw, states: dict, outcomes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per trial, the fingers' summed opening (m) and the nearest finger-object distance (m,
    capped at ``DIST_CAP_M``; negative: penetration) at the close mark; NaN for trials that did
    not fail by slipping or missing."""
    m = tw.model
    d = mujoco.MjData(m)
    opening, gap = np.full(len(outcomes), np.nan), np.full(len(outcomes), np.nan)
    for i in np.flatnonzero(np.isin(outcomes, FAILED)):
        q = states["closed"][0][i]
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        opening[i] = float(q[tw.finger_qadr].sum())
        gap[i] = min(mujoco.mj_geomDistance(m, d, int(f), int(o), DIST_CAP_M, None) for f in tw.finger_geoms for o in tw.object_geoms)
    return opening, gap


def reclassify(outcomes: np.ndarray, opening: np.ndarray, gap: np.ndarray, rule: str) -> np.ndarray:
    """``outcomes`` with every slipped / missed trial re-decided by ``rule``."""
    out = outcomes.copy()
    failed = np.isin(outcomes, FAILED)
    if rule == "touch":
        return out
    kind, mm = rule.rsplit("_", 1)
    limit = float(mm.removesuffix("mm")) * 1e-3
    missed = gap > limit if kind == "within" else opening < limit
    out[failed] = np.where(missed[failed], OUTCOMES.index("missed"), OUTCOMES.index("slipped"))
    return out


RULES = ("touch",) + tuple(f"within_{d}mm" for d in WITHIN_MM) + tuple(f"opening_{d}mm" for d in OPENING_MM)


def object_study(model, n_grasps: int, n_trials: int, seed: int) -> dict:
    per = {"native": [], "mjx": []}
    for tw, batch in pose_batches(model, n_grasps, n_trials, seed):
        for backend, run in (("native", run_native), ("mjx", run_mjx)):
            states = run(tw, batch)
            outcomes = classify(tw, batch, states)
            per[backend].append((outcomes, *close_measures(tw, states, outcomes)))
    joined = {b: [np.concatenate(x) for x in zip(*rows)] for b, rows in per.items()}
    (nat, nat_open, nat_gap), (mjx, mjx_open, mjx_gap) = joined["native"], joined["mjx"]
    rules = {}
    for rule in RULES:
        a, b = reclassify(nat, nat_open, nat_gap, rule), reclassify(mjx, mjx_open, mjx_gap, rule)
        rules[rule] = {"agreeing": int((a == b).sum()), "agreement": round(float((a == b).mean()), 3),
                       "missed_native": int((a == OUTCOMES.index("missed")).sum()), "missed_mjx": int((b == OUTCOMES.index("missed")).sum())}
    swaps = np.flatnonzero((nat != mjx) & np.isin(nat, FAILED) & np.isin(mjx, FAILED))
    mm = lambda x: None if np.isnan(x) else round(float(x) * 1e3, 2)  # noqa: E731
    return {"trials": int(len(nat)), "success_agreeing": int(((nat == 0) == (mjx == 0)).sum()), "rules": rules,
            "slipped_missed_swaps_mm": [{"native": OUTCOMES[nat[i]], "mjx": OUTCOMES[mjx[i]],
                                         "opening_native": mm(nat_open[i]), "opening_mjx": mm(mjx_open[i]),
                                         "gap_native": mm(nat_gap[i]), "gap_mjx": mm(mjx_gap[i])} for i in swaps]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ycb-root", default=None)
    ap.add_argument("--objects", nargs="+", required=True)
    ap.add_argument("--grasps", type=int, default=64)
    ap.add_argument("--trials", type=int, default=160)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    source = "ycb" if args.ycb_root else "proxy"
    path = Path(args.out or RESULTS / f"outcome_rules_{source}_seed{args.seed}.json")
    from sr_mjx.common.mjx_settings import GRASP_TRIALS
    from sr_mjx.world.sim import mjx_float

    header = {"source": source, "protocol": PROTOCOL, "grasps_requested": args.grasps, "trials_requested": args.trials, "seed": args.seed,
              "rules": list(RULES), "distance_cap_m": DIST_CAP_M, "mjx_float": np.dtype(mjx_float()).name,
              "mjx_solver_caps": [GRASP_TRIALS.iterations, GRASP_TRIALS.ls_iterations]}
    out = read_json(path) if path.is_file() else {}
    if any(out.get(k) != v for k, v in header.items()):
        out = {**header, "objects": {}}
    for oid in args.objects:
        if oid in out["objects"]:
            continue
        t0 = time.perf_counter()
        row = object_study(load_object(oid, source, args.ycb_root), args.grasps, args.trials, args.seed)
        out["objects"][oid] = row | {"seconds": round(time.perf_counter() - t0, 1), "date": time.strftime("%Y-%m-%d")}
        print(oid, row["trials"], {r: v["agreement"] for r, v in row["rules"].items()}, flush=True)
        atomic_write_json(path, out)


if __name__ == "__main__":
    main()

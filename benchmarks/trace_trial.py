#!/usr/bin/env python
"""Trace one unperturbed grasp trial: how the object rises, slides against the hand and turns
from the close to the judge, against the lift rule's thresholds (``common.lift_rule``).

The database stores one outcome per trial; this prints what led to it, for comparing a grasp's
trial with the benchmark's executions of the same grasp (their ``rise_m`` and
``slip_after_lift_m`` records are the same two measurements at the same moment, the end of the
lift). Native MuJoCo, the shipped grasp set (``assets/grasps/<source>/``), the trial world of
the grasp protocol in force.

    python benchmarks/trace_trial.py --object 021_bleach_cleanser --pose 0 --grasp 87 [--ycb-root ../shared/ycb]

Writes ``benchmarks/results/trial_trace_<source>_<object>_pose<k>_grasp<g>.json``.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from sr_mjx.assets.gripper import GRIPPERS
from sr_mjx.assets.objects import load_object
from sr_mjx.common.files import atomic_write_json
from sr_mjx.common.lift_rule import HELD_SLIP, LIFT_SHARE
from sr_mjx.common.poses import quat_angle_deg
from sr_mjx.grasps.database import set_filename
from sr_mjx.grasps.grasp_set import GraspSet
from sr_mjx.grasps.trial_world import trial_world
from sr_mjx.grasps.trials import LIFT_M, OUTCOMES, PROTOCOL, _to_hand, make_trials, run_trials
from sr_mjx.world.sim import full_physics_states, native_rollout_states

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def trace(tw, batch, every: int) -> list[dict]:
    """Rise from rest, slip against the hand's grasp point since the close and turn from rest, every
    ``every`` steps from the close to the end of the lift (the judge), of the batch's one trial."""
    m, a = tw.model, tw.object_qadr
    states = native_rollout_states(m, full_physics_states(m, batch.qpos0), batch.ctrl)[0]
    q = states[:, 1 : 1 + m.nq]
    rest, closed, end = (batch.marks[k] for k in ("approached", "closed", "end"))
    steps = sorted(set(range(closed, end + 1, every)) | {end})
    return [{"step": int(k), "t_after_close_s": round((k - closed) * m.opt.timestep, 3),
             "hand_rise_m": round(float(q[k, tw.hand_qadr[2]] - q[closed, tw.hand_qadr[2]]), 4),
             "object_rise_m": round(float(q[k, a + 2] - q[rest, a + 2]), 4),
             "slip_m": round(abs(_to_hand(tw, q[k]) - _to_hand(tw, q[closed])), 4),
             "turn_deg": round(float(quat_angle_deg(q[k, a + 3 : a + 7], q[rest, a + 3 : a + 7])), 1)} for k in steps]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--object", required=True)
    ap.add_argument("--pose", type=int, required=True, help="stable pose index")
    ap.add_argument("--grasp", type=int, required=True, help="index into the shipped grasp set")
    ap.add_argument("--gripper", choices=sorted(GRIPPERS), default="fetch")
    ap.add_argument("--ycb-root", default=None, help="real scans (default: the proxies)")
    ap.add_argument("--every", type=int, default=50, help="steps between printed rows")
    args = ap.parse_args()
    source, gripper = ("ycb" if args.ycb_root else "proxy"), GRIPPERS[args.gripper]
    obj = load_object(args.object, source, args.ycb_root)
    gs = GraspSet.load(ROOT / "assets" / "grasps" / source / set_filename(gripper.name, args.object))
    tw = trial_world(gripper, obj, args.pose, "parts")
    batch = make_trials(tw, gs.poses[[args.grasp]])
    outcome = OUTCOMES[int(run_trials(tw, batch, "native")[0])]
    rows = trace(tw, batch, args.every)
    for r in rows:
        print(r)
    last = rows[-1]
    out = {"study": "trace_trial", "date": time.strftime("%Y-%m-%d"), "source": source, "object": args.object, "gripper": gripper.name,
           "stable_pose": args.pose, "grasp": args.grasp, "protocol": PROTOCOL, "outcome": outcome,
           "stored_exact_success": float(gs.scores[f"exact_success_pose{args.pose}"][args.grasp]),
           "stored_success_rate": float(gs.scores[f"success_rate_pose{args.pose}"][args.grasp]),
           "rule": {"rise_min_m": LIFT_SHARE * LIFT_M, "slip_max_m": HELD_SLIP},
           "at_judge": {k: last[k] for k in ("object_rise_m", "slip_m", "turn_deg")}, "timeline": rows}
    print({k: out[k] for k in ("outcome", "stored_exact_success", "stored_success_rate", "rule", "at_judge")})
    atomic_write_json(RESULTS / f"trial_trace_{source}_{args.object}_pose{args.pose}_grasp{args.grasp}.json", out)


if __name__ == "__main__":
    main()

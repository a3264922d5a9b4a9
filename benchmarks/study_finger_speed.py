#!/usr/bin/env python
"""Grasp trials against the whole robot after the finger-speed fix (issue 18, grasp protocols 4-6).

The execution-calibration study (``study_execution_calibration.py``, protocol 3) found the trial
world 30-43 points more pessimistic than the whole robot under the database's perception noise.
The cause was the finger drive shared by both worlds: the finger target jumped to the squeeze
target, the fingers struck at 1-2 m/s and sank ~6 mm into the object within two steps, and
MuJoCo pushed the hand out of the overlap, off shallow grasps. Protocol 4 moves the finger
reference at the gripper's finger speed (0.05 m/s, the Fetch URDF's limit).

This study takes (object, stable pose, grasp) triples as the calibration study does (offline
grasps a trial-noise benchmark run executed, 8 per stored-score bin): with ``--protocol3-triples``
exactly that study's 39 triples and noise draws (from its report, kept in
``results/calibration_protocol3/``), otherwise those of the current trial-noise report. Per triple:
``n`` trials of the package's own protocol (``grasps.trials``) and the whole robot executing the
planned pick (standoff, approach, close, lift and a 0.2 s hold) with the object displaced by the
same draws, judged the trials' way (protocol 8: the lift rule at the end of the lift, as the benchmark judges;
protocols 3-6: >= 20 cm risen at the end of a 0.2 s hold, touching a finger) and the
benchmark's way. It reports the stored database score next to both, overall, per object and per
score bin. One thread, on the CPU this runs on.

    python benchmarks/study_finger_speed.py --out benchmarks/results/finger_speed.json

Protocol 6's run (2026-12-17): ``--same-triples results/finger_speed_protocol5.json --report
results/calibration_protocol4/selected_model_based_trial_noise`` (the triples of protocol 4's
trial-noise report, as protocol 5's run), with protocol 5's grasp reference as a trial variant.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import study_execution_calibration as C  # noqa: E402  (the triples, draws, planning and robot rollout)


VARIANTS = (("protocol4_lift_0.35s", 0.35, False, 0.0), ("lift_0.7s", 0.7, False, 0.0), ("lift_1.0s_robot_hand", 1.0, True, 0.0),
            ("protocol5_reference_2mm_above_rest", 1.0, False, 0.002))
# trial-world variants measured beside the shipped protocol (6: grasps referenced to the settled
# object; 5: a 1.0 s minimum-jerk lift, as the robot's ~1 s toppra-timed lift, peaking at 0.15 g):
# protocol 4's 0.35 s lift (peaking at 1.2 g), a 0.7 s lift, the robot's hand dynamics at this
# grasp (operational-space mass and servo stiffness, ``robot_hand_at_grasp``) and protocol 5's
# grasp reference, the object's start 2 mm above its rest (the last field: m added to the
# reference's height). Protocol 4's run (results/finger_speed_protocol4.json) measured its shipped
# 0.35 s lift beside 0.7 s, 1.0 s and 0.7 s with the robot hand.


def raised_reference(tw, dz: float):
    """Trial world ``tw`` with its grasp reference ``dz`` m above the settled object (protocol 5's: 0.002)."""
    import dataclasses

    if not dz:
        return tw
    p = list(tw.object_pose)
    p[2] += dz
    return dataclasses.replace(tw, object_pose=tuple(p))


def run_triple(t: dict, n: int) -> dict:
    from sr_mjx.assets.gripper import FETCH_GRIPPER
    from sr_mjx.assets.objects import load_object
    from sr_mjx.bench.execution import ExecutionWorld
    from sr_mjx.grasps import trials as T
    from sr_mjx.grasps.trial_world import trial_world
    from sr_mjx.scenes.grasp_pool import grasp_set_poses

    obj = load_object(t["object"], "proxy")
    g = grasp_set_poses(C.GRASPS, "fetch", t["object"], t["stable_pose"])[0][t["grasp"]]
    tw = trial_world(FETCH_GRIPPER, obj, t["stable_pose"])
    batch = T.make_trials(tw, g[None], C.POS_NOISE, C.YAW_NOISE, n, t["seed"])  # the draws of C.draws(seed, n)
    trial = float((T.run_trials(tw, batch, threads=1) == 0).mean())
    exact = float((T.run_trials(tw, T.make_trials(tw, g[None]), threads=1) == 0).mean())
    row = {"id": t["id"], "object": t["object"], "stored": t["stored"], "trial_noisy": trial, "trial_exact": exact}
    plan = C.plan_triple(t, t["pose"])
    row["planned"] = bool(plan.success)
    if not plan.success:
        row["plan_reason"] = plan.reason
        return row
    ew = ExecutionWorld.build("fetch", t["table"], [(t["object"], "proxy", tuple(t["pose"]))])
    rh = C.robot_hand_at_grasp(ew, plan.stages)
    robot_hand = {"mass": rh["mass_kg"], "inertia": rh["inertia_kgm2"], "kp_lin": rh["kp_lin"], "kp_rot": rh["kp_rot"]}
    variants = {}
    for name, lift_s, hand, dz in VARIANTS:
        w = raised_reference(C.hand_variant(tw, **robot_hand) if hand else tw, dz)
        with C.timeline(LIFT_S=lift_s):
            variants[name] = {"noisy": float((T.run_trials(w, T.make_trials(w, g[None], C.POS_NOISE, C.YAW_NOISE, n, t["seed"]), threads=1) == 0).mean()),
                              "exact": float((T.run_trials(w, T.make_trials(w, g[None]), threads=1) == 0).mean())}
    row["trial_variants"] = variants
    dxy, dyaw = C.draws(t["seed"], n)
    stages = C.retime(plan.stages, {})
    noisy = C.robot_condition(ew, t, stages, C.perturbed_qpos(ew, t["object"], t["pose"], dxy, dyaw))
    exact_r = C.robot_condition(ew, t, stages, [ew.initial_qpos({t["object"]: tuple(t["pose"])})])
    row.update(robot_noisy=float(np.mean(noisy["trial"])), robot_noisy_bench_judge=float(np.mean(noisy["bench"])),
               robot_exact=float(exact_r["trial"][0]), robot_errors=int(noisy["error"]))
    return row


def summarise(rows: list[dict]) -> dict:
    done = [r for r in rows if r.get("planned")]

    def block(rs: list[dict]) -> dict:
        a = np.array([[r["stored"], r["trial_noisy"], r["robot_noisy"]] for r in rs])
        return {"triples": len(rs), "stored": round(float(a[:, 0].mean()), 3), "trial": round(float(a[:, 1].mean()), 3),
                "robot": round(float(a[:, 2].mean()), 3), "mean_abs_gap_trial_robot": round(float(np.abs(a[:, 1] - a[:, 2]).mean()), 3),
                "mean_abs_gap_stored_robot": round(float(np.abs(a[:, 0] - a[:, 2]).mean()), 3)}

    def variant(name: str) -> dict:
        a = np.array([[r["trial_variants"][name]["noisy"], r["robot_noisy"], r["trial_variants"][name]["exact"], r["robot_exact"]] for r in done])
        return {"trial": round(float(a[:, 0].mean()), 3), "robot": round(float(a[:, 1].mean()), 3),
                "mean_abs_gap_trial_robot": round(float(np.abs(a[:, 0] - a[:, 1]).mean()), 3),
                "exact_agreement": round(float((a[:, 2] == a[:, 3]).mean()), 3)}

    a = np.array([[r["trial_exact"], r["robot_exact"]] for r in done])
    shipped = {"exact_agreement": round(float((a[:, 0] == a[:, 1]).mean()), 3)}
    per_obj, per_bin = defaultdict(list), defaultdict(list)
    for r in done:
        per_obj[r["object"]].append(r)
        per_bin[C.bin_of(r["stored"])].append(r)
    return {"overall": {**block(done), **shipped}, "trial_variants": {name: variant(name) for name, *_ in VARIANTS}, "per_object": {k: block(v) for k, v in sorted(per_obj.items())},
            "per_stored_bin": {k: block(v) for k, v in sorted(per_bin.items())}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--per-bin", type=int, default=8)
    ap.add_argument("--draws", type=int, default=20)
    ap.add_argument("--protocol3-triples", action="store_true", help="the calibration study's own triples and draws")
    ap.add_argument("--same-triples", default=None, help="a previous result of this study (JSON): the same triples and noise draws again")
    ap.add_argument("--report", default=None, help="the trial-noise report the triples come from (default: the current one)")
    ap.add_argument("--out", default=None, help="default results/finger_speed[_protocol3_triples].json")
    args = ap.parse_args()
    out_path = Path(args.out) if args.out else HERE / "results" / ("finger_speed_protocol3_triples.json" if args.protocol3_triples else "finger_speed.json")
    import mujoco

    from sr_mjx.grasps.trials import PROTOCOL

    t0 = time.perf_counter()
    before_doc = json.loads((HERE / "results" / "execution_calibration.json").read_text())
    if args.protocol3_triples:
        ids = list(before_doc["per_triple"])  # in the study's order: triple i drew with seed 1000 + 17 i
        pool = {t["id"]: t for t in C.select_triples(10**6, HERE / "results" / "calibration_protocol3" / "selected_model_based_trial_noise")}
        triples = []
        for i, tid in enumerate(ids):
            t = dict(pool[tid], seed=1000 + 17 * i, stored_protocol3=before_doc["per_triple"][tid]["stored"])
            triples.append(t)
    elif args.same_triples:  # select_triples seeds triple i with 1000 + 17 i, in the study's order
        prev = json.loads(Path(args.same_triples).read_text())
        pool = {t["id"]: t for t in C.select_triples(10**6, Path(args.report) if args.report else C.REPORT)}
        triples = [dict(pool[r["id"]], seed=1000 + 17 * i) for i, r in enumerate(prev["triples"])]
    else:
        triples = C.select_triples(args.per_bin, Path(args.report) if args.report else C.REPORT)
    rows = []
    for t in triples:
        rows.append(run_triple(t, args.draws))
        if "stored_protocol3" in t:
            rows[-1]["stored_protocol3"] = t["stored_protocol3"]
        r = rows[-1]
        print(f"{r['id']:34s} stored {r['stored']:.2f}  trial {r['trial_noisy']:.2f}  robot {r.get('robot_noisy', float('nan')):.2f}", flush=True)
    before = before_doc["key_numbers"]
    out = {"study": "grasp trials vs the whole robot after the finger-speed fix (issue 18)", "protocol": PROTOCOL,
           "triples_from": ("the protocol-3 calibration study's own" if args.protocol3_triples else
                            f"those of {args.same_triples}, from {args.report or C.REPORT}" if args.same_triples else
                            f"the trial-noise report {args.report or C.REPORT}"),
           "command": " ".join(["python", *sys.argv]), "machine": {"cpu": platform.machine(), "threads": 1, "mujoco": mujoco.__version__},
           "noise": {"pos_sigma_m_per_axis": C.POS_NOISE, "yaw_sigma_deg": float(np.degrees(C.YAW_NOISE))}, "draws_per_triple": args.draws,
           "judge": ("the benchmark's lift rule (common.lift_rule) at the end of the lift, trials and robot alike" if PROTOCOL >= 8 else
                     "the benchmark's lift rule (common.lift_rule) at the end of the 0.2 s hold after the lift, trials and robot alike"
                     if PROTOCOL >= 7 else "rose >= 0.2 m at the end of the 0.2 s hold after the lift, touching a finger (trials and robot alike)"),
           "before_protocol3": {"stored": before["predicted_stored"], "trial": before["trial_A"], "robot": before["robot_D_trial_noise"],
                                "source": "results/execution_calibration.json"},
           "summary": summarise(rows), "triples": rows, "wall_s": round(time.perf_counter() - t0, 1)}
    out_path.write_text(json.dumps(out, indent=1))
    s = out["summary"]["overall"]
    print(f"overall: stored {s['stored']} trial {s['trial']} robot {s['robot']}; mean |trial - robot| {s['mean_abs_gap_trial_robot']}"
          f" (protocol 3: stored {before['predicted_stored']} trial {before['trial_A']} robot {before['robot_D_trial_noise']})")


if __name__ == "__main__":
    main()

#!/usr/bin/env python
"""Which trial-world changes make the grasp trials agree with the whole robot, pick by pick
(issue 18, grasp protocol 8).

Every offline grasp that the oracle benchmark runs executed (object, the stable pose it rested in,
grasp index, and whether the robot lifted it: ``grasp_success``) is re-tried unperturbed in the
trial world under each variant, and the trial's verdict is compared with the robot's. An oracle
pick's prediction is exactly that unperturbed trial (``exact_success_pose<k>``), so the count of
disagreeing picks is the calibration error of the oracle rows, free of the per-object sampling
noise of a dozen picks.

Variants (one at a time and combined): ``hold_s`` -- seconds the hand holds the lift's top before
the judge (protocols 1-7: 0.2; protocol 8: 0, the moment the benchmark judges its robot's lift);
``coupled`` -- the fingers tied by the whole robot's equality constraint (both real grippers move
their fingers together; the trials' two finger servos are independent); ``close_s`` -- the close
lasting the robot's 2 s (``PickConfig.close_time``, SceneReplica's wait) instead of the
gripper's stroke plus 0.2 s (Fetch 1.2 s, Panda 1.0 s); ``hand`` -- the trial hand given the
whole Fetch's hand dynamics at one planned grasp (``ROBOT_HAND``, from
``study_execution_calibration.robot_hand_at_grasp`` on the YCB drill's grasp 18 in replica scene
39: operational-space mass 11 kg and inertia 0.93 kg m^2, servo stiffness 11.8 kN/m and 895
Nm/rad, where the trial hand's servos have 2 kN/m and 300 Nm/rad; the Fetch's values on the
Panda's rows too, so those rows say little).

The picks are read from report directories (``--reports``) and stored in the output, so a later
run can re-use them (``--picks-from``) after the reports are re-run; grasp poses do not change
between protocols, only their scores.

    python benchmarks/study_trial_variants.py --reports benchmarks/results/reports/<run> ... --out results/trial_variants.json
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

ROBOT_HAND = {"mass": 10.95, "inertia": 0.927, "kp_lin": 11765.0, "kp_rot": 894.5}  # kg, kg m^2, N/m, Nm/rad (docstring)

# name: (coupled fingers, close seconds or None for the trials' own, hold seconds before the judge, the robot's hand)
VARIANTS = {
    "protocol 7 (hold 0.2 s, uncoupled, own close)": (False, None, 0.2, False),
    "protocol 8: judged at the lift's end": (False, None, 0.0, False),
    "coupled fingers": (True, None, 0.2, False),
    "2 s close": (False, 2.0, 0.2, False),
    "coupled + 2 s close": (True, 2.0, 0.2, False),
    "judged at the lift's end + coupled": (True, None, 0.0, False),
    "judged at the lift's end + 2 s close": (False, 2.0, 0.0, False),
    "judged at the lift's end + coupled + 2 s close": (True, 2.0, 0.0, False),
    "judged at the lift's end + the Fetch's hand": (False, None, 0.0, True),
    "judged at the lift's end + coupled + the Fetch's hand": (True, None, 0.0, True),
    "judged at the lift's end + coupled + 2 s close + the Fetch's hand": (True, 2.0, 0.0, True),
}


def report_picks(report: Path) -> dict:
    """The executed offline grasps of one oracle report: its source, robot and picks."""
    run = json.loads((report / "run.json").read_text())
    scenes = json.loads((report / "scenes.json").read_text())
    first = scenes["scenes"][0]
    picks = []
    for line in (report / "picks.jsonl").read_text().splitlines():
        r = json.loads(line)
        if r.get("grasp") and r["grasp"].startswith("offline:") and r.get("predicted_success_exact") is not None:
            picks.append([r["object"], int(r["believed_stable_pose"]), int(r["grasp"].split(":")[1]), bool(r["grasp_success"]),
                          float(r["predicted_success_exact"])])
    return {"report": report.name, "pipeline": run["pipeline"]["name"], "source": first["source"], "robot": first["robot"], "picks": picks}


def trial_verdicts(source: str, robot: str, oid: str, k: int, grasps: list[int], coupled: bool, close_s, hold_s: float,
                   robot_hand: bool = False) -> dict:
    """{grasp: held} for unperturbed trials of ``grasps`` of ``oid`` in stable pose ``k``."""
    import study_execution_calibration as C

    from sr_mjx.assets.gripper import FETCH_GRIPPER, PANDA_GRIPPER
    from sr_mjx.assets.objects import load_object
    from sr_mjx.grasps import trials as T
    from sr_mjx.grasps.database import BUILTIN_DIR
    from sr_mjx.grasps.trial_world import trial_world
    from sr_mjx.scenes.grasp_pool import grasp_set_poses
    from sr_mjx.world.sim import full_physics_states, native_rollout_states, split_state

    gripper = FETCH_GRIPPER if robot == "fetch" else PANDA_GRIPPER
    obj = load_object(oid, source)
    poses, _ = grasp_set_poses(str(BUILTIN_DIR / source), robot, oid, k)
    tw = C.coupled_trial_world(gripper, obj, k) if coupled else trial_world(gripper, obj, k)
    if robot_hand:
        tw = C.hand_variant(tw, **ROBOT_HAND)
    with C.timeline(CLOSE_S=close_s):
        batch = T.make_trials(tw, poses[grasps])
    hold = int(round(hold_s / T.TIMESTEP))
    ctrl = np.concatenate([batch.ctrl, np.repeat(batch.ctrl[:, -1:], hold, axis=1)], axis=1)  # hold the lift's top
    m = tw.model
    states = native_rollout_states(m, full_physics_states(m, batch.qpos0), ctrl, 2)
    marks = dict(batch.marks, end=ctrl.shape[1] - 1)
    out = T.classify(tw, batch, {n: split_state(m, states[:, s]) for n, s in marks.items()})
    return {g: bool(o == 0 and not hit) for g, o, hit in zip(grasps, out, batch.table_hit)}


def study(sets: list[dict]) -> dict:
    results = {}
    for s in sets:
        worlds = defaultdict(set)
        for oid, k, g, *_ in s["picks"]:
            worlds[(oid, k)].add(g)
        rows = {}
        for name, (coupled, close_s, hold_s, hand) in VARIANTS.items():
            verdict = {}
            for (oid, k), gs in sorted(worlds.items()):
                for g, ok in trial_verdicts(s["source"], s["robot"], oid, k, sorted(gs), coupled, close_s, hold_s, hand).items():
                    verdict[(oid, k, g)] = ok
            dis, per = Counter(), defaultdict(lambda: [0, 0, 0])
            for oid, k, g, lifted, _ in s["picks"]:
                p = verdict[(oid, k, g)]
                per[oid][0] += 1
                per[oid][1] += p
                per[oid][2] += lifted
                if p != lifted:
                    dis["trial held, robot did not" if p else "robot held, trial did not"] += 1
            n = len(s["picks"])
            rows[name] = {"disagreeing_picks": sum(dis.values()), **dis, "predicted": round(sum(v[1] for v in per.values()) / n, 3),
                          "observed": round(sum(v[2] for v in per.values()) / n, 3),
                          "objects_within_10_points": sum(abs(v[1] - v[2]) / v[0] <= 0.10 for v in per.values()), "objects": len(per)}
            print(s["report"], name, rows[name], flush=True)
        results[s["report"]] = {"source": s["source"], "robot": s["robot"], "picks": len(s["picks"]), "variants": rows}
    totals = {name: sum(r["variants"][name]["disagreeing_picks"] for r in results.values()) for name in VARIANTS}
    return {"per_report": results, "disagreeing_picks_all_reports": totals, "picks_all_reports": sum(r["picks"] for r in results.values())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reports", nargs="*", default=[], help="oracle report directories (picks.jsonl, run.json, scenes.json)")
    ap.add_argument("--picks-from", default=None, help="a previous output of this study: re-use its picks")
    ap.add_argument("--out", default=str(HERE / "results" / "trial_variants.json"))
    args = ap.parse_args()
    if args.picks_from:
        sets = json.loads(Path(args.picks_from).read_text())["pick_sets"]
    else:
        sets = [report_picks(Path(r)) for r in args.reports]
    if not sets:
        ap.error("give --reports or --picks-from")
    from sr_mjx.grasps.trials import PROTOCOL

    t0 = time.perf_counter()
    out = {"study": "trial_variants", "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "shipped_protocol": PROTOCOL,
           "machine": {"cpus": os.cpu_count(), "platform": platform.platform()},
           "variants": {k: {"coupled": c, "close_s": cs, "hold_s": h, "robot_hand": ROBOT_HAND if rh else None}
                        for k, (c, cs, h, rh) in VARIANTS.items()}}
    out |= study(sets)
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    out["pick_sets"] = sets
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out["disagreeing_picks_all_reports"], indent=1))


if __name__ == "__main__":
    main()

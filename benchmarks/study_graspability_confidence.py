#!/usr/bin/env python
"""What a family-wise confidence would do to the shipped graspability verdicts, without a rebuild.

``grasps.graspability`` checks each candidate with a two-sided 95 % Wilson bound, but takes the
best of up to ``CANDIDATES_PER_POSE`` + 1 candidates and looks again after each of up to
``MAX_CONFIRM_TRIALS / CONFIRM_TRIALS`` rounds, so a pose at the threshold is called graspable far
more often than 2.5 % (``graspable_probability``). A Bonferroni split of a one-sided 5 % over
looks x candidates (16 checks: one-sided 0.3125 %, a two-sided confidence of 99.375 %) bounds it.
This study reports, for both confidences:

- the procedure's exact error at true success rates 0.20 / 0.25 / 0.28 / 0.30 (four candidates
  alike) and its power at 0.35 / 0.40 / 0.50;
- per shipped set (source x gripper), how many graspable verdicts the stored counts of their
  chosen candidate still support at the stricter bound (a lower bound: the rounds would have run
  on for the others, and some would have cleared it with more trials).

    python benchmarks/study_graspability_confidence.py

Writes ``benchmarks/results/graspability_confidence.json``.
"""
from __future__ import annotations

from pathlib import Path

from sr_mjx.common.files import atomic_write_json
from sr_mjx.grasps.database import BUILTIN_DIR
from sr_mjx.grasps.graspability import (
    CANDIDATES_PER_POSE,
    CONFIDENCE,
    CONFIRM_TRIALS,
    MAX_CONFIRM_TRIALS,
    MIN_SUCCESS,
    graspable_probability,
    wilson_interval,
)
from sr_mjx.grasps.grasp_set import GraspSet

RESULTS = Path(__file__).resolve().parent / "results"
CHECKS = (CANDIDATES_PER_POSE + 1) * (MAX_CONFIRM_TRIALS // CONFIRM_TRIALS)
FAMILY_CONFIDENCE = 1.0 - 2.0 * 0.05 / CHECKS  # two-sided level whose one-sided tail is 5 % / checks
RATES = (0.20, 0.25, 0.28, 0.30, 0.35, 0.40, 0.50)


def main() -> dict:
    out = {"study": "graspability_confidence", "min_success": MIN_SUCCESS, "checks_per_pose": CHECKS,
           "confidences": {"shipped": CONFIDENCE, "family_wise": round(FAMILY_CONFIDENCE, 6)}, "procedure": {}, "shipped_sets": {}}
    for name, conf in out["confidences"].items():
        out["procedure"][name] = {f"{r:.2f}": round(graspable_probability([r] * (CANDIDATES_PER_POSE + 1), confidence=conf), 4) for r in RATES}
    for source_dir in sorted(p for p in BUILTIN_DIR.iterdir() if p.is_dir() and p.name in ("proxy", "ycb")):
        for gripper in ("fetch", "panda"):
            graspable = kept = 0
            lost = []
            for path in sorted(source_dir.glob(f"{gripper}_gripper-*.json")):
                gs = GraspSet.load(path)
                for k, p in enumerate(gs.meta["graspability"]["poses"]):
                    if not p["graspable"]:
                        continue
                    graspable += 1
                    lo, _ = wilson_interval(p["successes"], p["trials"], FAMILY_CONFIDENCE)
                    if float(lo) >= MIN_SUCCESS:
                        kept += 1
                    else:
                        lost.append({"object": gs.object_id, "pose": k, "candidate": p["candidate"], "successes": p["successes"],
                                     "trials": p["trials"], "family_lower_bound": round(float(lo), 4)})
            out["shipped_sets"][f"{source_dir.name}_{gripper}"] = {"graspable": graspable, "supported_at_family_confidence": kept, "not_supported": lost}
    atomic_write_json(RESULTS / "graspability_confidence.json", out)
    return out


if __name__ == "__main__":
    r = main()
    for name, probs in r["procedure"].items():
        print(name, r["confidences"][name], probs)
    for key, v in r["shipped_sets"].items():
        print(key, f"{v['supported_at_family_confidence']} of {v['graspable']} graspable verdicts supported;",
              [f"{x['object']} pose {x['pose']} {x['successes']}/{x['trials']}" for x in v["not_supported"]])

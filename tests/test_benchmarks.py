"""The benchmark and maintenance scripts that tests can afford: the GPU benchmark at a tiny batch
on the CPU (so it cannot rot), the trial tracer, the MJX agreement's pooling of samples and the
grasp-digest re-stamp's check."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _tiny_gpu_run(tmp_path, workloads: str) -> dict:
    out = tmp_path / "gpu.json"
    proc = subprocess.run([sys.executable, str(REPO / "benchmarks" / "bench_gpu.py"), "--tiny", "--workloads", workloads, "--out", str(out)],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    report = json.loads(out.read_text())
    assert report["tiny"] and report["device"]["backend"] == "cpu"
    return report


def test_gpu_benchmark_runs_tiny_on_the_cpu(tmp_path):
    report = _tiny_gpu_run(tmp_path, "trials,settle")
    for workload in ("trials", "settle"):
        assert report[workload]["mjx"]["8"]["env_steps_per_s"] > 0
        assert report[workload]["native_cpu"]["env_steps_per_s"] > 0


@pytest.mark.slow
def test_gpu_benchmarks_execution_workload_runs_tiny_on_the_cpu(tmp_path):
    """The whole-robot execution workload (one more robot-world MJX compile: 48 s with a warm cache;
    the MJX execution path itself is tested in ``tests/bench/test_execution.py``)."""
    report = _tiny_gpu_run(tmp_path, "execution")
    assert report["execution"]["mjx"]["8"]["env_steps_per_s"] > 0 and report["execution"]["steps_per_pick"] == 3


def test_trial_trace_at_the_judge_gives_the_trials_verdict(monkeypatch):
    """``trace_trial.trace`` measures what ``grasps.trials.classify`` judges: its last row is the end
    of the lift with the rise and slip ``classify`` computes from the trial's states at its marks,
    and the lift rule on them gives the trial's outcome (the proxy cleanser's grasp 87 in pose 0,
    a hanging grasp the trial fails on both thresholds)."""
    monkeypatch.syspath_prepend(str(REPO / "benchmarks"))
    from trace_trial import trace

    from sr_mjx.assets.gripper import FETCH_GRIPPER
    from sr_mjx.assets.objects import load_object
    from sr_mjx.common.lift_rule import held_through_lift
    from sr_mjx.grasps.database import set_filename
    from sr_mjx.grasps.grasp_set import GraspSet
    from sr_mjx.grasps.trial_world import trial_world
    from sr_mjx.grasps.trials import LIFT_M, OUTCOMES, _to_hand, make_trials, run_native, run_trials

    oid = "021_bleach_cleanser"
    gs = GraspSet.load(REPO / "assets" / "grasps" / "proxy" / set_filename(FETCH_GRIPPER.name, oid))
    tw = trial_world(FETCH_GRIPPER, load_object(oid, "proxy"), 0, "parts")
    batch = make_trials(tw, gs.poses[[87]])
    rows = trace(tw, batch, every=200)
    assert rows[-1]["step"] == batch.marks["end"] and rows[0]["step"] == batch.marks["closed"]
    marks = {k: q[0] for k, (q, _) in run_native(tw, batch).items()}  # qpos at the marks, as classify reads them
    a = tw.object_qadr
    assert rows[-1]["object_rise_m"] == pytest.approx(marks["end"][a + 2] - marks["approached"][a + 2], abs=1e-4)
    assert rows[-1]["slip_m"] == pytest.approx(abs(_to_hand(tw, marks["end"]) - _to_hand(tw, marks["closed"])), abs=1e-4)
    outcome = OUTCOMES[int(run_trials(tw, batch, "native")[0])]
    held = held_through_lift(rows[-1]["object_rise_m"], LIFT_M, rows[-1]["slip_m"], 1)
    assert outcome == ("success" if held else "slipped") and outcome == "slipped"


def _agreement_file(path, seed: int, rows: dict) -> str:
    header = {"source": "ycb", "protocol": 8, "physics": "p", "trials_requested": 48, "grasps_requested": 24, "seed": seed,
              "mjx_convex": "fixed", "mjx_sat_edge_stage": "native_faces"}
    path.write_text(json.dumps({**header, "objects": rows}))
    return str(path)


def test_agreement_pooling_sums_trials_per_object_with_a_wilson_interval(tmp_path, monkeypatch):
    """``bench_mjx_agreement --pool``: two samples' trials and agreeing trials add up per object
    (objects not run are left out), with the pooled share's Wilson 95 % interval; files of another
    setup are refused."""
    monkeypatch.syspath_prepend(str(REPO / "benchmarks"))
    from bench_mjx_agreement import pool

    from sr_mjx.grasps.graspability import wilson_interval

    a = _agreement_file(tmp_path / "a.json", 0, {"x": {"parts": 1, "trials": 40, "agreement": 0.925, "success_agreement": 0.95,
                                                       "disagreements": {"success->slipped": 1, "missed->success": 1, "slipped->missed": 1}},
                                                 "y": {"parts": 32, "trials": 0, "note": "not run"}})
    b = _agreement_file(tmp_path / "b.json", 1, {"x": {"parts": 1, "trials": 120, "agreement": 0.975, "success_agreement": 1.0,
                                                       "disagreements": {"slipped->missed": 2, "missed->slipped": 1}}})
    out = pool([a, b])
    x = out["objects"]["x"]
    assert (x["trials"], x["agreeing"], x["success_agreeing"]) == (160, 37 + 117, 38 + 120) and "y" not in out["objects"]
    lo, hi = wilson_interval(154, 160)
    assert x["wilson95"] == [round(float(lo), 3), round(float(hi), 3)] and out["overall_agreement"] == round(154 / 160, 3)
    other = json.loads(Path(b).read_text()) | {"mjx_sat_edge_stage": "faces"}
    (tmp_path / "c.json").write_text(json.dumps(other))
    with pytest.raises(SystemExit, match="mjx_sat_edge_stage"):
        pool([a, str(tmp_path / "c.json")])


def test_outcome_rules_redecide_only_slipped_and_missed_trials(monkeypatch):
    """``study_outcome_rules.reclassify``: a failed trial is missed when no finger is within the
    rule's distance (or the fingers' opening is under it); other outcomes keep their class."""
    import numpy as np

    monkeypatch.syspath_prepend(str(REPO / "benchmarks"))
    from study_outcome_rules import reclassify

    from sr_mjx.grasps.trials import OUTCOMES

    out = np.array([OUTCOMES.index(o) for o in ("success", "slipped", "missed", "missed", "unstable")])
    opening = np.array([np.nan, 0.0, 0.0, 0.03, np.nan])
    gap = np.array([np.nan, 0.004, 0.001, -0.001, np.nan])
    names = lambda a: [OUTCOMES[i] for i in a]  # noqa: E731
    assert names(reclassify(out, opening, gap, "touch")) == names(out)
    assert names(reclassify(out, opening, gap, "within_3mm")) == ["success", "missed", "slipped", "slipped", "unstable"]
    assert names(reclassify(out, opening, gap, "opening_1mm")) == ["success", "missed", "missed", "slipped", "unstable"]


def test_the_digest_restamp_accepts_only_sets_true_to_the_object(monkeypatch):
    """``scripts/restamp_grasp_digests.py``'s check: a shipped set is current; the same set with
    its version-1 digest may be re-stamped; one whose geometry digest is another object's, or whose
    stored weights are not the object's probabilities, is refused with the reason."""
    import importlib.util

    from sr_mjx.assets.objects import load_object
    from sr_mjx.grasps.database import BUILTIN_DIR, set_filename
    from sr_mjx.grasps.grasp_set import GraspSet

    spec = importlib.util.spec_from_file_location("restamp", REPO / "scripts" / "restamp_grasp_digests.py")
    restamp = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(restamp)
    model = load_object("004_sugar_box", "proxy")
    path = BUILTIN_DIR / "proxy" / set_filename("fetch", model.object_id)
    assert restamp.check(GraspSet.load(path), model, verify=False) == "already current"
    gs = GraspSet.load(path)
    gs.meta["geometry_digest"] = restamp.digest_v1(model)
    assert restamp.check(gs, model, verify=False) is None
    gs.meta["geometry_digest"] = restamp.digest_v1(load_object("003_cracker_box", "proxy"))
    assert "geometry differs" in restamp.check(gs, model, verify=False)
    gs.meta["geometry_digest"] = restamp.digest_v1(model)
    gs.meta["scoring"]["stable_pose_weights"] = gs.meta["scoring"]["stable_pose_weights"][::-1]
    assert "weights" in restamp.check(gs, model, verify=False)

import numpy as np
import pytest

from sr_mjx.assets.gripper import FETCH_GRIPPER
from sr_mjx.assets.objects import load_object
from sr_mjx.common.errors import SrMjxError
from sr_mjx.grasps.graspability import confirm_graspable, graspable_poses, wilson_interval
from sr_mjx.grasps.grasp_set import GraspSet


def test_wilson_interval_matches_the_textbook_values():
    """3 of 10 at 95 %: (0.108, 0.603); 0 of 60: (0, 0.060); no trials: (0, 1)."""
    lo, hi = wilson_interval([3, 0, 0], [10, 60, 0])
    assert lo == pytest.approx([0.1078, 0.0, 0.0], abs=1e-3)
    assert hi == pytest.approx([0.6032, 0.0602, 1.0], abs=1e-3)


def test_more_trials_narrow_the_interval_around_the_same_rate():
    lo10, hi10 = wilson_interval(5, 10)
    lo100, hi100 = wilson_interval(50, 100)
    assert lo10 < lo100 < 0.5 < hi100 < hi10


def _set_with(model, poses, rates_per_pose):
    scores = {f"success_rate_pose{k}": np.asarray(r, float) for k, r in enumerate(rates_per_pose)}
    return GraspSet(model.object_id, "fetch", model.source, np.asarray(poses), np.full(len(poses), 0.05), 0, scores, {})


def test_a_grasp_that_misses_is_not_confirmed_but_the_topdown_grasp_can_be(sugar_grasps):
    """Stage 2 reruns the best stage-1 grasps and the top-down grasp: grasps moved 1 m away from
    the object miss every trial, so a pose is graspable only through a working top-down grasp,
    and the record names it."""
    model = load_object("004_sugar_box", "proxy")
    far = sugar_grasps.poses[:3].copy()
    far[:, :3, 3] += [1.0, 0.0, 0.0]
    gs = _set_with(model, far, [[0.9, 0.8, 0.7]] * len(model.stable_poses))
    record = confirm_graspable(gs, model, FETCH_GRIPPER, trials=20)
    for p in record["poses"]:
        assert p["candidate"] == "topdown" or not p["graspable"]
    standing = int(np.argmax(model.stable_poses.transforms[:, 2, 3]))  # the box upright: top-down works
    assert record["poses"][standing]["graspable"] and record["poses"][standing]["lower_bound"] >= 0.3


def test_graspable_poses_reads_the_stored_verdicts(sugar_grasps):
    model = load_object("004_sugar_box", "proxy")
    gs = _set_with(model, sugar_grasps.poses[:1], [[0.5]])
    gs.meta["graspability"] = {"min_success": 0.3, "confidence": 0.95, "poses": [
        {"graspable": True, "successes": 50, "trials": 60, "lower_bound": 0.7}, {"graspable": False, "successes": 5, "trials": 60, "lower_bound": 0.03},
        {"graspable": True, "successes": 30, "trials": 60, "lower_bound": 0.37}]}
    assert graspable_poses(gs, 3).tolist() == [True, False, True]
    with pytest.raises(SrMjxError, match="decides 3 stable poses, the object has 2"):
        graspable_poses(gs, 2)


def test_a_set_without_a_verdict_is_an_error(sugar_grasps):
    gs = _set_with(load_object("004_sugar_box", "proxy"), sugar_grasps.poses[:1], [[0.5]])
    with pytest.raises(SrMjxError, match="no graspability record"):
        graspable_poses(gs, 3)


def test_the_graspable_set_of_every_proxy_is_the_same_with_another_seed():
    """The shipped proxy sets (Fetch, decided with seed 0) get the same verdict in every stable
    pose when stage 2 is rerun with seed 1 (fresh perturbations): the decisions do not hang on a
    handful of trials."""
    from sr_mjx.assets.catalogue import object_ids
    from sr_mjx.grasps.database import BUILTIN_DIR, set_filename

    changed = []
    for oid in object_ids():
        model = load_object(oid, "proxy")
        gs = GraspSet.load(BUILTIN_DIR / "proxy" / set_filename("fetch", oid))
        before = graspable_poses(gs, len(model.stable_poses)).tolist()
        after = [p["graspable"] for p in confirm_graspable(gs, model, FETCH_GRIPPER, seed=1)["poses"]]
        if before != after:
            changed.append((oid, before, after))
    assert not changed



def test_a_candidate_whose_interval_straddles_the_threshold_gets_more_rounds(sugar_grasps, monkeypatch):
    """Stage 2's rounds, with the trial outcomes scripted per call: 22 of 60 (Wilson 0.26-0.49)
    straddles 0.3, so the candidate gets 60 more and 50 of 120 (0.33-0.51) makes the pose
    graspable; 18 of 60 in every round stays across 0.3 and stops undecided at 240 trials; 0 of
    60 (at most 0.06) is decided at once."""
    import sr_mjx.grasps.graspability as G

    model = load_object("004_sugar_box", "proxy")
    assert len(model.stable_poses) == 3
    gs = _set_with(model, sugar_grasps.poses[:1], [[0.9]] * 3)
    monkeypatch.setattr(G, "_topdown_in_object_frame", lambda *a: None)  # grasp 0 is each pose's one candidate
    script = iter([22, 28, 18, 18, 18, 18, 0])
    calls = []

    def scripted(tw, batch, backend, threads):
        calls.append(len(batch.qpos0))
        return np.where(np.arange(len(batch.qpos0)) < next(script), 0, 1)

    monkeypatch.setattr(G, "run_trials", scripted)
    poses = G.confirm_graspable(gs, model, FETCH_GRIPPER)["poses"]
    assert calls == [60] * 7
    assert [(p["graspable"], p["undecided"], p["successes"], p["trials"], p["rounds"]) for p in poses] == [
        (True, False, 50, 120, 2), (False, True, 72, 240, 4), (False, False, 0, 60, 1)]


def test_the_verdicts_exact_error_rate_is_the_rounds_own_frequency(sugar_grasps, monkeypatch):
    """``graspable_probability`` (a sum over binomial paths) against ``confirm_graspable`` itself
    run 300 times on two candidates whose every trial succeeds with probability 0.32 (drawn at
    random): the loop's share of graspable poses is the exact value within 4 standard errors, and
    both show the rounds and the best-of-candidates choice call such poses graspable far more often
    than one 95 % check of one candidate would (``candidate_clear_probability(..., max_trials=60)``)."""
    import sr_mjx.grasps.graspability as G

    model = load_object("004_sugar_box", "proxy")
    gs = _set_with(model, sugar_grasps.poses[:2], [[0.9, 0.8]] * 3)
    monkeypatch.setattr(G, "_topdown_in_object_frame", lambda *a: None)
    rng = np.random.default_rng(0)
    monkeypatch.setattr(G, "run_trials", lambda tw, batch, backend, threads: np.where(rng.random(len(batch.qpos0)) < 0.32, 0, 1))
    verdicts = [p["graspable"] for _ in range(100) for p in G.confirm_graspable(gs, model, FETCH_GRIPPER)["poses"]]
    exact = G.graspable_probability([0.32, 0.32])
    assert abs(np.mean(verdicts) - exact) < 4 * np.sqrt(exact * (1 - exact) / len(verdicts))
    assert exact > 3 * G.candidate_clear_probability(0.32, max_trials=60)

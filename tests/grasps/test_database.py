import numpy as np
import pytest

import sr_mjx.grasps.database as grasp_db
from sr_mjx.assets.objects import load_object
from sr_mjx.grasps.database import (
    geometry_digest,
    graspable_poses,
    load_or_build,
    set_filename,
)
from sr_mjx.grasps.grasp_set import GraspSet


@pytest.fixture(scope="module")
def sugar():
    return load_object("004_sugar_box", "proxy")


def _fake_set(model, rates_per_pose, topdown=None):
    n = len(rates_per_pose[0])
    scores = {f"success_rate_pose{k}": np.asarray(r, float) for k, r in enumerate(rates_per_pose)}
    scores["success_rate"] = np.mean(list(scores.values()), axis=0)
    from sr_mjx.grasps.trials import PROTOCOL

    meta = {"geometry_digest": geometry_digest(model), "scoring": {"n_perturb": 10, "protocol": PROTOCOL, "exact_trials": n * len(rates_per_pose)}}
    if topdown is not None:
        meta["topdown_success_pose"] = topdown
    meta["graspability"] = {"min_success": 0.3, "confidence": 0.95,
                            "poses": [{"graspable": True, "successes": 60, "trials": 60, "lower_bound": 0.9398} for _ in model.stable_poses.probabilities]}
    return GraspSet(model.object_id, "fetch", model.source, np.tile(np.eye(4), (n, 1, 1)), np.full(n, 0.05), 0, scores, meta)


def test_digest_changes_with_the_geometry(sugar):
    """The digest is stable for the same model and changes when the stable poses change."""
    import dataclasses

    from sr_mjx.assets.stable_poses import StablePoses

    sp = sugar.stable_poses
    moved = StablePoses(sp.transforms + 1e-3, sp.probabilities, sp.tilt_deg)
    assert geometry_digest(sugar) == geometry_digest(sugar)
    assert geometry_digest(dataclasses.replace(sugar, stable_poses=moved)) != geometry_digest(sugar)


def test_digest_changes_with_the_mass_and_the_stable_pose_probabilities(sugar):
    """The trials simulate the mass and ``success_rate`` is weighted by the probabilities: a set
    scored with other values must not match."""
    import dataclasses

    from sr_mjx.assets.stable_poses import StablePoses

    sp = sugar.stable_poses
    reweighted = StablePoses(sp.transforms, sp.probabilities[::-1].copy(), sp.tilt_deg)
    assert geometry_digest(dataclasses.replace(sugar, mass=sugar.mass * 2)) != geometry_digest(sugar)
    assert geometry_digest(dataclasses.replace(sugar, stable_poses=reweighted)) != geometry_digest(sugar)


def test_load_or_build_reuses_a_matching_builtin_and_rebuilds_a_stale_one(sugar, tmp_path, monkeypatch):
    """A built-in set with the model's digest is copied to the job's directory; one with another
    digest, scored by an older trial protocol or without its unperturbed trials is ignored and the
    set is rebuilt."""
    builtin = tmp_path / "builtin"
    good = _fake_set(sugar, [[0.7, 0.6]])
    good.save(builtin / "proxy" / set_filename("fetch", sugar.object_id))
    built = []
    monkeypatch.setattr(grasp_db, "build_scored_set", lambda m, g, *a, **k: built.append(1) or _fake_set(m, [[0.1]]))
    gs, path = load_or_build(sugar, "fetch", tmp_path / "job1", search=(builtin,))
    assert not built and path.is_file() and np.allclose(gs.scores["success_rate"], good.scores["success_rate"])
    stale = _fake_set(sugar, [[0.7, 0.6]])
    stale.meta["geometry_digest"] = "0" * 16
    stale.save(builtin / "proxy" / set_filename("fetch", sugar.object_id))
    gs, _ = load_or_build(sugar, "fetch", tmp_path / "job2", search=(builtin,))
    assert built == [1] and len(gs) == 1
    old_protocol = _fake_set(sugar, [[0.7, 0.6]])
    old_protocol.meta["scoring"]["protocol"] = 1
    old_protocol.save(builtin / "proxy" / set_filename("fetch", sugar.object_id))
    load_or_build(sugar, "fetch", tmp_path / "job3", search=(builtin,))
    assert built == [1, 1]
    no_exact = _fake_set(sugar, [[0.7, 0.6]])
    del no_exact.meta["scoring"]["exact_trials"]
    no_exact.save(builtin / "proxy" / set_filename("fetch", sugar.object_id))
    load_or_build(sugar, "fetch", tmp_path / "job4", search=(builtin,))
    assert built == [1, 1, 1]


@pytest.mark.parametrize("gripper", ["fetch", "panda"])
def test_builtin_proxy_sets_match_the_shipped_proxies(gripper):
    """Every built-in proxy grasp set matches the proxy geometry and the current trial protocol
    (so the scene job reuses it instead of rebuilding); with Fetch every object has a graspable
    stable pose."""
    from sr_mjx.assets.catalogue import object_ids

    for oid in object_ids():
        model = load_object(oid, "proxy")
        gs = GraspSet.load(grasp_db.BUILTIN_DIR / "proxy" / set_filename(gripper, oid))
        assert grasp_db.matches(gs, model, gripper), oid
        if gripper == "fetch":
            assert graspable_poses(gs, len(model.stable_poses)).any(), oid


def test_builtin_ycb_sets_match_the_shared_scans(ycb_root):
    """With the YCB scans present, the built-in YCB sets match them (both grippers)."""
    from sr_mjx.assets.catalogue import object_ids

    for oid in object_ids():
        model = load_object(oid, "ycb", ycb_root)
        for gripper in ("fetch", "panda"):
            gs = GraspSet.load(grasp_db.BUILTIN_DIR / "ycb" / set_filename(gripper, oid))
            assert grasp_db.matches(gs, model, gripper), (oid, gripper)

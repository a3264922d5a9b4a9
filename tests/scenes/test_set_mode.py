"""Set mode (lazy screening): its scenes pass every filter, re-checked here independently of the
job; the same seed gives the same files; its score is at least screening mode's on the same
candidates."""
from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from sr_mjx.scenes.files import load_scenes
from sr_mjx.scenes.set_mode import set_mode

from .helpers import CFG, job_dir, scene_hulls

SMALL = replace(CFG, n_candidates=256, chunk=256, plan_workers=1)
N, COUNTS = 3, (0, 3)


@pytest.fixture(scope="module")
def set_run(tmp_path_factory, coarse_reach_dir):
    d = job_dir(tmp_path_factory.mktemp("set"), coarse_reach_dir, "set")
    summary = set_mode(SMALL, d, N, COUNTS, progress=False)
    return d, summary


def test_set_mode_checks_only_what_it_selects(set_run):
    d, summary = set_run
    assert summary["pool"] > 50 and summary["mode"] == "set"
    assert summary["checked"]["settle"] < summary["pool"] / 4
    assert summary["checked"]["ompl"] <= summary["checked"]["settle"]
    assert summary["checked"]["settle"] >= N + summary["swaps"] + summary["polishing_swaps"]


def test_set_mode_scenes_pass_every_filter_rechecked_independently(set_run):
    """Footprints clear each other on the table, each scene stays put in 0.5 s of native physics
    stepped here, and every object has a whole planned pick (planned again)."""
    from sr_mjx.assets.objects import load_object
    from sr_mjx.scenes.footprints import polygons_overlap_np
    from sr_mjx.scenes.plan_filter import plan_survivor
    from sr_mjx.world.compose import PlacedObject, compose_world

    d, _ = set_run
    scenes, _ = load_scenes(d / "scenes_selected.json")
    assert len(scenes) == N and all(s.filters_passed == ["footprint", "reach", "settle", "ompl"] for s in scenes)
    for s in scenes:
        hulls = scene_hulls(s)
        for i in range(len(hulls)):
            assert s.table.contains_xy(hulls[i]).all()
            for j in range(i + 1, len(hulls)):
                assert not polygons_overlap_np(hulls[i], hulls[j]), (s.scene_id, i, j)
        world = compose_world(None, [PlacedObject(load_object(o.object_id, "proxy"), o.pose) for o in s.objects], s.table)
        data = mujoco.MjData(world.model)
        mujoco.mj_forward(world.model, data)
        start = data.qpos.copy()
        for _ in range(int(0.5 / world.model.opt.timestep)):
            mujoco.mj_step(world.model, data)
        for sl in world.object_qpos_slices():
            assert np.linalg.norm(data.qpos[sl][:3] - start[sl][:3]) < 0.01
        row = {"chunk": s.meta["chunk"], "index": s.meta["index"], "objects": [o.object_id for o in s.objects],
               "poses": [list(o.pose) for o in s.objects], "stable_poses": [o.stable_pose for o in s.objects]}
        verdict = plan_survivor((row, s.robot, "proxy", s.table.to_dict(), str(d / "grasps"), None))
        assert verdict["feasible"], verdict


def test_rerun_checks_nothing_again_and_writes_the_same_file(set_run):
    d, summary = set_run
    before = (d / "scenes_selected.json").read_bytes()
    again = set_mode(SMALL, d, N, COUNTS, resume=True, progress=False)
    assert again["checked"]["this_run"] == {"settle": 0, "ompl": 0}
    assert (d / "scenes_selected.json").read_bytes() == before


def test_a_resume_with_another_selection_seed_is_refused(set_run):
    """The recorded checks belong to the selection search of the job's own seed: a resume with
    another --select-seed is refused, naming both, before any work."""
    from sr_mjx.common.errors import SrMjxError

    d, _ = set_run
    before = (d / "scenes_selected.json").read_bytes()
    with pytest.raises(SrMjxError, match="select-seed 3: it selects with 0"):
        set_mode(SMALL, d, N, COUNTS, seed=3, resume=True, progress=False)
    assert (d / "scenes_selected.json").read_bytes() == before


def test_same_seed_gives_identical_files(set_run, tmp_path, coarse_reach_dir):
    d, _ = set_run
    other = job_dir(tmp_path, coarse_reach_dir, "other")
    set_mode(SMALL, other, N, COUNTS, progress=False)
    assert (other / "scenes_selected.json").read_bytes() == (d / "scenes_selected.json").read_bytes()


def test_set_mode_score_is_at_least_screening_modes(set_run, tmp_path, coarse_reach_dir):
    """Screening mode on the same seed and candidates (every survivor settled and planned) selects
    among fewer scenes; the set mode's score is not lower."""
    from sr_mjx.scenes.job import generate, select_stage
    from sr_mjx.scenes.plan_filter import plan_stage

    _, summary = set_run
    d = job_dir(tmp_path, coarse_reach_dir, "screen")
    cfg = replace(SMALL, max_planned=10**6, plan_workers=2)
    generate(cfg, d, progress=False)
    plan_stage(cfg, d, progress=False)
    screening = select_stage(cfg, d, n=N, count_range=COUNTS, require_plan=True)
    assert summary["score_nats"] >= screening["score_nats"] - 1e-9


def test_a_settle_killed_between_its_two_appends_resumes_without_a_duplicate_survivor(tmp_path, monkeypatch):
    """Killed after the survivors' append and before the verdicts': the resumed settle writes the
    verdict and not the survivor row again, as an uninterrupted run would."""
    import numpy as np

    import sr_mjx.scenes.set_mode as sm
    from sr_mjx.scenes.config import JobConfig

    class Screener:  # every candidate settles where it was put
        def settle_rows(self, rows):
            return np.ones(len(rows), bool), np.tile([0.7, 0, 0.8, 0, 0, 0, 1.0], (len(rows), 5, 1)), ["ok"] * len(rows)

    row = {"chunk": 0, "index": 3, "objects": ["003_cracker_box", "004_sugar_box", "005_tomato_soup_can", "006_mustard_bottle",
                                               "007_tuna_fish_can"], "stable_poses": [0] * 5, "yaws": [0.0] * 5, "cells": [[1, 1]] * 5,
           "xy": [[0.7, 0.0]] * 5}
    real = sm.append_jsonl

    def killed_after_survivors(path, rows):
        real(path, rows)
        if path.name == "survivors.jsonl":
            raise KeyboardInterrupt

    monkeypatch.setattr(sm, "append_jsonl", killed_after_survivors)
    with pytest.raises(KeyboardInterrupt):
        sm._Checks(Screener(), JobConfig(plan_workers=1), tmp_path).settle([row])
    monkeypatch.setattr(sm, "append_jsonl", real)
    sm._Checks(Screener(), JobConfig(plan_workers=1), tmp_path).settle([row])
    assert len((tmp_path / "survivors.jsonl").read_text().splitlines()) == 1
    assert len((tmp_path / "settled.jsonl").read_text().splitlines()) == 1

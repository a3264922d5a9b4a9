"""Benchmark runs on small scenes: outcomes of the failure taxonomy, carried state, resume and
determinism (built-in proxies, Fetch, native physics)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from sr_mjx.bench.pipelines import Pipeline
from sr_mjx.common.errors import SrMjxError
from sr_mjx.grasps.trials import PROTOCOL
from sr_mjx.perception.pose_noise import PoseNoise

from .conftest import CAN, GELATIN, GRASPS as GRASPS_DIR, TUNA, rows_of, run_bench


def first(out):
    return rows_of(out)[0]


def test_unobstructed_object_is_picked_and_placed_with_oracle_perception(oracle_run):
    r = next(r for r in rows_of(oracle_run) if r["object"] == CAN and r["order"] == "nearest_first")
    assert (r["type"], r["grasp_success"], r["pick_place_success"]) == ("S", True, True)
    assert r["target_add_s_m"] == 0.0 and r["rise_m"] > 0.2


def test_every_pick_has_one_record_with_its_taxonomy_fields(oracle_run):
    rows = rows_of(oracle_run)
    assert sorted((r["order"], r["order_index"]) for r in rows) == [("nearest_first", 0), ("nearest_first", 1), ("random", 0), ("random", 1)]
    for r in rows:
        assert r["type"] in ("S", "PEF", "PLF", "EF", "SIM") and r["versions"]["grasp_protocols"]


def test_large_pose_error_is_a_perception_failure(open_file, tmp_path):
    bad = Pipeline("bad_poses", PoseNoise(sigma_xy=0.08, sigma_z=0.0, sigma_rot=0.0))
    r = first(run_bench(open_file, tmp_path, bad).out)
    assert r["target_add_s_m"] > 0.02
    assert r["type"] == "PEF" and r["phase"] == ("during" if r["grasp"] else "pre"), r


def test_object_boxed_in_by_others_is_a_pre_grasp_planning_failure(boxed_file, tmp_path):
    r = first(run_bench(boxed_file, tmp_path, orders="random").out)
    assert (r["object"], r["type"], r["phase"], r["grasp"]) == (TUNA, "PLF", "pre", None)
    assert r["reason"].startswith("no_plan:") and r["grasps_tried"] > 0


def test_too_weak_a_grip_fails_during_the_grasp(open_file, tmp_path):
    r = first(run_bench(open_file, tmp_path, grip_force_scale=0.02).out)
    assert r["grasp"] is not None
    assert (r["type"], r["phase"], r["reason"], r["grasp_success"]) == ("PLF", "during", "failed_to_lift", False)


def test_release_outside_the_dropoff_is_a_post_grasp_execution_failure(open_file, tmp_path):
    r = first(run_bench(open_file, tmp_path, dropoff_pan_shift=0.7).out)
    assert (r["type"], r["phase"], r["reason"], r["grasp_success"]) == ("EF", "post", "released_outside_bin", True)


def test_disturbed_neighbour_stays_where_physics_left_it(open_file, tmp_path):
    from sr_mjx.bench.episodes import EpisodeKey, EpisodeState
    from sr_mjx.bench.run import BenchmarkRun

    run = BenchmarkRun(open_file, tmp_path, "model_based_oracle", orders="nearest_first", grasp_dir="assets/grasps/proxy", workers=1)
    st = EpisodeState.start(EpisodeKey(0, "nearest_first", "model_based_oracle", 0), run.scenes[0])
    moved = st.poses[GELATIN].copy()
    moved[:2] += [0.03, -0.02]
    st.poses[GELATIN] = moved
    reqs, ctx = run._requests([st])
    assert np.allclose(reqs[0].estimates[GELATIN], moved) and np.allclose(ctx[0]["truth"][GELATIN], moved)
    ew = run._world(st.scene)
    assert np.allclose(ew.object_pose(ew.initial_qpos(st.poses), GELATIN), moved)


def test_next_pick_starts_from_the_recorded_poses(oracle_run):
    rows = [r for r in rows_of(oracle_run) if r["order"] == "nearest_first"]
    after_first = rows[0]["poses_after"]
    assert CAN not in after_first and GELATIN in after_first  # the can went to the bin
    assert rows[1]["object"] == GELATIN


def test_same_seed_gives_identical_records(open_file, oracle_run, tmp_path):
    again = run_bench(open_file, tmp_path, orders="nearest_first,random").out
    strip = lambda rows: [{k: v for k, v in r.items() if k != "plan_s"} for r in rows]  # noqa: E731
    assert strip(rows_of(again)) == strip(rows_of(oracle_run))


def test_killed_run_resumes_without_losing_or_repeating_a_pick(open_file, oracle_run, tmp_path, monkeypatch):
    import sr_mjx.bench.run as run_module

    calls = {"n": 0}
    real = run_module.append_jsonl

    def crash_after_first_round(path, rows):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt("killed")
        real(path, rows)

    monkeypatch.setattr(run_module, "append_jsonl", crash_after_first_round)
    with pytest.raises(KeyboardInterrupt):
        run_bench(open_file, tmp_path, orders="nearest_first,random")
    assert len(rows_of(tmp_path)) == 2
    monkeypatch.setattr(run_module, "append_jsonl", real)
    from sr_mjx.bench.run import BenchmarkRun

    BenchmarkRun(open_file, tmp_path, "model_based_oracle", orders="nearest_first,random", grasp_dir="assets/grasps/proxy",
                 workers=1).run(resume=True, progress=False)
    strip = lambda rows: [{k: v for k, v in r.items() if k != "plan_s"} for r in rows]  # noqa: E731
    assert strip(rows_of(tmp_path)) == strip(rows_of(oracle_run))


def test_directory_with_another_run_is_refused(open_file, oracle_run):
    from sr_mjx.bench.run import BenchmarkRun

    with pytest.raises(SrMjxError, match="already holds a benchmark run"):
        BenchmarkRun(open_file, oracle_run, "model_based_oracle", orders="nearest_first,random", grasp_dir="assets/grasps/proxy").run()
    with pytest.raises(SrMjxError, match="other settings.*seeds"):
        BenchmarkRun(open_file, oracle_run, "model_based_oracle", orders="nearest_first,random", seeds=2,
                     grasp_dir="assets/grasps/proxy").run(resume=True)


@pytest.mark.parametrize("mutate, message", [
    (lambda r: r.update(object="003_cracker_box"), "records object '003_cracker_box'"),
    (lambda r: r.update(episode="bogus"), "labelled episode 'bogus'"),
    (lambda r: r["poses_after"].update({"999_nothing": r["poses_after"][next(iter(r["poses_after"]))]}), "999_nothing"),
    (lambda r: r.update(removed_after=["zzz"]), "zzz"),
])
def test_a_record_that_does_not_fit_its_episode_is_refused_on_resume(open_file, oracle_run, tmp_path, mutate, message):
    """Resuming replays the records through the episodes: a record of another object, another
    episode, or objects the scene does not hold is an error naming it, not a silently wrong state."""
    import shutil

    from sr_mjx.bench.run import BenchmarkRun

    run_dir = tmp_path / "run"
    shutil.copytree(oracle_run, run_dir)
    lines = (run_dir / "picks.jsonl").read_text().splitlines()
    first = json.loads(lines[0])
    mutate(first)
    (run_dir / "picks.jsonl").write_text("\n".join([json.dumps(first)] + lines[1:]) + "\n")
    with pytest.raises(SrMjxError, match=message):
        BenchmarkRun(open_file, run_dir, "model_based_oracle", orders="nearest_first,random", grasp_dir=GRASPS_DIR,
                     workers=1).run(resume=True, progress=False)


def test_an_output_path_that_is_a_file_is_refused_naming_it(open_file, tmp_path):
    from sr_mjx.bench.run import BenchmarkRun

    (tmp_path / "afile").write_text("x")
    with pytest.raises(SrMjxError, match="benchmark run directory"):
        BenchmarkRun(open_file, tmp_path / "afile", "model_based_oracle", grasp_dir=GRASPS_DIR).run(progress=False)


def test_grasp_directory_without_a_set_is_refused(open_file, tmp_path):
    from sr_mjx.bench.run import BenchmarkRun

    (tmp_path / "grasps").mkdir()
    with pytest.raises(SrMjxError, match=f"no grasp set for {CAN}"):
        BenchmarkRun(open_file, tmp_path / "run", "model_based_oracle", grasp_dir=tmp_path / "grasps").run()


def test_run_settings_are_written(oracle_run):
    s = json.loads((oracle_run / "run.json").read_text())
    assert s["pipeline"]["name"] == "model_based_oracle" and s["orders"] == ["nearest_first", "random"] and s["threshold_m"] == 0.02


def test_panda_episode_runs_through_the_benchmark(tmp_path):
    from .conftest import open_scene
    from .helpers import write_scenes

    sc = open_scene()
    sc.robot = "panda"
    f = write_scenes(tmp_path / "panda.json", [sc])
    rows = rows_of(run_bench(f, tmp_path / "run").out)
    assert [r["object"] for r in rows] == [CAN, GELATIN]
    assert rows[0]["versions"]["grasp_protocols"] == {f"panda/proxy/{CAN}": PROTOCOL, f"panda/proxy/{GELATIN}": PROTOCOL}
    assert all(r["grasp"] and r["grasp_success"] for r in rows) and any(r["type"] == "S" for r in rows)


def test_model_free_top_down_picks_from_the_partial_cloud(open_file, tmp_path):
    r = first(run_bench(open_file, tmp_path, "model_free_topdown").out)
    assert (r["object"], r["grasp"], r["type"]) == (CAN, "topdown", "S")
    assert r["estimates"][CAN]["pixels"] > 500 and r["estimates"][CAN]["add_s_m"] is None


def test_panda_model_free_top_down_episode(tmp_path):
    from .conftest import open_scene
    from .helpers import write_scenes

    sc = open_scene()
    sc.robot = "panda"
    f = write_scenes(tmp_path / "panda.json", [sc])
    rows = rows_of(run_bench(f, tmp_path / "run", "model_free_topdown").out)
    assert [r["object"] for r in rows] == [CAN, GELATIN]
    assert all(r["estimates"][r["object"]]["pixels"] > 300 for r in rows)
    assert rows[0]["grasp"] == "topdown" and rows[0]["type"] == "S"


def test_occlusion_scaled_noise_misses_a_hidden_target_and_records_visibility(boxed_file, tmp_path):
    """The boxed-in tuna can is not visible at all from the head: the visibility-scaled preset
    misses it (a pre-grasp perception failure) and every estimate carries its visible fraction."""
    rows = rows_of(run_bench(boxed_file, tmp_path, "model_based_noisy_occluded", orders="random").out)
    r = rows[0]
    assert r["object"] == TUNA and r["target_missed"] and (r["type"], r["phase"]) == ("PEF", "pre")
    assert r["estimates"][TUNA]["visible_fraction"] == 0.0 and r["estimates"]["003_cracker_box"]["visible_fraction"] > 0.9


def test_later_picks_record_the_database_prediction_for_the_pose_the_target_rests_in(oracle_run):
    """The second pick's target crept a fraction of a millimetre during the first pick; it still
    rests in its stable pose, so its executed offline grasp carries the database's predictions
    (under the trial noise, and the unperturbed trial's outcome)."""
    rows = [r for r in rows_of(oracle_run) if r["order_index"] == 1 and (r["grasp"] or "").startswith("offline:")]
    assert rows and all(r["predicted_success"] is not None and r["predicted_success_exact"] in (0.0, 1.0) for r in rows)

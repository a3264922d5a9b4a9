"""The scene job: filter counts add up, a resumed run equals an uninterrupted one, same seed same files."""
import pytest

from sr_mjx.common.errors import SrMjxError
from sr_mjx.common.jsonl import read_jsonl
from sr_mjx.scenes.files import load_scenes
from sr_mjx.scenes.job import generate, select_stage

from .helpers import CFG, job_dir


def test_filter_counts_add_up(full_run):
    """Every sampled candidate is counted once: rejected by one filter or surviving."""
    d, c = full_run
    assert c["sampled"] == CFG.n_candidates
    assert c["rejected_footprint"] + c["rejected_reach"] + c["rejected_settle"] + c["survivors"] == c["sampled"]
    assert c["passed_settle"] == c["survivors"] > 20


def test_resumed_run_matches_uninterrupted(full_run, tmp_path, coarse_reach_dir):
    """A run stopped after one chunk and resumed gives exactly the uninterrupted survivors."""
    d, _ = full_run
    r = job_dir(tmp_path, coarse_reach_dir, "resumed")
    generate(CFG, r, progress=False, stop_after_chunks=1)
    assert len(read_jsonl(r / "progress.jsonl")) == 1
    with open(r / "survivors.jsonl", "a") as f:  # a crash mid-write leaves a torn line
        f.write('{"chunk": 1, "index"')
    generate(CFG, r, resume=True, progress=False)
    key = lambda rows: sorted((x["chunk"], x["index"], tuple(x["objects"])) for x in rows)  # noqa: E731
    assert key(read_jsonl(r / "survivors.jsonl")) == key(read_jsonl(d / "survivors.jsonl"))


def test_same_seed_identical_scene_files(full_run, tmp_path, coarse_reach_dir):
    """Two runs with the same seed write identical selected scene files."""
    d, _ = full_run
    other = job_dir(tmp_path, coarse_reach_dir, "again")
    generate(CFG, other, progress=False)
    a = select_stage(CFG, d, n=6, count_range=(0, 4), require_plan=False)
    b = select_stage(CFG, other, n=6, count_range=(0, 4), require_plan=False)
    assert a["score_nats"] == b["score_nats"]
    assert (d / "scenes_selected.json").read_text() == (other / "scenes_selected.json").read_text()


def test_selected_scenes_are_valid_files(full_run):
    """The selected set loads through the validating loader (objects on the table, orders match)."""
    d, _ = full_run
    select_stage(CFG, d, n=6, count_range=(0, 4), require_plan=False)
    scenes, header = load_scenes(d / "scenes_selected.json")
    assert len(scenes) == 6 and all(len(s.objects) == 5 for s in scenes)


def test_panda_chain_runs_through_selection_and_rendering(tmp_path):
    """The Panda through the scene chain on a small job: its own reach map, screening, the whole-pick
    OMPL filter, a selection and reference images from its fixed external camera."""
    from sr_mjx.scenes.config import JobConfig
    from sr_mjx.scenes.images import render_stage
    from sr_mjx.scenes.job import generate, select_stage
    from sr_mjx.scenes.plan_filter import plan_stage

    cfg = JobConfig(robot="panda", n_candidates=256, chunk=256, seed=5, reach_resolution=0.04, max_planned=12, plan_workers=1)
    counts = generate(cfg, tmp_path, progress=False)
    assert counts["survivors"] > 0
    plan_stage(cfg, tmp_path, progress=False)
    select_stage(cfg, tmp_path, n=1, count_range=(0, 1), require_plan=True)
    scenes, _ = load_scenes(tmp_path / "scenes_selected.json")
    assert scenes and all(s.robot == "panda" and "ompl" in s.filters_passed for s in scenes)
    written = render_stage(tmp_path / "scenes_selected.json", tmp_path / "images")
    assert any(p.endswith("rgb.png") for p in written)


def test_shipped_reach_maps_match_the_current_code(tmp_path, monkeypatch):
    """The Fetch and Panda maps of the default table at 1 cm ship under today's key (else a first
    run recomputes them: rerun scripts/make_builtin_caches.py)."""
    from sr_mjx.reach.map import ReachConfig
    from sr_mjx.scenes.job import BUILTIN_REACH_DIR, reach_cache_key
    from sr_mjx.world.table import TableSpec

    for robot in ("fetch", "panda"):
        name = f"{robot}-{reach_cache_key(robot, TableSpec(), ReachConfig(resolution=0.01))}"
        assert (BUILTIN_REACH_DIR / f"{name}.npz").is_file(), f"no shipped {robot} reach map for the current code"


def test_a_new_job_in_a_directory_with_an_earlier_one_is_refused_not_deleted(full_run):
    """A rerun that forgot --resume keeps the finished work: the call is refused, the files stay."""
    d, _ = full_run
    before = (d / "survivors.jsonl").read_text()
    with pytest.raises(SrMjxError, match="already holds a scene job.*--resume"):
        generate(CFG, d, progress=False)
    assert (d / "survivors.jsonl").read_text() == before


def test_resuming_progress_files_without_their_job_file_is_refused(tmp_path, coarse_reach_dir):
    r = job_dir(tmp_path, coarse_reach_dir, "orphan")
    (r / "progress.jsonl").write_text('{"chunk": 0}\n')
    with pytest.raises(SrMjxError, match="without job.json"):
        generate(CFG, r, resume=True, progress=False)
    assert (r / "progress.jsonl").read_text() == '{"chunk": 0}\n'


def test_resuming_a_job_of_another_sampler_version_is_refused(full_run, tmp_path):
    """A job.json from before the sampler's version was recorded (version 1) is not resumed with
    today's sampler: the candidates would mix two distributions."""
    import json
    import shutil

    d, _ = full_run
    old = shutil.copytree(d, tmp_path / "old_sampler")
    header = json.loads((old / "job.json").read_text())
    assert header.pop("sampler") >= 2
    (old / "job.json").write_text(json.dumps(header))
    with pytest.raises(SrMjxError, match="sampler version 1"):
        generate(CFG, old, resume=True, progress=False)


def test_resuming_a_set_mode_job_as_a_screening_run_is_refused_and_keeps_its_work(full_run, tmp_path):
    """A set-mode job writes no progress.jsonl: a screening resume would take every chunk as
    unfinished and empty survivors.jsonl. It is refused, naming the mode, and nothing changes."""
    import json
    import shutil

    d, _ = full_run
    set_job = shutil.copytree(d, tmp_path / "set_job")
    header = json.loads((set_job / "job.json").read_text())
    assert header["mode"] == "screening"
    (set_job / "job.json").write_text(json.dumps({**header, "mode": "set"}))
    (set_job / "progress.jsonl").unlink()
    before = (set_job / "survivors.jsonl").read_text()
    with pytest.raises(SrMjxError, match="set-mode job .* screening-mode run"):
        generate(CFG, set_job, resume=True, progress=False)
    assert (set_job / "survivors.jsonl").read_text() == before

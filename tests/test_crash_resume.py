"""Fault injection: a long run killed with SIGKILL in the middle of a durable write
(``SR_MJX_KILL_AT_WRITE=k``, see ``sr_mjx.common.files``) and then resumed ends with the same files
as an uninterrupted run: nothing lost, nothing duplicated. The default suite kills at one write of
each kind; ``-m slow`` kills at every write."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

JOB = "JobConfig(n_candidates=700, chunk=256, seed=3, reach_resolution=0.04)"
GENERATE = f"""
import sys
from sr_mjx.scenes.config import JobConfig
from sr_mjx.scenes.job import generate
generate({JOB}, sys.argv[1], resume=sys.argv[2] == "1", progress=False)
"""
PLAN = f"""
import sys
from dataclasses import replace
from sr_mjx.scenes.config import JobConfig
from sr_mjx.scenes.plan_filter import plan_stage
plan_stage(replace({JOB}, max_planned=6, plan_workers=1), sys.argv[1], progress=False)
"""
# generate writes job.json (1), copies 16 built-in grasp sets (2-17), then per chunk appends the
# survivors and the progress line (18-23); plan appends one verdict per scene (1-6)
GENERATE_POINTS = [1, 2, 17, 18, 19, 22, 23]
PLAN_POINTS = [1, 3, 6]
TIMINGS = ("sample_s", "settle_s", "seconds")


def _run(code: str, out: Path, resume: bool, kill_at: int | None = None) -> int:
    env = {k: v for k, v in os.environ.items() if k != "SR_MJX_KILL_AT_WRITE"}
    if kill_at is not None:
        env["SR_MJX_KILL_AT_WRITE"] = str(kill_at)
    return subprocess.run([sys.executable, "-c", code, str(out), "1" if resume else "0"], env=env, capture_output=True,
                          timeout=600).returncode


def _content(out: Path, name: str) -> list:
    """The rows of a JSONL file without their timings (which differ from run to run)."""
    rows = [json.loads(line) for line in (out / name).read_text().splitlines()]

    def strip(v):
        if isinstance(v, dict):
            return {k: strip(x) for k, x in v.items() if k not in TIMINGS}
        return v

    return [strip(r) for r in rows]


def _fresh(tmp: Path, name: str, reach_dir: Path) -> Path:
    d = tmp / name
    d.mkdir()
    for f in reach_dir.iterdir():
        shutil.copy(f, d / f.name)
    return d


@pytest.fixture(scope="module")
def reference(tmp_path_factory, coarse_reach_dir):
    """An uninterrupted generate + plan run, in subprocesses like the killed ones."""
    d = _fresh(tmp_path_factory.mktemp("crash"), "reference", coarse_reach_dir)
    assert _run(GENERATE, d, False) == 0
    planned = tmp_path_factory.mktemp("crash") / "planned"
    shutil.copytree(d, planned)
    assert _run(PLAN, planned, False) == 0
    return d, planned


def _assert_same(out: Path, ref: Path, files) -> None:
    for name in files:
        assert _content(out, name) == _content(ref, name), name
    assert json.loads((out / "job.json").read_text()) == json.loads((ref / "job.json").read_text())


def _kill_then_resume(code: str, out: Path, kill_at: int) -> None:
    rc = _run(code, out, False, kill_at)
    assert rc == -signal.SIGKILL, f"the run was not killed at write {kill_at} (exit {rc})"
    assert _run(code, out, True) == 0


@pytest.mark.parametrize("kill_at", GENERATE_POINTS)
def test_generate_killed_at_a_write_resumes_to_the_same_files(kill_at, reference, tmp_path, coarse_reach_dir):
    """``scenes generate`` killed in its k-th write, then resumed, equals the uninterrupted run."""
    out = _fresh(tmp_path, "killed", coarse_reach_dir)
    _kill_then_resume(GENERATE, out, kill_at)
    _assert_same(out, reference[0], ("survivors.jsonl", "progress.jsonl"))


def test_resume_killed_while_rewriting_survivors_loses_nothing(reference, tmp_path, coarse_reach_dir):
    """A resume killed while it repairs and rewrites ``survivors.jsonl`` (torn by a first kill in
    the middle of an append) loses no survivor: a third run ends with the uninterrupted files."""
    out = _fresh(tmp_path, "killed", coarse_reach_dir)
    assert _run(GENERATE, out, False, kill_at=20) == -signal.SIGKILL  # torn survivors append of chunk 1
    assert _run(GENERATE, out, True, kill_at=1) == -signal.SIGKILL  # the resume dies repairing that file
    assert _run(GENERATE, out, True) == 0
    _assert_same(out, reference[0], ("survivors.jsonl", "progress.jsonl"))


@pytest.mark.parametrize("kill_at", PLAN_POINTS)
def test_plan_killed_at_a_write_resumes_to_the_same_verdicts(kill_at, reference, tmp_path):
    """``scenes plan`` killed in its k-th verdict append, then resumed, has the same verdicts."""
    out = tmp_path / "planned"
    shutil.copytree(reference[0], out)
    _kill_then_resume(PLAN, out, kill_at)
    _assert_same(out, reference[1], ("planned.jsonl",))


@pytest.mark.slow
@pytest.mark.parametrize("kill_at", range(1, 24))
def test_generate_killed_at_every_write(kill_at, reference, tmp_path, coarse_reach_dir):
    """The same as the default test, at every write point of ``scenes generate``."""
    out = _fresh(tmp_path, "killed", coarse_reach_dir)
    _kill_then_resume(GENERATE, out, kill_at)
    _assert_same(out, reference[0], ("survivors.jsonl", "progress.jsonl"))

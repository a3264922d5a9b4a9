"""A run's settings file and timing file: what was written reads back, and a file sr_mjx did not
write (a missing key, a wrong type) is refused naming the field, not half-read."""
from __future__ import annotations

import json

import pytest

from sr_mjx.bench.settings import RunSettings, Timing, read_run_settings
from sr_mjx.common.errors import FileFormatError

SETTINGS = RunSettings(scenes="s.json", scenes_sha256="ab" * 32, pipeline={
    "name": "model_based_oracle", "perception": {"sigma_xy_m": 0.0}, "grasps": "model_based", "standoff_m": 0.1,
    "max_grasps": None, "topdown": True, "description": ""}, orders=("nearest_first", "random"), seeds=1)


def _run_dir(tmp_path, doc) -> object:
    (tmp_path / "run.json").write_text(json.dumps(doc))
    return tmp_path


def test_written_settings_read_back(tmp_path):
    assert read_run_settings(_run_dir(tmp_path, SETTINGS.to_dict())) == SETTINGS.to_dict()


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.pop("scenes"), "missing key.*scenes"),
    (lambda d: d.update(pipeline="x"), "pipeline: expected an object"),
    (lambda d: d.update(orders=[]), "orders: expected 1"),
    (lambda d: d.update(seeds=0), "seeds: 0 is outside"),
    (lambda d: d.update(format="something"), "not an sr_mjx benchmark run file"),
    (lambda d: d["pipeline"].pop("name"), "pipeline: missing key"),
])
def test_a_malformed_run_file_is_refused_naming_the_field(tmp_path, mutate, message):
    doc = SETTINGS.to_dict()
    mutate(doc)
    with pytest.raises(FileFormatError, match=message):
        read_run_settings(_run_dir(tmp_path, doc))


def test_a_run_file_that_is_a_list_is_refused(tmp_path):
    with pytest.raises(FileFormatError, match="not an sr_mjx benchmark run file"):
        read_run_settings(_run_dir(tmp_path, []))


def test_written_timings_read_back(tmp_path):
    t = Timing(perception=1.5, planning=2.0, picks=4, rounds=2, sessions=[{"picks": 4, "wall_s": 3.5}])
    (tmp_path / "timing.json").write_text(json.dumps(t.to_dict()))
    assert Timing.load(tmp_path / "timing.json") == t


@pytest.mark.parametrize("doc, message", [
    ([], "expected an object"), ({"seconds": "x"}, "seconds: expected an object"), ({"picks": "abc"}, "picks: expected an integer"),
    ({"sessions": 5}, "sessions: expected a list"), ({"picks": -5}, "picks: -5 is outside"),
    ({"seconds": {"planning": -3}}, "planning: -3"), ({"other": 1}, "unknown key"),
])
def test_a_malformed_timing_file_is_refused_naming_the_field(tmp_path, doc, message):
    (tmp_path / "timing.json").write_text(json.dumps(doc))
    with pytest.raises(FileFormatError, match=message):
        Timing.load(tmp_path / "timing.json")

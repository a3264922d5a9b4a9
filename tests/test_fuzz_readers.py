"""Property-based fuzzing of every project-file reader: at least 1,000 generated malformed inputs
per reader (truncations, wrong types, NaN / inf / huge numbers, missing and extra keys, binary
garbage, deep nesting, and for scenes physically impossible poses), each built to be invalid.
Every one must raise the project's ``FileFormatError`` (never another exception, never silent
acceptance). With ``SR_MJX_FUZZ_REPORT=FILE`` the counts per reader are written to FILE as JSON."""
from __future__ import annotations

import copy
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sr_mjx.common.errors import FileFormatError

EXAMPLES = 1000
COUNTS: dict[str, dict[str, int]] = {}
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much,
                                           HealthCheck.data_too_large])


@pytest.fixture(scope="module", autouse=True)
def report():
    yield
    path = os.environ.get("SR_MJX_FUZZ_REPORT")
    if path:
        Path(path).write_text(json.dumps(COUNTS, indent=1))


# -- generic JSON mutations, each guaranteed to make a strict reader fail ---------------------

def _paths(doc, free, optional, prefix=()):  # noqa: C901
    """(path, value) of every node, skipping free-form sub-trees; optional keys marked."""
    out = []
    if isinstance(doc, dict):
        for k, v in doc.items():
            p = prefix + (k,)
            if _matches(p, free):
                continue
            out.append((p, v, _matches(p, optional)))
            out.extend(_paths(v, free, optional, p))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            p = prefix + (i,)
            out.append((p, v, True))  # list entries may be deleted validly: never delete them
            out.extend(_paths(v, free, optional, p))
    return out


def _matches(path, patterns) -> bool:
    """Patterns are tuples where "*" matches any key or index."""
    return any(len(path) == len(pat) and all(a == "*" or a == b for a, b in zip(pat, path)) for pat in patterns)


def _set(doc, path, value):
    obj = doc
    for k in path[:-1]:
        obj = obj[k]
    obj[path[-1]] = value


def _wrong_type(value):
    """Values whose JSON type differs from ``value``'s (bool is not a number here)."""
    options = ["text", [1, 2], {"k": 1}, None, True]
    if isinstance(value, str):
        options = [1.5, [1], {"k": 1}, None, False]
    elif isinstance(value, bool):
        options = ["true", 1.5, [1], None]
    elif isinstance(value, (int, float)):
        options = ["1", [1.0], {"v": 1}, None, True]
    elif isinstance(value, list):
        options = ["[]", 3, {"0": 1}, None, True]
    elif isinstance(value, dict):
        options = ["{}", 3, [1], None, False]
    elif value is None:
        options = [{"k": 1}, [1, 2]]
    return options


@st.composite
def json_mutation(draw, doc, free=(), optional=(), nullable=()):
    """Bytes of a document derived from ``doc`` that a strict reader must reject (``nullable``
    paths accept null, so null is not a wrong type there)."""
    kind = draw(st.sampled_from(["type", "nonfinite", "huge", "missing", "extra", "truncate", "garbage", "nesting"]))
    paths = _paths(doc, free, optional)
    if kind == "truncate":
        text = json.dumps(doc, indent=1).strip()
        return text[: draw(st.integers(0, len(text) - 1))].encode()
    if kind == "garbage":
        return draw(st.binary(min_size=1, max_size=300).filter(lambda b: not _is_object(b)))
    if kind == "nesting":
        n = draw(st.integers(65, 3000))
        return ('{"a": ' * n + "1" + "}" * n).encode() if draw(st.booleans()) else ("[" * n + "]" * n).encode()
    bad = copy.deepcopy(doc)
    if kind in ("type", "nonfinite", "huge"):
        leaves = [(p, v) for p, v, _ in paths if (kind == "type") or (isinstance(v, (int, float)) and not isinstance(v, bool))]
        if not leaves:
            return b"{"
        path, value = draw(st.sampled_from(leaves))
        if kind == "type":
            wrong = [w for w in _wrong_type(value) if not (w is None and _matches(path, nullable))]
            _set(bad, path, draw(st.sampled_from(wrong)))
        elif kind == "nonfinite":
            _set(bad, path, draw(st.sampled_from([math.nan, math.inf, -math.inf])))
        else:
            _set(bad, path, draw(st.sampled_from([1e300, -1e300, 1e19, -1e19, 10**40, 10**400, -(10**400)])))
        return json.dumps(bad).encode()  # NaN / Infinity are written as the literals JSON forbids
    if kind == "missing":
        keys = [p for p, _, opt in paths if not opt and not isinstance(p[-1], int)]
        path = draw(st.sampled_from(keys))
        obj = bad
        for k in path[:-1]:
            obj = obj[k]
        del obj[path[-1]]
        return json.dumps(bad).encode()
    dicts = [()] + [p for p, v, _ in paths if isinstance(v, dict)]
    path = draw(st.sampled_from(dicts))
    obj = bad
    for k in path:
        obj = obj[k]
    obj["zz_unknown_key"] = draw(st.sampled_from([0, "x", None, [1]]))
    return json.dumps(bad).encode()


def _is_object(b: bytes) -> bool:
    try:
        return isinstance(json.loads(b.decode()), dict)
    except Exception:  # noqa: BLE001
        return False


def _check(name: str, read, data: bytes, path: Path) -> None:
    """Write ``data`` to ``path`` and read it: only the project's error is acceptable."""
    c = COUNTS.setdefault(name, {"inputs": 0, "project_errors": 0, "uncaught": 0, "accepted_bad": 0})
    c["inputs"] += 1
    path.write_bytes(data)
    try:
        read(path)
    except FileFormatError:
        c["project_errors"] += 1
        return
    except Exception as exc:  # noqa: BLE001
        c["uncaught"] += 1
        raise AssertionError(f"{name}: {type(exc).__name__}: {exc}\ninput: {data[:300]!r}") from exc
    c["accepted_bad"] += 1
    raise AssertionError(f"{name} accepted an invalid input: {data[:300]!r}")


def _assert_count(name):
    assert COUNTS[name]["inputs"] >= EXAMPLES and COUNTS[name]["project_errors"] == COUNTS[name]["inputs"], COUNTS[name]


# -- seeds: one valid document per reader ----------------------------------------------------

def _scene_doc():
    from tests.scenes.helpers import valid_scene

    return {"format": "sr_mjx.scenes", "format_version": 1, "scenes": [valid_scene(1).to_dict(), valid_scene(2).to_dict()]}


def _grasp_doc():
    from sr_mjx.grasps.database import BUILTIN_DIR

    d = json.loads((BUILTIN_DIR / "proxy" / "fetch_gripper-004_sugar_box.json").read_text())
    d["grasps"] = d["grasps"][:4]
    return d


def _trajectory_doc():
    from sr_mjx.plan.trajectory import time_parameterize

    return time_parameterize(np.array([[0.0, 0.1, 0.2], [0.3, -0.2, 0.5]]), joint_names=("a", "b", "c"), gripper_q=0.02).to_dict()


def _pick_doc():
    from sr_mjx.plan.pick import STAGES, PickResult
    from sr_mjx.plan.trajectory import hold

    stages = {s: hold([0.1, 0.2], 1.0, ("a", "b"), 0.0) for s in STAGES}
    return PickResult(True, "", None, stages, "003_cracker_box", grasp_index=2, grasp=np.eye(4), grasp_reached=np.eye(4),
                      ee_T_object=np.eye(4), lift_height=0.25, attempts=[{"index": 2, "failed_stage": None, "reason": ""}],
                      seconds={"lift": 0.01}).to_dict()


def _job_doc():
    from dataclasses import asdict

    from sr_mjx.scenes.config import JobConfig

    return {"job": asdict(JobConfig()), "sr_mjx": "0.1.0"}


def _reference_doc():
    five = ["024_bowl", "004_sugar_box", "025_mug", "011_banana", "037_scissors"]
    return {"description": "x", "scenes": [{"scene_id": 10, "nearest_first": five, "random": five[::-1]},
                                           {"scene_id": 11, "nearest_first": five[1:] + five[:1], "random": five}]}


def _world_doc():
    from tests.scenes.helpers import valid_scene

    s = valid_scene()
    return {"robot": "fetch", "table": s.table.to_dict(), "objects": [{"object_id": o.object_id, "source": "proxy", "pose": o.pose} for o in s.objects]}


def _reach_header(tmp: Path):
    from sr_mjx.reach.map import ReachConfig, ReachMap
    from sr_mjx.world.table import TableSpec

    cfg = ReachConfig(resolution=0.1)
    xs, ys = np.array([0.42, 0.52, 0.62]), np.array([-0.58, -0.48])
    m = ReachMap("fetch", TableSpec(), cfg, xs, ys, np.zeros((3, 2, 3, 8), bool), np.full((3, 2, 7), np.nan, np.float32),
                 np.zeros((3, 2), np.float32), np.full((3, 2), -1, np.int8), np.full((3, 2), -1, np.int8), {"targets": 144})
    m.save(tmp / "reach")
    return json.loads((tmp / "reach.json").read_text())


def _estimate_doc(kind):
    can, box = "005_tomato_soup_can", "009_gelatin_box"
    pose = [0.6, -0.1, 0.8, 0.0, 0.0, 0.3826834, 0.9238795]
    step = {"scene_id": 3, "order": "random", "seed": 0, "step": 1, "state_digest": "0123456789abcdef"}
    if kind == "poses":
        return {"format": "sr_mjx.pose_estimates", "format_version": 1, "frame": "world", "steps": [{**step, "objects": {can: pose, box: None}}]}
    return {"format": "sr_mjx.grasp_estimates", "format_version": 1, "frame": "world",
            "steps": [{**step, "grasps": {can: [{"pose": pose, "score": 0.7}, {"pose": pose, "score": 0.1}]}}]}


def _loader(name):
    from sr_mjx.grasps.grasp_set import GraspSet
    from sr_mjx.perception.estimate_files import load_estimates
    from sr_mjx.plan.description import WorldDescription
    from sr_mjx.plan.pick import PickResult
    from sr_mjx.plan.trajectory import Trajectory
    from sr_mjx.reach.map import ReachMap
    from sr_mjx.scenes.config import load_job_config
    from sr_mjx.scenes.files import load_scenes
    from sr_mjx.scenes.replica import load_reference

    return {"scene set": (load_scenes, "s.json"), "grasp set": (GraspSet.load, "g.json"), "trajectory": (Trajectory.load, "t.json"),
            "pick plan": (PickResult.load, "p.json"), "job config": (lambda p: load_job_config(p.parent), "job.json"),
            "SceneReplica scene list": (load_reference, "r.json"), "world description": (WorldDescription.load, "w.json"),
            "reach-map header": (lambda p: ReachMap.load(p.with_suffix("")), "reach.json"),
            "pose estimates": (lambda p: load_estimates(p, "poses"), "pe.json"),
            "grasp estimates": (lambda p: load_estimates(p, "grasps"), "ge.json")}[name]


FREE = {"scene set": [("scenes", "*", "meta")], "grasp set": [("meta",), ("versions",)], "reach-map header": [("targets",), ("versions",)]}
NULLABLE = {"trajectory": [("gripper_q",)], "pick plan": [("robot",), ("failed_stage",), ("grasp_index",), ("grasp_world",), ("grasp_reached",),
                          ("ee_T_object",), ("stages", "*", "gripper_q"), ("attempts", "*", "failed_stage")],
            "job config": [("job", "ycb_root")], "pose estimates": [("steps", "*", "objects", "*")]}
OPTIONAL = {"scene set": [("sr_mjx",), ("pose_format",), ("job",), ("selection",), ("replica_of",), ("report",)],
            "world description": [("objects", "*", "source")], "SceneReplica scene list": [("description",)], "pick plan": [("seconds", "*")],
            "reach-map header": [("targets",), ("config", "backend")], "pose estimates": [("steps", "*", "objects", "*"), ("steps", "*", "state_digest")],
            "grasp estimates": [("steps", "*", "grasps", "*"), ("steps", "*", "state_digest")]}
SEEDS = {"scene set": _scene_doc, "grasp set": _grasp_doc, "trajectory": _trajectory_doc, "pick plan": _pick_doc,
         "job config": _job_doc, "SceneReplica scene list": _reference_doc, "world description": _world_doc,
         "pose estimates": lambda: _estimate_doc("poses"), "grasp estimates": lambda: _estimate_doc("grasps")}


@pytest.mark.parametrize("name", sorted(SEEDS) + ["reach-map header"])
def test_reader_rejects_every_malformed_input(name, tmp_path_factory):
    """Every generated malformed input of this reader raises the project's error."""
    tmp = tmp_path_factory.mktemp("fuzz")
    doc = _reach_header(tmp) if name == "reach-map header" else SEEDS[name]()
    read, filename = _loader(name)
    read(_write_valid(tmp / filename, doc))  # the seed itself is valid

    @SETTINGS
    @given(json_mutation(doc, FREE.get(name, ()), OPTIONAL.get(name, ()), NULLABLE.get(name, ())))
    def run(data):
        _check(name, read, data, tmp / filename)

    run()
    _assert_count(name)


def _write_valid(path: Path, doc) -> Path:
    path.write_text(json.dumps(doc))
    return path


# -- scenes: physically impossible variants of a valid scene -----------------------------------

@st.composite
def impossible_scene(draw):
    doc = _scene_doc()
    s = doc["scenes"][draw(st.integers(0, 1))]
    o = s["objects"][draw(st.integers(0, len(s["objects"]) - 1))]
    kind = draw(st.sampled_from(["float", "sink", "tilt", "pose_index", "off_table", "duplicate", "overlap", "cell", "order"]))
    if kind in ("float", "sink"):
        dz = draw(st.floats(0.0035, 1.0))
        o["pose"][2] += dz if kind == "float" else -dz
    elif kind == "tilt":
        from sr_mjx.common.poses import pose_to_xyzquat, xyzquat_to_pose

        T = xyzquat_to_pose(o["pose"])
        a = np.radians(draw(st.floats(6.0, 174.0)))
        axis = draw(st.sampled_from([(1, 0, 0), (0, 1, 0)]))
        R = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]]) if axis[0] else \
            np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
        T[:3, :3] = R @ T[:3, :3]
        o["pose"] = pose_to_xyzquat(T)
    elif kind == "pose_index":
        o["stable_pose"] = draw(st.one_of(st.integers(8, 10**6), st.integers(-10**6, -1)))
    elif kind == "off_table":
        o["pose"][draw(st.integers(0, 1))] += draw(st.sampled_from([-1, 1])) * draw(st.floats(0.7, 5.0))
    elif kind == "duplicate":
        s["objects"].append(copy.deepcopy(o))
    elif kind == "overlap":
        a, b = s["objects"]
        b["pose"][0], b["pose"][1] = a["pose"][0] + draw(st.floats(-0.01, 0.01)), a["pose"][1] + draw(st.floats(-0.01, 0.01))
    elif kind == "cell":
        o["cell"][draw(st.integers(0, 1))] += draw(st.sampled_from([-1, 1])) * draw(st.integers(3, 40))
        o["cell"] = [max(0, c) for c in o["cell"]] if min(o["cell"]) >= 0 else o["cell"]
    else:
        s["order_near_to_far"].reverse()
    return json.dumps(doc).encode()


def test_physically_impossible_scenes_are_rejected(tmp_path_factory):
    """Floating, sunk, tilted, off-table, duplicated, overlapping, mis-celled or mis-ordered objects
    and out-of-range stable poses are all rejected."""
    tmp = tmp_path_factory.mktemp("fuzz_physics")
    from sr_mjx.scenes.files import load_scenes

    @SETTINGS
    @given(impossible_scene())
    def run(data):
        _check("scene set (physics)", load_scenes, data, tmp / "s.json")

    run()
    _assert_count("scene set (physics)")


# -- JSONL rows: a bad line that is not the torn last line -----------------------------------

def _rows(kind):
    if kind == "progress":
        return [{"chunk": c, "sampled": 10, "rejected_footprint": 3, "rejected_reach": 2, "rejected_settle": 0, "passed_settle": 5,
                 "sample_s": 0.1, "settle_s": 0.2, "survivors": 5} for c in range(3)]
    if kind == "survivors":
        from tests.scenes.helpers import valid_scene

        s = valid_scene()
        return [{"chunk": 0, "index": i, "objects": [o.object_id for o in s.objects], "stable_poses": [o.stable_pose for o in s.objects],
                 "yaws": [0.3, 1.0], "poses": [o.pose for o in s.objects], "cells": [o.cell for o in s.objects]} for i in range(3)]
    return [{"chunk": 0, "index": i, "feasible": True, "objects": {"003_cracker_box": {"feasible": True, "reason": "", "seconds": 0.5}},
             "seconds": 0.6} for i in range(3)]


@pytest.mark.parametrize("kind", ["progress", "survivors", "planned"])
def test_jsonl_rows_reject_every_malformed_line(kind, tmp_path_factory):
    """A malformed row (anywhere but a torn last line) raises the project's error naming the line."""
    from sr_mjx.common.jsonl import read_jsonl
    from sr_mjx.scenes.rows import (
        parse_planned_row,
        parse_progress_row,
        parse_survivor_row,
    )

    parse = {"progress": parse_progress_row, "survivors": parse_survivor_row, "planned": parse_planned_row}[kind]
    tmp = tmp_path_factory.mktemp("fuzz_jsonl")
    rows = _rows(kind)
    free = [("objects", "*", "seconds")] if kind == "planned" else []

    @SETTINGS
    @given(st.integers(0, len(rows) - 2), json_mutation(rows[0], (), free))
    def run(line, data):
        if b"\n" in data:  # a row is one line; deep nesting and garbage keep to one line
            data = data.replace(b"\n", b" ")
        good = [json.dumps(r).encode() for r in rows]
        good[line] = data
        _check(f"{kind}.jsonl", lambda p: read_jsonl(p, parse), b"\n".join(good) + b"\n", tmp / f"{kind}.jsonl")

    run()
    _assert_count(f"{kind}.jsonl")


# -- reach-map arrays: damaged or inconsistent .npz files -------------------------------------

@st.composite
def damaged_npz(draw, good: bytes):
    import io

    kind = draw(st.sampled_from(["truncate", "garbage", "shape", "dtype", "missing"]))
    if kind == "truncate":
        return good[: draw(st.integers(0, len(good) - 1))]
    if kind == "garbage":
        return draw(st.binary(min_size=0, max_size=400))
    with np.load(io.BytesIO(good)) as z:
        arrays = {k: z[k] for k in z.files}
    key = draw(st.sampled_from(sorted(arrays)))
    if kind == "missing":
        del arrays[key]
    elif kind == "shape":
        a = arrays[key]
        arrays[key] = np.resize(a, (a.shape[0] + draw(st.integers(1, 3)),) + a.shape[1:])
    else:
        arrays[key] = arrays[key].astype(np.float64) if arrays[key].dtype.kind in "ib" else arrays[key].astype(np.int32)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def test_reach_map_arrays_reject_every_damaged_file(tmp_path_factory):
    """Truncated, garbage, reshaped, retyped or incomplete reach-map arrays raise the project's error."""
    from sr_mjx.reach.map import ReachMap

    tmp = tmp_path_factory.mktemp("fuzz_npz")
    _reach_header(tmp)
    good = (tmp / "reach.npz").read_bytes()

    @SETTINGS
    @given(damaged_npz(good))
    def run(data):
        _check("reach-map arrays", lambda p: ReachMap.load(p.with_suffix("")), data, tmp / "reach.npz")

    run()
    _assert_count("reach-map arrays")

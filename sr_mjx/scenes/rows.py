"""The rows of the scene job's JSONL files, checked on every read (``common.jsonl.read_jsonl``):

- ``progress.jsonl``: one row per finished chunk, its filter counts and stage seconds;
- ``survivors.jsonl``: one row per candidate that passed footprints, reach and settle;
- ``planned.jsonl``: the OMPL verdict of one survivor;
- set mode (``set_mode``): ``pool_progress.jsonl`` (one row per sampled chunk: counts of the cheap
  filters), ``pool.jsonl`` (one row per candidate that passed footprints and reach, before
  settling) and ``settled.jsonl`` (the settle verdict of each pool candidate checked).

A row with a missing, unknown or mistyped field is an error naming the file and the line.
"""
from __future__ import annotations

from ..assets.catalogue import CATALOGUE
from ..common.validate import Field

COUNT_KEYS = ("sampled", "rejected_footprint", "rejected_reach", "rejected_settle", "passed_settle", "survivors")
SECONDS_KEYS = ("sample_s", "settle_s")
MAX_OBJECTS = 16


def parse_progress_row(f: Field) -> dict:
    d = f.dict(required=("chunk",) + COUNT_KEYS + SECONDS_KEYS)
    row = {"chunk": d["chunk"].int(0, 10**9)}
    row.update({k: d[k].int(0, 10**9) for k in COUNT_KEYS})
    row.update({k: d[k].float(0.0, 1e7, unit="s") for k in SECONDS_KEYS})
    if row["rejected_footprint"] + row["rejected_reach"] + row["rejected_settle"] + row["passed_settle"] != row["sampled"]:
        f.fail("the filter counts do not add up to 'sampled'")
    if row["survivors"] != row["passed_settle"]:
        f.fail("'survivors' differs from 'passed_settle'")
    return row


def _candidate_fields(f: Field, extra: tuple[str, ...]) -> tuple[dict, dict, int]:
    """The fields every candidate row has (chunk, index, objects, stable poses, yaws, cells),
    checked, plus the ``extra`` keys unparsed: (row, extra fields, object count)."""
    d = f.dict(required=("chunk", "index", "objects", "stable_poses", "yaws", "cells") + extra)
    objects = [o.str(choices=CATALOGUE) for o in d["objects"].list(min_len=1, max_len=MAX_OBJECTS)]
    n = len(objects)
    if len(set(objects)) != n:
        d["objects"].fail("an object appears more than once")
    row = {"chunk": d["chunk"].int(0, 10**9), "index": d["index"].int(0, 2**31), "objects": objects,
           "stable_poses": [p.int(0, 63) for p in d["stable_poses"].list(length=n)],
           "yaws": [y.float(-10.0, 10.0, unit="rad") for y in d["yaws"].list(length=n)],
           "cells": [[c.int(0, 100_000) for c in cell.list(length=2)] for cell in d["cells"].list(length=n)]}
    return row, {k: d[k] for k in extra}, n


def parse_survivor_row(f: Field) -> dict:
    row, extra, n = _candidate_fields(f, ("poses",))
    return {**row, "poses": [p.pose().tolist() for p in extra["poses"].list(length=n)]}


def parse_planned_row(f: Field) -> dict:
    d = f.dict(required=("chunk", "index", "feasible", "objects", "seconds"))
    objects = d["objects"]
    if not isinstance(objects.value, dict) or not objects.value or not all(k in CATALOGUE for k in objects.value):
        objects.fail("expected a non-empty object keyed by object ids")
    verdicts = {}
    for k, v in objects.mapping().items():
        vd = v.dict(required=("feasible", "reason"), optional=("seconds",))
        verdicts[k] = {"feasible": vd["feasible"].bool(), "reason": vd["reason"].str(max_len=100_000)}
        if "seconds" in vd:
            verdicts[k]["seconds"] = vd["seconds"].float(0.0, 1e7, unit="s")
    feasible = d["feasible"].bool()
    if feasible != all(v["feasible"] for v in verdicts.values()):
        d["feasible"].fail(f"the scene is marked {'feasible' if feasible else 'infeasible'} but its object verdicts say "
                           f"{'not every' if feasible else 'every'} object can be picked (the filter stops at the first infeasible one)")
    return {"chunk": d["chunk"].int(-10**9, 10**9), "index": d["index"].int(0, 2**31), "feasible": feasible,
            "objects": verdicts, "seconds": d["seconds"].float(0.0, 1e7, unit="s")}


POOL_COUNT_KEYS = ("sampled", "rejected_footprint", "rejected_reach", "pooled")


def parse_pool_progress_row(f: Field) -> dict:
    d = f.dict(required=("chunk",) + POOL_COUNT_KEYS + ("sample_s",))
    row = {"chunk": d["chunk"].int(0, 10**9), **{k: d[k].int(0, 10**9) for k in POOL_COUNT_KEYS},
           "sample_s": d["sample_s"].float(0.0, 1e7, unit="s")}
    if row["rejected_footprint"] + row["rejected_reach"] + row["pooled"] != row["sampled"]:
        f.fail("the filter counts do not add up to 'sampled'")
    return row


def parse_pool_row(f: Field) -> dict:
    row, extra, n = _candidate_fields(f, ("xy",))
    return {**row, "xy": [xy.vector(2, -100.0, 100.0).tolist() for xy in extra["xy"].list(length=n)]}


def parse_settled_row(f: Field) -> dict:
    d = f.dict(required=("chunk", "index", "passed", "reason"))
    return {"chunk": d["chunk"].int(0, 10**9), "index": d["index"].int(0, 2**31), "passed": d["passed"].bool(),
            "reason": d["reason"].str(max_len=1000)}

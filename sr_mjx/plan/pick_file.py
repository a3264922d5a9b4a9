"""Reading a pick-plan file back (``PickResult.to_dict``), every field checked: stages known, in
execution order and without gaps, each a trajectory starting where the one before it ends; poses
rigid transforms; a catalogue object; a successful pick has every stage, its grasp and the carried
object's pose; a failed one names its stage, with only the stages before it."""
from __future__ import annotations

import numpy as np

from ..common.validate import Field
from .pick import FORMAT_VERSION, STAGES, PickResult
from .trajectory import TRAJECTORY_KEYS, parse_trajectory

PICK_KEYS = ("format", "format_version", "robot", "object", "success", "reason", "failed_stage", "grasp_index", "grasp_world",
             "grasp_reached", "ee_T_object", "lift_height_m", "attempts", "seconds", "stages")
SECONDS_KEYS = STAGES + ("total",)
JOIN_TOL_RAD = 1e-4  # a stage starts within this of where the previous one ended (the file rounds q to 1e-6)


def _rigid(f: Field) -> np.ndarray | None:
    if f.value is None:
        return None
    T = f.matrix(4, 4, 4)
    if (not np.allclose(T[3], [0, 0, 0, 1]) or not np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-4)
            or np.linalg.det(T[:3, :3]) <= 0 or np.abs(T[:3, 3]).max() > 10.0):
        f.fail("expected a rigid transform (a rotation: orthonormal with determinant +1, not a mirror; last row [0 0 0 1], position within 10 m)")
    return T


def parse_pick_plan(f: Field) -> PickResult:
    """A ``PickResult`` from its JSON form, strictly checked."""
    from ..assets.catalogue import CATALOGUE
    from ..assets.robots import ROBOTS

    f.expect_format("sr_mjx.pick_plan", "pick-plan")
    d = f.dict(required=PICK_KEYS)
    d["format_version"].int(FORMAT_VERSION, FORMAT_VERSION)
    d["robot"].optional("str", choices=ROBOTS)
    stages = {}
    for e in d["stages"].list(max_len=len(STAGES)):
        name = e.dict(required=("name",), optional=TRAJECTORY_KEYS)["name"].str(choices=STAGES)
        if name in stages or (stages and STAGES.index(name) < STAGES.index(list(stages)[-1])):
            e.fail(f"stage {name!r} repeats or comes out of order (order: {list(STAGES)})")
        stages[name] = parse_trajectory(e, extra_keys=("name",))
    if list(stages) != list(STAGES[: len(stages)]):
        d["stages"].fail(f"stages {list(stages)} leave a gap: a pick's stages run {list(STAGES)} from the first")
    names = list(stages)
    for before, after in zip(names, names[1:]):
        gap = float(np.abs(stages[after].q[0] - stages[before].q[-1]).max(initial=0.0))
        if stages[after].q.shape[1] != stages[before].q.shape[1] or gap > JOIN_TOL_RAD:
            d["stages"].fail(f"stage {after!r} does not start where {before!r} ends ({gap:.3g} rad apart)")
    success = d["success"].bool()
    failed = d["failed_stage"].optional("str", choices=STAGES)
    if success and (failed is not None or list(stages) != list(STAGES)):
        d["success"].fail(f"a successful pick has every stage {list(STAGES)} and no failed stage")
    if not success and (failed is None or len(stages) > STAGES.index(failed)):
        d["failed_stage"].fail(f"a failed pick names the stage it failed at and has only stages before it (stages: {list(stages)})")
    if success and any(d[k].value is None for k in ("grasp_index", "grasp_world", "ee_T_object")):
        d["success"].fail("a successful pick has its grasp_index, grasp_world and ee_T_object")
    attempts = []
    for a in d["attempts"].list(max_len=100_000):
        ad = a.dict(required=("index", "failed_stage", "reason"))
        attempts.append({"index": ad["index"].int(0, 10**9), "failed_stage": ad["failed_stage"].optional("str", max_len=100),
                         "reason": ad["reason"].str(max_len=100_000)})
    seconds = {k: v.float(0.0, 1e7, unit="s") for k, v in d["seconds"].dict(optional=SECONDS_KEYS).items()}
    return PickResult(success, d["reason"].str(max_len=100_000), failed, stages, d["object"].str(choices=CATALOGUE),
                      d["grasp_index"].optional("int", 0, 10**9), _rigid(d["grasp_world"]), _rigid(d["grasp_reached"]),
                      _rigid(d["ee_T_object"]), d["lift_height_m"].float(-10.0, 10.0, unit="m"), attempts, seconds)

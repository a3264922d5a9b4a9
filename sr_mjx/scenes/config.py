"""The scene job's settings: robot, object source, candidate count and chunking, seed, reach-map
resolution and how many settled survivors go to the OMPL filter. Recorded in every output file of
a job, and compared on ``--resume``."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from ..common.errors import FileFormatError, SrMjxError
from ..common.files import read_json
from ..common.validate import Field


@dataclass(frozen=True)
class JobConfig:
    robot: str = "fetch"
    source: str = "proxy"
    ycb_root: str | None = None
    n_candidates: int = 10000
    chunk: int = 4096
    seed: int = 0
    reach_resolution: float = 0.01
    max_planned: int = 800  # settled survivors sent to OMPL (in order)
    plan_workers: int = 0  # 0: one per core
    graspable_poses_only: bool = True  # sample only stable poses with a grasp that works in trials (grasp_db)

    def __post_init__(self):
        bad = [f"{k}={getattr(self, k)!r}" for k, ok in (
            ("n_candidates", self.n_candidates >= 1), ("chunk", 1 <= self.chunk <= 2**20), ("seed", self.seed >= 0),
            ("reach_resolution", 0.001 <= self.reach_resolution <= 0.5), ("max_planned", self.max_planned >= 0),
            ("plan_workers", self.plan_workers >= 0), ("source", self.source in ("proxy", "ycb"))) if not ok]
        if bad:
            raise SrMjxError(f"invalid job settings: {', '.join(bad)} (counts >= 1, chunk <= 2**20, resolution 1 mm .. 50 cm)")


def parse_job_config(f: Field) -> JobConfig:
    """A ``JobConfig`` from its JSON form (exactly its fields, typed and ranged)."""
    from ..assets.robots import ROBOTS

    d = f.dict(required=tuple(JobConfig.__dataclass_fields__))
    return JobConfig(robot=d["robot"].str(choices=ROBOTS), source=d["source"].str(choices=("proxy", "ycb")),
                     ycb_root=d["ycb_root"].optional("str"), n_candidates=d["n_candidates"].int(1, 10**9),
                     chunk=d["chunk"].int(1, 2**20), seed=d["seed"].int(0, 2**31 - 1),
                     reach_resolution=d["reach_resolution"].float(0.001, 0.5, unit="m"), max_planned=d["max_planned"].int(0, 10**9),
                     plan_workers=d["plan_workers"].int(0, 1024), graspable_poses_only=d["graspable_poses_only"].bool())


def load_job_config(out) -> JobConfig:
    """The settings of the job in directory ``out`` (its ``job.json``, written by ``generate``)."""
    return load_job_header(out)[0]


JOB_MODES = ("set", "screening")


class JobHeader(NamedTuple):
    """What ``job.json`` records besides the settings (``load_job_header``)."""

    config: JobConfig
    sampler: int
    mode: str
    selection_seed: int | None  # set mode's, None when not recorded


def load_job_header(out) -> JobHeader:
    """The job's settings, the candidate sampler's version it was started with
    (``sampler.SAMPLER_VERSION``; 1 for a job.json from before the version was recorded), its
    mode (``"set"`` or ``"screening"``; a job.json without one is a screening job's, which
    recorded none before 2026-12-24) and set mode's selection seed, from one read of ``out``'s
    ``job.json``."""
    path = Path(out) / "job.json"
    if not path.is_file():
        raise FileFormatError(f"no job in {str(out)!r} ({path.name} is missing): run `sr-mjx scenes generate --out {out}` first")
    top = Field(read_json(path, "job file"), str(path)).dict(required=("job", "sr_mjx"), optional=("mode", "sampler", "selection_seed"))
    mode = top["mode"].str(choices=JOB_MODES) if "mode" in top else "screening"
    top["sr_mjx"].str(max_len=100)
    return JobHeader(parse_job_config(top["job"]), top["sampler"].int(1, 1000) if "sampler" in top else 1, mode,
                     top["selection_seed"].int(0, 2**63 - 1) if "selection_seed" in top else None)

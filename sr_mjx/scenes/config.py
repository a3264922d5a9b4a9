"""The scene job's settings: robot, object source, candidate count and chunking, seed, reach-map
resolution and how many settled survivors go to the OMPL filter. Recorded in every output file of
a job, and compared on ``--resume``."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from ..common.errors import SrMjxError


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


def load_job_config(out) -> JobConfig:
    """The settings of the job in directory ``out`` (its ``job.json``, written by ``generate``)."""
    path = Path(out) / "job.json"
    try:
        header = json.loads(path.read_text())
        return JobConfig(**header["job"])
    except FileNotFoundError:
        raise SrMjxError(f"no job in {str(out)!r} ({path.name} is missing): run `sr-mjx scenes generate --out {out}` first") from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SrMjxError(f"{str(path)!r} is not a job file of this version ({type(exc).__name__}: {exc})") from exc

"""A benchmark run's settings (``run.json``: everything that changes its records) and its stage
timings (``timing.json``), and the rule that a run directory holds one run."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..common.errors import FileFormatError, SrMjxError
from ..common.files import read_json
from ..common.validate import Field
from .taxonomy import DEFAULT_THRESHOLD

FORMAT = "sr_mjx.bench_run"
FORMAT_VERSION = 1


@dataclass
class RunSettings:
    """What a run is: everything that changes its records."""

    scenes: str
    scenes_sha256: str
    pipeline: dict
    orders: tuple
    seeds: int
    backend: str = "native"
    reset_between_picks: bool = False
    threshold: float = DEFAULT_THRESHOLD
    grasp_dir: str = ""
    grip_force_scale: float = 1.0
    dropoff_pan_shift: float = 0.0
    estimate_files: dict = field(default_factory=dict)  # "poses" / "grasps" -> {"path", "sha256"} of the files read

    def to_dict(self) -> dict:
        d = {"format": FORMAT, "format_version": FORMAT_VERSION, "sr_mjx": __version__, "scenes": self.scenes,
             "scenes_sha256": self.scenes_sha256, "pipeline": self.pipeline, "orders": list(self.orders), "seeds": self.seeds,
             "backend": self.backend, "reset_between_picks": self.reset_between_picks, "threshold_m": self.threshold,
             "grasp_dir": self.grasp_dir, "grip_force_scale": self.grip_force_scale, "dropoff_pan_shift_rad": self.dropoff_pan_shift}
        if self.estimate_files:  # only where set, so the settings of earlier runs still compare equal
            d["estimate_files"] = self.estimate_files
        return d


RUN_KEYS = ("format", "format_version", "sr_mjx", "scenes", "scenes_sha256", "pipeline", "orders", "seeds", "backend",
            "reset_between_picks", "threshold_m", "grasp_dir", "grip_force_scale", "dropoff_pan_shift_rad")
PIPELINE_KEYS = ("name", "perception", "grasps", "standoff_m", "max_grasps", "topdown", "description")
PIPELINE_EXTRA_KEYS = ("mask_noise_px", "min_visible_fraction", "pose_file", "grasp_file", "seed_name")


def read_run_settings(out: str | Path) -> dict:
    """The settings of the run in directory ``out`` (its ``run.json``), every field checked: a
    file that is not one sr_mjx wrote is refused naming the field, not read half-way."""
    path = Path(out) / "run.json"
    f = Field(read_json(path, "benchmark run file"), str(path), error=FileFormatError)
    f.expect_format(FORMAT, "benchmark run")
    d = f.dict(required=RUN_KEYS, optional=("estimate_files",))
    d["format_version"].int(FORMAT_VERSION, FORMAT_VERSION)
    for k in ("sr_mjx", "scenes", "scenes_sha256", "grasp_dir"):
        d[k].str()
    d["backend"].str(choices=("native", "mjx"))
    d["seeds"].int(1)
    d["reset_between_picks"].bool()
    d["threshold_m"].float(0.0, unit="m")
    d["grip_force_scale"].float(0.0)
    d["dropoff_pan_shift_rad"].float(unit="rad")
    for o in d["orders"].list(min_len=1):
        o.str()
    p = d["pipeline"].dict(required=PIPELINE_KEYS, optional=PIPELINE_EXTRA_KEYS)
    for k in ("name", "grasps", "description"):
        p[k].str()
    p["perception"].mapping()
    p["standoff_m"].float(0.0, unit="m")
    p["max_grasps"].optional("int", 1)
    p["topdown"].bool()
    if "estimate_files" in d:
        for entry in d["estimate_files"].dict(optional=("poses", "grasps")).values():
            e = entry.dict(required=("path", "sha256"))
            e["path"].str()
            e["sha256"].str()
    return f.value


STAGES = ("perception", "planning", "execution", "judging")


@dataclass
class Timing:
    """Seconds spent per stage of a run, summed over its sessions."""

    perception: float = 0.0
    planning: float = 0.0
    execution: float = 0.0
    judging: float = 0.0
    picks: int = 0
    rounds: int = 0
    sessions: list = field(default_factory=list)

    @classmethod
    def load(cls, path: Path) -> "Timing":
        """The timings so far of a run (zero when ``path`` does not exist), every field checked."""
        out = cls()
        if Path(path).is_file():
            f = Field(read_json(path, "timing file"), str(path), error=FileFormatError)
            d = f.dict(optional=("seconds", "total_s", "picks", "rounds", "sessions"))
            if "seconds" in d:
                for k, v in d["seconds"].dict(optional=STAGES).items():
                    setattr(out, k, v.float(0.0, unit="s"))
            out.picks = d["picks"].int(0) if "picks" in d else 0
            out.rounds = d["rounds"].int(0) if "rounds" in d else 0
            for session in d["sessions"].list() if "sessions" in d else []:
                sd = session.dict(required=("picks", "wall_s"))
                out.sessions.append({"picks": sd["picks"].int(0), "wall_s": sd["wall_s"].float(0.0, unit="s")})
        return out

    def to_dict(self) -> dict:
        stages = {k: round(getattr(self, k), 3) for k in STAGES}
        return {"seconds": stages, "total_s": round(sum(stages.values()), 3), "picks": self.picks, "rounds": self.rounds,
                "sessions": self.sessions}


def check_settings(out: Path, settings: RunSettings, resume: bool) -> None:
    """Refuse ``out`` when it holds a run and ``resume`` is off, or a run with other settings."""
    path = out / "run.json"
    if not path.is_file():
        if (out / "picks.jsonl").is_file():
            raise SrMjxError(f"{out}: picks.jsonl without run.json; not a run directory sr_mjx wrote")
        return
    old = read_run_settings(out)
    new = settings.to_dict()
    differ = sorted(k for k in set(new) | set(old) if k != "sr_mjx" and old.get(k) != new.get(k))
    if not resume:
        raise SrMjxError(f"{out} already holds a benchmark run; pass --resume to continue it or choose another --out")
    if differ:
        raise SrMjxError(f"{out} holds a run with other settings ({', '.join(differ)}); --resume needs the same settings")

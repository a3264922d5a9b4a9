"""A benchmark run's settings (``run.json``: everything that changes its records) and its stage
timings (``timing.json``), and the rule that a run directory holds one run."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..common.errors import SrMjxError
from ..common.files import read_json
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
        """The timings so far of a run (zero when ``path`` does not exist)."""
        out = cls()
        if Path(path).is_file():
            old = read_json(path, "timing file")
            for k in ("perception", "planning", "execution", "judging"):
                setattr(out, k, float(old.get("seconds", {}).get(k, 0.0)))
            out.picks, out.rounds, out.sessions = int(old.get("picks", 0)), int(old.get("rounds", 0)), list(old.get("sessions", []))
        return out

    def to_dict(self) -> dict:
        stages = {k: round(getattr(self, k), 3) for k in ("perception", "planning", "execution", "judging")}
        return {"seconds": stages, "total_s": round(sum(stages.values()), 3), "picks": self.picks, "rounds": self.rounds,
                "sessions": self.sessions}


def check_settings(out: Path, settings: RunSettings, resume: bool) -> None:
    """Refuse ``out`` when it holds a run and ``resume`` is off, or a run with other settings."""
    path = out / "run.json"
    if not path.is_file():
        if (out / "picks.jsonl").is_file():
            raise SrMjxError(f"{out}: picks.jsonl without run.json; not a run directory sr_mjx wrote")
        return
    old = read_json(path, "benchmark run file")
    new = settings.to_dict()
    differ = sorted(k for k in set(new) | set(old) if k != "sr_mjx" and old.get(k) != new.get(k))
    if not resume:
        raise SrMjxError(f"{out} already holds a benchmark run; pass --resume to continue it or choose another --out")
    if differ:
        raise SrMjxError(f"{out} holds a run with other settings ({', '.join(differ)}); --resume needs the same settings")

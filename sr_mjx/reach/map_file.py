"""Reading a reach map back: ``<stem>.json`` (header) and ``<stem>.npz`` (arrays), every header
field and every array shape, dtype and value checked against each other (``FileFormatError``
names the file, the field and the problem)."""
from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from ..assets.robots import ROBOTS, get_robot
from ..common.errors import FileFormatError
from ..common.files import read_json
from ..common.validate import Field
from ..world.table import parse_table
from .map import FORMAT_VERSION, ReachConfig, ReachMap
from .solve import BACKENDS

HEADER_KEYS = ("format", "format_version", "sr_mjx", "robot", "table", "config", "grid", "thresholds", "versions")
META_KEYS = ("targets", "targets_solved", "repaired_targets", "strategy", "backend", "first_chunk_s_including_compile", "collision_check_s",
             "total_s", "ik_converged", "in_collision", "reachable", "reach_sphere", "wrist_bound")  # what compute_reach_map records
ARRAYS = ("xs", "ys", "reachable", "best_q", "manipulability", "best_height", "best_yaw")


def _parse_config(f: Field) -> ReachConfig:
    d = f.dict(required=tuple(k for k in ReachConfig.__dataclass_fields__ if k != "backend"), optional=("backend",))  # maps before the backend field: "jax"
    cfg = ReachConfig(resolution=d["resolution"].float(1e-4, 1.0, unit="m"),
                      heights=tuple(h.float(0.0, 2.0, unit="m") for h in d["heights"].list(min_len=1, max_len=16)),
                      n_yaws=d["n_yaws"].int(1, 360), edge_margin=d["edge_margin"].float(0.0, 1.0, unit="m"),
                      strategy=d["strategy"].str(choices=("warm", "restarts")), restarts=d["restarts"].int(1, 1000),
                      iterations=d["iterations"].int(1, 10**5), warm_iterations=d["warm_iterations"].int(1, 10**5),
                      repair_restarts=d["repair_restarts"].int(1, 1000), repair_iterations=d["repair_iterations"].int(1, 10**5),
                      pos_tol=d["pos_tol"].float(0.0, 1.0, unit="m"), rot_tol_deg=d["rot_tol_deg"].float(0.0, 180.0, unit="deg"),
                      clearance=d["clearance"].float(0.0, 0.1, unit="m"), seed=d["seed"].int(0, 2**63 - 1),
                      chunk=d["chunk"].int(1, 2**24),
                      backend=d["backend"].str(choices=BACKENDS) if "backend" in d else "jax")
    return cfg


def load_reach_map(path: str | Path) -> ReachMap:
    """A ``ReachMap`` from ``<path>.json`` + ``<path>.npz``, strictly checked."""
    path = Path(path).with_suffix("")
    jpath, npath = path.with_suffix(".json"), path.with_suffix(".npz")
    h = Field(read_json(jpath, "reach-map header"), str(jpath))
    h.expect_format("sr_mjx.reachmap", "reach-map")
    hd = h.dict(required=HEADER_KEYS, optional=META_KEYS)
    hd["format"].str(choices=("sr_mjx.reachmap",))
    hd["format_version"].int(FORMAT_VERSION, FORMAT_VERSION)
    hd["sr_mjx"].str(max_len=100)
    robot = get_robot(hd["robot"].str(choices=ROBOTS))
    table, cfg = parse_table(hd["table"]), _parse_config(hd["config"])
    th = hd["thresholds"].dict(required=("pos_tol_m", "rot_tol_deg", "clearance_m"))
    for key, value in (("pos_tol_m", cfg.pos_tol), ("rot_tol_deg", cfg.rot_tol_deg), ("clearance_m", cfg.clearance)):
        if th[key].float(-1e3, 1e3) != value:
            th[key].fail(f"differs from the config's value {value}")
    versions = hd["versions"].dict(optional=tuple(hd["versions"].value) if isinstance(hd["versions"].value, dict) else ())
    for v in versions.values():
        v.str(max_len=100)
    g = hd["grid"].dict(required=("nx", "ny", "x0", "y0"))
    nx, ny = g["nx"].int(1, 10**5), g["ny"].int(1, 10**5)
    x0, y0 = g["x0"].float(-10.0, 10.0, unit="m"), g["y0"].float(-10.0, 10.0, unit="m")
    try:
        with np.load(npath, allow_pickle=False) as z:
            missing = [k for k in ARRAYS if k not in z.files]
            if missing:
                raise FileFormatError(f"reach-map arrays {str(npath)!r}: missing {missing}")
            arrays = {k: z[k] for k in ARRAYS}
    except FileNotFoundError:
        raise FileFormatError(f"reach-map arrays {str(npath)!r} do not exist") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise FileFormatError(f"reach-map arrays {str(npath)!r} cannot be read ({type(exc).__name__}: {exc})") from None
    n_arm, nh = len(robot.arm_joints), len(cfg.heights)
    shapes = {"xs": (nx,), "ys": (ny,), "reachable": (nx, ny, nh, cfg.n_yaws), "best_q": (nx, ny, n_arm),
              "manipulability": (nx, ny), "best_height": (nx, ny), "best_yaw": (nx, ny)}
    kinds = {"reachable": "b", "best_height": "i", "best_yaw": "i"}
    for k, shape in shapes.items():
        a = arrays[k]
        if a.shape != shape:
            raise FileFormatError(f"{str(npath)!r}: {k} has shape {a.shape}; the header says {shape}")
        if a.dtype.kind != kinds.get(k, "f"):
            raise FileFormatError(f"{str(npath)!r}: {k} has dtype {a.dtype}, expected kind {kinds.get(k, 'f')!r}")
    solved = arrays["best_height"] >= 0
    if np.any(arrays["best_height"] >= nh) or np.any(arrays["best_yaw"] >= cfg.n_yaws) or np.any((arrays["best_yaw"] >= 0) != solved):
        raise FileFormatError(f"{str(npath)!r}: best_height / best_yaw are out of range or disagree")
    if not np.array_equal(solved, arrays["reachable"].any(axis=(2, 3))):
        raise FileFormatError(f"{str(npath)!r}: best_height does not mark the reachable cells")
    grid_x, grid_y = x0 + cfg.resolution * np.arange(nx), y0 + cfg.resolution * np.arange(ny)
    if not (np.allclose(arrays["xs"], grid_x, atol=1e-6) and np.allclose(arrays["ys"], grid_y, atol=1e-6)):
        raise FileFormatError(f"{str(npath)!r}: xs/ys are not the header's grid (x0, y0, resolution)")
    if not (table.contains_xy(np.c_[grid_x[[0, -1]], grid_y[[0, -1]]]).all()):
        raise FileFormatError(f"{str(jpath)!r}: the grid leaves the table top")
    if not np.all(np.isfinite(arrays["best_q"][solved])) or not np.all(np.isfinite(arrays["manipulability"])):
        raise FileFormatError(f"{str(npath)!r}: non-finite joint solutions or manipulability in reachable cells")
    meta = {k: v.value for k, v in hd.items() if k not in HEADER_KEYS}
    return ReachMap(robot.name, table, cfg, arrays["xs"], arrays["ys"], arrays["reachable"], arrays["best_q"],
                    arrays["manipulability"], arrays["best_height"], arrays["best_yaw"], meta)

"""Reachability maps of the table top: a grid of cells, top-down targets per cell, batched IK and
capsule collision checks in JAX, and the ``ReachMap`` product (save / load / plot).

A target is the end-effector site (grasp centre, x = approach) at ``height`` m above the table top,
pointing straight down, with its closing direction at ``yaw``. A target is reachable when IK
converges within ``pos_tol`` m and ``rot_tol`` rad and the arm clears the table and itself by
``margin`` m in the capsule model (``arm_collision``).
"""
from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from . import __version__
from .arm_collision import build_arm_capsules, collision_margin
from .cache import enable_jax_compilation_cache
from .errors import SrMjxError
from .kinematics import build_chain, forward_kinematics, jacobian, solve_ik, top_down_rotation
from .robots import get_robot
from .world import TableSpec

FORMAT_VERSION = 1


@dataclass(frozen=True)
class ReachConfig:
    resolution: float = 0.01  # m between cell centres
    heights: tuple[float, ...] = (0.05, 0.10, 0.20)  # grasp-centre heights above the top, m
    n_yaws: int = 8  # closing-direction yaws over [0, pi)
    edge_margin: float = 0.02  # cells this far inside the table edges, m
    restarts: int = 4
    iterations: int = 40
    pos_tol: float = 0.002  # m
    rot_tol_deg: float = 2.0
    collision_margin: float = 0.0  # m
    seed: int = 0
    chunk: int = 4096  # targets per compiled call

    def validate(self) -> None:
        if not (np.isfinite(self.resolution) and self.resolution > 0):
            raise SrMjxError(f"resolution must be a positive number of metres, got {self.resolution!r}")
        if self.n_yaws < 1 or self.restarts < 1 or self.iterations < 1:
            raise SrMjxError("n_yaws, restarts and iterations must be at least 1")
        if not self.heights or min(self.heights) < 0:
            raise SrMjxError(f"heights must be non-negative metres above the table, got {self.heights!r}")


def table_grid(table: TableSpec, resolution: float, edge_margin: float = 0.02, region=None):
    """Cell centres (xs, ys) over the table top; ``region`` = (xmin, xmax, ymin, ymax) must lie on it."""
    if not (np.isfinite(resolution) and resolution > 0):
        raise SrMjxError(f"grid resolution must be a positive number of metres, got {resolution!r}")
    tx0, tx1 = table.centre_x - table.size_x / 2 + edge_margin, table.centre_x + table.size_x / 2 - edge_margin
    ty0, ty1 = table.centre_y - table.size_y / 2 + edge_margin, table.centre_y + table.size_y / 2 - edge_margin
    if region is None:
        x0, x1, y0, y1 = tx0, tx1, ty0, ty1
    else:
        x0, x1, y0, y1 = region
        if x0 < tx0 - 1e-9 or x1 > tx1 + 1e-9 or y0 < ty0 - 1e-9 or y1 > ty1 + 1e-9 or x0 >= x1 or y0 >= y1:
            raise SrMjxError(f"grid region {region} is off the table top x [{tx0:.3f}, {tx1:.3f}], y [{ty0:.3f}, {ty1:.3f}] m")
    xs = np.arange(x0, x1 + 1e-9, resolution)
    ys = np.arange(y0, y1 + 1e-9, resolution)
    return xs, ys


@dataclass
class ReachMap:
    """Per cell (ix, iy): reachable[ix, iy, height, yaw], best joint solution, and scores."""

    robot: str
    table: TableSpec
    config: ReachConfig
    xs: np.ndarray
    ys: np.ndarray
    reachable: np.ndarray  # (nx, ny, nh, nyaw) bool
    best_q: np.ndarray  # (nx, ny, n_arm) at the lowest reachable height, best-manipulability yaw; NaN if none
    manipulability: np.ndarray  # (nx, ny) sqrt(det(J J^T)) of best_q; 0 if none
    clearance: np.ndarray  # (nx, ny) collision margin of best_q (m)
    meta: dict = field(default_factory=dict)

    @property
    def yaws(self) -> np.ndarray:
        return np.arange(self.config.n_yaws) * np.pi / self.config.n_yaws

    def fraction(self) -> np.ndarray:
        """(nx, ny, nh) fraction of yaws reachable per height."""
        return self.reachable.mean(axis=-1)

    def cell_reachable(self, min_fraction: float = 0.5, height_index: int = 0) -> np.ndarray:
        return self.fraction()[..., height_index] >= min_fraction

    def lookup(self, xy, height_index: int = 0) -> np.ndarray:
        """Fraction of yaws reachable at the cells nearest to points ``xy`` (..., 2); 0 off the grid."""
        xy = np.asarray(xy, dtype=float)
        r = self.config.resolution
        ix = np.rint((xy[..., 0] - self.xs[0]) / r).astype(int)
        iy = np.rint((xy[..., 1] - self.ys[0]) / r).astype(int)
        ok = (ix >= 0) & (ix < len(self.xs)) & (iy >= 0) & (iy < len(self.ys))
        frac = self.fraction()[..., height_index]
        return np.where(ok, frac[np.clip(ix, 0, len(self.xs) - 1), np.clip(iy, 0, len(self.ys) - 1)], 0.0)

    def header(self) -> dict:
        return {"format": "sr_mjx.reachmap", "format_version": FORMAT_VERSION, "sr_mjx": __version__,
                "robot": self.robot, "table": self.table.to_dict(), "config": asdict(self.config),
                "grid": {"nx": len(self.xs), "ny": len(self.ys), "x0": float(self.xs[0]), "y0": float(self.ys[0])},
                "thresholds": {"pos_tol_m": self.config.pos_tol, "rot_tol_deg": self.config.rot_tol_deg,
                               "collision_margin_m": self.config.collision_margin},
                "versions": {"jax": jax.__version__}, **self.meta}

    def save(self, path: str | Path) -> Path:
        """Write ``<path>.npz`` (arrays) and ``<path>.json`` (header); returns the npz path."""
        path = Path(path).with_suffix("")
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path.with_suffix(".npz"), xs=self.xs, ys=self.ys, reachable=self.reachable, best_q=self.best_q,
                            manipulability=self.manipulability, clearance=self.clearance)
        path.with_suffix(".json").write_text(json.dumps(self.header(), indent=1))
        return path.with_suffix(".npz")

    @classmethod
    def load(cls, path: str | Path) -> "ReachMap":
        path = Path(path).with_suffix("")
        try:
            header = json.loads(path.with_suffix(".json").read_text())
            arrays = np.load(path.with_suffix(".npz"))
        except (OSError, ValueError) as exc:
            raise SrMjxError(f"cannot read reach map {str(path)!r}.npz/.json: {exc}") from exc
        if header.get("format") != "sr_mjx.reachmap":
            raise SrMjxError(f"{str(path)!r}.json is not an sr_mjx reach map header")
        cfg = header["config"]
        cfg["heights"] = tuple(cfg["heights"])
        meta = {k: v for k, v in header.items() if k not in ("format", "format_version", "sr_mjx", "robot", "table", "config", "grid", "thresholds", "versions")}
        return cls(header["robot"], TableSpec(**header["table"]), ReachConfig(**cfg), arrays["xs"], arrays["ys"],
                   arrays["reachable"], arrays["best_q"], arrays["manipulability"], arrays["clearance"], meta)

    def plot(self, path: str | Path, height_index: int = 0) -> Path:
        """PNG heat map of the fraction of reachable yaws, with the table outline and robot base."""
        from .plotting import heatmap_png

        robot = get_robot(self.robot)
        return heatmap_png(path, self.xs, self.ys, self.fraction()[..., height_index], self.table, robot.base_pos[:2],
                           title=f"{self.robot}: yaws reachable at {self.config.heights[height_index] * 100:.0f} cm")


@lru_cache(maxsize=4)
def _solver(robot_name: str, table: TableSpec, cfg: ReachConfig):
    """jit(vmap) of IK + collision + manipulability over targets (shared across chunks)."""
    enable_jax_compilation_cache()
    robot = get_robot(robot_name)
    chain = build_chain(robot)
    arm = build_arm_capsules(robot, chain)
    rot_tol = np.radians(cfg.rot_tol_deg)

    def one(pos, yaw, seeds):
        R = top_down_rotation(yaw)
        res = solve_ik(chain, pos, R, seeds, iterations=cfg.iterations, pos_tol=cfg.pos_tol, rot_tol=rot_tol)
        margin = collision_margin(arm, chain, table, res.q)
        J = jacobian(chain, res.q)
        manip = jnp.sqrt(jnp.maximum(jnp.linalg.det(J @ J.T), 0.0))
        return res.q, res.converged, margin, manip, res.pos_err, res.rot_err

    return jax.jit(jax.vmap(one, in_axes=(0, 0, 0))), chain


def compute_reach_map(robot_name: str, table: TableSpec = TableSpec(), config: ReachConfig = ReachConfig(), region=None,
                      progress: bool = False) -> ReachMap:
    """Solve every (cell, height, yaw) target in fixed-size chunks and assemble the map."""
    config.validate()
    robot = get_robot(robot_name)
    xs, ys = table_grid(table, config.resolution, config.edge_margin, region)
    yaws = np.arange(config.n_yaws) * np.pi / config.n_yaws
    heights = np.asarray(config.heights)
    X, Y, H, W = np.meshgrid(xs, ys, heights, yaws, indexing="ij")
    shape = X.shape
    pos = np.stack([X.ravel(), Y.ravel(), table.top_z + H.ravel()], axis=1).astype(np.float32)
    yaw = W.ravel().astype(np.float32)
    n = len(pos)
    solver, chain = _solver(robot.name, table, config)
    rng = np.random.default_rng(config.seed)
    home = np.asarray(robot.home, dtype=np.float32)
    out_q = np.zeros((n, len(robot.arm_joints)), np.float32)
    out_ok = np.zeros(n, bool)
    out_margin = np.zeros(n, np.float32)
    out_manip = np.zeros(n, np.float32)
    chunk = config.chunk
    t_compile = None
    t0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n, unit="target", desc=f"reach {robot.name}")
    for start in range(0, n, chunk):
        stop = min(start + chunk, n)
        idx = np.arange(start, stop)
        pad = chunk - len(idx)
        p = np.concatenate([pos[idx], np.repeat(pos[idx[-1:]], pad, 0)])
        w = np.concatenate([yaw[idx], np.repeat(yaw[idx[-1:]], pad, 0)])
        seeds = rng.uniform(chain.lower, chain.upper, size=(chunk, config.restarts, len(home))).astype(np.float32)
        seeds[:, 0] = home
        t1 = time.perf_counter()
        q, ok, margin, manip, _, _ = jax.block_until_ready(solver(p, w, seeds))
        if t_compile is None:
            t_compile = time.perf_counter() - t1
        k = len(idx)
        out_q[idx], out_ok[idx] = np.asarray(q)[:k], np.asarray(ok)[:k]
        out_margin[idx], out_manip[idx] = np.asarray(margin)[:k], np.asarray(manip)[:k]
        if bar is not None:
            bar.update(k)
    if bar is not None:
        bar.close()
    total = time.perf_counter() - t0
    reachable = (out_ok & (out_margin > config.collision_margin)).reshape(shape)
    nx, ny = len(xs), len(ys)
    q4 = out_q.reshape(shape + (-1,))
    man4 = np.where(reachable, out_manip.reshape(shape), -1.0)
    marg4 = out_margin.reshape(shape)
    best_q = np.full((nx, ny, q4.shape[-1]), np.nan, np.float32)
    best_m = np.zeros((nx, ny), np.float32)
    best_c = np.full((nx, ny), np.nan, np.float32)
    any_h = reachable.any(axis=-1)  # (nx, ny, nh)
    for h in reversed(range(len(heights))):  # the lowest reachable height wins
        cells = any_h[..., h]
        yaw_i = np.argmax(man4[..., h, :], axis=-1)
        ii, jj = np.nonzero(cells)
        best_q[ii, jj] = q4[ii, jj, h, yaw_i[ii, jj]]
        best_m[ii, jj] = man4[ii, jj, h, yaw_i[ii, jj]]
        best_c[ii, jj] = marg4[ii, jj, h, yaw_i[ii, jj]]
    meta = {"targets": int(n), "first_chunk_s_including_compile": round(t_compile or 0.0, 3), "total_s": round(total, 3),
            "ik_converged": float(out_ok.mean()), "reachable": float(reachable.mean())}
    return ReachMap(robot.name, table, config, xs, ys, reachable, best_q, best_m, best_c, meta)


def reach_hook_plan(reach_map: ReachMap, plan_fn) -> np.ndarray:
    """Supplement D.1 with a planner: ``plan_fn(q_goal) -> bool`` for each cell's best solution.

    Returns (nx, ny) booleans (False where the IK map has no solution). The planning issue plugs
    OMPL in here; until then a caller can pass any feasibility predicate.
    """
    out = np.zeros(reach_map.best_q.shape[:2], bool)
    for ix, iy in zip(*np.nonzero(np.all(np.isfinite(reach_map.best_q), axis=-1))):
        out[ix, iy] = bool(plan_fn(reach_map.best_q[ix, iy]))
    return out

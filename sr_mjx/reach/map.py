"""Reachability maps of the table top: a grid of cells, top-down targets per cell, batched IK and
capsule collision checks in JAX, and the ``ReachMap`` product (save / load / plot).

A target is the end-effector site (grasp centre, x = approach) at ``height`` m above the table top,
pointing straight down, with its closing direction at ``yaw``. A target is reachable when IK
converges within ``pos_tol`` m and ``rot_tol`` rad and the arm clears the table and itself by
``margin`` m in the capsule model (``arm_collision``).
"""
from __future__ import annotations

import io
import time
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .. import __version__
from ..assets.robots import get_robot
from ..common.cache import enable_jax_compilation_cache
from ..common.errors import SrMjxError
from ..common.files import atomic_write_bytes, atomic_write_json
from ..world.table import TableSpec
from .arm_collision import build_arm_capsules, collision_margin
from .kinematics import (
    build_chain,
    manipulability,
    reach_sphere,
    solve_ik,
    top_down_rotation,
)

FORMAT_VERSION = 1


@dataclass(frozen=True)
class ReachConfig:
    resolution: float = 0.01  # m between cell centres
    heights: tuple[float, ...] = (0.05, 0.10, 0.20)  # grasp-centre heights above the top, m
    n_yaws: int = 8  # closing-direction yaws over [0, pi)
    edge_margin: float = 0.02  # cells this far inside the table edges, m
    strategy: str = "warm"  # "warm": yaws solved in sequence, each seeded from the last; "restarts": independent
    restarts: int = 4  # "restarts": seeds per target (first = home); "warm": seeds for the first yaw
    iterations: int = 25  # "restarts": per seed; "warm": for the first yaw
    warm_iterations: int = 6  # "warm": for each further yaw
    pos_tol: float = 0.002  # m
    rot_tol_deg: float = 2.0
    collision_margin: float = 0.0  # m
    seed: int = 0
    chunk: int = 4096  # targets per compiled call

    def solver_key(self) -> tuple:
        """The fields that change the compiled solver (seed and grid do not)."""
        return (self.n_yaws, self.restarts, self.iterations, self.warm_iterations, self.pos_tol, self.rot_tol_deg)

    def validate(self) -> None:
        if not (np.isfinite(self.resolution) and self.resolution > 0):
            raise SrMjxError(f"resolution must be a positive number of metres, got {self.resolution!r}")
        if self.n_yaws < 1 or self.restarts < 1 or self.iterations < 1 or self.warm_iterations < 1:
            raise SrMjxError("n_yaws, restarts and iterations must be at least 1")
        if self.strategy not in ("warm", "restarts"):
            raise SrMjxError(f"unknown IK strategy {self.strategy!r}; expected 'warm' or 'restarts'")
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


class _KeyConfig(NamedTuple):
    n_yaws: int
    restarts: int
    iterations: int
    warm_iterations: int
    pos_tol: float
    rot_tol_deg: float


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
        """Write ``<path>.npz`` (arrays) and ``<path>.json`` (header), each atomically; returns the npz path."""
        path = Path(path).with_suffix("")
        buf = io.BytesIO()
        np.savez_compressed(buf, xs=self.xs, ys=self.ys, reachable=self.reachable, best_q=self.best_q,
                            manipulability=self.manipulability, clearance=self.clearance)
        atomic_write_bytes(path.with_suffix(".npz"), buf.getvalue())
        atomic_write_json(path.with_suffix(".json"), self.header())
        return path.with_suffix(".npz")

    @classmethod
    def load(cls, path: str | Path) -> "ReachMap":
        """Read ``<path>.json`` and ``<path>.npz``; every header field and array is checked
        (``FileFormatError`` names the file, the field and the problem)."""
        from .map_file import load_reach_map

        return load_reach_map(path)

    def plot(self, path: str | Path, height_index: int = 0) -> Path:
        """PNG heat map of the fraction of reachable yaws, with the table outline and robot base."""
        from ..common.plotting import heatmap_png

        robot = get_robot(self.robot)
        return heatmap_png(path, self.xs, self.ys, self.fraction()[..., height_index], self.table, robot.base_pos[:2],
                           title=f"{self.robot}: yaws reachable at {self.config.heights[height_index] * 100:.0f} cm")


def _solver(robot_name: str, table: TableSpec, cfg: ReachConfig):
    return _restarts_solver(robot_name, table, cfg.solver_key())


@lru_cache(maxsize=4)
def _chain_and_capsules(robot_name: str):
    """The robot, its kinematic chain and its capsule model (built once per robot)."""
    enable_jax_compilation_cache()
    robot = get_robot(robot_name)
    chain = build_chain(robot)
    return robot, chain, build_arm_capsules(robot, chain)


@lru_cache(maxsize=4)
def _restarts_solver(robot_name: str, table: TableSpec, key: tuple):
    """jit(vmap) of IK + collision + manipulability over targets (shared across chunks)."""
    cfg = _KeyConfig(*key)
    robot, chain, arm = _chain_and_capsules(robot_name)
    rot_tol = np.radians(cfg.rot_tol_deg)

    def one(pos, yaw, seeds):
        R = top_down_rotation(yaw)
        res = solve_ik(chain, pos, R, seeds, iterations=cfg.iterations, pos_tol=cfg.pos_tol, rot_tol=rot_tol)
        margin = collision_margin(arm, chain, table, res.q)
        return res.q, res.converged, margin, manipulability(chain, res.q), res.pos_err, res.rot_err

    return jax.jit(jax.vmap(one, in_axes=(0, 0, 0))), chain


def _warm_solver(robot_name: str, table: TableSpec, cfg: ReachConfig):
    return _warm_solver_compiled(robot_name, table, cfg.solver_key())


@lru_cache(maxsize=4)
def _warm_solver_compiled(robot_name: str, table: TableSpec, key: tuple):
    """jit(vmap) over (cell, height) items; inside, a scan over the yaws: yaw 0 from ``restarts``
    seeds, every next yaw from [previous solution with the last joint turned by the yaw step,
    home]. The last joint of both arms turns the gripper about its approach axis, so the warm
    start is nearly exact and ``warm_iterations`` suffice."""
    cfg = _KeyConfig(*key)
    robot, chain, arm = _chain_and_capsules(robot_name)
    rot_tol = np.radians(cfg.rot_tol_deg)
    yaws = jnp.arange(cfg.n_yaws) * jnp.pi / cfg.n_yaws
    # Turning the last joint by theta turns the gripper about its approach axis (ee x) by
    # theta * (axis . x); a yaw step about world +z is a turn about the downward approach by -step.
    last = int(np.flatnonzero(chain.arm_index == len(chain.lower) - 1)[0])
    axis_in_ee = chain.site_rot.T @ chain.joint_axis[last] if last == len(chain.names) - 1 else None
    along = float(axis_in_ee[0]) if axis_in_ee is not None else 1.0
    step = -(jnp.pi / cfg.n_yaws) / (along if abs(along) > 0.5 else 1.0)
    home = jnp.asarray(robot.home, jnp.float32)
    lower, upper = jnp.asarray(chain.lower), jnp.asarray(chain.upper)

    def item(pos, seeds):
        first = solve_ik(chain, pos, top_down_rotation(yaws[0]), seeds, iterations=cfg.iterations, pos_tol=cfg.pos_tol, rot_tol=rot_tol)

        def next_yaw(prev_q, yaw):
            init = jnp.clip(jnp.stack([prev_q.at[-1].add(step), home]), lower, upper)
            res = solve_ik(chain, pos, top_down_rotation(yaw), init, iterations=cfg.warm_iterations, pos_tol=cfg.pos_tol, rot_tol=rot_tol)
            return res.q, res

        _, rest = jax.lax.scan(next_yaw, first.q, yaws[1:])
        q = jnp.concatenate([first.q[None], rest.q])
        ok = jnp.concatenate([first.converged[None], rest.converged])
        margin = jax.vmap(lambda qq: collision_margin(arm, chain, table, qq))(q)
        return q, ok, margin, jax.vmap(lambda qq: manipulability(chain, qq))(q)

    return jax.jit(jax.vmap(item)), chain


@lru_cache(maxsize=4)
def _reach_sphere(robot_name: str) -> tuple[np.ndarray, float]:
    return reach_sphere(_chain_and_capsules(robot_name)[1])


def _run_chunks(solver, inputs: list[np.ndarray], n: int, chunk: int, bar=None) -> tuple[list[np.ndarray], float]:
    """Call ``solver`` on fixed-size chunks of ``inputs`` (padded with the last row)."""
    outs: list[list[np.ndarray]] = []
    t_first = None
    for start in range(0, n, chunk):
        idx = np.arange(start, min(start + chunk, n))
        pad = chunk - len(idx)
        args = [np.concatenate([a[idx], np.repeat(a[idx[-1:]], pad, 0)]) for a in inputs]
        t1 = time.perf_counter()
        res = jax.block_until_ready(solver(*args))
        if t_first is None:
            t_first = time.perf_counter() - t1
        outs.append([np.asarray(r)[: len(idx)] for r in res])
        if bar is not None:
            bar.update(len(idx))
    if not outs:
        return [], 0.0
    return [np.concatenate(parts) for parts in zip(*outs)], t_first or 0.0


def compute_reach_map(robot_name: str, table: TableSpec = TableSpec(), config: ReachConfig = ReachConfig(), region=None,
                      progress: bool = False) -> ReachMap:
    """Solve every (cell, height, yaw) target in fixed-size chunks and assemble the map.

    Targets whose position lies outside the arm's reach sphere (``kinematics.reach_sphere``) are
    marked unreachable without solving.
    """
    config.validate()
    robot = get_robot(robot_name)
    xs, ys = table_grid(table, config.resolution, config.edge_margin, region)
    heights = np.asarray(config.heights)
    nx, ny, nh, nw = len(xs), len(ys), len(heights), config.n_yaws
    n_arm = len(robot.arm_joints)
    X, Y, H = np.meshgrid(xs, ys, heights, indexing="ij")
    item_pos = np.stack([X.ravel(), Y.ravel(), table.top_z + H.ravel()], axis=1).astype(np.float32)  # (cells*heights, 3)
    rng = np.random.default_rng(config.seed)
    home = np.asarray(robot.home, dtype=np.float32)
    q = np.zeros((len(item_pos), nw, n_arm), np.float32)
    ok = np.zeros((len(item_pos), nw), bool)
    margin = np.full((len(item_pos), nw), -1.0, np.float32)
    manip = np.zeros((len(item_pos), nw), np.float32)
    t0 = time.perf_counter()
    if config.strategy == "warm":
        solver, chain = _warm_solver(robot.name, table, config)
    else:
        solver, chain = _solver(robot.name, table, config)
    centre, radius = _reach_sphere(robot.name)
    inside = np.flatnonzero(np.linalg.norm(item_pos - centre, axis=1) <= radius)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(inside) * (1 if config.strategy == "warm" else nw), unit="item", desc=f"reach {robot.name}")
    if config.strategy == "warm":
        seeds = rng.uniform(chain.lower, chain.upper, size=(len(inside), config.restarts, n_arm)).astype(np.float32)
        seeds[:, 0] = home
        res, t_first = _run_chunks(solver, [item_pos[inside], seeds], len(inside), max(1, config.chunk // nw), bar)
        if res:
            q[inside], ok[inside], margin[inside], manip[inside] = res
        # Fallback: in items where some yaws converged and others did not (a joint limit broke
        # the warm chain), solve the failed yaws independently from random restarts.
        partial = ok.any(axis=1) & ~ok.all(axis=1)
        fi, fw = np.nonzero(partial[:, None] & ~ok)
        if len(fi):
            fsolver, _ = _solver(robot.name, table, config)
            fseeds = rng.uniform(chain.lower, chain.upper, size=(len(fi), config.restarts, n_arm)).astype(np.float32)
            fseeds[:, 0] = home
            yaw_values = (fw * np.pi / nw).astype(np.float32)
            fres, _ = _run_chunks(fsolver, [item_pos[fi], yaw_values, fseeds], len(fi), config.chunk)
            fq, fok, fmargin, fmanip = fres[:4]
            better = fok & ~ok[fi, fw]
            q[fi[better], fw[better]], ok[fi[better], fw[better]] = fq[better], True
            margin[fi[better], fw[better]], manip[fi[better], fw[better]] = fmargin[better], fmanip[better]
        n_fallback = len(fi)
    else:
        n_fallback = 0
        yaws = (np.arange(nw) * np.pi / nw).astype(np.float32)
        pos = np.repeat(item_pos[inside], nw, axis=0)
        yaw = np.tile(yaws, len(inside))
        seeds = rng.uniform(chain.lower, chain.upper, size=(len(pos), config.restarts, n_arm)).astype(np.float32)
        seeds[:, 0] = home
        res, t_first = _run_chunks(solver, [pos, yaw, seeds], len(pos), config.chunk, bar)
        if res:
            rq, rok, rmargin, rmanip = res[:4]
            q[inside], ok[inside] = rq.reshape(-1, nw, n_arm), rok.reshape(-1, nw)
            margin[inside], manip[inside] = rmargin.reshape(-1, nw), rmanip.reshape(-1, nw)
    if bar is not None:
        bar.close()
    total = time.perf_counter() - t0
    shape = (nx, ny, nh, nw)
    reachable = (ok & (margin > config.collision_margin)).reshape(shape)
    q4 = q.reshape(shape + (n_arm,))
    man4 = np.where(reachable, manip.reshape(shape), -1.0)
    marg4 = margin.reshape(shape)
    best_q = np.full((nx, ny, n_arm), np.nan, np.float32)
    best_m = np.zeros((nx, ny), np.float32)
    best_c = np.full((nx, ny), np.nan, np.float32)
    any_h = reachable.any(axis=-1)  # (nx, ny, nh)
    for h in reversed(range(nh)):  # the lowest reachable height wins
        ii, jj = np.nonzero(any_h[..., h])
        yaw_i = np.argmax(man4[ii, jj, h, :], axis=-1)
        best_q[ii, jj] = q4[ii, jj, h, yaw_i]
        best_m[ii, jj] = man4[ii, jj, h, yaw_i]
        best_c[ii, jj] = marg4[ii, jj, h, yaw_i]
    n_targets = nx * ny * nh * nw
    meta = {"targets": int(n_targets), "targets_solved": int(len(inside) * nw), "fallback_targets": int(n_fallback), "strategy": config.strategy,
            "first_chunk_s_including_compile": round(t_first, 3), "total_s": round(total, 3),
            "ik_converged": float(ok.mean()), "reachable": float(reachable.mean()),
            "reach_sphere": {"centre": np.round(centre, 4).tolist(), "radius_m": round(radius, 4)}}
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


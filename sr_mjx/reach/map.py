"""Reachability maps of the table top: a grid of cells, top-down targets per cell, batched IK in
JAX (``solve``), collision verdicts under sr_mjx's one collision policy (``world.collision_policy``,
the planner's: mesh robot, 5 mm clearance) on MuJoCo's thread pool, and the ``ReachMap`` product
(save / load / plot).

A target is the end-effector site (grasp centre, x = approach) at ``height`` m above the table top,
pointing straight down, with its closing direction at ``yaw``. It is reachable when IK converges
within ``pos_tol`` m and ``rot_tol_deg`` deg and the solution is collision-free under that policy,
so every stored solution is one the planner accepts.
"""
from __future__ import annotations

import io
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import jax
import numpy as np

from .. import __version__
from ..assets.robots import get_robot
from ..common.errors import SrMjxError
from ..common.files import atomic_write_bytes, atomic_write_json
from ..world.collision_policy import CLEARANCE, ArmBatch
from ..world.compose import compose_world
from ..world.table import TableSpec
from .kinematics import top_down_rotation, top_down_wrist_reachable
from .solve import (
    BACKENDS,
    SolverKey,
    restarts_solver,
    robot_chain,
    robot_reach_sphere,
    robot_wrist_bound,
    run_chunks,
    warm_solver,
)

FORMAT_VERSION = 2  # 2: verdicts under the collision policy, best_height / best_yaw stored
REPAIR_SEEDS_PER_ROUND = 2  # the repair tries its random seeds this many at a time; a target leaves at its first good round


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
    repair_restarts: int = 8  # random seeds for each target the first pass left unreachable (see compute_reach_map)
    repair_iterations: int = 25
    pos_tol: float = 0.002  # m
    rot_tol_deg: float = 2.0
    clearance: float = CLEARANCE  # m: the collision policy's (contacts closer are collisions)
    seed: int = 0
    chunk: int = 4096  # targets per compiled call
    backend: str = "jax"  # IK kinematics: "jax" (pure-JAX chain, faster) or "mjx" (MJX on the robot model); verdicts alike

    def solver_key(self) -> SolverKey:
        """The fields that change the compiled solver (seed and grid do not)."""
        return SolverKey(self.n_yaws, self.restarts, self.iterations, self.warm_iterations, self.pos_tol, self.rot_tol_deg, self.backend)

    def validate(self) -> None:
        if not (np.isfinite(self.resolution) and self.resolution > 0):
            raise SrMjxError(f"resolution must be a positive number of metres, got {self.resolution!r}")
        if self.n_yaws < 1 or self.restarts < 1 or self.iterations < 1 or self.warm_iterations < 1:
            raise SrMjxError("n_yaws, restarts and iterations must be at least 1")
        if self.backend not in BACKENDS:
            raise SrMjxError(f"unknown kinematics backend {self.backend!r}; expected one of {', '.join(BACKENDS)}")
        if self.strategy not in ("warm", "restarts"):
            raise SrMjxError(f"unknown IK strategy {self.strategy!r}; expected 'warm' or 'restarts'")
        if not self.heights or min(self.heights) < 0:
            raise SrMjxError(f"heights must be non-negative metres above the table, got {self.heights!r}")
        if self.resolution > 0.2:
            raise SrMjxError(f"resolution {self.resolution} m would leave one or two cells on the table; use at most 0.2 m")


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
    best_height: np.ndarray  # (nx, ny) int8 index into config.heights of best_q's target; -1 if none
    best_yaw: np.ndarray  # (nx, ny) int8 index into yaws of best_q's target; -1 if none
    meta: dict = field(default_factory=dict)

    def best_target(self, ix: int, iy: int) -> np.ndarray:
        """The 4x4 world ee pose of cell (ix, iy)'s stored solution ``best_q``."""
        from ..common.poses import pose_matrix

        h, w = int(self.best_height[ix, iy]), int(self.best_yaw[ix, iy])
        if h < 0:
            raise SrMjxError(f"cell ({ix}, {iy}) has no reachable target")
        R = np.asarray(top_down_rotation(self.yaws[w]), float)
        return pose_matrix([self.xs[ix], self.ys[iy], self.table.top_z + self.config.heights[h]], R)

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
                               "clearance_m": self.config.clearance},
                "versions": {"jax": jax.__version__}, **self.meta}

    def save(self, path: str | Path) -> Path:
        """Write ``<path>.npz`` (arrays) and ``<path>.json`` (header), each atomically; returns the npz path."""
        path = Path(path).with_suffix("")
        buf = io.BytesIO()
        np.savez_compressed(buf, xs=self.xs, ys=self.ys, reachable=self.reachable, best_q=self.best_q,
                            manipulability=self.manipulability, best_height=self.best_height, best_yaw=self.best_yaw)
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


def compute_reach_map(robot_name: str, table: TableSpec = TableSpec(), config: ReachConfig = ReachConfig(), region=None,
                      progress: bool = False) -> ReachMap:
    """Solve every (cell, height, yaw) target in fixed-size chunks and assemble the map.

    Targets outside the arm's reach sphere, or whose wrist would be out of the arm's reach
    (``kinematics.top_down_wrist_reachable``), are unreachable without solving. After the ``warm``
    chains, failed yaws are re-solved from random restarts in every (cell, height) item where
    another yaw converged, the cell converged at another height, or a neighbouring cell converged
    at this height (a joint limit can break a whole warm chain). Every converged solution is then
    checked for collision with the table and the robot itself under the collision policy. The
    repair runs its seeds ``REPAIR_SEEDS_PER_ROUND`` at a time and keeps, per target, the
    best-manipulability good solution of the first round that has one: the verdicts are those of
    trying every seed at once, at the cost of the rounds actually needed.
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
    manip = np.zeros((len(item_pos), nw), np.float32)
    t0 = time.perf_counter()
    _, chain = robot_chain(robot.name)
    centre, radius = robot_reach_sphere(robot.name)
    wrist = robot_wrist_bound(robot.name)
    inside = np.flatnonzero((np.linalg.norm(item_pos - centre, axis=1) <= radius)
                            & top_down_wrist_reachable(wrist, item_pos, config.pos_tol, np.radians(config.rot_tol_deg)))

    def seeds(n, r):
        out = rng.uniform(chain.lower, chain.upper, size=(n, r, n_arm)).astype(np.float32)
        out[:, 0] = home
        return out

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(inside) * (1 if config.strategy == "warm" else nw), unit="item", desc=f"reach {robot.name}")
    checker = ArmBatch(compose_world(robot, [], table), config.clearance)
    t_check = 0.0
    if config.strategy == "warm":
        solver, _ = warm_solver(robot.name, config.solver_key())
        res, t_first = run_chunks(solver, [item_pos[inside], seeds(len(inside), config.restarts)], len(inside), max(1, config.chunk // nw), bar)
        if res:
            q[inside], ok[inside], manip[inside] = res
        t1 = time.perf_counter()
        valid = np.zeros_like(ok)
        valid[ok] = checker.valid(q[ok])
        t_check += time.perf_counter() - t1
    else:
        valid, t_first = np.zeros_like(ok), 0.0
    # Repair (and the whole of "restarts"): every target left unreachable in an item next to
    # reachable ones, from random restarts, in rounds; per target the best-manipulability
    # collision-free converged seed of the first round that has one is kept.
    todo = np.nonzero(_fallback_items(ok & valid, inside, (nx, ny, nh), config.strategy != "warm")[:, None] & ~(ok & valid))
    n_repair = len(todo[0])
    if n_repair:
        key = config.solver_key()._replace(restarts=config.repair_restarts, iterations=config.repair_iterations)
        rsolver, _ = restarts_solver(robot.name, key)
        fi, fw = todo
        repair_pos, repair_yaw = item_pos[fi], (fw * np.pi / nw).astype(np.float32)
        repair_seeds = seeds(len(fi), config.repair_restarts)
        left = np.arange(len(fi))  # repair targets without a good solution yet
        for start in range(0, config.repair_restarts, REPAIR_SEEDS_PER_ROUND):
            if not len(left):
                break
            res, t_r = run_chunks(rsolver, [repair_pos[left], repair_yaw[left], repair_seeds[left, start:start + REPAIR_SEEDS_PER_ROUND]],
                                  len(left), max(1, config.chunk // REPAIR_SEEDS_PER_ROUND))
            t_first = t_first or t_r
            rq, rok, rmanip = res
            t1 = time.perf_counter()
            rvalid = np.zeros_like(rok)
            rvalid[rok] = checker.valid(rq[rok])
            t_check += time.perf_counter() - t1
            good = rok & rvalid
            hit = good.any(axis=1)
            pick = np.argmax(np.where(good, rmanip, -1.0), axis=1)
            rows = np.flatnonzero(hit)
            ti, tw = fi[left[rows]], fw[left[rows]]
            q[ti, tw], manip[ti, tw] = rq[rows, pick[rows]], rmanip[rows, pick[rows]]
            ok[ti, tw] = valid[ti, tw] = True
            left = left[~hit]
    if bar is not None:
        bar.close()
    reachable = (ok & valid).reshape(nx, ny, nh, nw)
    best_q, best_m, best_h, best_w = _best_solutions(reachable, q.reshape(nx, ny, nh, nw, n_arm), manip.reshape(nx, ny, nh, nw))
    meta = {"targets": int(nx * ny * nh * nw), "targets_solved": int(len(inside) * nw), "repaired_targets": int(n_repair),
            "strategy": config.strategy, "backend": config.backend, "first_chunk_s_including_compile": round(t_first, 3),
            "collision_check_s": round(t_check, 3), "total_s": round(time.perf_counter() - t0, 3),
            "ik_converged": float(ok.mean()), "in_collision": float((ok & ~valid).mean()), "reachable": float(reachable.mean()),
            "reach_sphere": {"centre": np.round(centre, 4).tolist(), "radius_m": round(radius, 4)},
            "wrist_bound": {"body": chain.names[wrist.body], "offset_in_ee_m": np.round(wrist.offset, 4).tolist(),
                            "centre": np.round(wrist.centre, 4).tolist(), "radius_m": round(wrist.radius, 4)}}
    return ReachMap(robot.name, table, config, xs, ys, reachable, best_q, best_m, best_h, best_w, meta)


def _fallback_items(ok: np.ndarray, inside: np.ndarray, shape: tuple[int, int, int], everywhere: bool = False) -> np.ndarray:
    """(items,) which (cell, height) items get random restarts for their failed yaws: those inside
    the reach sphere where some yaw succeeded, the cell succeeded at another height, or a
    4-neighbour cell succeeded at this height (``everywhere``: every item inside the sphere)."""
    nx, ny, nh = shape
    if everywhere:
        mask = np.zeros(nx * ny * nh, bool)
        mask[inside] = True
        return mask
    conv = ok.any(axis=1).reshape(nx, ny, nh)
    near = conv.any(axis=2, keepdims=True) | conv
    pad = np.pad(conv, ((1, 1), (1, 1), (0, 0)))
    near |= pad[:-2, 1:-1] | pad[2:, 1:-1] | pad[1:-1, :-2] | pad[1:-1, 2:]
    mask = np.zeros(nx * ny * nh, bool)
    mask[inside] = True
    return near.reshape(-1) & mask & ~ok.all(axis=1)


def _best_solutions(reachable, q5, manip4):
    """Per cell: the solution at the lowest reachable height with the best manipulability, its
    manipulability, and the height and yaw indices (-1 where the cell is unreachable)."""
    nx, ny, nh, nw, n_arm = q5.shape
    man4 = np.where(reachable, manip4, -1.0)
    best_q = np.full((nx, ny, n_arm), np.nan, np.float32)
    best_m = np.zeros((nx, ny), np.float32)
    best_h = np.full((nx, ny), -1, np.int8)
    best_w = np.full((nx, ny), -1, np.int8)
    any_h = reachable.any(axis=-1)
    for h in reversed(range(nh)):  # the lowest reachable height wins
        ii, jj = np.nonzero(any_h[..., h])
        w = np.argmax(man4[ii, jj, h, :], axis=-1)
        best_q[ii, jj], best_m[ii, jj], best_h[ii, jj], best_w[ii, jj] = q5[ii, jj, h, w], man4[ii, jj, h, w], h, w
    return best_q, best_m, best_h, best_w


def reach_hook_plan(reach_map: ReachMap, plan_fn) -> np.ndarray:
    """Supplement D.1 with a planner: ``plan_fn(q_goal) -> bool`` for each cell's best solution.

    Returns (nx, ny) booleans (False where the IK map has no solution). The planning issue plugs
    OMPL in here; until then a caller can pass any feasibility predicate.
    """
    out = np.zeros(reach_map.best_q.shape[:2], bool)
    for ix, iy in zip(*np.nonzero(np.all(np.isfinite(reach_map.best_q), axis=-1))):
        out[ix, iy] = bool(plan_fn(reach_map.best_q[ix, iy]))
    return out


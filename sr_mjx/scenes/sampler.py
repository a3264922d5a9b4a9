"""Batched scene-candidate sampling in pure JAX (PRNG keys, padding and masks; no Python loop per
candidate).

One candidate: ``N_OBJECTS`` distinct objects (random, or given), for each a stable pose drawn by
its probability (or uniformly over the kept poses) and a yaw uniform in [0, 2 pi). The first is
placed on a reachable grid cell near the front edge; each next one on a cell near an object already
placed (SceneReplica's breadth-first spread: an anchor among the placed objects, a random direction,
a distance between 0.6 and 1 times the sum of the two footprint radii plus ``spread`` m, snapped to
the grid), accepted when its footprint lies on the table, its cell is reachable and its footprint
clears every placed footprint by ``clearance`` m (exact separating-axis test). ``tries`` spots are
drawn per object; a candidate with an object that found no spot is rejected, and the filter that
rejected it is reported (footprint: no spot on the table free of overlap; reach: free spots but
none reachable).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..assets.objects import ObjectModel
from ..reach.map import ReachMap
from .footprints import (
    MAX_VERTICES,
    footprint_edges,
    footprint_polygon,
    overlap_of_translates,
)

N_OBJECTS = 5
SAMPLER_VERSION = 2  # recorded in job.json; 2: the anchor distance's two terms are independent draws (1 drew both from one key)


MAX_POSES = 8


REJECT_NONE, REJECT_FOOTPRINT, REJECT_REACH = 0, 1, 2


@dataclass(frozen=True)
class SamplerConfig:
    clearance: float = 0.01  # m between footprints
    spread: float = 0.05  # m of extra distance to the anchor
    tries: int = 12
    front_band: float = 0.12  # m: first object's cell within this of the nearest reachable x
    min_reach_fraction: float = 0.5  # of yaws reachable at the lowest height that has reachable cells
    table_margin: float = 0.02  # m: footprints this far inside the table edges
    pose_sampling: str = "probability"  # or "uniform"


class SamplerTables(NamedTuple):
    """Static arrays the sampler reads (all numpy, float32)."""

    footprints: np.ndarray  # (n_obj, MAX_POSES, MAX_VERTICES, 2)
    pose_logits: np.ndarray  # (n_obj, MAX_POSES), -inf for padding
    radius: np.ndarray  # (n_obj, MAX_POSES)
    cells: np.ndarray  # (M, 2) reachable cell centres
    front_cells: np.ndarray  # (F, 2) reachable cells in the front band
    reach_frac: np.ndarray  # (nx, ny)
    grid: np.ndarray  # (x0, y0, resolution)
    table_box: np.ndarray  # (xmin, xmax, ymin, ymax) inner bounds for footprints
    object_logits: np.ndarray  # (n_obj,) 0, or -inf for an object that is never chosen
    normals: np.ndarray  # (n_obj, MAX_POSES, MAX_VERTICES, 2) outward unit edge normals at yaw 0
    offsets: np.ndarray  # (n_obj, MAX_POSES, MAX_VERTICES) n . v of each edge at yaw 0, origin
    edge_ok: np.ndarray  # (n_obj, MAX_POSES, MAX_VERTICES) edges of non-zero length


def build_tables(models: list[ObjectModel], reach_map: ReachMap, cfg: SamplerConfig, pose_masks=None) -> SamplerTables:
    """Sampler tables for ``models``. ``pose_masks``: per model None or a bool mask over its stable
    poses; only poses marked True are drawn (probabilities renormalised over them). An object whose
    mask allows no pose is never chosen; fewer than ``N_OBJECTS`` choosable objects is an error."""
    n = len(models)
    excluded: list[int] = []
    fp = np.zeros((n, MAX_POSES, MAX_VERTICES, 2), np.float32)
    logits = np.full((n, MAX_POSES), -np.inf, np.float32)
    radius = np.zeros((n, MAX_POSES), np.float32)
    for i, m in enumerate(models):
        k = min(len(m.stable_poses), MAX_POSES)
        probs = m.stable_poses.probabilities[:k] if cfg.pose_sampling == "probability" else np.ones(k)
        if pose_masks is not None and pose_masks[i] is not None:
            allowed = np.asarray(pose_masks[i], bool)[:k]
            if allowed.any():
                probs = np.where(allowed, probs, 0.0)
            else:  # no allowed pose: the object is never chosen (its pose table stays valid)
                excluded.append(i)
        probs = probs / probs.sum()
        for p in range(k):
            fp[i, p] = footprint_polygon(m, p)
            radius[i, p] = np.linalg.norm(fp[i, p], axis=1).max()
        for p in range(k, MAX_POSES):
            fp[i, p] = fp[i, 0]
        with np.errstate(divide="ignore"):
            logits[i, :k] = np.log(probs)
    if n - len(excluded) < N_OBJECTS:
        from ..common.errors import SrMjxError

        names = [models[i].object_id for i in excluded]
        raise SrMjxError(f"only {n - len(excluded)} objects have an allowed stable pose (excluded: {names}); a scene needs {N_OBJECTS}")
    object_logits = np.zeros(n, np.float32)
    object_logits[excluded] = -np.inf
    # The lowest target height with any reachable cell: 5 cm for both robots. (With the gym
    # Panda's capsule fingers, whose tips ended 49.5 mm beyond the grasp point, the Panda reached
    # no top-down target 5 cm above the top and this fell back to 10 cm; its fingers now carry the
    # trial gripper's pads, ending at 42 mm.)
    fractions = reach_map.fraction()
    level = next((h for h in range(fractions.shape[-1]) if np.any(fractions[..., h] >= cfg.min_reach_fraction)), 0)
    frac = fractions[..., level].astype(np.float32)
    X, Y = np.meshgrid(reach_map.xs, reach_map.ys, indexing="ij")
    ok = frac >= cfg.min_reach_fraction
    cells = np.stack([X[ok], Y[ok]], axis=1).astype(np.float32)
    if len(cells) == 0:
        from ..common.errors import SrMjxError

        raise SrMjxError("the reach map has no reachable cell: no scene can be placed")
    front = cells[:, 0] <= cells[:, 0].min() + cfg.front_band
    t = reach_map.table
    box = np.array([t.centre_x - t.size_x / 2 + cfg.table_margin, t.centre_x + t.size_x / 2 - cfg.table_margin,
                    t.centre_y - t.size_y / 2 + cfg.table_margin, t.centre_y + t.size_y / 2 - cfg.table_margin], np.float32)
    grid = np.array([reach_map.xs[0], reach_map.ys[0], reach_map.config.resolution], np.float32)
    normals, offsets, edge_ok = footprint_edges(fp)
    return SamplerTables(fp, logits, radius, cells, cells[front], frac, grid, box, object_logits, normals, offsets, edge_ok)


class Candidates(NamedTuple):
    objects: jax.Array  # (B, N) indices into the model list
    poses: jax.Array  # (B, N) stable-pose indices
    yaws: jax.Array  # (B, N) rad
    xy: jax.Array  # (B, N, 2) m
    valid: jax.Array  # (B,)
    reject: jax.Array  # (B,) REJECT_* code


def _reach_lookup(t: SamplerTables, xy):
    x0, y0, res = t.grid[0], t.grid[1], t.grid[2]
    ix = jnp.round((xy[..., 0] - x0) / res).astype(jnp.int32)
    iy = jnp.round((xy[..., 1] - y0) / res).astype(jnp.int32)
    nx, ny = t.reach_frac.shape
    inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
    return jnp.where(inside, jnp.asarray(t.reach_frac)[jnp.clip(ix, 0, nx - 1), jnp.clip(iy, 0, ny - 1)], 0.0)


def sample_candidate(t: SamplerTables, cfg: SamplerConfig, key, fixed_objects=None):
    """One candidate (pure JAX). ``fixed_objects`` (N,) int array or None for a random choice."""
    n_obj = t.footprints.shape[0]
    k_obj, k_pose, k_yaw, k_first, k_place = jax.random.split(key, 5)
    if fixed_objects is None:  # N distinct objects among the choosable ones (Gumbel top-k)
        g = jax.random.gumbel(k_obj, (n_obj,)) + jnp.asarray(t.object_logits)
        objs = jnp.argsort(-g)[:N_OBJECTS]
    else:
        objs = fixed_objects
    poses = jax.random.categorical(k_pose, jnp.asarray(t.pose_logits)[objs], axis=-1)
    yaws = jax.random.uniform(k_yaw, (N_OBJECTS,), maxval=2 * jnp.pi)
    polys = jnp.asarray(t.footprints)[objs, poses]  # (N, K, 2) at yaw 0, origin
    radii = jnp.asarray(t.radius)[objs, poses]
    res = t.grid[2]
    origin = t.grid[:2]

    first = jax.random.randint(k_first, (cfg.tries,), 0, len(t.front_cells))
    xy_try0 = jnp.asarray(t.front_cells)[first]
    placed_poly = jnp.zeros((N_OBJECTS, MAX_VERTICES, 2))
    xy = jnp.zeros((N_OBJECTS, 2))
    ok_all = jnp.array(True)
    reject = jnp.array(REJECT_NONE)

    normals0 = jnp.asarray(t.normals)[objs, poses]  # (N, K, 2) edge normals at yaw 0
    offsets0 = jnp.asarray(t.offsets)[objs, poses]
    edge_ok = jnp.asarray(t.edge_ok)[objs, poses]  # object i is placed i-th, so its edges are placed_ok[i]
    placed_ok = edge_ok
    placed_n = jnp.zeros((N_OBJECTS, MAX_VERTICES, 2))
    placed_d = jnp.zeros((N_OBJECTS, MAX_VERTICES))

    def choose(xy_tries, i, placed_poly, placed_n, placed_d, n_placed):
        # The object's footprint and edges rotated once (a rotation turns the normals and keeps the
        # offsets n . v at the origin); every try is a translate of it, so the table test needs
        # only the footprint's extent and the separating-axis test shares its projections.
        c, s = jnp.cos(yaws[i]), jnp.sin(yaws[i])
        R = jnp.array([[c, -s], [s, c]])
        rot = polys[i] @ R.T  # (K, 2) at the origin
        n_rot = normals0[i] @ R.T  # (K, 2)
        lo, hi = rot.min(axis=0), rot.max(axis=0)
        box = t.table_box
        on_table = ((xy_tries[:, 0] + lo[0] >= box[0]) & (xy_tries[:, 0] + hi[0] <= box[1])
                    & (xy_tries[:, 1] + lo[1] >= box[2]) & (xy_tries[:, 1] + hi[1] <= box[3]))

        if n_placed == 0:
            free = on_table
        else:  # n_placed is static: compare with the placed footprints only
            hit = jax.vmap(lambda q, qn, qd, qok: overlap_of_translates(rot, n_rot, offsets0[i], edge_ok[i], xy_tries, q, qn, qd, qok,
                                                                        cfg.clearance))(
                placed_poly[:n_placed], placed_n[:n_placed], placed_d[:n_placed], placed_ok[:n_placed])  # (placed, T)
            free = on_table & ~jnp.any(hit, axis=0)
        reach_ok = _reach_lookup(t, xy_tries) >= cfg.min_reach_fraction
        good = free & reach_ok
        idx = jnp.argmax(good)
        code = jnp.where(jnp.any(good), REJECT_NONE, jnp.where(jnp.any(free), REJECT_REACH, REJECT_FOOTPRINT))
        spot = xy_tries[idx]
        return spot, rot + spot, n_rot, offsets0[i] + n_rot @ spot, jnp.any(good), code

    p0, poly0, n0, d0, ok0, code0 = choose(xy_try0, 0, placed_poly, placed_n, placed_d, 0)
    xy = xy.at[0].set(p0)
    placed_poly = placed_poly.at[0].set(poly0)
    placed_n, placed_d = placed_n.at[0].set(n0), placed_d.at[0].set(d0)
    ok_all = ok0
    reject = code0
    keys = jax.random.split(k_place, N_OBJECTS)
    for i in range(1, N_OBJECTS):  # static unroll over the 5 objects
        ka, kt, kd, ks = jax.random.split(keys[i], 4)
        anchor = jax.random.randint(ka, (cfg.tries,), 0, i)
        theta = jax.random.uniform(kt, (cfg.tries,), maxval=2 * jnp.pi)
        rsum = radii[i] + radii[anchor]
        dist = jax.random.uniform(kd, (cfg.tries,), minval=0.6, maxval=1.0) * rsum + jax.random.uniform(ks, (cfg.tries,), maxval=cfg.spread)
        raw = xy[anchor] + dist[:, None] * jnp.stack([jnp.cos(theta), jnp.sin(theta)], axis=1)
        snapped = jnp.round((raw - origin) / res) * res + origin
        pi, polyi, ni, di, oki, codei = choose(snapped, i, placed_poly, placed_n, placed_d, i)
        xy = xy.at[i].set(pi)
        placed_poly = placed_poly.at[i].set(polyi)
        placed_n, placed_d = placed_n.at[i].set(ni), placed_d.at[i].set(di)
        reject = jnp.where(ok_all & ~oki, codei, reject)
        ok_all = ok_all & oki
    return objs, poses, yaws, xy, ok_all, reject


SUB_BATCH = 4096  # candidates per vmapped block inside one call (lax.map over blocks)


@lru_cache(maxsize=8)
def _batched(cfg: SamplerConfig, tables_id: int, fixed: bool, sub: int | None = None):
    """jit of the vmapped sampler; with ``sub``, a ``lax.map`` over blocks of ``sub`` candidates.
    Measured (16,384 candidates, 2 cores, 2026-12-17, translate-shared separating-axis test):
    blocks of 1,024 / 2,048 / 4,096 / 8,192 and one vmap of all: 51k / 65k / 71k / 71k / 66k
    candidates/s (before that test, when every try materialised its own polygon products: 35k /
    38k / 33k and 27k for one vmap)."""
    from ..common.cache import enable_jax_compilation_cache

    enable_jax_compilation_cache()
    tables = _TABLES[tables_id]
    if fixed:
        one = jax.vmap(lambda k, o: sample_candidate(tables, cfg, k, o))
    else:
        one = jax.vmap(lambda k: sample_candidate(tables, cfg, k))
    if sub is None:
        return jax.jit(one)

    def blocked(*args):
        out = jax.lax.map(lambda a: one(*a), tuple(x.reshape((-1, sub) + x.shape[1:]) for x in args))
        return tuple(o.reshape((-1,) + o.shape[2:]) for o in out)

    return jax.jit(blocked)


_TABLES: dict[int, SamplerTables] = {}


def sample_candidates(tables: SamplerTables, cfg: SamplerConfig, key, batch: int, fixed_objects: np.ndarray | None = None) -> Candidates:
    """``batch`` candidates from ``key`` (jit + vmap, compiled once per tables/config/batch)."""
    _TABLES.setdefault(id(tables), tables)
    keys = jax.random.split(key, batch)
    sub = SUB_BATCH if batch > SUB_BATCH and batch % SUB_BATCH == 0 else None
    if fixed_objects is None:
        out = _batched(cfg, id(tables), False, sub)(keys)
    else:
        objs = jnp.broadcast_to(jnp.asarray(fixed_objects, jnp.int32), (batch, N_OBJECTS))
        out = _batched(cfg, id(tables), True, sub)(keys, objs)
    return Candidates(*[np.asarray(o) for o in out])

"""Goal configurations of end-effector poses: batched JAX IK from several seeds (home, the start,
then random), clipped to the limits, filtered to collision-free and mutually distinct solutions,
nearest to the start first. Poses are 4x4 world-frame ``sr_mjx:ee`` poses; joints in radians."""
from __future__ import annotations

import math
from typing import Callable

import jax.numpy as jnp
import numpy as np

from ..common.errors import PlanningError
from .ik import IK_CHUNK, jit_ik


def ik_seeds(rng: np.random.Generator, limits: np.ndarray, count: int, home: np.ndarray, start_q=None) -> np.ndarray:
    """(count, n) float32 seeds: home, the start (when given), then uniform within ``limits``."""
    seeds = rng.uniform(limits[:, 0], limits[:, 1], size=(count, len(limits)))
    seeds[0] = home
    if start_q is not None:
        seeds[1] = start_q
    return seeds.astype(np.float32)


def collision_free_ik(robot_name: str, iterations: int, poses, limits: np.ndarray, seeds: Callable[[], np.ndarray],
                      valid: Callable[[np.ndarray], bool], reference: np.ndarray, distinct: float = 0.05) -> list[tuple[np.ndarray, int]]:
    """For each pose (G, 4, 4): the collision-free IK solutions (K, n) at least ``distinct`` rad
    (L2) apart, nearest to ``reference`` first, and how many seeds converged. One jit(vmap) call
    per ``IK_CHUNK`` poses (a single pose is its own shape); ``seeds()`` gives (S, n) per pose."""
    T = np.asarray(poses, float)
    if T.ndim != 3 or T.shape[1:] != (4, 4) or not np.all(np.isfinite(T)):
        raise PlanningError(f"pose goals must be finite 4x4 matrices, got shape {T.shape}")
    G, n = len(T), len(limits)
    chunk = 1 if G == 1 else IK_CHUNK
    size = chunk * math.ceil(G / chunk)
    T = np.concatenate([T, np.repeat(T[-1:], size - G, 0)])
    f = jit_ik(robot_name, iterations)
    all_seeds = np.stack([seeds() for _ in range(size)])
    out = []
    for c in range(0, size, chunk):
        sl = slice(c, c + chunk)
        res = f(jnp.asarray(T[sl, :3, 3], jnp.float32), jnp.asarray(T[sl, :3, :3], jnp.float32), all_seeds[sl])
        for ok, qs in zip(np.asarray(res.converged), np.asarray(res.q, float)):
            qs = np.clip(qs[ok], limits[:, 0], limits[:, 1])
            qs = qs[np.argsort(np.linalg.norm(qs - reference, axis=1), kind="stable")]
            keep = []
            for q in qs:
                if all(np.linalg.norm(q - p) > distinct for p in keep) and valid(q):
                    keep.append(q)
            out.append((np.array(keep).reshape(-1, n), int(ok.sum())))
    return out[:G]

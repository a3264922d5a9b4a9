"""Scene-set selection: N scenes with each object's count in a range and maximal stable-pose
diversity.

Score = sum over objects of the Shannon entropy (nats) of the histogram of that object's
stable-pose ids over the selected set. (SceneReplica's script took the entropy of the pose id
values themselves, which rewards large ids rather than many distinct poses; this counts poses.)
Optimiser: greedy construction from several random starts (their number a work budget, so a
small pool gets many), then best-improvement local search
(one selected scene for one unselected, over the whole pool) while the score rises and the counts
stay in range. Random valid selections are drawn for comparison.

The score changes are computed for every pool scene at once (``PoolIndex``): an object's entropy
is ``log N - S / N`` with N its count and S the sum of ``h log h`` over its pose histogram, so
adding or removing one scene changes N and S of its objects only, in O(1) each.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.errors import SrMjxError


def _xlogx(x):
    x = np.asarray(x, float)
    return np.where(x > 0, x * np.log(np.maximum(x, 1e-300)), 0.0)


class PoolIndex:
    """The pool as arrays: per scene its objects (indices into the universe) and pose ids."""

    def __init__(self, object_ids: list[list[str]], pose_ids: list[list[int]], universe: list[str]):
        idx = {o: k for k, o in enumerate(universe)}
        self.m, self.u = len(object_ids), len(universe)
        width = max((len(r) for r in object_ids), default=0)
        self.obj = np.full((self.m, width), -1, int)
        self.pose = np.zeros((self.m, width), int)
        for i, (objs, poses) in enumerate(zip(object_ids, pose_ids)):
            self.obj[i, : len(objs)] = [idx[o] for o in objs]
            self.pose[i, : len(objs)] = poses
        self.n_pose = int(self.pose.max()) + 1 if self.m else 1
        self.scene_counts = np.zeros((self.m, self.u), int)
        rows = np.repeat(np.arange(self.m), width)
        ok = self.obj.ravel() >= 0
        np.add.at(self.scene_counts, (rows[ok], self.obj.ravel()[ok]), 1)
        self.scene_mask = self.scene_counts.astype(np.float64)  # for BLAS matrix-vector products

    def histogram(self, chosen) -> np.ndarray:
        """(universe, poses) counts of the chosen scenes."""
        h = np.zeros((self.u, self.n_pose), int)
        sel = self.obj[list(chosen)]
        ok = sel >= 0
        np.add.at(h, (sel[ok], self.pose[list(chosen)][ok]), 1)
        return h

    @staticmethod
    def _terms(h: np.ndarray):
        """Per object: count N, S = sum of h log h, entropy log N - S / N (0 for an unused one)."""
        n = h.sum(axis=1).astype(float)
        s = _xlogx(h).sum(axis=1)
        return n, s, np.where(n > 0, np.log(np.maximum(n, 1.0)) - s / np.maximum(n, 1.0), 0.0)

    @staticmethod
    def score(h: np.ndarray) -> float:
        return float(PoolIndex._terms(h)[2].sum())

    def gains(self, h: np.ndarray) -> np.ndarray:
        """(m,) score change of adding each pool scene to the histogram ``h``."""
        n, s, ent = self._terms(h)
        ok = self.obj >= 0
        o = np.where(ok, self.obj, 0)
        hop = h[o, self.pose]
        n2 = n[o] + 1.0
        s2 = s[o] - _xlogx(hop) + _xlogx(hop + 1)
        new = np.log(n2) - s2 / n2
        return np.where(ok, new - ent[o], 0.0).sum(axis=1)


def _fits(sc: np.ndarray, c: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """(m,) whether ``c + sc[i]`` lies in [lo, hi] for every object; ``sc`` holds 0/1 (a scene
    has each object at most once), so this is two matrix-vector products."""
    short = c < lo
    if np.any(c < lo - 1) or np.any(c > hi):
        return np.zeros(len(sc), bool)
    return (sc @ (c >= hi).astype(sc.dtype) == 0) & (sc @ short.astype(sc.dtype) == short.sum())


def _fits_above(sc: np.ndarray, c: np.ndarray, hi: int) -> np.ndarray:
    """(m,) whether ``c + sc[i]`` stays at or below ``hi`` for every object."""
    return sc @ (c >= hi).astype(sc.dtype) == 0


def pose_entropy_score(object_ids: list[list[str]], pose_ids: list[list[int]], chosen) -> float:
    hist: dict[str, dict[int, int]] = {}
    for i in chosen:
        for o, p in zip(object_ids[i], pose_ids[i]):
            h = hist.setdefault(o, {})
            h[p] = h.get(p, 0) + 1
    total = 0.0
    for h in hist.values():
        c = np.array(list(h.values()), float)
        q = c / c.sum()
        total += float(-(q * np.log(q)).sum())
    return total


def counts(object_ids: list[list[str]], chosen, universe: list[str]) -> np.ndarray:
    idx = {o: k for k, o in enumerate(universe)}
    c = np.zeros(len(universe), int)
    for i in chosen:
        for o in object_ids[i]:
            c[idx[o]] += 1
    return c


@dataclass
class Selection:
    chosen: list[int]
    score: float
    counts: dict[str, int]
    random_scores: list[float]
    n_candidates: int

    def summary(self) -> dict:
        """The score beside random valid selections' mean and best (None when no random draw was
        a valid selection: a narrow count range can leave none)."""
        r = np.asarray(self.random_scores, float)
        return {"score_nats": round(self.score, 4), "random_valid_mean": round(float(r.mean()), 4) if len(r) else None,
                "random_valid_max": round(float(r.max()), 4) if len(r) else None, "random_valid_draws": len(r),
                "n_candidates": self.n_candidates}


def _local_search(pool: PoolIndex, chosen: list[int], lo: int, hi: int, banned=None, eps: float = 1e-9) -> list[int]:
    """Best-improvement swaps over the whole pool until none raises the score."""
    blocked = np.zeros(pool.m, bool)
    if banned is not None:
        blocked[list(banned)] = True
    while True:
        h = pool.histogram(chosen)
        base = PoolIndex.score(h)
        c = pool.scene_counts[chosen].sum(axis=0)
        best = (eps, None, None)
        taken = blocked.copy()
        taken[chosen] = True
        for a in chosen:
            ha = h.copy()
            oa = pool.obj[a][pool.obj[a] >= 0]
            np.add.at(ha, (oa, pool.pose[a][: len(oa)]), -1)
            rest = PoolIndex.score(ha)
            ca = c - pool.scene_counts[a]
            ok = _fits(pool.scene_mask, ca, lo, hi) & ~taken
            if not ok.any():
                continue
            g = np.where(ok, rest + pool.gains(ha) - base, -np.inf)
            b = int(np.argmax(g))
            if g[b] > best[0]:
                best = (g[b], a, b)
        if best[1] is None:
            return chosen
        chosen = [best[2] if x == best[1] else x for x in chosen]


RESTART_BUDGET = 2_000_000  # pool scenes x selected scenes x starts of the default optimiser


def select_scenes(object_ids: list[list[str]], pose_ids: list[list[int]], universe: list[str], n: int = 20,
                  count_range: tuple[int, int] = (5, 7), seed: int = 0, restarts: int | None = None, random_draws: int = 200) -> Selection:
    """Choose ``n`` of the candidate scenes (each a list of object ids and stable-pose ids).
    ``restarts``: greedy starts, by default a fixed budget of pool scenes x selected scenes
    (``RESTART_BUDGET``) between 20 and 400 starts: a 20-of-5,000 selection gets 20, a small pool
    the many starts its rugged score needs (3 of 102: 400)."""
    lo, hi = count_range
    m = len(object_ids)
    if restarts is None:
        restarts = int(np.clip(RESTART_BUDGET // max(1, m * n), 20, 400))
    if m < n:
        raise SrMjxError(f"need at least {n} candidate scenes to select from, got {m}")
    rng = np.random.default_rng(seed)
    pool = PoolIndex(object_ids, pose_ids, universe)
    sc = pool.scene_counts
    best = None
    for _ in range(restarts):
        chosen, c = [], np.zeros(len(universe), int)
        taken = np.zeros(m, bool)
        tiebreak = rng.permutation(m)  # this start's order among equals
        for _step in range(n):
            # greedy: the scene that most helps under-filled objects, then the least-used objects
            # (keeps counts level), then the largest entropy gain among the 64 best so far
            ok = ~taken & _fits_above(pool.scene_mask, c, hi)
            if not ok.any():
                break
            need = sc @ (np.maximum(lo - c, 0) > 0)
            need = np.where(ok, need, -1)
            cand = np.flatnonzero(need == need.max())
            load = sc[cand] @ c
            top = cand[np.lexsort((tiebreak[cand], load))][:64]
            g = pool.gains(pool.histogram(chosen))[top] if chosen else np.zeros(len(top))
            pick = int(top[int(np.argmax(g))])
            chosen.append(pick)
            taken[pick] = True
            c += sc[pick]
        if len(chosen) < n or not np.all((c >= lo) & (c <= hi)):
            continue
        chosen = _local_search(pool, chosen, lo, hi)
        score = PoolIndex.score(pool.histogram(chosen))
        if best is None or score > best[1] + 1e-12:
            best = (chosen, score)
    if best is None:
        raise SrMjxError(f"no selection of {n} scenes keeps every object's count in {count_range}; generate more candidates or widen the range")
    # Baseline: random valid selections (uniform picks among the scenes that serve an under-filled
    # object without overfilling any; plain uniform draws of 20 almost never meet the counts).
    randoms = []
    for _ in range(random_draws * 2):
        if len(randoms) >= random_draws:
            break
        chosen_r, c = [], np.zeros(len(universe), int)
        for _step in range(n):
            deficit = np.maximum(lo - c, 0) > 0
            ok = _fits_above(pool.scene_mask, c, hi) & ((pool.scene_mask @ deficit > 0) | ~deficit.any())
            ok[chosen_r] = False
            if not ok.any():
                break
            pick = int(rng.choice(np.flatnonzero(ok)))
            chosen_r.append(pick)
            c += sc[pick]
        if len(chosen_r) == n and np.all((c >= lo) & (c <= hi)):
            randoms.append(PoolIndex.score(pool.histogram(chosen_r)))
    chosen, score = best
    c = sc[chosen].sum(axis=0)
    return Selection(sorted(int(i) for i in chosen), float(score), {o: int(c[k]) for k, o in enumerate(universe)}, randoms, m)


def best_swaps(pool: PoolIndex, chosen: list[int], out: int, banned: set[int], count_range: tuple[int, int], k: int = 1) -> list[int]:
    """Up to ``k`` scenes that best replace ``chosen``'s scene ``out``, best first: among the pool
    scenes not chosen and not ``banned``, those whose swap keeps every object's count in
    ``count_range``, by the score after the swap (ties: the lowest index)."""
    lo, hi = count_range
    rest = [i for i in chosen if i != out]
    h = pool.histogram(rest)
    c = pool.scene_counts[rest].sum(axis=0) if rest else np.zeros(pool.u, int)
    ok = _fits(pool.scene_mask, c, lo, hi)
    ok[list(set(chosen) | set(banned))] = False
    if not ok.any():
        return []
    g = np.where(ok, pool.gains(h), -np.inf)
    order = np.lexsort((np.arange(pool.m), -g))
    return [int(b) for b in order[: min(k, int(ok.sum()))]]


def widened_ranges(count_range: tuple[int, int], n: int):
    """Count ranges from ``count_range`` outwards, by the total widening (lower bound lowered plus
    upper bound raised, 0 first: the range itself), at each total the lower bound lowered most
    first; never below 0 or above ``n``. Either bound moves only as far as needed: a pool that
    forces one object above the upper bound keeps the lower bound."""
    lo, hi = count_range
    for total in range(lo + max(n - hi, 0) + 1):
        for down in range(min(total, lo), -1, -1):
            if hi + total - down <= max(n, hi):
                yield lo - down, hi + total - down


def ranges_around(count_range: tuple[int, int], n: int, current: tuple[int, int]):
    """``widened_ranges`` of ``count_range`` that hold ``current`` (a range already in use) and are
    wider than it, the least widened first: what a search that must widen ``current`` tries next."""
    return (r for r in widened_ranges(count_range, n) if r[0] <= current[0] and r[1] >= current[1] and r != tuple(current))


def select_relaxed(object_ids: list[list[str]], pose_ids: list[list[int]], universe: list[str], n: int, count_range: tuple[int, int],
                   seed: int = 0) -> tuple[Selection, tuple[int, int], str | None]:
    """``select_scenes`` in the count range relaxed only as far as needed: the range itself, else
    one bound moved, the least first (the lower bound at a tie, as before), else both
    (``widened_ranges``). Returns (selection, range used, a note saying why, or None)."""
    from collections import Counter

    lo, hi = count_range

    def attempt(r):
        try:
            return select_scenes(object_ids, pose_ids, universe, n, r, seed)
        except SrMjxError:
            return None

    sel = attempt((lo, hi))
    if sel is not None:
        return sel, (lo, hi), None
    used = None  # one bound alone first, by how far it moves (the lower first at a tie), both only when neither suffices
    one_sided = [r for d in range(1, max(lo, n - hi) + 1) for r in ((lo - d, hi), (lo, hi + d)) if r[0] >= 0 and r[1] <= max(n, hi)]
    two_sided = [r for r in widened_ranges(count_range, n) if r[0] < lo and r[1] > hi]
    for r in one_sided + two_sided:
        if (sel := attempt(r)) is not None:
            used = r
            break
    if used is None:  # nothing at any range: the widest one's own error names the problem
        used = (0, max(n, hi))
        sel = select_scenes(object_ids, pose_ids, universe, n, used, seed)
    note = None
    if used != (lo, hi):
        avail = Counter(o for r in object_ids for o in r)
        scarce = {o: avail.get(o, 0) for o in universe if avail.get(o, 0) < lo}
        note = f"no selection found within count range {tuple(count_range)} for this pool; used {used}"
        if scarce:
            note += f". Objects in fewer than {lo} passing scenes: {scarce}"
    return sel, used, note

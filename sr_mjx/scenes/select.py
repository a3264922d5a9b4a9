"""Scene-set selection: N scenes with each object's count in a range and maximal stable-pose
diversity.

Score = sum over objects of the Shannon entropy (nats) of the histogram of that object's
stable-pose ids over the selected set. (SceneReplica's script took the entropy of the pose id
values themselves, which rewards large ids rather than many distinct poses; this counts poses.)
Optimiser: greedy construction from several random starts, then local swaps (one selected scene for
one unselected) while the score improves and the counts stay in range. Random valid selections are
drawn for comparison.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.errors import SrMjxError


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
        r = np.array(self.random_scores) if self.random_scores else np.array([np.nan])
        return {"score_nats": round(self.score, 4), "random_valid_mean": round(float(np.nanmean(r)), 4),
                "random_valid_max": round(float(np.nanmax(r)), 4), "random_valid_draws": len(self.random_scores),
                "n_candidates": self.n_candidates, "object_counts": self.counts}


def select_scenes(object_ids: list[list[str]], pose_ids: list[list[int]], universe: list[str], n: int = 20,
                  count_range: tuple[int, int] = (5, 7), seed: int = 0, restarts: int = 20, random_draws: int = 200) -> Selection:
    """Choose ``n`` of the candidate scenes (each a list of object ids and stable-pose ids)."""
    lo, hi = count_range
    m = len(object_ids)
    if m < n:
        raise SrMjxError(f"need at least {n} candidate scenes to select from, got {m}")
    rng = np.random.default_rng(seed)
    idx = {o: k for k, o in enumerate(universe)}
    scene_counts = np.zeros((m, len(universe)), int)
    for i, objs in enumerate(object_ids):
        for o in objs:
            scene_counts[i, idx[o]] += 1

    def feasible(c):
        return np.all(c <= hi)

    def valid(c):
        return np.all((c >= lo) & (c <= hi))

    best = None
    for _ in range(restarts):
        chosen, c = [], np.zeros(len(universe), int)
        order = rng.permutation(m)
        for _step in range(n):
            # greedy: the scene that most helps under-filled objects, ties broken by entropy gain
            cand = [i for i in order if i not in chosen and feasible(c + scene_counts[i])]
            if not cand:
                break
            deficit = np.maximum(lo - c, 0)
            need = np.array([scene_counts[i] @ (deficit > 0) for i in cand])
            # among the most helpful, prefer scenes of objects used least so far (keeps counts level)
            load = np.array([scene_counts[i] @ c for i in cand])
            best_need = np.flatnonzero(need == need.max())
            top = [cand[k] for k in best_need[np.argsort(load[best_need], kind="stable")][:64]]
            gains = [pose_entropy_score(object_ids, pose_ids, chosen + [i]) for i in top]
            pick = top[int(np.argmax(gains))]
            chosen.append(pick)
            c += scene_counts[pick]
        if len(chosen) < n:
            continue
        score = pose_entropy_score(object_ids, pose_ids, chosen) if valid(c) else -np.inf
        improved = True
        while improved:  # local swaps
            improved = False
            for a in list(chosen):
                for b in rng.permutation(m)[:200]:
                    if b in chosen:
                        continue
                    c2 = c - scene_counts[a] + scene_counts[b]
                    if not valid(c2):
                        continue
                    trial = [x for x in chosen if x != a] + [b]
                    s2 = pose_entropy_score(object_ids, pose_ids, trial)
                    if s2 > score + 1e-9:
                        chosen, c, score, improved = trial, c2, s2, True
                        break
                if improved:
                    break
        if valid(c) and (best is None or score > best[1]):
            best = (chosen, score, c)
    if best is None:
        raise SrMjxError(f"no selection of {n} scenes keeps every object's count in {count_range}; generate more candidates or widen the range")
    # Baseline: random valid selections (uniform picks among the scenes that serve an under-filled
    # object without overfilling any; plain uniform draws of 20 almost never meet the counts).
    randoms = []
    for _ in range(random_draws * 5):
        if len(randoms) >= random_draws:
            break
        chosen_r, c = [], np.zeros(len(universe), int)
        for _step in range(n):
            deficit = np.maximum(lo - c, 0) > 0
            ok = np.all(c + scene_counts <= hi, axis=1) & ((scene_counts @ deficit > 0) | ~deficit.any())
            ok[chosen_r] = False
            if not ok.any():
                break
            pick = int(rng.choice(np.flatnonzero(ok)))
            chosen_r.append(pick)
            c += scene_counts[pick]
        if len(chosen_r) == n and valid(c):
            randoms.append(pose_entropy_score(object_ids, pose_ids, chosen_r))
    chosen, score, c = best
    return Selection(sorted(int(i) for i in chosen), float(score), {o: int(c[k]) for k, o in enumerate(universe)}, randoms, m)

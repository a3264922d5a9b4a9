"""Which stable poses of an object are graspable, decided with a stated confidence.

Stage 1 (``trials.score_grasp_set``) tries every grasp ``n_perturb`` (10) times per pose: enough
to rank grasps, too few to decide anything (3 successes in 10 has a 95 % interval of 11-60 %).
Stage 2 here takes, per stable pose, the ``CANDIDATES_PER_POSE`` best grasps of stage 1 and
SceneReplica's top-down grasp, and runs ``CONFIRM_TRIALS`` fresh perturbed trials of each (new
seeds, the same perception noise). A pose is *graspable* when some candidate's Wilson score lower
bound at ``CONFIDENCE`` (two-sided, so 97.5 % one-sided per check) clears ``MIN_SUCCESS``. The
procedure takes the best of its candidates and looks again after every round, so as a whole it
is looser than one check: ``graspable_probability`` gives its exact error, e.g. 0.27 for a pose
whose four candidates all succeed 30 % of the time, 0.016 at 25 %, 0.0004 at 20 % (README); at a
two-sided ``confidence`` of 99.375 % (a one-sided 5 % split over 16 checks) it is 0.048 at 30 %
(``benchmarks/study_graspability_confidence.py``). A candidate whose interval still straddles ``MIN_SUCCESS`` gets another
``CONFIRM_TRIALS`` fresh trials, up to ``MAX_CONFIRM_TRIALS`` in all, until one candidate clears
the bound or none straddles it any more; a pose where no candidate clears it is not graspable,
flagged ``undecided`` when some candidate's upper bound still reaches ``MIN_SUCCESS`` after the
last round. The rounds make the verdict of a grasp that succeeds ~40 % of the time stop hanging on
one set of 60 draws: the proxy cleanser lying, grasp 78 (grasp protocol 8's rebuild), held 26 of
60 with seed 0 (lower bound 0.316: graspable at once) and 23 of 60 with seed 1 (0.271: undecided,
so not graspable in one round); with the rounds seed 1 gets 74 of 180 (0.342: graspable).
``tests/grasps/test_graspability.py`` reruns every proxy with seed 1.
"""
from __future__ import annotations

import numpy as np

from ..assets.gripper import GripperSpec
from ..assets.objects import ObjectModel
from ..common.errors import SrMjxError
from .grasp_set import GraspSet
from .trial_world import object_world_pose, trial_world
from .trials import DEFAULT_BACKEND, make_trials, run_trials

MIN_SUCCESS = 0.3


CONFIDENCE = 0.95


CONFIRM_TRIALS = 60  # per candidate and round


MAX_CONFIRM_TRIALS = 240  # per candidate, all rounds


CANDIDATES_PER_POSE = 3


STAGE2_SEED_OFFSET = 7919  # stage-2 trials never reuse stage-1 perturbations


def z_value(confidence: float) -> float:
    """Two-sided normal quantile for ``confidence`` (0.95 -> 1.960)."""
    from statistics import NormalDist

    if not 0.5 < confidence < 1.0:
        raise SrMjxError(f"confidence must lie in (0.5, 1), got {confidence}")
    return NormalDist().inv_cdf(0.5 + confidence / 2)


def wilson_interval(successes, trials, confidence: float = CONFIDENCE) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval (lower, upper) of a success probability from ``successes`` out of
    ``trials`` (arrays broadcast); (0, 1) where there are no trials."""
    k, n = np.asarray(successes, float), np.asarray(trials, float)
    z = z_value(confidence)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = np.where(n > 0, k / n, 0.0)
        centre = (p + z * z / (2 * n)) / (1 + z * z / n)
        half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    lo = np.where(n > 0, np.clip(centre - half, 0.0, 1.0), 0.0)
    hi = np.where(n > 0, np.clip(centre + half, 0.0, 1.0), 1.0)
    return lo, hi


def candidate_clear_probability(true_rate: float, trials: int = CONFIRM_TRIALS, max_trials: int = MAX_CONFIRM_TRIALS,
                                min_success: float = MIN_SUCCESS, confidence: float = CONFIDENCE) -> float:
    """Exact probability that one candidate whose trials succeed with ``true_rate`` clears the
    Wilson lower bound in ``confirm_graspable``'s rounds (``trials`` per round while its interval
    straddles ``min_success``, at most ``max_trials`` in all): a sum over the binomial paths."""
    from scipy.stats import binom

    dist, n, cleared = np.array([1.0]), 0, 0.0  # dist[k]: P(k successes so far, still undecided)
    step = binom.pmf(np.arange(trials + 1), trials, true_rate)
    while dist.size and n + trials <= max_trials:
        dist, n = np.convolve(dist, step), n + trials
        lo, hi = wilson_interval(np.arange(dist.size), n, confidence)
        cleared += float(dist[lo >= min_success].sum())
        dist = np.where((lo < min_success) & (min_success <= hi), dist, 0.0)
        if not dist.any():
            break
    return cleared


def graspable_probability(true_rates, **kwargs) -> float:
    """Exact probability that ``confirm_graspable`` calls a pose graspable whose candidates succeed
    with ``true_rates`` (one per candidate, independent trials; ``kwargs`` as
    ``candidate_clear_probability``). The loop stops early only once a candidate has cleared, so
    the pose is graspable exactly when some candidate would clear its bound on its own rounds."""
    never = 1.0
    for r in np.atleast_1d(true_rates):
        never *= 1.0 - candidate_clear_probability(float(r), **kwargs)
    return 1.0 - never


def _topdown_in_object_frame(obj: ObjectModel, gripper: GripperSpec, tw) -> np.ndarray | None:
    from .topdown import topdown_grasp

    T = object_world_pose(tw)
    g = topdown_grasp(obj.visual.vertices @ T[:3, :3].T + T[:3, 3], tw.table_z, gripper)
    return np.linalg.inv(T) @ g.pose if g.ok else None


def confirm_graspable(gs: GraspSet, obj: ObjectModel, gripper: GripperSpec, trials: int = CONFIRM_TRIALS,
                      candidates: int = CANDIDATES_PER_POSE, min_success: float = MIN_SUCCESS, confidence: float = CONFIDENCE,
                      seed: int = 0, backend: str = DEFAULT_BACKEND, threads: int | None = None,
                      max_trials: int = MAX_CONFIRM_TRIALS) -> dict:
    """Stage 2 for every stable pose of ``obj``; stored in ``gs.meta["graspability"]`` and returned.

    Needs stage-1 scores (``success_rate_pose<k>``) for the ranking; poses without them get only
    the top-down candidate. ``trials`` per candidate and round, rounds while a candidate's interval
    straddles ``min_success`` and it has had fewer than ``max_trials`` (module docstring). Per pose
    the record names the best candidate (``"grasp <i>"`` or ``"topdown"``), its successes, trials
    and Wilson bounds, and the rounds run."""
    per_pose = []
    for k in range(len(obj.stable_poses)):
        tw = trial_world(gripper, obj, k, "parts")
        rates = np.asarray(gs.scores.get(f"success_rate_pose{k}", np.zeros(len(gs))), float)
        order = [int(i) for i in np.argsort(-rates, kind="stable")[:candidates] if rates[i] > 0]
        names, poses = [f"grasp {i}" for i in order], [gs.poses[i] for i in order]
        top = _topdown_in_object_frame(obj, gripper, tw)
        if top is not None:
            names.append("topdown")
            poses.append(top)
        best = {"graspable": False, "undecided": False, "candidate": None, "successes": 0, "trials": 0, "lower_bound": 0.0, "upper_bound": 0.0,
                "rounds": 0}
        if poses:
            wins, n, rounds = np.zeros(len(poses), int), np.zeros(len(poses), int), 0
            todo = np.arange(len(poses))
            while len(todo):
                # round 0's seed is the one-round design's, so a pose decided at once keeps its record
                batch = make_trials(tw, np.asarray(poses)[todo], 0.005, np.radians(3.0), trials,
                                    seed + STAGE2_SEED_OFFSET + 101 * k + 10007 * rounds)
                wins[todo] += (run_trials(tw, batch, backend, threads) == 0).reshape(len(todo), trials).sum(axis=1)
                n[todo] += trials
                rounds += 1
                lo, hi = wilson_interval(wins, n, confidence)
                if (lo >= min_success).any():
                    break
                todo = np.flatnonzero((lo < min_success) & (min_success <= hi) & (n + trials <= max_trials))
            j = int(np.argmax(lo))
            best = {"graspable": bool(lo[j] >= min_success), "undecided": bool(lo[j] < min_success <= hi.max()), "candidate": names[j],
                    "successes": int(wins[j]), "trials": int(n[j]), "lower_bound": round(float(lo[j]), 4), "upper_bound": round(float(hi[j]), 4),
                    "rounds": rounds}
        per_pose.append(best)
    record = {"min_success": min_success, "confidence": confidence, "trials_per_candidate": trials, "max_trials_per_candidate": max_trials,
              "candidates_per_pose": candidates, "seed": seed, "backend": backend, "poses": per_pose}
    gs.meta["graspability"] = record
    return record


def graspable_poses(gs: GraspSet, n_poses: int) -> np.ndarray:
    """(n_poses,) the stored stage-2 verdicts (``confirm_graspable``) of a scored set."""
    record = gs.meta.get("graspability")
    if record is None:
        raise SrMjxError(f"grasp set of {gs.object_id} ({gs.gripper}) has no graspability record; rebuild it with `sr-mjx grasps score`")
    poses = record.get("poses", [])
    if len(poses) != n_poses:
        raise SrMjxError(f"grasp set of {gs.object_id} ({gs.gripper}) decides {len(poses)} stable poses, the object has {n_poses}")
    return np.array([bool(p.get("graspable")) for p in poses])

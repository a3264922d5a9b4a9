"""Accuracy-threshold curves of pose errors, as in the YCB-Video toolbox: the share of estimates
whose error is at most a threshold, for thresholds up to ``max_threshold`` (0.1 m), and the area
under that curve normalised to the range. A missed object counts as an infinite error and stays in
the denominator. Pure numpy; errors in metres (or degrees for the rotation histogram).
"""
from __future__ import annotations

import numpy as np

MAX_THRESHOLD = 0.1  # m


def _errors(errors) -> np.ndarray:
    e = np.asarray([np.inf if v is None else float(v) for v in errors], float)
    if np.any(np.isnan(e)) or np.any(e < 0):
        raise ValueError("pose errors must be non-negative numbers (None or inf for a miss)")
    return e


def accuracy_curve(errors, max_threshold: float = MAX_THRESHOLD, steps: int = 101) -> tuple[np.ndarray, np.ndarray]:
    """(thresholds (steps,), share of estimates with error <= threshold (steps,))."""
    e = _errors(errors)
    t = np.linspace(0.0, max_threshold, steps)
    if len(e) == 0:
        return t, np.zeros_like(t)
    return t, (e[None, :] <= t[:, None]).mean(axis=1)


def auc(errors, max_threshold: float = MAX_THRESHOLD) -> float:
    """Area under the accuracy curve over [0, max_threshold], divided by max_threshold (1 when
    every error is 0, 0 when every estimate is missed or beyond the range): exactly the mean of
    max(0, 1 - error / max_threshold)."""
    e = _errors(errors)
    if len(e) == 0:
        return 0.0
    return float(np.mean(np.clip(1.0 - e / max_threshold, 0.0, 1.0)))


def rotation_histogram(errors_deg, bin_deg: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """(bin edges 0..180 deg, counts) of rotation errors; misses are left out."""
    e = np.asarray([v for v in errors_deg if v is not None and np.isfinite(v)], float)
    edges = np.arange(0.0, 180.0 + bin_deg, bin_deg)
    return edges, np.histogram(np.clip(e, 0.0, 180.0), edges)[0]

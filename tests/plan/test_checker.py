"""The planner's collision checker: its allowed-contact rules and agreement with the dense re-check."""
from __future__ import annotations

import numpy as np


def test_checker_rules_and_agreement_with_dense_check(planner, dense):
    """Home is valid; the fingers and home-penetrating links are excluded; on random
    configurations the planner's checker never accepts one the independent check rejects, and
    it does see self-collisions that the world's own collision bits filter out."""
    assert planner.is_valid(planner.home)
    excluded = planner.checker.excluded_pairs
    assert ("robot0:l_gripper_finger_link", "robot0:r_gripper_finger_link") in excluded
    assert ("robot0:head_tilt_link", "robot0:upperarm_roll_link") in excluded  # hulls overlap at home
    rng = np.random.default_rng(3)
    qs = rng.uniform(planner.limits[:, 0], planner.limits[:, 1], size=(300, 7))
    ours = np.array([planner.is_valid(q) for q in qs])
    theirs = np.array([not dense.collisions(q[None]) for q in qs])
    assert not np.any(ours & ~theirs), "planner accepted a configuration in collision"
    assert np.mean(ours == theirs) > 0.85
    self_only = [q for q in qs if dense.collisions(q[None]) and all(b.startswith("self") for b in dense.collisions(q[None]))]
    assert self_only and not any(planner.is_valid(q) for q in self_only)

"""Accuracy-threshold curves and their areas (YCB-Video toolbox conventions)."""
from __future__ import annotations

import numpy as np
import pytest

from sr_mjx.perception.curves import accuracy_curve, auc, rotation_histogram


def test_perfect_estimates_have_the_maximum_area():
    assert auc([0.0, 0.0, 0.0]) == 1.0


def test_all_misses_have_zero_area_and_stay_in_the_denominator():
    assert auc([None, np.inf]) == 0.0
    assert auc([0.0, None]) == 0.5


def test_area_matches_a_hand_computation():
    # errors 2 cm and 5 cm under a 10 cm range: (0.8 + 0.5) / 2; a 20 cm error adds 0 to the mean
    assert np.isclose(auc([0.02, 0.05]), 0.65) and np.isclose(auc([0.02, 0.05, 0.2]), 1.3 / 3)


def test_curve_counts_errors_up_to_each_threshold():
    t, a = accuracy_curve([0.01, 0.03, None], steps=11)
    assert np.isclose(t[1], 0.01) and a[0] == 0 and np.isclose(a[1], 1 / 3) and np.isclose(a[-1], 2 / 3)
    assert np.all(np.diff(a) >= 0)


def test_rotation_histogram_bins_of_ten_degrees_leave_misses_out():
    edges, counts = rotation_histogram([5.0, 15.0, 17.0, None, 179.0])
    assert len(edges) == 19 and counts[0] == 1 and counts[1] == 2 and counts[-1] == 1 and counts.sum() == 4


def test_negative_error_is_refused():
    with pytest.raises(ValueError):
        auc([-0.01])

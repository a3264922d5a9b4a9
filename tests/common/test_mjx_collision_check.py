"""Pad placements against a hull, and the census of MJX's distances against native's."""
import numpy as np
import trimesh

from sr_mjx.common.mjx_collision_check import Placements, census, sample_placements


def test_untilted_placements_press_the_box_between_zero_and_max_depth_into_a_box_hull():
    p = sample_placements(trimesh.creation.box([0.06, 0.16, 0.21]), np.array([0.03, 0.007, 0.01]), 64, seed=1,
                          max_depth=0.001, tilt_deg=0.0)
    assert np.all(p.native_dist <= 1e-9) and np.all(p.native_dist >= -0.001 - 1e-6)


def test_census_counts_mjx_separated_where_native_penetrates():
    native = np.array([-0.0005, -0.0005, -0.00005, 0.001])
    mjx = np.array([-0.0005, 0.002, 0.001, 0.001])
    row = census(Placements(None, np.zeros((4, 3)), np.zeros((4, 4)), native, np.zeros((4, 3)), np.zeros(4, int)), mjx)
    assert (row["penetrating"], row["false_separation"], row["depth_error_over_1mm"]) == (2, 1, 1)

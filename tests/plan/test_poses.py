"""SceneReplica's grasp order: too-low grasps dropped, nearest first."""
from __future__ import annotations

import numpy as np

from sr_mjx.plan.poses import order_grasps, top_down_pose

from .helpers import TABLE


def test_grasp_ordering_drops_low_grasps_and_sorts_by_distance():
    top = TABLE.top_z
    grasps = np.stack([top_down_pose([0.6, 0.0, top + 0.01], 0.0),   # below top + 2 cm: dropped
                       top_down_pose([0.8, 0.0, top + 0.10], 0.0),
                       top_down_pose([0.6, 0.1, top + 0.05], 0.0),
                       top_down_pose([0.6, 0.0, top + 0.019], 0.0)])  # dropped
    order = order_grasps(grasps, ee_pos=[0.55, 0.1, top + 0.2], table_top=top)
    assert order.tolist() == [2, 1]

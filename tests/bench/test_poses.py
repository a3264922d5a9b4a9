"""The pose report of a run: every estimate, curves and areas."""
from __future__ import annotations

from sr_mjx.bench.poses import write_pose_report


def test_oracle_run_has_perfect_pose_areas(oracle_run):
    out = write_pose_report(oracle_run)
    total = out["table"][-1]
    assert total[0] == "ALL" and total[1] == 6  # 2 + 1 estimates per episode, two episodes
    assert total[3] == 1.0 and total[4] == 1.0 and total[5] == 1.0
    assert (oracle_run / "pose_curves.png").read_bytes()[:4] == b"\x89PNG"

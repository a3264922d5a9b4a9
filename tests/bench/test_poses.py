"""The pose report of a run: every estimate, curves and areas."""
from __future__ import annotations

from sr_mjx.bench.poses import write_pose_report


def test_oracle_run_has_perfect_pose_areas(oracle_run):
    out = write_pose_report(oracle_run)
    total = out["table"][-1]
    assert total[0] == "ALL" and total[1] == 6  # 2 + 1 estimates per episode, two episodes
    assert total[3] == 1.0 and total[4] == 1.0 and total[5] == 1.0
    assert (oracle_run / "pose_curves.png").read_bytes()[:4] == b"\x89PNG"


def test_a_run_without_pose_estimates_is_refused_by_name(oracle_run, tmp_path):
    """A model-free run's records see objects but hold no pose: the pose report says so rather
    than drawing curves of nothing."""
    import json
    import shutil

    import pytest

    from sr_mjx.common.errors import SrMjxError

    run = shutil.copytree(oracle_run, tmp_path / "seen_only")
    rows = [json.loads(line) for line in (run / "picks.jsonl").read_text().splitlines()]
    for r in rows:
        r["estimates"] = {o: dict.fromkeys(m, None) | {"missed": False} for o, m in r["estimates"].items()}
    (run / "picks.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    with pytest.raises(SrMjxError, match="holds no pose estimate"):
        write_pose_report(run)

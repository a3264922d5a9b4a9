"""``benchmarks/compare_runs.py``: two runs of the same scenes compared pick by pick."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_a_changed_verdict_is_reported_and_counted(oracle_run, tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(REPO / "benchmarks"))
    from compare_runs import compare

    other = shutil.copytree(oracle_run, tmp_path / "other")
    rows = [json.loads(line) for line in (other / "picks.jsonl").read_text().splitlines()]
    rows[0] |= {"type": "PLF", "phase": "during", "reason": "failed_to_lift", "grasp_success": False, "pick_place_success": False}
    (other / "picks.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    same = compare(oracle_run, oracle_run)
    c = compare(oracle_run, other)
    assert same["picks_changed"] == 0 and same["before"] == same["after"]
    assert c["picks_changed"] == 1 and c["changes"][0]["new"]["type"] == "PLF"
    assert c["after"]["types"]["PLF"] == c["before"]["types"]["PLF"] + 1
    assert c["before"]["add_s_auc"] == 1.0

"""The report: Table 2, Tables 3-4 per order and phase, CSV and PNG files."""
from __future__ import annotations

import csv

import pytest

from sr_mjx.bench.report import table2, table34, write_report
from sr_mjx.common.errors import SrMjxError


def _row(obj, order, typ, phase=None, gs=False, pp=False):
    return {"pipeline": "p", "order": order, "object": obj, "type": typ, "phase": phase, "reason": "r",
            "grasp_success": gs, "pick_place_success": pp, "predicted_success": None}


def test_table2_counts_both_successes_per_order():
    rows = [_row("a", "random", "S", gs=True, pp=True), _row("b", "random", "EF", "post", gs=True), _row("a", "nearest_first", "PLF", "pre")]
    t = {(r[0], r[1]): r for r in table2(rows)[1:]}
    assert t[("p", "random")][3:5] == ["1 / 2", "2 / 2"] and t[("p", "nearest_first")][3:5] == ["0 / 1", "0 / 1"]


def test_tables34_count_types_per_object_with_a_total():
    rows = [_row("003_cracker_box", "random", "S"), _row("003_cracker_box", "random", "PEF", "pre"), _row("007_tuna", "random", "PLF", "during")]
    t = table34(rows, "random")
    assert t[0] == ["object", "count", "S", "PEF", "PLF", "EF", "SIM"]
    assert t[1] == ["003 cracker_box", 2, 1, 1, 0, 0, 0] and t[-1] == ["ALL", 3, 1, 1, 1, 0, 0]


def test_report_files_of_a_run(oracle_run):
    out = write_report(oracle_run)
    for name in ("report.md", "table2.csv", "table34_nearest_first.csv", "phases_random.csv", "outcomes_random.png"):
        assert name in out["files"]
    with open(out["files"]["table34_random.csv"]) as f:
        rows = list(csv.reader(f))
    assert rows[-1][0] == "ALL" and int(rows[-1][1]) == 2
    assert (oracle_run / "outcomes_nearest_first.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "real Fetch" in (oracle_run / "report.md").read_text()
    assert "execution.csv" in out["files"] and "| S | placed |" in (oracle_run / "report.md").read_text().split("## Execution diagnostics")[1]


def test_report_of_a_directory_without_a_run_is_an_error(tmp_path):
    with pytest.raises(SrMjxError, match="not a benchmark run directory"):
        write_report(tmp_path)


def test_calibration_bins_group_executed_grasps_by_predicted_success():
    from sr_mjx.bench.report import calibration_bins

    rows = [{**_row("a", "random", "S", gs=True), "predicted_success": p} for p in (0.1, 0.15, 0.9)]
    rows[1]["grasp_success"] = False
    bins = calibration_bins(rows)
    assert bins[1] == ["0.0-0.2", 2, 0.125, 0.5] and bins[2] == ["0.8-1.0", 1, 0.9, 1.0]


def test_execution_table_gives_medians_per_outcome_and_skips_rows_without_diagnostics():
    from sr_mjx.bench.report import execution_table

    def ex(err, force, slip):
        return {"grasp_position_error_m": err, "grasp_rotation_error_deg": 0.5, "close_touching": [True, force > 10],
                "close_force_n": force, "lift_slip_m": slip, "lift_force_n": force}

    rows = [{**_row("a", "random", "S"), "execution": ex(e, 60.0, 0.001)} for e in (0.002, 0.003, 0.004)]
    rows += [{**_row("a", "random", "PLF"), "reason": "failed_to_lift", "execution": ex(0.003, 1.2, 0.24)},
             _row("b", "random", "PLF"), {**_row("b", "random", "PEF"), "execution": None}]
    t = execution_table(rows)
    assert t[1] == ["PLF", "failed_to_lift", 1, 3.0, 0.5, 0.0, 1.2, 240.0, 1.2]
    assert t[2] == ["S", "r", 3, 3.0, 0.5, 1.0, 60.0, 1.0, 60.0] and len(t) == 3


def test_calibration_puts_the_exact_prediction_beside_the_noisy_one():
    from sr_mjx.bench.report import calibration

    rows = [{**_row("a", "random", "S", gs=True), "predicted_success": 0.2, "predicted_success_exact": 1.0},
            {**_row("a", "random", "PLF", "during"), "predicted_success": 0.6, "predicted_success_exact": 0.0}]
    head, a, total = calibration(rows)
    assert head[:5] == ["object", "executed", "predicted_mean", "predicted_exact_mean", "observed_lift_rate"]
    assert a[:5] == ["a", 2, 0.4, 0.5, 0.5] and total[0] == "ALL"
    assert calibration([{**rows[0], "predicted_success_exact": None}])[1][3] == ""


def test_calibration_gives_the_observed_rates_95_percent_interval():
    """1 of 2 lifted: Wilson's 95 % interval is 0.095-0.905; 12 of 12: 12 / (12 + 1.96^2) = 0.758 to 1."""
    from sr_mjx.bench.report import calibration

    two = [{**_row("a", "random", "S", gs=True), "predicted_success": 0.5}, {**_row("a", "random", "PLF", "during"), "predicted_success": 0.5}]
    assert calibration(two)[1][5:] == [0.095, 0.905]
    twelve = [{**_row("b", "random", "S", gs=True), "predicted_success": 0.9}] * 12
    assert calibration(twelve)[1][5:] == [0.758, 1.0]


def test_calibration_verdicts_tell_within_outside_and_undecided_by_the_interval():
    """40 of 40 lifted (interval 0.912-1) against 0.95 predicted: within 10 points; 0 of 40
    (0-0.088) against 0.95: outside; 1 of 2 against 0.5 (0.095-0.905): undecided."""
    from sr_mjx.bench.report import calibration_verdicts

    def rows(obj, lifted, n, pred):
        return [{**_row(obj, "random", "S" if i < lifted else "PLF", gs=i < lifted), "predicted_success_exact": pred} for i in range(n)]

    v = {r[0]: r for r in calibration_verdicts(rows("a", 40, 40, 0.95) + rows("b", 0, 40, 0.95) + rows("c", 1, 2, 0.5),
                                               "predicted_success_exact")[1:]}
    assert (v["a"][7], v["b"][7], v["c"][7]) == ("within", "outside", "undecided")
    assert v["b"][6] == -0.95 and v["ALL"][1] == 82


def test_calibration_verdicts_refuse_an_unknown_prediction_field():
    from sr_mjx.bench.report import calibration_verdicts

    with pytest.raises(SrMjxError, match="unknown prediction field"):
        calibration_verdicts([], "predicted")


def test_markdown_tables_dash_zero_counts_but_keep_zero_rates():
    from sr_mjx.bench.report import _md

    line = _md([["object", "count", "S", "rate"], ["mug", 0, 0, 0.0]]).splitlines()[-1]
    assert line == "| mug | 0 | - | 0.0 |"


def test_compare_runs_reports_and_counts_a_changed_verdict(oracle_run, tmp_path, monkeypatch):
    """``benchmarks/compare_runs.py`` over two runs read by ``load_run``: a run against itself
    changes nothing; one edited pick is reported with its new type and counted."""
    import json
    import shutil
    from pathlib import Path

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[2] / "benchmarks"))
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

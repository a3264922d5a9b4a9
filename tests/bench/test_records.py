"""A pick's record: the measured execution diagnostics it carries, and older rows still read."""
from __future__ import annotations

import pytest

from sr_mjx.bench.diagnostics import EXECUTION_KEYS, TRACKING_BOUND_DEG, TRACKING_BOUND_M
from sr_mjx.bench.records import parse_row
from sr_mjx.bench.taxonomy import HELD_SLIP
from sr_mjx.common.errors import FileFormatError
from sr_mjx.common.validate import Field

from .conftest import rows_of


def test_every_executed_pick_records_its_execution_diagnostics(oracle_run):
    """Oracle run of the open scene: each executed pick's record holds every diagnostic, the hand
    within the tracking bound at the grasp; a placed object was squeezed by both fingers and did
    not slip in the hand; an unexecuted pick records none."""
    rows = rows_of(oracle_run)
    assert any(r["type"] == "S" for r in rows)
    for r in rows:
        e = r["execution"]
        if r["grasp"] is None:
            assert e is None
            continue
        assert tuple(e) == EXECUTION_KEYS
        assert e["grasp_position_error_m"] < TRACKING_BOUND_M and e["grasp_rotation_error_deg"] < TRACKING_BOUND_DEG
        if r["type"] == "S":
            assert e["close_touching"] == [True, True] and e["close_force_n"] > 10.0 and e["lift_force_n"] > 10.0
            assert e["lift_slip_m"] < HELD_SLIP and round(e["lift_slip_m"], 6) == e["lift_slip_m"]


def test_rows_written_before_the_execution_field_still_read(oracle_run):
    row = dict(rows_of(oracle_run)[0])
    del row["execution"]
    assert parse_row(Field(row, "picks.jsonl")) == row


def test_unknown_execution_diagnostic_is_refused(oracle_run):
    row = dict(rows_of(oracle_run)[0])
    row["execution"] = {"grasp_position_error_m": 0.001, "made_up_n": 1.0}
    with pytest.raises(FileFormatError, match="made_up_n"):
        parse_row(Field(row, "picks.jsonl"))


@pytest.mark.parametrize("field, value", [
    ("grasp_success", "yes"), ("pipeline", [1]), ("removed_after", [[1]]), ("predicted_success", "high"),
    ("estimates", {"005_tomato_soup_can": "x"}), ("estimates", [1, 2]), ("rise_m", float("nan")), ("order_index", -1),
    ("displacement_m", {"009_gelatin_box": -1.0}), ("versions", {}),
])
def test_a_wrongly_typed_field_is_refused_naming_it(oracle_run, field, value):
    """Every field is checked as a report or a resume reads it, not only the ones resuming needs."""
    row = dict(rows_of(oracle_run)[0])
    row[field] = value
    with pytest.raises(FileFormatError, match=field):
        parse_row(Field(row, "picks.jsonl"))

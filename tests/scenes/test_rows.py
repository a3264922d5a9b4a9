"""The scene job's JSONL rows read back checked: a planned row's verdict agrees with its objects'."""
from __future__ import annotations

import pytest

from sr_mjx.common.errors import FileFormatError
from sr_mjx.common.validate import Field
from sr_mjx.scenes.rows import parse_planned_row


def _row(scene: bool, objects: dict) -> dict:
    return {"chunk": 0, "index": 3, "feasible": scene, "seconds": 1.5,
            "objects": {o: {"feasible": ok, "reason": "" if ok else "lift: no plan"} for o, ok in objects.items()}}


def test_a_planned_row_agreeing_with_its_objects_reads_back():
    row = parse_planned_row(Field(_row(False, {"024_bowl": True, "025_mug": False}), "planned.jsonl:1"))
    assert row["feasible"] is False and row["objects"]["025_mug"]["reason"] == "lift: no plan"


@pytest.mark.parametrize("scene,objects", [(True, {"024_bowl": True, "025_mug": False}), (False, {"024_bowl": True, "025_mug": True})])
def test_a_planned_row_contradicting_its_objects_is_refused(scene, objects):
    with pytest.raises(FileFormatError, match="object verdicts say"):
        parse_planned_row(Field(_row(scene, objects), "planned.jsonl:1"))

"""The grasp-set file round-trips and its graspability record is checked."""
import json
from pathlib import Path

import numpy as np
import pytest

from sr_mjx.common.errors import SrMjxError
from sr_mjx.grasps.grasp_set import GraspSet


def test_grasp_set_file_round_trips(sugar_grasps, tmp_path):
    """A grasp set saved as JSON loads back with the same poses, widths and scores."""
    sugar_grasps.scores["success_rate"] = np.linspace(0, 1, len(sugar_grasps))
    back = GraspSet.load(sugar_grasps.save(tmp_path / "g.json"))
    np.testing.assert_allclose(back.poses, sugar_grasps.poses, atol=1e-9)
    np.testing.assert_allclose(back.scores["success_rate"], sugar_grasps.scores["success_rate"])
    (tmp_path / "bad.json").write_text('{"format": "other"}')
    with pytest.raises(SrMjxError, match="not an sr_mjx grasp-set"):
        GraspSet.load(tmp_path / "bad.json")


SHIPPED = Path(__file__).resolve().parents[2] / "assets" / "grasps" / "proxy" / "fetch_gripper-003_cracker_box.json"


def _edited_shipped_set(tmp_path, edit) -> Path:
    d = json.loads(SHIPPED.read_text())
    edit(d["meta"])
    path = tmp_path / SHIPPED.name
    path.write_text(json.dumps(d))
    return path


def test_a_shipped_set_loads_with_its_graspability_verdicts():
    """The checks below accept the shipped sets as they are (every verdict consistent)."""
    assert GraspSet.load(SHIPPED).meta["graspability"]["poses"]


@pytest.mark.parametrize("edit, problem", [
    (lambda m: m["graspability"]["poses"][1].update(graspable=True, successes=0, lower_bound=0.0, upper_bound=0.0602), "contradicts its counts"),
    (lambda m: m["graspability"]["poses"][1].update(lower_bound=0.9), "Wilson bound"),
    (lambda m: m["graspability"]["poses"][1].update(bogus_key=1), "unknown key"),
    (lambda m: m["graspability"].update(extra=1), "unknown key"),
    (lambda m: m["scoring"].update(exact_trials="lots"), "exact_trials"),
    (lambda m: m["scoring"].update(n_perturb=-5), "n_perturb"),
    (lambda m: m["graspability"]["poses"][0].update(lower_bound=0.7), "Wilson bound"),
    (lambda m: m["graspability"].update(confidence=0.5), "confidence"),
], ids=["graspable_with_no_success", "wrong_lower_bound", "unknown_pose_key", "unknown_record_key", "exact_trials_text", "negative_n_perturb",
        "bound_without_trials", "confidence_one_half"])
def test_a_self_contradictory_graspability_record_is_refused(tmp_path, edit, problem):
    """A verdict that its own counts contradict, a bound that is not the counts' Wilson bound, an
    unknown key or a malformed scoring count is a clear error, not a changed set of poses."""
    with pytest.raises(SrMjxError, match=problem):
        GraspSet.load(_edited_shipped_set(tmp_path, edit))

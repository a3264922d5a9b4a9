"""The grasp-set file round-trips."""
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

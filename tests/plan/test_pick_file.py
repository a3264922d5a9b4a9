"""The pick-plan reader's checks of its transforms."""
from __future__ import annotations

import numpy as np
import pytest

from sr_mjx.common.errors import SrMjxError
from sr_mjx.common.validate import Field
from sr_mjx.plan.pick_file import _rigid


def test_a_mirror_is_not_a_rigid_transform():
    """diag(-1, 1, 1) is orthonormal but a reflection: refused; a rotation about z is accepted."""
    c, s = np.cos(0.3), np.sin(0.3)
    rotation = np.array([[c, -s, 0, 0.1], [s, c, 0, 0.2], [0, 0, 1, 0.3], [0, 0, 0, 1]])
    np.testing.assert_allclose(_rigid(Field(rotation.tolist(), "plan.json")), rotation)
    with pytest.raises(SrMjxError, match="determinant"):
        _rigid(Field(np.diag([-1.0, 1.0, 1.0, 1.0]).tolist(), "plan.json"))

"""Execution diagnostics helpers: rotation angles and the record's rounding and keys."""
from __future__ import annotations

import numpy as np
import pytest

from sr_mjx.bench.diagnostics import EXECUTION_KEYS, ExecutionDiagnostics, rotation_angle_deg


def test_rotation_angle_of_a_known_turn():
    a = np.radians(30.0)
    R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
    assert rotation_angle_deg(np.eye(3), R) == pytest.approx(30.0, abs=1e-9)
    assert rotation_angle_deg(R, R) == pytest.approx(0.0, abs=1e-5)


def test_record_holds_every_key_rounded_and_plain():
    d = ExecutionDiagnostics(0.00123456789, 0.123456789, 0.0101010101, [0.0212345678, np.float64(0.02)], [np.True_, False],
                             59.98765, None, None, None)
    rec = d.to_record()
    assert tuple(rec) == EXECUTION_KEYS
    assert rec["grasp_position_error_m"] == 0.001235 and rec["grasp_rotation_error_deg"] == 0.1235
    assert rec["close_force_n"] == 59.9877 and rec["lift_slip_m"] is None
    assert rec["close_touching"] == [True, False] and type(rec["close_touching"][0]) is bool

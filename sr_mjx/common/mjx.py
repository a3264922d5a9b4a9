"""``mujoco.mjx``, imported quietly (it prints a line when the optional Warp backend is absent)."""
from __future__ import annotations

import contextlib
import io

with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx  # noqa: F401

"""``mujoco.mjx``, imported quietly (it prints a line when the optional Warp backend is absent),
with sr_mjx's fix of its convex-convex edge test installed (``common.mjx_convex_fix``; set
``SR_MJX_MJX_CONVEX=upstream`` to run MJX's own code)."""
from __future__ import annotations

import contextlib
import io

from .mjx_convex_fix import install, wanted

with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx  # noqa: F401

if wanted():
    install()

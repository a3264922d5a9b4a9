"""``mujoco.mjx``, imported quietly (it prints a line when the optional Warp backend is absent),
with sr_mjx's two fixes of its convex collision installed: the convex-convex edge test verified
against the hulls' support functions (``common.mjx_convex_fix``; ``SR_MJX_MJX_CONVEX=upstream``
runs MJX's own code) and hull faces kept whole instead of thinned past 20 vertices
(``common.mjx_hull_faces``; ``SR_MJX_MJX_FACES=upstream`` keeps MJX's thinning); and the
separating-axis test's edge stage as matrix products (``common.mjx_sat_matmul``, the same
decisions; ``SR_MJX_MJX_SAT=upstream`` runs MJX's gather code, ``faces`` and ``segments`` add
the module's optional edge-contact rules)."""
from __future__ import annotations

import contextlib
import io

from . import mjx_convex_fix, mjx_hull_faces, mjx_sat_matmul

with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx  # noqa: F401

if mjx_convex_fix.wanted():
    mjx_convex_fix.install()
if mjx_hull_faces.wanted():
    mjx_hull_faces.install()
if mjx_sat_matmul.wanted():
    mjx_sat_matmul.install()  # after mjx_convex_fix, whose verified edge distance it carries over

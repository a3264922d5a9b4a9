"""``mujoco.mjx``, imported quietly (it prints a line when the optional Warp backend is absent),
with sr_mjx's amendments of its JAX code installed, each with an environment variable that keeps
MJX's own:

- the convex-convex edge test verified against the hulls' support functions
  (``common.mjx_convex_fix``; ``SR_MJX_MJX_CONVEX=upstream``);
- hull faces kept whole instead of thinned past 20 vertices (``common.mjx_hull_faces``;
  ``SR_MJX_MJX_FACES=upstream``);
- the separating-axis test's edge stage as matrix products, MJX's decisions, with optional
  edge-contact rules per workload (``common.mjx_sat_matmul``; ``SR_MJX_MJX_SAT=upstream`` runs
  MJX's gather code, a rule name forces that rule);
- the implicit integrators' velocity derivative without force-clamped actuators, as native MuJoCo
  has it (``common.mjx_clamped_actuators``; ``SR_MJX_MJX_IMPLICIT=upstream``);
- each point of a convex face manifold reported once (``common.mjx_manifold_points``;
  ``SR_MJX_MJX_MANIFOLD=upstream``).
"""
from __future__ import annotations

import contextlib
import io

from . import mjx_clamped_actuators, mjx_convex_fix, mjx_hull_faces, mjx_manifold_points, mjx_sat_matmul

with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx  # noqa: F401

if mjx_convex_fix.wanted():
    mjx_convex_fix.install()
if mjx_hull_faces.wanted():
    mjx_hull_faces.install()
if mjx_sat_matmul.wanted():
    mjx_sat_matmul.install()  # after mjx_convex_fix, whose verified edge distance it carries over
if mjx_clamped_actuators.wanted():
    mjx_clamped_actuators.install()
if mjx_manifold_points.wanted():
    mjx_manifold_points.install()


def amendments(edge_rules: str = "matmul") -> dict:
    """Which of sr_mjx's amendments a step traced now for a workload asking for ``edge_rules``
    runs, as benchmark results record it: the convex edge fix (bool), the hull-face vertex cap,
    the edge stage (``mjx_sat_matmul.edge_stage``), the clamped-actuator derivative ("native"
    with the fix, "upstream" without) and the face manifold's points ("once" with the fix,
    "upstream" without)."""
    return {"convex_edge_fix": mjx_convex_fix.installed(), "hull_face_vertex_cap": mjx_hull_faces.face_vertex_cap(),
            "sat_edge_stage": mjx_sat_matmul.edge_stage(edge_rules),
            "clamped_actuators": "native" if mjx_clamped_actuators.installed() else "upstream",
            "manifold_points": "once" if mjx_manifold_points.installed() else "upstream"}

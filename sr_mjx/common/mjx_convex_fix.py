"""A fix for MJX's convex-convex collision (mujoco-mjx 3.17.0): edge-edge separations verified
against the hulls' support functions.

The defect (measured, ``benchmarks/bench_mjx_convex_fix.py``): ``mjx._src.collision_convex.
_sat_gaussmap`` (the separating-axis test behind every box-mesh and mesh-mesh pair) picks the
best edge-edge axis among the edge pairs it judges to form a Minkowski face, and takes
``dot(axis, b_edge_point - a_edge_point)`` as the separation along it. When the Minkowski-face
test passes for a pair that does not support the hulls along that axis (nearly parallel faces, as
when a gripper pad presses on a face of a scanned object's hull with many small facets), that
number is not the hulls' separation: MJX reported a pad 7 mm clear of a cracker-box hull that it
penetrated by 0.06 mm (native MuJoCo, same state), dropped the contact, and the finger sank 6.7 mm
into the box within 8 steps and later pushed through it. Of the Fetch pad pressed 0-1 mm into the
scans' parts at random, 42 of 17,299 placements were reported separated (the bowl 25 of 2,037,
the cracker box 8 of 511).

The fix: the chosen edge axis's separation is replaced by ``min(b . n) - max(a . n)`` over the two
hulls' vertices when that is smaller. For a genuine Minkowski-face pair both are the same number
(the edge points are the supporting features), so correct edge contacts are unchanged; a false
one falls back to the face manifold the function already computed. Cost: two matrix-vector
products over the hulls' vertices per pair; no step cost was measurable on a cracker-box trial
world (46-53 against 52-64 ms per batch-64 step, the two codes alternating in one process).

``install`` rewrites that one statement of the upstream function's source and swaps the module's
function (``common.mjx_source_patch``); ``sr_mjx.common.mjx`` calls it on import, so every MJX path in sr_mjx (trials, settle,
execution, reach) runs with it. Set ``SR_MJX_MJX_CONVEX=upstream`` before the import to run the
unpatched upstream code (the A/B benchmark does). If the upstream source no longer contains the
statement (another mujoco-mjx version, where it may be fixed), ``install`` raises, naming it.
"""
from __future__ import annotations

from .mjx_source_patch import SourcePatch

ENV = "SR_MJX_MJX_CONVEX"

_PATCH = SourcePatch(
    module="mujoco.mjx._src.collision_convex",
    function="_sat_gaussmap",
    target="  best_edge_dist = edge_dist[best_edge_idx]\n",
    replacement=(
        "  best_edge_dist = edge_dist[best_edge_idx]\n"
        "  _support_sep = jp.min(vertices_b @ edge_axes[best_edge_idx]) - jp.max(vertices_a @ edge_axes[best_edge_idx])\n"
        "  best_edge_dist = jp.where(jp.isinf(best_edge_dist), best_edge_dist, jp.minimum(best_edge_dist, _support_sep))\n"
    ),
    env=ENV,
    owner="sr_mjx.common.mjx_convex_fix (install it before common.mjx_sat_matmul)",
)

installed = _PATCH.installed  # whether this process's MJX runs the verified edge separation
wanted = _PATCH.wanted  # False when SR_MJX_MJX_CONVEX=upstream asks for MJX's own code
install = _PATCH.install  # patch collision_convex._sat_gaussmap (idempotent), before the first trace
upstream_code = _PATCH.upstream_code  # a block in which MJX's own _sat_gaussmap is in place

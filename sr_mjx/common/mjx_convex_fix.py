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
function; ``sr_mjx.common.mjx`` calls it on import, so every MJX path in sr_mjx (trials, settle,
execution, reach) runs with it. Set ``SR_MJX_MJX_CONVEX=upstream`` before the import to run the
unpatched upstream code (the A/B benchmark does). If the upstream source no longer contains the
statement (another mujoco-mjx version, where it may be fixed), ``install`` raises, naming it.
"""
from __future__ import annotations

import contextlib
import inspect
import os
import textwrap

from .errors import SrMjxError

ENV = "SR_MJX_MJX_CONVEX"

_TARGET = "  best_edge_dist = edge_dist[best_edge_idx]\n"
_VERIFIED = (
    "  best_edge_dist = edge_dist[best_edge_idx]\n"
    "  _support_sep = jp.min(vertices_b @ edge_axes[best_edge_idx]) - jp.max(vertices_a @ edge_axes[best_edge_idx])\n"
    "  best_edge_dist = jp.where(jp.isinf(best_edge_dist), best_edge_dist, jp.minimum(best_edge_dist, _support_sep))\n"
)
_state = {"installed": False, "upstream": None, "fixed": None}


def installed() -> bool:
    """Whether this process's MJX runs the verified edge separation."""
    return _state["installed"]


def wanted() -> bool:
    """False when ``SR_MJX_MJX_CONVEX=upstream`` asks for MJX's own code."""
    value = os.environ.get(ENV, "fixed").strip().lower()
    if value not in ("fixed", "upstream"):
        raise SrMjxError(f"{ENV} must be 'fixed' or 'upstream', got {value!r}")
    return value == "fixed"


def install() -> None:
    """Patch ``collision_convex._sat_gaussmap`` in place (idempotent). Call before the first jit
    trace of an MJX step: compiled functions keep the collision code they were traced with."""
    if _state["installed"]:
        return
    from mujoco.mjx._src import collision_convex

    if not inspect.isfunction(collision_convex._sat_gaussmap):
        raise SrMjxError("collision_convex._sat_gaussmap is no longer MJX's function (common.mjx_sat_matmul installed first?); "
                         "install mjx_convex_fix before mjx_sat_matmul")
    source = textwrap.dedent(inspect.getsource(collision_convex._sat_gaussmap))
    if source.count(_TARGET) != 1:
        raise SrMjxError("mujoco-mjx's collision_convex._sat_gaussmap no longer has the statement "
                         f"{_TARGET.strip()!r} that sr_mjx.common.mjx_convex_fix verifies; check whether this "
                         f"mujoco-mjx version still needs the fix, or set {ENV}=upstream")
    namespace = dict(vars(collision_convex))
    exec(compile(source.replace(_TARGET, _VERIFIED), collision_convex.__file__, "exec"), namespace)  # noqa: S102
    _state["upstream"], _state["fixed"] = collision_convex._sat_gaussmap, namespace["_sat_gaussmap"]
    collision_convex._sat_gaussmap = _state["fixed"]
    _state["installed"] = True


@contextlib.contextmanager
def upstream_code():
    """Within the block, MJX's own ``_sat_gaussmap`` (for A/B measurements): only functions first
    traced inside the block use it."""
    from mujoco.mjx._src import collision_convex

    if not _state["installed"]:
        yield
        return
    previous = collision_convex._sat_gaussmap  # the fixed function, or common.mjx_sat_matmul's over it
    collision_convex._sat_gaussmap = _state["upstream"]
    try:
        yield
    finally:
        collision_convex._sat_gaussmap = previous

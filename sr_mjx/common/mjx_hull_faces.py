"""MJX's convex hulls with their faces kept whole (mujoco-mjx 3.17.0).

The defect (measured, ``benchmarks/bench_mjx_settle_agreement.py``): when ``mjx.put_model``
prepares a mesh for convex collision, ``mjx._src.mesh._merge_coplanar`` merges coplanar triangles
into polygon faces and thins every face of ``_MAX_HULL_FACE_VERTICES`` (20) or more vertices to
every k-th vertex (``k = n // 20 + 1``; it warns "coplanar face with more than 20 vertices" only
past 20). A 24-sided cylinder's cap becomes a 12-gon whose chords are no edge of any side face,
and ``_get_edge_normals`` then drops every edge with a single adjacent face: the cap's chords and
all 24 rim edges (72 edges -> 24). Such a hull has no rim: a table box pressed on a 24-sided
cylinder's rim got MJX depths 208-313 mm off native MuJoCo's in 11 of 480 placements
(``tests/common/test_mjx_hull_faces.py``); in a settle of five proxies MJX agreed with native on
79.7 % of 64 stressed candidates, 98.4 % with whole faces; MJX grasp trials on the soup and tuna
cans agreed with native on 67.5 and 52.4 %, 100 and 97.6 % with whole faces (README). The
proxies' cylinders (cans, bottles, the marker, the bowl's and mug's bodies, the drill's grip)
have 24-vertex caps; of the scans' convex parts, some of the banana's, drill's and scissors' have
flat cut faces of 21-29 vertices.

The fix: the cap is raised to ``FACE_VERTEX_CAP`` (64), so faces of up to 63 vertices stay whole
and keep their rim edges (MJX still thins one of 64 or more). A mesh whose faces all have fewer
than 20 vertices is prepared exactly as before. The rims' edges cost time: MJX's separating-axis
test pairs every edge of one hull with every edge of the other (2.0-3.2x per settle, README).

``install`` sets the cap (``sr_mjx.common.mjx`` calls it on import). It acts in ``put_model``,
not in a compiled step: a model put while it is installed keeps whole faces.
``SR_MJX_MJX_FACES=upstream`` before the import keeps MJX's 20; ``upstream_faces()`` does so
for the models put within the block (the A/B benchmark).
"""
from __future__ import annotations

import contextlib
import os

from .errors import SrMjxError

ENV = "SR_MJX_MJX_FACES"
FACE_VERTEX_CAP = 64
UPSTREAM_CAP = 20  # mujoco-mjx 3.17.0's _MAX_HULL_FACE_VERTICES


def wanted() -> bool:
    """False when ``SR_MJX_MJX_FACES=upstream`` asks for MJX's own face thinning."""
    value = os.environ.get(ENV, "whole").strip().lower()
    if value not in ("whole", "upstream"):
        raise SrMjxError(f"{ENV} must be 'whole' or 'upstream', got {value!r}")
    return value == "whole"


def _mesh_module():
    from mujoco.mjx._src import mesh

    if not isinstance(getattr(mesh, "_MAX_HULL_FACE_VERTICES", None), int):
        raise SrMjxError("mujoco-mjx's mjx._src.mesh no longer has _MAX_HULL_FACE_VERTICES, which "
                         "sr_mjx.common.mjx_hull_faces raises; check whether this mujoco-mjx version "
                         f"still thins hull faces, or set {ENV}=upstream")
    return mesh


def face_vertex_cap() -> int:
    """MJX's face-vertex cap in this process: hull faces of fewer vertices stay whole."""
    return int(_mesh_module()._MAX_HULL_FACE_VERTICES)


def install() -> None:
    """Raise MJX's face-vertex cap to ``FACE_VERTEX_CAP`` (idempotent; never lowers it)."""
    mesh = _mesh_module()
    mesh._MAX_HULL_FACE_VERTICES = max(int(mesh._MAX_HULL_FACE_VERTICES), FACE_VERTEX_CAP)


@contextlib.contextmanager
def upstream_faces():
    """Within the block, ``mjx.put_model`` thins faces as MJX does (cap 20); ``world.sim``'s cached
    MJX steppers are keyed by the cap, so a model stepped inside the block is put again."""
    mesh = _mesh_module()
    before = mesh._MAX_HULL_FACE_VERTICES
    mesh._MAX_HULL_FACE_VERTICES = UPSTREAM_CAP
    try:
        yield
    finally:
        mesh._MAX_HULL_FACE_VERTICES = before

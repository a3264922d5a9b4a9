"""MJX's separating-axis test for convex pairs with its edge-edge stage as matrix products
(mujoco-mjx 3.17.0; issue 17's settle profile).

MJX tests every box-mesh and mesh-mesh pair with ``collision_convex._sat_gaussmap``: the face
axes of both hulls, then every edge of one hull against every edge of the other (the Gauss-map
test for a Minkowski face, the edge-edge axis, its distance). Its edge stage gathers each of the
``E_a x E_b`` edge pairs' normals, points and directions into ``(E_a E_b, 3)`` arrays and works on
those; on this CPU that stage is most of a settle step among cylinders (their 24-vertex caps keep
72-120 edges a hull: ``benchmarks/study_mjx_profile.py``, the object-object mesh pairs 578 of 795
ms per batch-64 step of five proxy cylinders).

Every quantity of that stage is a bilinear form of one vector per edge of ``a`` and one per edge of
``b``, so it is an ``(E_b, 3) @ (3, E_a)`` product here, and nothing of size ``E_a E_b x 3`` is made:

- the Minkowski-face test of MJX's ``_arcs_intersect(a1, a2, -b1, -b2)`` (``a1, a2`` the two face
  normals at an edge of ``a``, ``b1, b2`` at an edge of ``b``): its four triple products
  ``(-b1) . (a2 x a1)``, ``(-b2) . (a2 x a1)``, ``a1 . (b2 x b1)``, ``a2 . (b2 x b1)``;
- the edge axis ``u x v`` of the two unit edge directions: ``|u x v|^2 = |u|^2 |v|^2 - (u . v)^2``
  (MJX's degenerate test, ``|u x v|^2 < 1e-6``); its orientation, the sign of
  ``(u x v) . (p_a - c_a) = v . ((p_a - c_a) x u)``; the distance along it,
  ``(u x v) . (p_b - p_a) / |u x v| = (u . (v x p_b) - v . (p_a x u)) / |u x v|``.

The products only choose the pair: its axis and its distance are then formed from its two edges
as MJX forms them (the ``|u x v|^2`` identity loses relative precision for nearly parallel edges,
up to ~12 % at ``sin = 1.5e-3`` in float32, which can only swap two nearly equal candidates). The
products run at full float32 precision (JAX's default may be TF32 on a GPU). Everything else is
MJX's own computation: the face axes and the face manifold (``_create_contact_manifold``), the
choice between face and edge contact, the edge contact's position; and sr_mjx's verified edge
separation (``common.mjx_convex_fix``) is applied to the chosen edge axis when that fix is
installed. ``tests/common/test_mjx_sat_matmul.py`` compares both codes on a pad pressed onto a box
and onto a scan-like hull and on a table tilted under a cylinder.

Two optional rules answer a defect of MJX's edge contact (an edge of each hull giving an axis that
is a face normal itself, as a pad pressed flat on a box or a can's rim on the table: MJX prefers
the edge on the tie and places one point midway between the edges' closest points, at times off
both hulls): ``faces`` keeps the face manifold against an edge axis within ``PARALLEL_DEG`` of the
chosen face axis, ``segments`` keeps an edge contact only where the two segments meet. Measured
(README, "The separating-axis test's edge stage as matrix products"): ``segments`` settles closer
to native MuJoCo; on the grasp trials both agreed slightly less with native until MJX's repeated
manifold points were fixed (``common.mjx_manifold_points``), after which ``faces`` gives a flat
pad native's contact patch and agrees as well or better (README, "MJX's contact manifolds").

A third, ``native_faces``, follows native MuJoCo's multi-contact (``mjc_multicontact`` of
``engine_collision_gjk.c``), where MJX's choice of normal differs from it: natively the axis of
least penetration (EPA's, an edge axis included) picks the features, and two faces there within
``mjFACE_TOL`` (~5.1 deg) of facing each other make a face-face contact whose normal is the second
geom's face; MJX takes the face axis of least overlap and its own edge test. A pad pressed onto a
scan's rounded corner got a normal 4-26 deg from native's that way and squeezed the box out of the
fingers (README, "MJX's contact normal, as native MuJoCo chooses it"). The rule takes ``b``'s face
as the second geom's: for a box against a mesh (the trials' pad and table pairs) ``b`` is the
mesh, as natively; for two meshes MJX makes ``b`` the one with more vertices, natively the second
geom of the pair, so the two may differ there. A fourth, ``native_manifold``, adds native's point
count where the two hulls' faces at that axis are not within ``mjFACE_TOL``: natively an edge at
the other hull's deepest vertex within ``mjEDGE_TOL`` (~5.1 deg) of the face's plane gives two
points (the edge clipped to the face), else the one deepest point; MJX clips the other hull's
whole face and keeps every point of it that penetrates (a pad tilted 8-20 deg on a box: MJX's
count native's on a third of the placements, ``native_manifold``'s on 77-85 %). Not emulated:
native's face-face clipping where it keeps fewer points than MJX's (the pudding-box scan's pads
at the trials' close: 1.8-2.2 native points against MJX's 2.4-2.7 with either rule). So the rules are a
per-workload setting (``common.mjx_settings.MjxSettings.edge_rules``: the settle takes
``segments``, the grasp trials ``native_faces``, the execution ``matmul``, MJX's decisions): a step function traced
inside ``rules_for_trace(name)`` runs that rule, one traced outside runs ``matmul``.

``install`` swaps ``collision_convex._sat_gaussmap`` for this module's dispatcher (the rule in
force at trace time); ``sr_mjx.common.mjx`` calls it on import unless ``SR_MJX_MJX_SAT=upstream``
(then MJX's gather code runs, with the convex fix when that is wanted). ``SR_MJX_MJX_SAT`` set to
a rule forces it on every workload (the benchmarks compare rules so); unset, each workload's own.
Install before the first trace of an MJX step: compiled functions keep the collision code they
were traced with.
"""
from __future__ import annotations

import contextlib
import functools
import math
import os

from .errors import SrMjxError

ENV = "SR_MJX_MJX_SAT"
RULE_FLAGS = {  # this module's edge stage: MJX's decisions, and the optional rules as ``sat_gaussmap``'s switches
    "matmul": {},
    "faces": {"face_on_parallel": True},
    "segments": {"edge_on_segments": True},
    "native_faces": {"face_on_parallel": True, "second_face_ref": True},
    "native_manifold": {"face_on_parallel": True, "second_face_ref": True, "face_edge_points": True},
}
RULES = tuple(RULE_FLAGS)
MODES = RULES + ("upstream",)
SEGMENT_GAP = 1e-3  # m: an edge contact's two segments may lie this much farther apart than its depth
PARALLEL_DEG = 1.0  # "faces": an edge axis this close to the chosen face axis is that face's
PARALLEL_COS = math.cos(math.radians(PARALLEL_DEG))
NATIVE_FACE_COS = 0.996  # MuJoCo's mjFACE_TOL (~5.1 deg): two faces this aligned make a face-face contact natively
NATIVE_EDGE_SIN = 0.0888  # MuJoCo's mjEDGE_TOL (~5.1 deg): an edge this close to a face's plane makes a face-edge contact natively
DEPTH_TOL = 1e-5  # m: "native_faces": an edge axis is the axis of least penetration when it penetrates this much less
_state = {"previous": None, "verify_edge": False, "forced": None, "tracing": None}  # set by install, rules_for_trace


def mode() -> str | None:
    """``SR_MJX_MJX_SAT``: a rule of ``RULES`` forced on every workload ("matmul": MJX's decisions
    as matrix products; "faces": plus a face manifold kept against a parallel edge axis;
    "segments": plus an edge contact only where its segments meet), "upstream" (MJX's own gather
    code), or None when unset (each workload's own rule)."""
    raw = os.environ.get(ENV)
    if raw is None or not raw.strip():
        return None
    value = raw.strip().lower()
    if value not in MODES:
        raise SrMjxError(f"{ENV} must be one of {MODES} or unset, got {value!r}")
    return value


def wanted() -> bool:
    """False when ``SR_MJX_MJX_SAT=upstream`` asks for MJX's own edge stage."""
    return mode() != "upstream"


def installed() -> bool:
    """Whether this process's MJX runs the matrix-product edge stage (``install`` ran)."""
    return _state["previous"] is not None


def check_rules(rules: str) -> str:
    """``rules`` if it names one of ``RULES``, else a clear error."""
    if rules not in RULES:
        raise SrMjxError(f"unknown MJX edge-contact rules {rules!r}; expected one of {RULES}")
    return rules


def edge_stage(rules: str = "matmul") -> str:
    """The edge stage a step traced for a workload asking for ``rules`` runs in this process, as
    results record it: ``SR_MJX_MJX_SAT``'s rule when it forces one, else ``rules``; "upstream"
    (MJX's gather code) when this module is not installed."""
    check_rules(rules)
    if not installed():
        return "upstream"
    return _state["forced"] or rules


@contextlib.contextmanager
def rules_for_trace(rules: str):
    """Within the block, a trace of MJX's collision uses the edge-contact ``rules`` (one of
    ``RULES``; ``SR_MJX_MJX_SAT`` still forces its own). Enter it inside the function that is
    jitted, around ``mjx.step``, so the rule is part of what that function traces; a compiled
    function keeps the rule it was traced with."""
    check_rules(rules)
    before = _state["tracing"]
    _state["tracing"] = rules
    try:
        yield
    finally:
        _state["tracing"] = before


def _installed_sat_gaussmap(*args):
    """What ``install`` puts in place of ``collision_convex._sat_gaussmap``: ``sat_gaussmap`` with
    the rule in force at trace time (``edge_stage``'s) and the convex fix's verified distance
    when that fix is installed."""
    rules = _state["forced"] or _state["tracing"] or "matmul"
    return sat_gaussmap(*args, verify_edge=_state["verify_edge"], **RULE_FLAGS[rules])


def sat_gaussmap(centroid_a, faces_a, faces_b, vertices_a, vertices_b, normals_a, normals_b, edges_a, edges_b,
                 edge_face_normals_a, edge_face_normals_b, verify_edge: bool = True, face_on_parallel: bool = False,
                 edge_on_segments: bool = False, second_face_ref: bool = False, face_edge_points: bool = False):
    """(dist (4,), pos (4, 3), normal (3,)) of hull ``a`` against hull ``b``, both in ``b``'s frame,
    as ``collision_convex._sat_gaussmap`` returns them (same arguments; ``edges_*`` (E, 2, 3) edge
    end points, ``edge_face_normals_*`` (E, 2, 3) the normals of the two faces at each edge).
    ``verify_edge``: replace the chosen edge axis's distance by the hulls' separation along it when
    that is smaller (``common.mjx_convex_fix``). ``face_on_parallel``: an edge axis within
    ``PARALLEL_DEG`` of the chosen face axis does not replace a face manifold with a penetrating
    point (module docstring). ``edge_on_segments``: an edge contact is kept only where the two
    edge segments' closest points lie within ``SEGMENT_GAP`` plus its depth of each other (else the
    face manifold stands). ``second_face_ref`` (native MuJoCo's multi-contact, module docstring):
    the axis of least penetration decides, the chosen face axis's or the edge axis's where the
    hulls penetrate ``DEPTH_TOL`` less along it (MJX compares the edge's distance with the face
    manifold's shallowest point instead); where the two faces that meet along it (at a face axis,
    each hull's face most aligned with it; at an edge axis, the two faces at each edge) are
    anti-parallel within MuJoCo's ``mjFACE_TOL`` (~5.1 deg), they make a face manifold with
    ``b``'s face as the reference and normal, as natively the second geom's face is (``b`` is that
    geom for a box against a mesh, the grasp trials' pad-object and object-table pairs); else the
    edge contact where the edge axis penetrates least, the face manifold where the face axis does.
    ``face_edge_points`` (with ``second_face_ref``; native's point count): where no face of the
    other hull faces that axis's face within ``mjFACE_TOL``, native's face-edge contact (an edge
    at the other hull's deepest vertex within ``mjEDGE_TOL`` of the face's plane, clipped to the
    face: ``_edge_on_face``) replaces the manifold, or, without such an edge, its deepest point
    alone (native's one vertex contact)."""
    import jax
    import jax.numpy as jp
    from mujoco.mjx._src import math as mjx_math
    from mujoco.mjx._src.collision_convex import _create_contact_manifold

    high = functools.partial(jp.dot, precision=jax.lax.Precision.HIGH)
    # face axes: a's face normals and b's reversed; the hulls' overlap along each
    axes = jp.concatenate([normals_a, -normals_b])
    overlap = high(axes, vertices_a.T).max(axis=1) - high(axes, vertices_b.T).min(axis=1)
    is_face_separating = (overlap < 0).any()
    support = jp.where(overlap < 0, 1e6, overlap)
    best_idx = jp.argmin(support)
    best_axis = axes[best_idx]
    face_a_idx, face_b_idx = (normals_a @ best_axis).argmax(), (normals_b @ -best_axis).argmax()
    on_a = best_idx < normals_a.shape[0]
    aligned = False
    if second_face_ref:
        aligned = jp.dot(normals_a[face_a_idx], normals_b[face_b_idx]) < -NATIVE_FACE_COS
        best_axis = jp.where(aligned, -normals_b[face_b_idx], best_axis)
        on_a = on_a & ~aligned
    # edge pairs as (E_b, E_a) matrices: entry [j, i] is edge i of a against edge j of b
    n_a = edges_a.shape[0]
    a1, a2 = edge_face_normals_a[:, 0], edge_face_normals_a[:, 1]
    b1, b2 = edge_face_normals_b[:, 0], edge_face_normals_b[:, 1]
    # full float32 products (JAX's default may drop to TF32 on a GPU, far coarser than the 1e-6 test)
    mm = functools.partial(jp.matmul, precision=jax.lax.Precision.HIGHEST)
    ba, dc = jp.cross(a2, a1), jp.cross(b2, b1)  # MJX's cross(b, a) of arc a, cross(d, c) of arc -b
    cba, dba = -mm(b1, ba.T), -mm(b2, ba.T)
    adc, bdc = mm(dc, a1.T), mm(dc, a2.T)
    is_minkowski_face = (cba * dba < 0) & (adc * bdc < 0) & (cba * bdc > 0)
    u = jax.vmap(mjx_math.normalize)(edges_a[:, 0] - edges_a[:, 1])
    v = jax.vmap(mjx_math.normalize)(edges_b[:, 0] - edges_b[:, 1])
    p_a, p_b = edges_a[:, 0], edges_b[:, 0]
    uv = mm(v, u.T)
    cross2 = jp.outer(jp.sum(v * v, axis=1), jp.sum(u * u, axis=1)) - uv * uv
    degenerate = cross2 < 1e-6
    facing = mm(jp.cross(v, p_b), u.T) - mm(v, jp.cross(p_a, u).T)  # (u x v) . (p_b - p_a)
    side = mm(v, jp.cross(p_a - centroid_a, u).T)  # (u x v) . (p_a - c_a)
    sign = jp.where(side > 0.0, 1.0, -1.0)
    edge_dist = sign * facing / jp.sqrt(jp.where(degenerate, 1.0, cross2))
    edge_dist = jp.where(degenerate | ~is_minkowski_face, -jp.inf, edge_dist).reshape(-1)

    best_edge_idx = edge_dist.argmax()
    best_edge_dist = edge_dist[best_edge_idx]
    ia, ib = best_edge_idx % n_a, best_edge_idx // n_a
    axis = mjx_math.normalize(jp.cross(u[ia], v[ib]))
    axis = axis * jp.where(jp.dot(axis, p_a[ia] - centroid_a) > 0.0, 1.0, -1.0)
    # the chosen pair's distance by MJX's own formula (the products only choose the pair: their
    # |u x v|^2 loses relative precision for nearly parallel edges, and their sign may round apart)
    best_edge_dist = jp.where(jp.isinf(best_edge_dist), best_edge_dist, jp.dot(axis, p_b[ib] - p_a[ia]))
    if verify_edge:
        separation = jp.min(vertices_b @ axis) - jp.max(vertices_a @ axis)
        best_edge_dist = jp.where(jp.isinf(best_edge_dist), best_edge_dist, jp.minimum(best_edge_dist, separation))
    if second_face_ref:
        # native MuJoCo follows the axis of least penetration; where that is the edge axis, the
        # faces at the two edges that face each other within mjFACE_TOL make a face-face contact
        edge_least = ~jp.isinf(best_edge_dist) & (best_edge_dist > -support[best_idx] + DEPTH_TOL)
        na2, nb2 = edge_face_normals_a[ia], edge_face_normals_b[ib]
        facing_dots = na2 @ nb2.T
        k = facing_dots.argmin()
        edge_faces = edge_least & (facing_dots.min() < -NATIVE_FACE_COS)
        face_a_idx = jp.where(edge_faces, (normals_a @ na2[k // 2]).argmax(), face_a_idx)
        face_b_idx = jp.where(edge_faces, (normals_b @ nb2[k % 2]).argmax(), face_b_idx)
        best_axis = jp.where(edge_faces, -normals_b[face_b_idx], best_axis)
        on_a = on_a & ~edge_faces
        aligned = aligned | edge_faces
    ref_face = jp.where(on_a, faces_a[face_a_idx], faces_b[face_b_idx])
    incident_face = jp.where(on_a, faces_b[face_b_idx], faces_a[face_a_idx])
    ref_norm = jp.where(on_a, normals_a[face_a_idx], normals_b[face_b_idx])
    incident_norm = jp.where(on_a, normals_b[face_b_idx], normals_a[face_a_idx])
    dist, pos, normal = _create_contact_manifold(ref_face, incident_face, ref_norm, incident_norm, -best_axis)
    dist = jp.where(is_face_separating, 1.0, dist)
    if face_edge_points:
        # a face axis with no face of the other hull within mjFACE_TOL of it: natively an edge of
        # that hull lying in the face (within mjEDGE_TOL) gives two points, else one point
        edge_b, edge_a = _edge_on_face(ref_face, ref_norm, vertices_b, edges_b), _edge_on_face(ref_face, ref_norm, vertices_a, edges_a)
        edge_dist, edge_pos, has_edge = (jp.where(on_a, x, y) for x, y in zip(edge_b, edge_a))
        unaligned = ~aligned & (dist.min() < 0.0)
        dist = jp.where(unaligned & has_edge, edge_dist, dist)
        pos = jp.where(unaligned & has_edge, edge_pos, pos)
        deepest = dist.argmin()
        one_point = unaligned & ~has_edge
        dist = jp.where(one_point, jp.full_like(dist, dist[deepest]), dist)
        pos = jp.where(one_point, jp.tile(pos[deepest], (4, 1)), pos)
    # where the face manifold penetrates, whether the edge contact replaces it
    if second_face_ref:  # the edge penetrates least and no two faces at it meet
        edge_wins = edge_least & ~edge_faces
    else:  # MJX's: the edge's distance against the manifold's shallowest point
        edge_wins = best_edge_dist > dist.max() - 1e-6
    is_edge_contact = jp.where(dist.max() < 0.0, edge_wins, (best_edge_dist < 0) & ~jp.isinf(best_edge_dist))
    is_edge_contact = is_edge_contact & ~is_face_separating
    if face_on_parallel:
        parallel = jp.abs(jp.dot(axis, best_axis)) > PARALLEL_COS
        is_edge_contact = is_edge_contact & ~(parallel & (dist.min() < 0.0))
    a_closest, b_closest = mjx_math.closest_segment_to_segment_points(edges_a[ia, 0], edges_a[ia, 1], edges_b[ib, 0], edges_b[ib, 1])
    if edge_on_segments:
        apart = jp.linalg.norm(b_closest - a_closest) > jp.abs(best_edge_dist) + SEGMENT_GAP
        is_edge_contact = is_edge_contact & ~(apart & (dist.min() < 0.0))
    normal = jp.where(is_edge_contact, axis, normal)
    dist = jp.where(is_edge_contact, jp.array([best_edge_dist, 1, 1, 1]), dist)
    pos = jp.where(is_edge_contact, jp.tile(0.5 * (a_closest + b_closest), (4, 1)), pos)
    return dist, pos, normal


def _edge_on_face(ref_face, ref_norm, inc_vertices, inc_edges):
    """Native MuJoCo's face-edge contact (``mjc_multicontact``'s ``alignedFaceEdge`` and
    ``polygonClip``) of an incident hull against the reference face ``ref_face`` (V, 3) with
    outward normal ``ref_norm``, both in the pair's frame: among the incident hull's edges
    (``inc_edges`` (E, 2, 3) end points) at its vertex deepest into the face, the one within
    ``mjEDGE_TOL`` of lying in the face's plane, clipped by the face's side planes. Returns
    (dist (4,), pos (4, 3), found): the clipped ends' signed distances to the face plane (m,
    negative = penetrating) and their projections onto it, as MJX's face manifold reports them
    (each penetrating end in its slots, repeated: ``common.mjx_manifold_points`` reports it once);
    ``found`` when such an edge has a penetrating clipped end."""
    import jax.numpy as jp

    deepest = inc_vertices[jp.argmin(inc_vertices @ ref_norm)]
    e0, e1 = inc_edges[:, 0], inc_edges[:, 1]
    at_deepest = (jp.sum((e0 - deepest) ** 2, axis=1) < 1e-12) | (jp.sum((e1 - deepest) ** 2, axis=1) < 1e-12)
    length = jp.linalg.norm(e1 - e0, axis=1)
    tilt = jp.abs((e1 - e0) @ ref_norm) / jp.where(length > 0.0, length, 1.0)
    candidate = at_deepest & (length > 0.0) & (tilt < NATIVE_EDGE_SIN)
    k = jp.argmin(jp.where(candidate, tilt, jp.inf))
    p, q = e0[k], e1[k]
    # the face's side planes (MJX's clipping planes: cross(edge, normal), outward for its winding)
    prev = jp.roll(ref_face, 1, axis=0)
    side = jp.cross(ref_face - prev, ref_norm)
    f0, f1 = jp.sum((p - prev) * side, axis=1), jp.sum((q - prev) * side, axis=1)
    rate = f1 - f0  # inside where f0 + t * rate <= 0
    safe = jp.where(rate == 0.0, 1.0, rate)
    t_lo = jp.max(jp.where(rate < 0.0, -f0 / safe, 0.0), initial=0.0)
    t_hi = jp.min(jp.where(rate > 0.0, -f0 / safe, 1.0), initial=1.0)
    inside = (t_lo <= t_hi) & jp.all((rate != 0.0) | (f0 <= 0.0))
    ends = p + jp.stack([t_lo, t_hi])[:, None] * (q - p)
    d = (ends - ref_face[0]) @ ref_norm
    on_plane = ends - d[:, None] * ref_norm
    first = jp.where(d[0] < 0.0, 0, 1)
    last = jp.where(d[1] < 0.0, 1, 0)
    order = jp.stack([first, last, last, last])
    found = jp.any(candidate) & inside & (d.min() < 0.0)
    return d[order], on_plane[order], found


def install() -> None:
    """Swap ``collision_convex._sat_gaussmap`` for this module's (idempotent), with the rule
    ``SR_MJX_MJX_SAT`` forces if any, and the convex fix's verified edge distance when
    ``mjx_convex_fix`` is installed (install that first: it rewrites the function in place here)."""
    if installed():
        return
    from mujoco.mjx._src import collision_convex

    from . import mjx_convex_fix

    forced = mode()
    _state["previous"], _state["forced"] = collision_convex._sat_gaussmap, forced if forced in RULES else None
    _state["verify_edge"] = mjx_convex_fix.installed()
    collision_convex._sat_gaussmap = _installed_sat_gaussmap


@contextlib.contextmanager
def gather_code():
    """Within the block, the ``_sat_gaussmap`` that was in place before ``install`` (MJX's gather
    code, with the convex fix if it was installed) where this module's is in place (inside
    ``mjx_convex_fix.upstream_code`` MJX's own code stays): only functions first traced inside use
    it."""
    from mujoco.mjx._src import collision_convex

    if collision_convex._sat_gaussmap is not _installed_sat_gaussmap:
        yield
        return
    collision_convex._sat_gaussmap = _state["previous"]
    try:
        yield
    finally:
        collision_convex._sat_gaussmap = _installed_sat_gaussmap

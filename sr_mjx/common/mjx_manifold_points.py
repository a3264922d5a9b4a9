"""A fix for MJX's convex-convex face manifold (mujoco-mjx 3.17.0): each contact point once.

The defect (measured, ``tests/common/test_mjx_manifold_points.py``): MJX's face manifold
(``collision_convex._create_contact_manifold``, used by its box-box and convex-convex collisions)
clips the incident face against the reference face and keeps four of the clipped points,
chosen by ``_manifold_points``. When fewer than four distinct points survive the clipping (a
corner or an edge of one hull pressed into a face of the other) that choice repeats indices, and
the manifold reports the same point two to four times, each copy a penetrating contact. MJX's
own plane-convex and height-field colliders drop such repeats (``unique``, a copy gets
``dist = 1``: no contact); the face manifold does not, and native MuJoCo reports the test's
three corners once each. Each copy is a constraint of its own in the solve (its own regularisation and friction
pyramid), so MJX weighs that point n times where native MuJoCo weighs it once.
At identical states of the grasp trials (``benchmarks/study_mjx_contacts.py``: the sugar-box
proxy's 128 trials at the close, native states, ``results/mjx_contacts_matmul_upstream.json``)
MJX repeated a point in 34 of 103 left-pad pairs and 55 of 128 object-table pairs.

The fix: after MJX's choice between the face manifold and an edge contact (which compares the
edge's depth with the manifold's shallowest point, so the manifold itself must keep its copies),
a penetrating contact at exactly the point of an earlier penetrating contact of the same pair
gets ``dist = 1``, as MJX's plane-convex collider does with a repeated index. A repeated index
gives exactly equal positions (two clipped points that coincide to the bit are one point anyway).
Everything else is MJX's code. ``install`` rewrites the last statement of
``collision_convex._convex_convex`` and of ``collision_convex._box_box`` (``common.mjx_source_patch``;
MJX's ``convex_convex`` and ``box_box`` colliders call them through the module), so the rule
holds with MJX's separating-axis code and with ``common.mjx_sat_matmul``'s alike;
``sr_mjx.common.mjx`` calls it on import. Set ``SR_MJX_MJX_MANIFOLD=upstream`` before the import
to run MJX's own code. If the upstream source no longer holds the statement (another mujoco-mjx
version), ``install`` raises, naming it.
"""
from __future__ import annotations

import contextlib

from .mjx_source_patch import SourcePatch

ENV = "SR_MJX_MJX_MANIFOLD"

_TARGET = "  dist = jp.where(jp.isinf(dist), jp.finfo(dist.dtype).max, dist)\n"
_REPLACEMENT = (
    _TARGET
    + "  _at_earlier = jp.all(pos[:, None, :] == pos[None, :, :], axis=-1) & (dist[None, :] < 0)\n"
    + "  dist = jp.where(jp.tril(_at_earlier, k=-1).any(axis=1), jp.ones_like(dist), dist)\n"
)
_PATCHES = tuple(
    SourcePatch(module="mujoco.mjx._src.collision_convex", function=function, target=_TARGET, replacement=_REPLACEMENT,
                env=ENV, owner="sr_mjx.common.mjx_manifold_points")
    for function in ("_convex_convex", "_box_box")
)


def wanted() -> bool:
    """False when SR_MJX_MJX_MANIFOLD=upstream asks for MJX's own code."""
    return _PATCHES[0].wanted()


def installed() -> bool:
    """Whether this process's MJX reports each point of a convex or box contact once."""
    return all(p.installed() for p in _PATCHES)


def install() -> None:
    """Swap ``_convex_convex`` and ``_box_box`` (idempotent), before the first trace."""
    for p in _PATCHES:
        p.install()


@contextlib.contextmanager
def upstream_code():
    """A block in which MJX's own ``_convex_convex`` and ``_box_box`` are in place."""
    with contextlib.ExitStack() as stack:
        for p in _PATCHES:
            stack.enter_context(p.upstream_code())
        yield

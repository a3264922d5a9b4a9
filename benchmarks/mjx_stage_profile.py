"""Where one ``jit(vmap(mjx.step))`` spends its time on this CPU (issue 17's profile), for any
MJX model and batch state: each pipeline stage of ``mjx.step`` jitted alone and timed on its own
input, and the collision stage split by the kind of geom pair it tests.

Shared by ``study_mjx_settings.py`` (the grasp-trial world) and ``study_mjx_profile.py`` (the
settle and execution worlds). Times are milliseconds per call of the whole batch, the median of
``reps`` calls after one warm call; compile time (trace + XLA) is reported apart.
"""
from __future__ import annotations

import time
from collections import defaultdict

import numpy as np


def stage_list():
    """(name, fn(m, d) -> d) for each stage of ``mjx.step`` with the implicitfast integrator, in
    order (the pinned mujoco-mjx's ``forward.forward`` then ``forward.implicit``)."""
    from mujoco.mjx._src import collision_driver, constraint, forward, smooth, solver

    def other(m, d):
        d = smooth.camlight(m, d)
        d = smooth.tendon(m, d)
        return smooth.tendon_armature(m, d)

    return [("kinematics", smooth.kinematics), ("com_pos", smooth.com_pos), ("camlight + tendon + tendon_armature", other),
            ("crb", smooth.crb), ("factor_m", smooth.factor_m), ("collision", collision_driver.collision),
            ("make_constraint", constraint.make_constraint), ("transmission", smooth.transmission),
            ("fwd_velocity", forward.fwd_velocity), ("fwd_actuation", forward.fwd_actuation),
            ("fwd_acceleration", forward.fwd_acceleration), ("solve", solver.solve), ("integrator (implicitfast)", forward.implicit)]


def timed(fn, x, reps: int):
    """(output, median s per call, compile s, XLA's flop estimate or None) of ``jit(fn)(x)``."""
    import jax

    t0 = time.perf_counter()
    c = jax.jit(fn).lower(x).compile()
    t_c = time.perf_counter() - t0
    try:
        ca = c.cost_analysis()
        ca = ca[0] if isinstance(ca, (list, tuple)) else ca
        flops = float(ca["flops"]) if np.isfinite(float(ca.get("flops", np.nan))) else None
    except Exception:  # noqa: BLE001 - the estimate is optional
        flops = None
    y = c(x)
    jax.block_until_ready(y)
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        y = c(x)
        jax.block_until_ready(y)
        ts.append(time.perf_counter() - t0)
    return y, float(np.median(ts)), t_c, flops


def step_stages(mx, d, reps: int = 20) -> dict:
    """Each stage of ``mjx.step`` under ``vmap`` on the batch ``d`` (its output feeds the next),
    beside the whole step at the same state; shares of the whole step, the contact slots MJX
    carries and how many are active per row, and the constraint rows."""
    import jax

    from sr_mjx.common.mjx import mjx

    rows, x = [], d
    for name, fn in stage_list():
        y, t, t_c, flops = timed(jax.vmap(lambda dd, fn=fn: fn(mx, dd)), x, reps)
        rows.append({"stage": name, "ms": round(1e3 * t, 3), "compile_s": round(t_c, 2), "xla_flops": flops})
        x = y
    _, t_step, t_c, flops = timed(jax.vmap(lambda dd: mjx.step(mx, dd)), d, reps)
    for r in rows:
        r["share_of_step"] = round(r["ms"] / (1e3 * t_step), 3)
    slots = int(x._impl.contact.dist.shape[-1])
    active = np.asarray(x._impl.contact.dist < 0).sum(axis=-1) if slots else np.zeros(1)
    return {"stages": rows, "sum_of_stages_ms": round(sum(r["ms"] for r in rows), 3), "whole_step_ms": round(1e3 * t_step, 3),
            "whole_step_compile_s": round(t_c, 2), "whole_step_xla_flops": flops, "contact_slots": slots,
            "active_contacts_per_row": {"mean": round(float(active.mean()), 2), "max": int(active.max())},
            "constraint_rows": int(x._impl.efc_J.shape[-2])}


def geom_role(m, g: int, object_bodies) -> str:
    """"floor", "table", "object" or "robot": what geom ``g`` of the native model belongs to."""
    body = m.body(m.geom_bodyid[g]).name
    if body in object_bodies:
        return "object"
    if m.geom_bodyid[g] == 0:
        return "floor" if m.geom_type[g] == 0 else "table"
    return "robot"


def collision_groups(m_native, mx, d, object_bodies, reps: int = 20) -> dict:
    """The collision stage split by pair kind: MJX runs one collision function per (geom types,
    meshes, condim) group; the groups are pooled by (role pair, geom-type pair), e.g. ("object",
    "object", "MESH-MESH"), and each pool is jitted alone under ``vmap`` on the state ``d`` after
    kinematics. Per pool: geom pairs, MJX groups, the largest meshes' vertex / face / edge counts,
    ms per call (the pools together roughly make the collision stage: the driver's own gather and
    concatenation is not in them)."""
    import jax
    import mujoco
    from mujoco.mjx._src import collision_driver as cd
    from mujoco.mjx._src import smooth

    pools = defaultdict(list)
    for key, geoms in cd._geom_groups(mx).items():
        g1, g2 = geoms[0][0], geoms[0][1]
        roles = tuple(sorted((geom_role(m_native, g1, object_bodies), geom_role(m_native, g2, object_bodies))))
        types = "-".join(mujoco.mjtGeom(int(t)).name.replace("mjGEOM_", "") for t in key.types)
        pools[(roles[0], roles[1], types)].append((key, np.array([g[:2] for g in geoms])))
    x = jax.jit(jax.vmap(lambda dd: smooth.kinematics(mx, dd)))(d)
    out = []
    for (r1, r2, types), groups in sorted(pools.items()):
        def run(dd, groups=groups):
            return [cd._COLLISION_FUNC[k.types](mx, dd, k, g)[0] for k, g in groups]

        _, t, t_c, flops = timed(jax.vmap(run), x, reps)
        sizes = []
        for k, _ in groups:
            for t_, i in zip(k.types, k.data_ids):
                if int(t_) == int(mujoco.mjtGeom.mjGEOM_MESH):
                    c = mx._impl.mesh_convex[i]
                    sizes.append((int(c.vert.shape[0]), int(c.face.shape[0]), int(c.edge.shape[0])))
        out.append({"roles": f"{r1}-{r2}", "types": types, "geom_pairs": int(sum(len(g) for _, g in groups)),
                    "mjx_groups": len(groups), "ms": round(1e3 * t, 3), "compile_s": round(t_c, 2), "xla_flops": flops,
                    "largest_mesh_vert_face_edge": list(max(sizes, key=lambda s: s[2])) if sizes else None})
    return {"pools": out, "sum_ms": round(sum(p["ms"] for p in out), 3)}

#!/usr/bin/env python
"""MJX's contacts against native MuJoCo's at identical states (issues 13 and 17): where the two
backends' grasp trials part, is it the contact geometry?

World and trials: ``study_mjx_settings.trial_setup`` (the grasp-trial world of the sugar-box
proxy, or ``--object`` / ``--ycb-root``'s, 128 table-free perturbed trials of 16 grasps). Native MuJoCo runs every trial; at two of
its states (the "closed" mark: fingers squeezing, object on the table; and halfway from there to
the end of the lift) each state's contacts are computed by ``mj_forward`` and by ``mjx.forward``
(traced with the grasp trials' edge-contact rules, ``common.mjx_settings.GRASP_TRIALS``, or the
rule ``SR_MJX_MJX_SAT`` forces), so no dynamics enter. Per geom pair and state: the penetrating
contacts each backend reports, their centroid, their spread (largest extent of the points, any
axis), whether MJX reports one point more than once (``repeats``), and the angle between the two
backends' normals of their deepest contact (``normal_gap_deg``).

    python benchmarks/study_mjx_contacts.py                               # the trials' rules
    SR_MJX_MJX_SAT=matmul SR_MJX_MJX_MANIFOLD=upstream python benchmarks/study_mjx_contacts.py
    python benchmarks/study_mjx_contacts.py --object 008_pudding_box --ycb-root ../shared/ycb

Writes ``benchmarks/results/mjx_contacts_<edge stage>_<manifold points>[_<source>_<object>].json``
(the suffix for any world but the sugar-box proxy's).
"""
from __future__ import annotations

import argparse
import time
from collections import defaultdict
from pathlib import Path

import mujoco
import numpy as np
from study_mjx_settings import trial_setup  # this directory is on sys.path when run as a script

from sr_mjx.common.files import atomic_write_json
from sr_mjx.common.mjx import amendments, mjx
from sr_mjx.common.mjx_sat_matmul import rules_for_trace
from sr_mjx.common.mjx_settings import GRASP_TRIALS
from sr_mjx.world.sim import full_physics_states, native_rollout_states, split_state

RESULTS = Path(__file__).resolve().parent / "results"


def _add_contact(out: dict, m, g1: int, g2: int, dist: float, pos, normal) -> None:
    """File one penetrating contact under its geom-name pair (sorted), its normal (from ``g1`` to
    ``g2``) turned to point from the pair's first name's geom to the second's."""
    names = (m.geom(g1).name, m.geom(g2).name)
    out[tuple(sorted(names))].append((dist, pos, (1.0 if names[0] <= names[1] else -1.0) * normal))


def native_contacts(m, d) -> dict:
    """geom-name pair -> [(dist m, position (3,), normal (3,))] of the penetrating contacts of
    ``d`` (``_add_contact``)."""
    out = defaultdict(list)
    for c in d.contact[: d.ncon]:
        if c.dist < 0:
            _add_contact(out, m, c.geom1, c.geom2, float(c.dist), c.pos.copy(), c.frame[:3].copy())
    return out


def mjx_contacts(m, dist, geom, pos, normal) -> dict:
    """``native_contacts`` of MJX's contact arrays (``normal``: each contact frame's first row)."""
    out = defaultdict(list)
    for j in np.flatnonzero(dist < 0):
        _add_contact(out, m, int(geom[j, 0]), int(geom[j, 1]), float(dist[j]), pos[j], normal[j])
    return out


def compare(a: list, b: list) -> dict:
    """One pair at one state: native's contacts ``a`` against MJX's ``b``."""
    pa, pb = (np.array([c[1] for c in x]) for x in (a, b))
    row = {"native": len(a), "mjx": len(b), "mjx_distinct": int(len(np.unique(pb, axis=0))) if len(b) else 0}
    if len(a) and len(b):
        row["centroid_gap_mm"] = 1e3 * float(np.linalg.norm(pa.mean(0) - pb.mean(0)))
        row["spread_native_mm"], row["spread_mjx_mm"] = (1e3 * float(np.ptp(p, axis=0).max()) for p in (pa, pb))
        row["deepest_gap_um"] = 1e6 * abs(min(c[0] for c in a) - min(c[0] for c in b))
        na, nb = (min(x, key=lambda c: c[0])[2] for x in (a, b))
        row["normal_gap_deg"] = float(np.degrees(np.arccos(np.clip(na @ nb / (np.linalg.norm(na) * np.linalg.norm(nb)), -1.0, 1.0))))
    return row


def summarise(rows: list[dict]) -> dict:
    both = [r for r in rows if "centroid_gap_mm" in r]
    gaps = np.array([r["centroid_gap_mm"] for r in both])
    normals = np.array([r["normal_gap_deg"] for r in both])
    return {"pairs": len(rows), "in_contact_on_both": len(both),
            "mean_contacts": {"native": round(float(np.mean([r["native"] for r in rows])), 2), "mjx": round(float(np.mean([r["mjx"] for r in rows])), 2)},
            "mjx_one_point_where_native_spreads_5mm": sum(1 for r in both if r["mjx_distinct"] == 1 and r["spread_native_mm"] > 5.0),
            "mjx_repeats_a_point": sum(1 for r in rows if r["mjx_distinct"] < r["mjx"]),
            "centroid_gap_mm": {"median": round(float(np.median(gaps)), 3), "p90": round(float(np.percentile(gaps, 90)), 3),
                                "max": round(float(gaps.max()), 3)} if len(gaps) else None,
            "deepest_point_gap_um_max": round(max(r["deepest_gap_um"] for r in both), 3) if both else None,
            "normal_gap_deg": {"median": round(float(np.median(normals)), 3), "p90": round(float(np.percentile(normals, 90)), 3),
                               "max": round(float(normals.max()), 3), "share_within_0.5": round(float((normals < 0.5).mean()), 3)}
            if len(normals) else None}


def main() -> None:
    import jax
    import jax.numpy as jnp

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--object", default="004_sugar_box")
    ap.add_argument("--ycb-root", default=None, help="the real scan's world (default: the proxy's)")
    args = ap.parse_args()
    source = "ycb" if args.ycb_root else "proxy"
    code = amendments(GRASP_TRIALS.edge_rules)
    tw, batch, info = trial_setup(128, args.object, source, args.ycb_root)
    info["source"] = source
    m = tw.model
    states = native_rollout_states(m, full_physics_states(m, batch.qpos0), batch.ctrl, 2)
    mx = mjx.put_model(m)

    def contacts(q, v, u):
        c = mjx.forward(mx, mjx.make_data(mx).replace(qpos=q, qvel=v, ctrl=u))._impl.contact
        return c.dist, c.geom, c.pos, c.frame[:, 0]

    with rules_for_trace(GRASP_TRIALS.edge_rules):
        forward = jax.jit(jax.vmap(contacts)).lower(*(jnp.zeros((len(states), n), jnp.float32) for n in (m.nq, m.nv, m.nu))).compile()
    closed, end = batch.marks["closed"], batch.marks["end"]
    out = {"study": "mjx_contacts", "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "world": info, "mjx_code": code,
           "states": {"closed": closed, "mid_lift": (closed + end) // 2}, "pair_kinds": {}}
    d = mujoco.MjData(m)
    for label, k in out["states"].items():
        q, v = split_state(m, states[:, k])
        u = batch.ctrl[:, k]
        dist, geom, pos, normal = (np.asarray(x, np.float64) for x in forward(*(jnp.asarray(x, jnp.float32) for x in (q, v, u))))
        per_kind = defaultdict(list)
        for i in range(len(q)):
            d.qpos[:], d.qvel[:], d.ctrl[:] = q[i], v[i], u[i]
            mujoco.mj_forward(m, d)
            nat, mj = native_contacts(m, d), mjx_contacts(m, dist[i], geom[i], pos[i], normal[i])
            for pair in set(nat) | set(mj):
                per_kind["|".join(pair)].append(compare(nat.get(pair, []), mj.get(pair, [])))
        out["pair_kinds"][label] = {kind: summarise(rows) for kind, rows in sorted(per_kind.items())}
        for kind, s in out["pair_kinds"][label].items():
            print(label, kind, s, flush=True)
    world = "" if (source, args.object) == ("proxy", "004_sugar_box") else f"_{source}_{args.object}"
    name = f"mjx_contacts_{code['sat_edge_stage']}_{code['manifold_points']}{world}.json"
    atomic_write_json(RESULTS / name, out)
    print("wrote", RESULTS / name)


if __name__ == "__main__":
    main()

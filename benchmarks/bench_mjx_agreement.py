#!/usr/bin/env python
"""MJX vs native MuJoCo on the same grasp trials: per object, the share of trials whose outcome
(success, slipped, missed, unstable) agrees, on the geometry the scores use (the collision parts)
and the physics of ``grasps.trial_world.TrialPhysics``.

For each object: ``--grasps`` grasps (Fetch gripper) are sampled, and up to ``--trials``
table-free perturbed trials spread over its stable poses are run on both backends. Objects with
more than ``--max-parts`` convex parts are recorded as not run with the reason (MJX's convex
collision cost grows with the part pairs: on this 2-core CPU 64 trials of the 48-part mug did not
finish in 13 minutes). Results are written after every object; a rerun resumes. MJX runs with
sr_mjx's convex-collision fix (``common.mjx_convex_fix``) unless ``SR_MJX_MJX_CONVEX=upstream``;
the file records which (``mjx_convex``), and with MJX's hull faces kept whole
(``common.mjx_hull_faces``, ``mjx_hull_face_vertex_cap`` 64) unless ``SR_MJX_MJX_FACES=upstream``
(20), and with the separating-axis test's edge stage as matrix products (``common.mjx_sat_matmul``,
``mjx_sat_edge_stage``) unless ``SR_MJX_MJX_SAT=upstream``, and with force-clamped actuators undamped by
the implicit integrator as natively (``common.mjx_clamped_actuators``, ``mjx_clamped_actuators``)
unless ``SR_MJX_MJX_IMPLICIT=upstream``, and with each point of a convex contact manifold reported
once (``common.mjx_manifold_points``, ``mjx_manifold_points``) unless ``SR_MJX_MJX_MANIFOLD=upstream``. MJX steps in float32, or float64 with ``JAX_ENABLE_X64=1``
(``world.sim.mjx_float``, recorded as ``mjx_float``). Beside each object's agreement: native against native
on the same trials with the object's start moved 10 nm and 100 nm (``native_vs_native_shifted_10nm``,
``..._100nm``: about float32's resolution at 1 m), the agreement the outcomes' own sensitivity
leaves to any second backend (``--floor-only`` adds what is missing
to objects already measured).

    python benchmarks/bench_mjx_agreement.py [--ycb-root ../shared/ycb] [--trials 48] [--grasps 24] [--seed 0] [--out FILE]
    python benchmarks/bench_mjx_agreement.py --pool FILE [FILE ...] [--out POOLED.json]

``--pool`` sums the trials and agreeing trials per object over result files of independent
samples (other seeds) and writes each object's pooled agreement with its Wilson 95 % interval.
"""
from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from sr_mjx.assets.catalogue import object_ids
from sr_mjx.assets.gripper import FETCH_GRIPPER
from sr_mjx.assets.objects import load_object
from sr_mjx.common.files import atomic_write_json, read_json
from sr_mjx.common.mjx import amendments  # importing it installs sr_mjx's MJX fixes unless the environment says otherwise
from sr_mjx.common.mjx_hull_faces import UPSTREAM_CAP
from sr_mjx.common.mjx_settings import GRASP_TRIALS
from sr_mjx.grasps.graspability import wilson_interval
from sr_mjx.grasps.sampling import generate_grasp_set
from sr_mjx.grasps.trial_world import TrialPhysics, trial_world
from sr_mjx.grasps.trials import OUTCOMES, PROTOCOL, TrialBatch, make_trials, run_trials, subset
from sr_mjx.world.sim import mjx_float

RESULTS = Path(__file__).resolve().parent / "results"


FLOOR_SHIFTS_M = (1e-8, 1e-7)  # the native sensitivity floor's object shifts: 10 nm (below float32's resolution at 1 m, ~0.1 um) and 100 nm (about it)


# files from before an amendment or option have no key for it: they ran MJX's own code, float32 and GRASP_TRIALS' 10 / 10 caps
BEFORE = {"grasps_requested": 24, "seed": 0, "mjx_convex": "upstream", "mjx_hull_face_vertex_cap": UPSTREAM_CAP, "mjx_sat_edge_stage": "upstream",
          "mjx_clamped_actuators": "upstream", "mjx_manifold_points": "upstream", "mjx_float": "float32", "mjx_solver_caps": [10, 10]}


def floor_key(shift: float) -> str:
    return f"native_vs_native_shifted_{round(shift * 1e9)}nm"


def pose_batches(model, n_grasps: int, n_trials: int, seed: int = 0) -> list:
    """(trial world, table-free perturbed trials) per stable pose: ``n_grasps`` Fetch grasps, up to
    ``n_trials`` trials spread over the poses, two perturbations per grasp."""
    gs = generate_grasp_set(model, FETCH_GRIPPER, count=n_grasps, seed=seed)
    per_pose = max(1, n_trials // len(model.stable_poses))
    out = []
    for k in range(len(model.stable_poses)):
        tw = trial_world(FETCH_GRIPPER, model, k, "parts")
        batch = make_trials(tw, gs.poses, 0.005, np.radians(3.0), 2, seed=seed + k)
        free = np.flatnonzero(~batch.table_hit)[:per_pose]
        if len(free):
            out.append((tw, subset(batch, free)))
    return out


def shifted(tw, batch: TrialBatch, shift: float, seed: int) -> TrialBatch:
    """``batch`` with every trial's object start moved ``shift`` m in a random direction."""
    d = np.random.default_rng(seed).normal(size=(len(batch.qpos0), 3))
    q = batch.qpos0.copy()
    q[:, tw.object_qadr : tw.object_qadr + 3] += shift * d / np.linalg.norm(d, axis=1, keepdims=True)
    return TrialBatch(q, batch.ctrl, batch.marks, batch.grasp_world, batch.table_hit)


def native_floor(batches: list, seed: int = 0, ref: np.ndarray | None = None, shifts=FLOOR_SHIFTS_M) -> dict:
    """Native against native on the same trials with the object shifted by each of ``shifts`` (m):
    the agreement the outcomes' own sensitivity allows any second backend (at 100 nm, about
    float32's resolution at 1 m: what a float32 backend's rounding alone may move). ``ref``:
    native's outcomes on the unshifted ``batches`` when already run."""
    if ref is None:
        ref = np.concatenate([run_trials(tw, b, "native") for tw, b in batches])
    out = {}
    for shift in shifts:
        moved = np.concatenate([run_trials(tw, shifted(tw, b, shift, seed + i), "native") for i, (tw, b) in enumerate(batches)])
        out[floor_key(shift)] = round(float((ref == moved).mean()), 3)
    return out


def object_agreement(model, n_grasps: int, n_trials: int, seed: int = 0, mjx_settings=GRASP_TRIALS) -> dict:
    batches = pose_batches(model, n_grasps, n_trials, seed)
    if not batches:
        return {"trials": 0, "note": "no table-free trial in any stable pose"}
    rows = {"native": [], "mjx": []}
    seconds = {"native": 0.0, "mjx": 0.0}
    for tw, batch in batches:
        for backend in ("native", "mjx"):
            t0 = time.perf_counter()
            rows[backend].append(run_trials(tw, batch, backend, mjx_settings=mjx_settings))
            seconds[backend] += time.perf_counter() - t0
    nat, mjx = np.concatenate(rows["native"]), np.concatenate(rows["mjx"])
    confusion = {f"{OUTCOMES[a]}->{OUTCOMES[b]}": int(((nat == a) & (mjx == b)).sum())
                 for a in range(len(OUTCOMES)) for b in range(len(OUTCOMES)) if a != b and ((nat == a) & (mjx == b)).any()}
    return {"trials": int(len(nat)), "agreement": round(float((nat == mjx).mean()), 3),
            "success_agreement": round(float(((nat == 0) == (mjx == 0)).mean()), 3),
            "success_native": round(float((nat == 0).mean()), 3), "success_mjx": round(float((mjx == 0).mean()), 3),
            "disagreements": confusion, "seconds_native": round(seconds["native"], 2), "seconds_mjx_incl_compile": round(seconds["mjx"], 1),
            **native_floor(batches, seed, ref=nat)}


def pool(paths: list[str]) -> dict:
    """Per object, the trials and agreeing trials summed over the result files ``paths`` (samples
    with other seeds, so other grasps and perturbations), the pooled agreement and its Wilson 95 %
    interval; the files must be of one source, protocol and MJX code."""
    files = [read_json(Path(p)) for p in paths]
    keys = ("source", "protocol", "physics") + tuple(sorted({k for f in files for k in f if k.startswith("mjx_")}))
    setup = lambda f, k: f.get(k, BEFORE.get(k))  # noqa: E731
    for p, f in zip(paths[1:], files[1:]):
        differ = [k for k in keys if setup(f, k) != setup(files[0], k)]
        if differ:
            raise SystemExit(f"{p} differs from {paths[0]} in {differ}: not samples of one setup")
    objects = {}
    for p, f in zip(paths, files):
        for oid, row in f["objects"].items():
            if not row.get("trials"):
                continue
            o = objects.setdefault(oid, {"parts": row["parts"], "trials": 0, "agreeing": 0, "success_agreeing": 0, "files": []})
            swaps = row["disagreements"]  # "native->mjx" outcome counts: the counts behind the rounded shares
            o["trials"] += row["trials"]
            o["agreeing"] += row["trials"] - sum(swaps.values())
            o["success_agreeing"] += row["trials"] - sum(c for k, c in swaps.items() if "success" in k.split("->"))
            o["files"].append(Path(p).name)
    for o in objects.values():
        lo, hi = wilson_interval(o["agreeing"], o["trials"])
        o |= {"agreement": round(o["agreeing"] / o["trials"], 3), "wilson95": [round(float(lo), 3), round(float(hi), 3)],
              "success_agreement": round(o["success_agreeing"] / o["trials"], 3)}
    n, k = sum(o["trials"] for o in objects.values()), sum(o["agreeing"] for o in objects.values())
    return {**{k: setup(files[0], k) for k in keys}, "pooled_files": [Path(p).name for p in paths], "objects": objects,
            "overall_agreement": round(k / max(1, n), 3), "trials": n,
            "objects_at_95": sum(o["agreement"] >= 0.95 for o in objects.values()),
            "objects_below_95_by_interval": sorted(oid for oid, o in objects.items() if o["wilson95"][1] < 0.95)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ycb-root", default=None)
    ap.add_argument("--grasps", type=int, default=24)
    ap.add_argument("--trials", type=int, default=48)
    ap.add_argument("--max-parts", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0, help="the grasps' and perturbations' seed (another seed: an independent sample)")
    ap.add_argument("--objects", nargs="*", default=object_ids())
    ap.add_argument("--out", default=None)
    ap.add_argument("--floor-only", action="store_true", help="only add the native sensitivity floor to objects already measured")
    ap.add_argument("--pool", nargs="+", default=None, metavar="FILE", help="pool result files of independent samples (see above)")
    ap.add_argument("--mjx-caps", nargs=2, type=int, default=None, metavar=("ITERATIONS", "LS_ITERATIONS"),
                    help="MJX's solver caps instead of GRASP_TRIALS' (recorded as mjx_solver_caps): is the gap the caps?")
    args = ap.parse_args()
    settings = replace(GRASP_TRIALS, iterations=args.mjx_caps[0], ls_iterations=args.mjx_caps[1]) if args.mjx_caps else GRASP_TRIALS
    if args.pool:
        pooled = pool(args.pool)
        for oid, o in pooled["objects"].items():
            print(f"{oid:24s} {o['agreeing']:4d} / {o['trials']:4d}  {100 * o['agreement']:5.1f} %  Wilson 95 % {o['wilson95']}")
        print("overall", pooled["overall_agreement"], "of", pooled["trials"])
        if args.out:
            atomic_write_json(Path(args.out), pooled)
        return
    source = "ycb" if args.ycb_root else "proxy"
    out_path = Path(args.out or RESULTS / f"mjx_agreement_{source}.json")
    out = read_json(out_path) if out_path.is_file() else {}
    code = amendments(settings.edge_rules)
    header = {"source": source, "protocol": PROTOCOL, "physics": repr(TrialPhysics()), "trials_requested": args.trials,
              "grasps_requested": args.grasps, "seed": args.seed,
              "mjx_convex": "fixed" if code["convex_edge_fix"] else "upstream", "mjx_hull_face_vertex_cap": code["hull_face_vertex_cap"],
              "mjx_sat_edge_stage": code["sat_edge_stage"], "mjx_clamped_actuators": code["clamped_actuators"],
              "mjx_manifold_points": code["manifold_points"], "mjx_float": np.dtype(mjx_float()).name,
              "mjx_solver_caps": [settings.iterations, settings.ls_iterations]}
    if any(out.get(k, BEFORE.get(k)) != v for k, v in header.items() if k != "source"):
        out = {**header, "objects": {}}
    for oid in args.objects:
        if args.floor_only:
            row = out["objects"].get(oid)
            missing = [x for x in FLOOR_SHIFTS_M if floor_key(x) not in (row or {})]
            if row and row.get("trials") and missing:
                batches = pose_batches(load_object(oid, source, args.ycb_root), args.grasps, args.trials, args.seed)
                row.update(native_floor(batches, args.seed, shifts=missing))
                print(oid, row, flush=True)
                atomic_write_json(out_path, out)
            continue
        if oid in out["objects"]:
            continue
        model = load_object(oid, source, args.ycb_root)
        n_parts = len(model.collision_parts)
        if n_parts > args.max_parts:
            row = {"parts": n_parts, "trials": 0, "note": f"not run: {n_parts} convex parts exceed --max-parts {args.max_parts} (MJX CPU cost)"}
        else:
            row = {"parts": n_parts} | object_agreement(model, args.grasps, args.trials, args.seed, settings)
        out["objects"][oid] = row | {"date": time.strftime("%Y-%m-%d")}
        print(oid, row, flush=True)
        run = [r for r in out["objects"].values() if r.get("trials")]
        out["overall_agreement"] = round(sum(r["agreement"] * r["trials"] for r in run) / max(1, sum(r["trials"] for r in run)), 3)
        atomic_write_json(out_path, out)


if __name__ == "__main__":
    main()

#!/usr/bin/env python
"""Where MJX's step spends its time on this CPU in the settle and execution worlds (issue 17's
profile; the grasp-trial world's per-setting profile is ``study_mjx_settings.py``'s).

Each workload's batch is brought to a state with contacts by native MuJoCo on the same model (the
profile needs a representative state, not MJX's trajectory to it), put on MJX, and profiled with
``mjx_stage_profile``: every stage of ``mjx.step`` jitted alone under ``vmap`` and timed, and the
collision stage split by pair kind (object-object mesh pairs, object-table, robot-object, ...).

- ``trials``: the grasp-trial world of ``study_mjx_settings.py`` (Fetch gripper, sugar-box
  proxy's collision parts, table; ``common.mjx_settings.GRASP_TRIALS``), ``--batch`` of its
  real trials at their "closed" mark (fingers squeezing the object).
- ``settle``: ``SettleWorld``'s MJX variant (each object's convex parts, MuJoCo's solver defaults
  as the MJX settle keeps them) of five proxies, ``--objects single`` (cracker box, sugar box,
  soup can, tuna can, gelatin box) or ``cylinders`` (soup can, mustard bottle, tuna can, bleach
  cleanser, marker); ``--batch`` stressed candidates of ``bench_mjx_settle_agreement.py``'s
  sampler, ``--settle-steps`` native steps into the settle (objects on the table, pushing).
- ``execution``: the default set's first scene's first pick on its MJX twin
  (``ExecutionWorld.mjx_twin``: the arm's capsules, the hand's boxes, each object's parts;
  ``common.mjx_settings.EXECUTION``), ``--batch`` copies, at the end of its "close" stage (fingers
  closed on the object).

    python benchmarks/study_mjx_profile.py --workload trials
    python benchmarks/study_mjx_profile.py --workload settle --objects single
    python benchmarks/study_mjx_profile.py --workload settle --objects cylinders
    python benchmarks/study_mjx_profile.py --workload execution --batch 8

Writes ``benchmarks/results/mjx_profile_<workload>[_<objects>][_gather].json`` (``_gather`` with
``SR_MJX_MJX_SAT=upstream``: MJX's own gather code for the separating-axis test's edge stage
instead of ``common.mjx_sat_matmul``).
"""
from __future__ import annotations

import argparse
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
from mjx_stage_profile import collision_groups, step_stages  # this directory is on sys.path when run as a script

from sr_mjx.common.files import atomic_write_json

RESULTS = Path(__file__).resolve().parent / "results"
OBJECT_SETS = {
    "single": ("003_cracker_box", "004_sugar_box", "005_tomato_soup_can", "007_tuna_fish_can", "009_gelatin_box"),
    "cylinders": ("005_tomato_soup_can", "006_mustard_bottle", "007_tuna_fish_can", "021_bleach_cleanser", "040_large_marker"),
}


def advanced_native(model, qpos, qvel, ctrl_rows, steps: int):
    """(qpos, qvel) of each batch row after ``steps`` native steps under ``ctrl_rows`` (B, T, nu)."""
    from sr_mjx.world.sim import full_physics_states, native_rollout_states, split_state

    state = full_physics_states(model, qpos, qvel)
    states = native_rollout_states(model, state, ctrl_rows[:, :steps])
    q, v = split_state(model, states[:, -1])
    return q.copy(), v.copy()


def on_mjx(world, q, v, u, settings):
    """(native model, mjx.Model, batched mjx.Data) of a composed world's batch of states."""
    from sr_mjx.world.sim import mjx_batch

    mx, d = mjx_batch(world, q, v, u, settings)
    return world.model, mx, d


def trials_setup(batch: int):
    """The grasp-trial world of ``study_mjx_settings.py`` (Fetch gripper, sugar-box proxy's
    collision parts, table; ``common.mjx_settings.GRASP_TRIALS``) at the trials' "closed" mark."""
    from study_mjx_settings import trial_setup

    from sr_mjx.common.mjx import mjx
    from sr_mjx.common.mjx_settings import GRASP_TRIALS
    from sr_mjx.world.sim import batched_mjx_data

    tw, b, tinfo = trial_setup(batch)
    m = tw.model
    steps = int(b.marks["closed"]) + 1
    q, v = advanced_native(m, b.qpos0, np.zeros((len(b.qpos0), m.nv)), b.ctrl, steps)
    mx = mjx.put_model(GRASP_TRIALS.apply(m))
    d = batched_mjx_data(m, q, v, b.ctrl[:, steps])
    body = m.body(m.geom_bodyid[tw.object_geoms[0]]).name
    info = {"world": "the grasp-trial world (Fetch gripper, the object's collision parts, table)", **tinfo,
            "state": f"step {steps} of the trial timeline (after the 'closed' mark), native", "solver": f"common.mjx_settings.GRASP_TRIALS ({GRASP_TRIALS})"}
    return m, mx, d, [body], info


def settle_setup(objects: str, batch: int, steps: int, seed: int = 3):
    from bench_scenes import stressed_candidates

    from sr_mjx.assets.objects import load_object
    from sr_mjx.scenes.job import load_or_compute_reach
    from sr_mjx.scenes.sampler import SamplerConfig
    from sr_mjx.scenes.settle import SettleWorld
    from sr_mjx.world.table import TableSpec

    models = [load_object(o, "proxy") for o in OBJECT_SETS[objects]]
    table = TableSpec()
    with tempfile.TemporaryDirectory() as tmp:
        rmap = load_or_compute_reach(Path(tmp), "fetch", table, 0.01)
    c, rows = stressed_candidates(models, rmap, SamplerConfig(), batch, -0.015, seed)
    sw = SettleWorld(models, table, "mjx", "parts")
    m = sw.world.model
    qpos = np.array([sw.candidate_qpos(c.objects[r], c.poses[r], c.yaws[r], c.xy[r])[0] for r in rows])
    q, v = advanced_native(m, qpos, np.zeros((len(qpos), m.nv)), np.zeros((len(qpos), steps, m.nu)), steps)
    info = {"world": "SettleWorld, variant mjx, each object's convex parts", "objects": list(OBJECT_SETS[objects]),
            "candidates": int(len(rows)), "state": f"after {steps} native steps of the settle ({steps * m.opt.timestep:.3f} s)",
            "solver": "the model's (Newton 100 / 50), as the MJX settle keeps it"}
    return (*on_mjx(sw.world, q, v, np.zeros((len(q), m.nu)), None), list(sw.world.object_bodies), info)


def execution_setup(batch: int):
    from bench_mjx_execution import DEFAULT_SCENES, plan_scene_picks

    from sr_mjx.common.mjx_settings import EXECUTION
    from sr_mjx.scenes.files import load_scenes

    scenes, _ = load_scenes(DEFAULT_SCENES)
    _, runs, _ = plan_scene_picks(scenes[0], max_picks=1)
    run = runs[0]
    twin = run.world.mjx_twin()
    m = twin.model
    steps = int(run.marks["close"])
    q, v = advanced_native(m, run.qpos0[None], np.zeros((1, m.nv)), run.ctrl[None], steps)
    info = {"world": "the scene's MJX twin (arm capsules, hand boxes, each object's convex parts)", "scene_file": str(DEFAULT_SCENES),
            "target": run.target, "copies": batch, "state": f"end of the close stage (step {steps} of {len(run.ctrl)}), native on the twin",
            "solver": f"common.mjx_settings.EXECUTION ({EXECUTION})"}
    rep = lambda a: np.repeat(a, batch, axis=0)  # noqa: E731
    return (*on_mjx(twin, rep(q), rep(v), rep(run.ctrl[steps][None]), EXECUTION), list(twin.object_bodies), info)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--workload", choices=("trials", "settle", "execution"), required=True)
    ap.add_argument("--objects", choices=tuple(OBJECT_SETS), default="single", help="settle only")
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--settle-steps", type=int, default=50, help="native steps into the settle before the profiled state")
    ap.add_argument("--reps", type=int, default=10)
    args = ap.parse_args()
    import jax

    from sr_mjx.common.mjx import amendments  # installs sr_mjx's MJX fixes, so what it reports is what runs

    t0 = time.perf_counter()
    if args.workload == "trials":
        m, mx, d, bodies, info = trials_setup(args.batch)
    elif args.workload == "settle":
        m, mx, d, bodies, info = settle_setup(args.objects, args.batch, args.settle_steps)
    else:
        m, mx, d, bodies, info = execution_setup(args.batch)
    out = {"study": "study_mjx_profile", "date": time.strftime("%Y-%m-%d"), "workload": args.workload, **info,
           "batch": int(d.qpos.shape[0]), "jax": jax.__version__, "jax_devices": len(jax.devices()), "machine": platform.processor() or platform.machine(),
           "mjx_code": amendments(),  # every stage below is traced outside a workload's rules: MJX's decisions
           "setup_s": round(time.perf_counter() - t0, 1)}
    name = f"mjx_profile_{args.workload}{'_' + args.objects if args.workload == 'settle' else ''}{'_gather' if out['mjx_code']['sat_edge_stage'] == 'upstream' else ''}"
    t0 = time.perf_counter()
    out["step"] = step_stages(mx, d, args.reps)
    print("stages", f"{time.perf_counter() - t0:.0f} s", out["step"]["whole_step_ms"], flush=True)
    atomic_write_json(RESULTS / f"{name}.json", out)
    t0 = time.perf_counter()
    out["collision_by_pair_kind"] = collision_groups(m, mx, d, bodies, args.reps)
    print("collision", f"{time.perf_counter() - t0:.0f} s", flush=True)
    atomic_write_json(RESULTS / f"{name}.json", out)
    for r in out["step"]["stages"]:
        print(f"{r['stage']:40s} {r['ms']:9.2f} ms {100 * r['share_of_step']:5.1f} %")
    print("whole step", out["step"]["whole_step_ms"], "ms;", out["step"]["active_contacts_per_row"], "active contacts per row")
    for p in out["collision_by_pair_kind"]["pools"]:
        print(f"{p['roles']:15s} {p['types']:12s} pairs {p['geom_pairs']:4d} groups {p['mjx_groups']:4d} {p['ms']:9.2f} ms  {p['largest_mesh_vert_face_edge']}")


if __name__ == "__main__":
    main()

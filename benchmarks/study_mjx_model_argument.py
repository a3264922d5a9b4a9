#!/usr/bin/env python
"""Study (issue 17): the MJX step with the model as a jit argument against the model closed over
as constants (``world.sim.mjx_control_stepper``, ``MODEL_AS_ARGUMENT``), on the grasp trials.

Closed over, a model's arrays are constants of its compiled step: every model compiles on its own,
and each stable pose of an object has its own trial world, so an object with P poses compiles P
times. As an argument, one compiled step serves every model of the same structure. For each
object, the same table-free perturbed trials (``bench_mjx_agreement.pose_batches``: Fetch gripper,
the collision parts, spread over the stable poses) run through ``grasps.trials.run_trials`` on MJX
in a fresh process per mode, with JAX's persistent compilation cache off: the seconds for each
pose (compile and steps), the warm step time at the batch's padded size, and the outcomes, which
are compared between the modes and with native MuJoCo.

    python benchmarks/study_mjx_model_argument.py [--ycb-root ../shared/ycb] [--objects 004_sugar_box ...] [--trials 16]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from sr_mjx.common.files import atomic_write_json

RESULTS = Path(__file__).resolve().parent / "results"


def one_mode(oid: str, source: str, ycb_root: str | None, n_trials: int, as_argument: bool) -> dict:
    """Run in a child process: the MJX trials of one object with one mode."""
    import jax

    from sr_mjx.assets.objects import load_object
    from sr_mjx.grasps.trials import run_trials
    from sr_mjx.world import sim

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_mjx_agreement import pose_batches

    jax.config.update("jax_enable_compilation_cache", False)  # measure compiles, not cache reads
    sim.MODEL_AS_ARGUMENT = as_argument
    model = load_object(oid, source, ycb_root)
    batches = pose_batches(model, 24, n_trials)
    per_pose, outcomes, native = [], [], []
    for tw, batch in batches:
        t0 = time.perf_counter()
        outcomes.append(run_trials(tw, batch, "mjx"))
        per_pose.append(round(time.perf_counter() - t0, 2))
        native.append(run_trials(tw, batch, "native"))
    tw, batch = batches[-1]
    from sr_mjx.common.mjx import mjx
    from sr_mjx.common.mjx_devices import put_rows
    from sr_mjx.common.mjx_settings import GRASP_TRIALS

    _, step = sim.mjx_control_stepper(tw.model, GRASP_TRIALS)
    n_devices = sim.mjx_stepper_devices()
    B = sim.mjx_padded_batch(len(batch.qpos0), n_devices)  # the size the trials ran at; timed at the model's default state
    dx = put_rows(sim.jax_broadcast(mjx.make_data(tw.model), B), n_devices)
    u = put_rows(jax.numpy.zeros((B, tw.model.nu), jax.numpy.float32), n_devices)
    dx = step(dx, u)
    jax.block_until_ready(dx.qpos)
    t0 = time.perf_counter()
    for _ in range(30):
        dx = step(dx, u)
    jax.block_until_ready(dx.qpos)
    out_m, out_n = np.concatenate(outcomes), np.concatenate(native)
    return {"poses": len(batches), "trials": int(len(out_m)), "trial_steps": int(batch.ctrl.shape[1]), "seconds_per_pose": per_pose,
            "seconds_total": round(sum(per_pose), 1), "warm_step_ms": round((time.perf_counter() - t0) / 30 * 1e3, 2), "batch": B,
            "outcomes": out_m.tolist(), "agreement_with_native": round(float((out_m == out_n).mean()), 3)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ycb-root", default=None)
    ap.add_argument("--objects", nargs="*", default=["004_sugar_box", "003_cracker_box"])
    ap.add_argument("--trials", type=int, default=16)
    ap.add_argument("--out", default=None)
    ap.add_argument("--child", nargs=2, metavar=("OBJECT", "MODE"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    source = "ycb" if args.ycb_root else "proxy"
    if args.child:
        oid, mode = args.child
        print(json.dumps(one_mode(oid, source, args.ycb_root, args.trials, mode == "argument")))
        return
    out_path = Path(args.out or RESULTS / f"mjx_model_argument_{source}.json")
    out = json.loads(out_path.read_text()) if out_path.is_file() else {}
    out.update({"study": "study_mjx_model_argument", "source": source, "trials_requested": args.trials,
                "machine": {"cpus": os.cpu_count()}, "backend": "mjx (CPU, jax 0.7.0)"})
    out.setdefault("objects", {})
    for oid in args.objects:
        row = {}
        for mode in ("closure", "argument"):
            cmd = [sys.executable, __file__, "--child", oid, mode, "--trials", str(args.trials)]
            if args.ycb_root:
                cmd += ["--ycb-root", args.ycb_root]
            t0 = time.perf_counter()
            res = subprocess.run(cmd, capture_output=True, text=True, check=True)
            row[mode] = json.loads(res.stdout.strip().splitlines()[-1]) | {"process_s": round(time.perf_counter() - t0, 1)}
            print(oid, mode, {k: v for k, v in row[mode].items() if k != "outcomes"}, flush=True)
        a, b = np.array(row["closure"]["outcomes"]), np.array(row["argument"]["outcomes"])
        row["modes_agree"] = round(float((a == b).mean()), 3)
        row["date"] = time.strftime("%Y-%m-%d")
        out["objects"][oid] = row
        atomic_write_json(out_path, out)


if __name__ == "__main__":
    main()

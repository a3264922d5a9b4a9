#!/usr/bin/env python
"""Does splitting an MJX batch over the CPU's cores speed it up (issue 17: "sharding the batch over
the CPU's devices, one per core")? One MJX step kept 1.2-1.65 of this CPU's 2 cores busy, where
native MuJoCo's rollout keeps a thread per core; ``common.mjx_devices`` splits a batch's rows over
JAX's local devices with ``shard_map``, and a CPU process started with
``XLA_FLAGS=--xla_force_host_platform_device_count=N`` has N of them.

Each configuration runs in a fresh process: the grasp trials (``bench_gpu.py``'s trial world: the
Fetch gripper and the sugar-box proxy's 32-vertex hull; 64 table-free trials, the whole timeline,
``grasps.trials.run_mjx``) and scene settling (``scenes.settle.SettleWorld`` of 5 proxies, one hull each, 64
candidates, 250 steps, ``world.sim.rollout``). Each is called once to compile and once timed; the
cores used are the process's CPU time over the timed call's wall time. The trials' outcomes are
compared with native MuJoCo's, and the settled states with the one-device run's.
``--execution-steps N`` adds the benchmark's execution stage (``bench_mjx_execution.execution_workload``:
the default set's first pick on its MJX twin, batch 8, its first N steps). The one-device
process also times native MuJoCo (``mujoco.rollout`` on every core) on the same trials and
candidates (the settle candidates in the native settle world of the same objects).

    python benchmarks/study_mjx_devices.py [--devices 1 2] [--tag T]

Writes ``benchmarks/results/mjx_devices.json`` (``mjx_devices_<T>.json`` with a tag).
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

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"

CHILD = r"""
import json, os, resource, sys, time
import numpy as np
sys.path.insert(0, sys.argv[1])
from bench_trials import sugar_box_trials
from sr_mjx.common.mjx_devices import device_count
from sr_mjx.grasps.trials import classify, run_mjx, run_native
from sr_mjx.assets.catalogue import object_ids
from sr_mjx.assets.objects import load_object
from sr_mjx.scenes.settle import SettleWorld
from sr_mjx.world.sim import rollout
from sr_mjx.world.table import TableSpec

def cpu_s():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime

def timed(fn):
    t0, c0 = time.perf_counter(), cpu_s()
    out = fn()
    wall = time.perf_counter() - t0
    return out, wall, (cpu_s() - c0) / wall

out = {"devices": device_count()}
_, _, tw, batch = sugar_box_trials(64)
_, first, _ = timed(lambda: run_mjx(tw, batch))
states, wall, cores = timed(lambda: run_mjx(tw, batch))
steps = batch.ctrl.shape[1]
mjx_outcomes = classify(tw, batch, states)
native_outcomes = classify(tw, batch, run_native(tw, batch))
out["trials"] = {"trials": 64, "steps_per_trial": int(steps), "first_call_s": round(first, 1), "sim_s": round(wall, 2), "cores_used": round(cores, 2),
                 "env_steps_per_s": round(64 * steps / wall), "trials_per_s": round(64 / wall, 2),
                 "agreement_with_native": float(np.mean(mjx_outcomes == native_outcomes)), "outcomes": mjx_outcomes.tolist()}
if sys.argv[2] == "native":  # native MuJoCo's rollout on every core, the same trials (the CPU default's figure)
    _, wall, cores = timed(lambda: run_native(tw, batch, os.cpu_count()))
    out["trials"]["native"] = {"threads": os.cpu_count(), "sim_s": round(wall, 2), "cores_used": round(cores, 2), "env_steps_per_s": round(64 * steps / wall)}
print("trials", out["trials"], file=sys.stderr, flush=True)

models = [load_object(o, "proxy") for o in object_ids()[:5]]
sw = SettleWorld(models, TableSpec(), variant="mjx", mjx_object_geometry="hull")  # the workload recorded (the MJX default until 2026-12-18)
rng = np.random.default_rng(0)
q = np.array([sw.candidate_qpos(np.arange(5), np.zeros(5, int), rng.uniform(0, 6.28, 5),
              np.stack([np.full(5, 0.6), np.linspace(-0.4, 0.4, 5)], axis=1) + rng.uniform(-0.01, 0.01, (5, 2)))[0] for _ in range(64)])
m = sw.world.model
zv, zu = np.zeros((64, m.nv)), np.zeros((64, m.nu))
_, first, _ = timed(lambda: rollout(sw.world, q, zv, zu, 1, backend="mjx"))
(q_end, _), wall, cores = timed(lambda: rollout(sw.world, q, zv, zu, 250, backend="mjx"))
out["settle"] = {"candidates": 64, "steps": 250, "first_call_s": round(first, 1), "sim_s": round(wall, 2), "cores_used": round(cores, 2),
                 "env_steps_per_s": round(64 * 250 / wall), "q_end": q_end.tolist()}
if sys.argv[2] == "native":
    native = SettleWorld(models, TableSpec(), variant="native")
    rollout(native.world, q, zv, zu, 1, backend="native")
    _, wall, cores = timed(lambda: rollout(native.world, q, zv, zu, 250, backend="native"))
    out["settle"]["native"] = {"threads": os.cpu_count(), "sim_s": round(wall, 3), "cores_used": round(cores, 2), "env_steps_per_s": round(64 * 250 / wall),
                               "world": "the native settle world of the same objects"}
print("settle", {k: v for k, v in out["settle"].items() if k != "q_end"}, file=sys.stderr, flush=True)
if int(sys.argv[3]):  # the benchmark's execution stage: the default set's first pick, batch 8, its first steps
    from bench_mjx_execution import execution_workload
    ex = execution_workload([8], int(sys.argv[3]))
    out["execution"] = {"picks": 8, "steps": ex["steps_per_pick"], "target": ex["target"], **ex["mjx"]["8"]}
    print("execution", out["execution"], file=sys.stderr, flush=True)
print(json.dumps(out))
"""


def run_child(devices: int, execution_steps: int = 0) -> dict:
    env = dict(os.environ, SR_MJX_MJX_DEVICES=str(devices))
    if devices > 1:
        env["XLA_FLAGS"] = f"{env.get('XLA_FLAGS', '')} --xla_force_host_platform_device_count={devices}".strip()
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", CHILD, str(ROOT / "benchmarks"), "native" if devices == 1 else "-", str(execution_steps)],
                          cwd=ROOT, env=env, capture_output=True, text=True)
    if proc.returncode:
        return {"devices": devices, "error": proc.stderr[-1500:]}
    row = json.loads(proc.stdout.strip().splitlines()[-1])
    row["process_s"] = round(time.perf_counter() - t0, 1)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--devices", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--tag", default="", help="writes results/mjx_devices_<tag>.json instead")
    ap.add_argument("--execution-steps", type=int, default=0,
                    help="also time this many steps of the benchmark's execution stage on MJX (the default set's first pick, batch 8)")
    args = ap.parse_args()
    if 1 not in args.devices:
        raise SystemExit("--devices must include 1 (the baseline, and the process that times native MuJoCo)")
    rows = []
    for n in args.devices:
        rows.append(run_child(n, args.execution_steps))
        print({k: ({kk: vv for kk, vv in v.items() if kk not in ("outcomes", "q_end")} if isinstance(v, dict) else v) for k, v in rows[-1].items()},
              flush=True)
    base = next((r for r in rows if r.get("devices") == 1 and "error" not in r), None)
    for r in rows:
        if base is not None and r is not base and "error" not in r:
            r["trials"]["same_outcome_as_one_device"] = float(np.mean(np.array(r["trials"]["outcomes"]) == np.array(base["trials"]["outcomes"])))
            r["settle"]["max_abs_qpos_diff_vs_one_device"] = float(np.abs(np.array(r["settle"]["q_end"]) - np.array(base["settle"]["q_end"])).max())
            for w in ("trials", "settle", "execution"):
                if w in r and w in base:
                    r[w]["speedup_vs_one_device"] = round(r[w]["env_steps_per_s"] / base[w]["env_steps_per_s"], 2)
    for r in rows:
        r.get("settle", {}).pop("q_end", None)
    out = {"study": "study_mjx_devices", "date": time.strftime("%Y-%m-%d"), "cpus": os.cpu_count(),
           "note": "each configuration in a fresh process; one compile call, then one timed call; cores_used = process CPU time / wall of the timed call",
           "rows": rows}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / (f"mjx_devices_{args.tag}.json" if args.tag else "mjx_devices.json")).write_text(json.dumps(out, indent=1) + "\n")
    for r in rows:
        print(r.get("devices"), {w: {k: r[w].get(k) for k in ("env_steps_per_s", "cores_used", "speedup_vs_one_device", "agreement_with_native")}
                                 for w in ("trials", "settle", "execution") if w in r})


if __name__ == "__main__":
    main()

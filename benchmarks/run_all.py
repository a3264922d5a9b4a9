#!/usr/bin/env python
"""Every benchmark in one go: a guard for the known JAX trap first, then each benchmark script in
its own process (one after the other, so none shares the cores with another), then one JSON with
the machine's description and versions (``benchmarks/results/run_all.json``) and one table of
the headline figures, so a regression shows at once. Each benchmark runs with its own default
settings and writes its usual result file, so those files stay the canonical figures. With
``--only`` the other benchmarks' rows of the previous ``run_all.json`` are kept, each with the date
it was measured.

The guard: on jax >= 0.7.1 MJX on the CPU is hundreds of times slower (or deadlocks;
``shared/docs/MEASUREMENTS.md``). An unbatched, jitted ``mjx.kinematics`` of a 7-link chain takes
about 0.5 ms on jax 0.7.0 and ~550 ms on later versions; above ``GUARD_MS`` the run stops before
any benchmark, naming the versions.

    python benchmarks/run_all.py [--only scenes,reach] [--skip episodes] [--scenes out/main/scenes_selected.json]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
GUARD_MS = 20.0


CHAIN_XML = """<mujoco><worldbody><body name="l0">{}</body></worldbody></mujoco>"""


def _chain(n: int = 7) -> str:
    inner = ""
    for i in reversed(range(n)):
        inner = (f'<body name="l{i + 1}" pos="0 0 0.1"><joint name="j{i}" type="hinge" axis="{"0 0 1" if i % 2 else "0 1 0"}"/>'
                 f'<geom type="capsule" size="0.02" fromto="0 0 0 0 0 0.1"/>{inner}</body>')
    return CHAIN_XML.format(inner)


def jax_trap_guard() -> dict:
    """Median time (ms) of an unbatched jitted ``mjx.kinematics`` of a 7-link chain."""
    import jax
    import mujoco
    import numpy as np
    from mujoco import mjx

    model = mujoco.MjModel.from_xml_string(_chain())
    mx = mjx.put_model(model)
    dx = mjx.make_data(model)
    fn = jax.jit(mjx.kinematics)
    jax.block_until_ready(fn(mx, dx))  # compile
    times = []
    for i in range(20):
        d = dx.replace(qpos=dx.qpos + 0.01 * i)
        t0 = time.perf_counter()
        jax.block_until_ready(fn(mx, d))
        times.append(time.perf_counter() - t0)
    ms = float(np.median(times) * 1e3)
    return {"median_ms": round(ms, 3), "limit_ms": GUARD_MS, "ok": ms < GUARD_MS}


def machine() -> dict:
    from importlib import metadata

    cpu = ""
    try:
        cpu = next((ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines() if ln.startswith("model name")), "")
    except OSError:
        pass
    mem_gb = None
    try:
        kb = next(int(ln.split()[1]) for ln in Path("/proc/meminfo").read_text().splitlines() if ln.startswith("MemTotal"))
        mem_gb = round(kb / 2**20, 1)
    except (OSError, StopIteration):
        pass
    versions = {}
    for pkg in ("jax", "jaxlib", "mujoco", "mujoco-mjx", "ompl", "numpy", "scipy", "trimesh", "toppra", "sr_mjx"):
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    return {"cpu": cpu, "cpus": os.cpu_count(), "memory_gib": mem_gb, "platform": platform.platform(), "python": platform.python_version(),
            "versions": versions, "gpu": "none (CPU-only run)"}


# name -> (script, extra args, result file, headline rows: (label, path into the JSON, unit))
BENCHMARKS = {
    "world": ("bench_world.py", [], "world_step.json", [
        ("native env-steps/s, 5-object Fetch world", ("native", 0, "mesh_robot_world_env_steps_per_s"), "steps/s")]),
    "reach": ("bench_reach.py", [], "reach.json", [
        ("reach map Fetch 1 cm, JAX warm, steady", ("jax_warm", "steady_s"), "s"),
        ("reach map targets/s", ("jax_warm", "targets_per_s"), "targets/s")]),
    "scenes": ("bench_scenes.py", [], "scenes.json", [
        ("sampling + footprints + reach", ("sampler_jax", "best_candidates_per_s"), "cand/s"),
        ("settle, early exit", ("settle", "early_exit", "candidates_per_s"), "cand/s"),
        ("settle, full 0.5 s", ("settle", "full", "candidates_per_s"), "cand/s"),
        ("settle verdict agreement early/full", ("settle", "verdict_agreement"), "")]),
    "plan": ("bench_plan.py", [], "plan.json", [
        ("standoff query median", ("checker_kinematics_collision", "median_ms"), "ms"),
        ("standoff query p95", ("checker_kinematics_collision", "p95_ms"), "ms")]),
    "trials": ("bench_trials.py", [], "trials.json", [
        ("grasp trials native, 2 threads", ("native", "2", "trials_per_s"), "trials/s"),
        ("grasp trials MJX, batch 256", ("mjx", "256", "trials_per_s"), "trials/s")]),
    "episodes": ("bench_episodes.py", [], "bench_episodes.json", [
        ("benchmark episodes, batched", ("batched", "picks_per_s"), "picks/s"),
        ("benchmark episodes, sequential", ("sequential", "picks_per_s"), "picks/s")]),
}


def _path_get(d, path):
    for k in path:
        if isinstance(d, list) and isinstance(k, int) and k < len(d):
            d = d[k]
        elif isinstance(d, dict) and k in d:
            d = d[k]
        else:
            return None
    return d


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default=None, help="comma-separated names among " + ",".join(BENCHMARKS))
    ap.add_argument("--skip", default="", help="comma-separated names to leave out")
    ap.add_argument("--scenes", default=str(ROOT / "out" / "main" / "scenes_selected.json"), help="scene set for the episode benchmark")
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per benchmark")
    args = ap.parse_args()
    names = args.only.split(",") if args.only else list(BENCHMARKS)
    names = [n for n in names if n not in set(args.skip.split(","))]
    bad = [n for n in names if n not in BENCHMARKS]
    if bad:
        raise SystemExit(f"unknown benchmarks {bad}; known: {list(BENCHMARKS)}")
    report = {"benchmark": "run_all", "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "machine": machine(), "guard": jax_trap_guard(), "runs": {}}
    previous = RESULTS / "run_all.json"
    if args.only and previous.exists():  # a subset re-run keeps the other benchmarks' rows, each with its own date
        try:
            old = json.loads(previous.read_text())
            report["runs"] = {k: {"date": old.get("date"), **v} for k, v in old.get("runs", {}).items() if k not in names and k in BENCHMARKS}
        except (OSError, ValueError):
            pass
    g = report["guard"]
    print(f"jax trap guard: unbatched mjx.kinematics of a 7-link chain {g['median_ms']} ms (limit {GUARD_MS} ms)")
    if not g["ok"]:
        raise SystemExit(f"the JAX trap: {g['median_ms']} ms > {GUARD_MS} ms on jax {report['machine']['versions']['jax']}; "
                         "pin jax/jaxlib 0.7.0 (pyproject.toml) before benchmarking anything")
    for name in names:
        script, extra, result, _rows = BENCHMARKS[name]
        if name == "episodes":
            extra = ["--scenes", args.scenes]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), *extra], cwd=ROOT, capture_output=True, text=True,
                                  timeout=args.timeout)
            rc, tail = proc.returncode, (proc.stderr or "")[-1500:]
        except subprocess.TimeoutExpired:
            rc, tail = "timeout", ""
        wall = round(time.perf_counter() - t0, 1)
        data = None
        if rc == 0:
            try:
                data = json.loads((RESULTS / result).read_text())
            except (OSError, ValueError) as exc:
                rc, tail = "no result file", str(exc)
        report["runs"][name] = {"date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "script": script, "args": extra, "wall_s": wall, "returncode": rc, "result_file": f"benchmarks/results/{result}",
                                "headline": {label: _path_get(data, path) for label, path, _ in BENCHMARKS[name][3]} if data else None,
                                "error_tail": None if rc == 0 else tail}
        print(f"{name}: {'ok' if rc == 0 else rc} in {wall} s", flush=True)
        (RESULTS / "run_all.json").write_text(json.dumps(report, indent=1))  # after each benchmark: a crash keeps what finished
    print()
    print(f"| benchmark | figure | value | unit |  ({report['machine']['cpu']}, {report['machine']['cpus']} cores, jax "
          f"{report['machine']['versions']['jax']}, mujoco {report['machine']['versions']['mujoco']})")
    print("|---|---|---|---|")
    for name, run in report["runs"].items():
        if run["headline"] is None:
            print(f"| {name} | FAILED ({run['returncode']}) | | |")
            continue
        units = {label: unit for label, _path, unit in BENCHMARKS[name][3]}
        for label, value in run["headline"].items():  # a kept row may carry labels of its own day
            print(f"| {name} | {label} | {value} | {units.get(label, '')} |")


if __name__ == "__main__":
    main()

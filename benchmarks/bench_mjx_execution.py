#!/usr/bin/env python
"""The benchmark's whole-robot execution on MJX against native MuJoCo.

    python benchmarks/bench_mjx_execution.py                    # one scene's picks, whole picks
    python benchmarks/bench_mjx_execution.py --until lift       # up to the end of the lift only
    python benchmarks/bench_mjx_execution.py --tiny             # 2 picks, 60 steps: a smoke run

A scene's picks (its near-to-far order; each planned from the scene as it was set, with oracle
poses, the benchmark's planner and the job's grasps, as ``sr-mjx bench run --reset-between-picks``
finds it) run as one batch three ways:

- ``native``: native MuJoCo in the benchmark's own world (mesh robot, decomposed objects);
- ``native_twin``: native MuJoCo on the scene's MJX twin (capsule links, one 32-vertex hull per
  object; ``bench.execution.ExecutionWorld.mjx_twin``): the geometry's share of a difference;
- ``mjx``: ``jit(vmap(mjx.step))`` on the twin (float32, ``common.mjx_settings.EXECUTION``).

Each pick is judged as the benchmark judges it (``records.execution_facts``, ``taxonomy.judge``):
verdict, rise, slip in the hand, hand tracking error at the grasp. Reported: the verdict agreement
of ``native_twin`` and ``mjx`` with ``native``, the largest differences, and the wall time and
env-steps/s of each. Writes ``benchmarks/results/mjx_execution.json`` (``--out``).
``execution_workload`` is the execution stage of ``bench_gpu.py``.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
DEFAULT_SCENES = RESULTS / "reports" / "selected_model_based_oracle" / "scenes.json"


def plan_scene_picks(scene, ycb_root=None, max_picks: int | None = None, seed: int = 5):
    """(execution world, runs, plans) of ``scene``'s near-to-far picks, each planned from the scene
    as set (oracle poses of every object) with the benchmark's planner and the built-in grasps."""
    from sr_mjx.bench.execution import ExecutionWorld, PickRun, pick_controls
    from sr_mjx.bench.pipelines import get_pipeline
    from sr_mjx.bench.planning import PickRequest, plan_request

    grasp_dir = str(HERE.parent / "assets" / "grasps" / scene.source)
    poses = {o.object_id: tuple(o.pose) for o in scene.objects}
    ew = ExecutionWorld.build(scene.robot, scene.table.to_dict(), [(o, scene.source, p) for o, p in poses.items()], ycb_root)
    runs, plans = [], []
    for target in scene.order_near_to_far[:max_picks]:
        plan = plan_request(PickRequest(f"scene{scene.scene_id}", target, scene.robot, scene.table.to_dict(), scene.source, poses,
                                        get_pipeline("model_based_oracle"), grasp_dir, seed, ycb_root))
        if plan.success:
            ctrl, marks = pick_controls(ew.world, plan.stages)
            runs.append(PickRun(ew, ew.initial_qpos(poses), ctrl, marks, target))
            plans.append(plan)
    return ew, runs, plans


def truncated(run, steps: int):
    """``run`` cut after ``steps`` control steps (marks past the cut dropped, "end" at the cut)."""
    from sr_mjx.bench.execution import PickRun

    marks = {k: v for k, v in run.marks.items() if v <= steps and k != "end"}
    marks["end"] = min(steps, len(run.ctrl))
    return PickRun(run.world, run.qpos0, run.ctrl[:steps], marks, run.target)


def native_on_twin(runs):
    """``execute(runs)`` with native MuJoCo on the scene's MJX twin instead of its own world."""
    from sr_mjx.bench import execution as E

    return E._rollout_group(runs, runs[0].world.mjx_twin().model)


def judged(run, trace, truth: dict, robot: str) -> dict:
    """The benchmark's verdict and measured facts of one executed pick (oracle perception)."""
    from sr_mjx.bench.records import execution_facts
    from sr_mjx.bench.taxonomy import PickFacts, judge

    if trace.error:
        return {"reason": f"simulation_error: {trace.error}"}
    out = {}
    if "lift" in run.marks and "dropoff" in run.marks and "open" in run.marks:
        facts, _ = execution_facts(trace, run.world, run.target, truth, robot)
        v = judge(PickFacts(target_recognised=True, planned=True, failed_stage=None, target_error=0.0, obstacle_error=0.0, **facts))
        out.update(reason=v.reason, grasp_success=v.grasp_success, rise_m=round(facts["rise"], 4),
                   slip_after_lift_m=round(facts["slip_after_lift"], 4), touching_fingers=facts["touching_fingers"])
    elif "lift" in run.marks:  # --until lift: the grasp's verdict only
        from sr_mjx.bench.taxonomy import lifted

        z0 = truth[run.target][2]
        rise = float(run.world.object_pose(trace.at["lift"], run.target)[2] - z0)
        d = lambda m: float(np.linalg.norm(run.world.object_pose(trace.at[m], run.target)[:3] - trace.ee_at[m]))  # noqa: E731
        f = PickFacts(target_recognised=True, planned=True, failed_stage=None, target_error=0.0, obstacle_error=0.0, rise=rise,
                      slip_after_lift=abs(d("lift") - d("close")), touching_fingers=trace.touching_fingers)
        out.update(reason="lifted" if lifted(f) else "failed_to_lift", grasp_success=lifted(f), rise_m=round(rise, 4),
                   slip_after_lift_m=round(f.slip_after_lift, 4), touching_fingers=trace.touching_fingers)
    if trace.diagnostics is not None:
        out["grasp_position_error_mm"] = round(1e3 * trace.diagnostics.grasp_position_error_m, 2)
    arm = [run.world.world.model.jnt_qposadr[run.world.world.model.joint(j).id] for j in run.world.world.robot.arm_joints]
    out["final_arm_q"] = np.round(trace.final[arm], 5).tolist() if trace.final is not None else None
    return out


def compare(scene, runs, backends=("native", "native_twin", "mjx")) -> dict:
    """Run ``runs`` on each backend; per pick the judged results, plus agreement and timings."""
    from sr_mjx.bench.execution import execute

    truth = {o.object_id: list(o.pose) for o in scene.objects}
    steps = sum(len(r.ctrl) for r in runs)
    out = {"picks": [{"target": r.target, "steps": len(r.ctrl)} for r in runs], "timing": {}}
    results = {}
    for b in backends:
        t0 = time.perf_counter()
        traces = native_on_twin(runs) if b == "native_twin" else execute(runs, backend=b)
        dt = time.perf_counter() - t0
        out["timing"][b] = {"wall_s": round(dt, 2), "env_steps_per_s": round(steps / dt, 1)}
        results[b] = [judged(r, t, truth, scene.robot) for r, t in zip(runs, traces)]
        print(b, out["timing"][b], [x.get("reason") for x in results[b]], flush=True)
    for i, p in enumerate(out["picks"]):
        p.update({b: results[b][i] for b in backends})
    ref = results["native"]
    for b in backends:
        if b == "native":
            continue
        same = [x.get("reason") == y.get("reason") for x, y in zip(results[b], ref)]
        arm = [np.abs(np.subtract(x["final_arm_q"], y["final_arm_q"])).max() for x, y in zip(results[b], ref)
               if x.get("final_arm_q") is not None and y.get("final_arm_q") is not None]
        rise = [abs(x["rise_m"] - y["rise_m"]) for x, y in zip(results[b], ref) if "rise_m" in x and "rise_m" in y]
        out[f"{b}_vs_native"] = {"same_verdict": int(sum(same)), "of": len(same),
                                 "max_final_arm_difference_rad": round(float(max(arm, default=0.0)), 5),
                                 "max_rise_difference_m": round(float(max(rise, default=0.0)), 4)}
    return out


def execution_workload(batches: list[int], steps: int | None, scene_file=DEFAULT_SCENES) -> dict:
    """``bench_gpu``'s execution stage: the scene's first pick replicated to each batch size,
    ``steps`` steps of it (None: the whole pick) on MJX; env-steps/s of a second call (the first
    compiles, its time reported apart)."""
    from sr_mjx.bench.execution import PickRun, execute
    from sr_mjx.scenes.files import load_scenes

    scenes, _ = load_scenes(scene_file)
    _, runs, _ = plan_scene_picks(scenes[0], max_picks=1)
    run = runs[0] if steps is None else truncated(runs[0], steps)
    n = len(run.ctrl)
    out = {"scene_file": str(scene_file), "target": run.target, "steps_per_pick": n, "mjx": {}}
    for b in batches:
        batch = [PickRun(run.world, run.qpos0, run.ctrl, run.marks, run.target) for _ in range(b)]
        t0 = time.perf_counter()
        execute(batch, backend="mjx")
        t_first = time.perf_counter() - t0
        t0 = time.perf_counter()
        execute(batch, backend="mjx")
        dt = time.perf_counter() - t0
        out["mjx"][str(b)] = {"first_call_s_incl_compile": round(t_first, 2), "sim_s": round(dt, 3),
                              "env_steps_per_s": round(b * n / dt, 1), "picks_per_s": round(b / dt, 3)}
        print("execution mjx", b, out["mjx"][str(b)], flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default=str(DEFAULT_SCENES), help="a scene file (default: the default set's report scenes)")
    ap.add_argument("--scene-index", default="0", help="a scene's index in the file, or several, comma-separated (one result each)")
    ap.add_argument("--picks", type=int, default=None, help="at most this many picks (default: all of the scene)")
    ap.add_argument("--until", choices=("end", "lift"), default="end", help="whole picks, or up to the end of the lift")
    ap.add_argument("--tiny", action="store_true", help="2 picks, 60 steps each: a smoke run (figures mean nothing)")
    ap.add_argument("--ycb-root", default=None)
    ap.add_argument("--mjx-solver", type=int, nargs=2, default=None, metavar=("ITERATIONS", "LS_ITERATIONS"),
                    help="MJX solver caps instead of common.mjx_settings.EXECUTION (e.g. 100 50: MuJoCo's defaults)")
    ap.add_argument("--edge-rules", default=None, help="the MJX step's edge-contact rules (common.mjx_sat_matmul.RULES) instead of EXECUTION's")
    ap.add_argument("--backends", default="native,native_twin,mjx",
                    help="comma-separated, native first: native, native_twin (native MuJoCo on the MJX twin), mjx")
    ap.add_argument("--out", default=str(RESULTS / "mjx_execution.json"))
    args = ap.parse_args()
    backends = tuple(b.strip() for b in args.backends.split(","))
    if backends[0] != "native" or not set(backends) <= {"native", "native_twin", "mjx"}:
        ap.error(f"--backends must start with native and name only native, native_twin, mjx; got {args.backends!r}")
    from sr_mjx.bench import execution as E
    from sr_mjx.common.mjx import amendments
    from sr_mjx.common.mjx_settings import MjxSettings

    E.MJX_SOLVER = MjxSettings(*(args.mjx_solver or (E.MJX_SOLVER.iterations, E.MJX_SOLVER.ls_iterations)),
                               edge_rules=args.edge_rules or E.MJX_SOLVER.edge_rules)
    if args.edge_rules and args.out == ap.get_default("out"):  # another rule: its own file beside the default's
        args.out = str(Path(args.out).with_name(f"mjx_execution_{args.edge_rules}.json"))
    import jax
    import mujoco

    from sr_mjx.scenes.files import load_scenes

    scenes, _ = load_scenes(args.scenes, ycb_root=args.ycb_root)
    indices = [int(k) for k in args.scene_index.split(",")]
    results = []
    for k in indices:
        scene = scenes[k]
        t0 = time.perf_counter()
        _, runs, _ = plan_scene_picks(scene, args.ycb_root, 2 if args.tiny else args.picks)
        t_plan = time.perf_counter() - t0
        if args.tiny:
            runs = [truncated(r, 60) for r in runs]
        elif args.until == "lift":
            runs = [truncated(r, r.marks["lift"]) for r in runs]
        one = {"scene_id": scene.scene_id, "objects": [o.object_id for o in scene.objects], "planned": len(runs),
               "of": len(scene.order_near_to_far[: 2 if args.tiny else args.picks]), "plan_s": round(t_plan, 1)}
        one.update(compare(scene, runs, backends))
        results.append(one)
    report = {"benchmark": "mjx_execution", "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "tiny": args.tiny, "until": args.until,
              "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "jax_backend": jax.default_backend()},
              "versions": {"jax": jax.__version__, "mujoco": mujoco.__version__},
              "mjx_solver": {"iterations": E.MJX_SOLVER.iterations, "ls_iterations": E.MJX_SOLVER.ls_iterations},
              "mjx_code": amendments(E.MJX_SOLVER.edge_rules),
              "twin": "capsule arm links, the hand's bounding boxes, each object's convex parts (bench.execution._compose)",
              "scene_file": args.scenes, "backends": list(backends)}
    if len(results) == 1:
        report.update(results[0])
    else:
        report["scenes"] = results
        for b in backends[1:]:
            key = f"{b}_vs_native"
            report[key] = {"same_verdict": sum(r[key]["same_verdict"] for r in results), "of": sum(r[key]["of"] for r in results),
                           "max_rise_difference_m": max(r[key]["max_rise_difference_m"] for r in results)}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=1) + "\n")
    print(json.dumps({k: v for k, v in report.items() if k.endswith("_vs_native") or k == "timing"}, indent=1))


if __name__ == "__main__":
    main()

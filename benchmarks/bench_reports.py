"""The benchmark's reports for the README: the selected default set under four perception
settings (oracle and three pose-noise presets) and the SceneReplica-20 replica under oracle and
the middle preset, both orders, one seed. Each run directory (run.json, picks.jsonl, timing.json,
report.md, poses.md, CSVs, PNGs) and a copy of its scene file go to
benchmarks/results/reports/<set>_<pipeline>/; a summary to benchmarks/results/bench_reports.json.

    python benchmarks/bench_reports.py --selected out/main/scenes_selected.json --replica out/main/scenes_replica.json
"""
from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def main() -> None:
    from sr_mjx.bench.pipelines import get_pipeline
    from sr_mjx.bench.poses import write_pose_report
    from sr_mjx.bench.report import write_report
    from sr_mjx.bench.run import BenchmarkRun

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--selected", default=str(ROOT / "out" / "main" / "scenes_selected.json"))
    ap.add_argument("--replica", default=str(ROOT / "out" / "main" / "scenes_replica.json"))
    ap.add_argument("--selected-pipelines", default="model_based_oracle,model_based_noisy_low,model_based_noisy,model_based_noisy_high")
    ap.add_argument("--replica-pipelines", default="model_based_oracle,model_based_noisy")
    args = ap.parse_args()
    summary = {"benchmark": "bench_reports", "machine": {"cpus": __import__("os").cpu_count()}, "backend": "native", "runs": {}}
    for set_name, scene_file, pipelines in (("selected", args.selected, args.selected_pipelines),
                                            ("replica", args.replica, args.replica_pipelines)):
        for pipeline in pipelines.split(","):
            out = RESULTS / "reports" / f"{set_name}_{pipeline}"
            shutil.rmtree(out, ignore_errors=True)
            out.mkdir(parents=True)
            scenes = out / "scenes.json"
            shutil.copy(scene_file, scenes)
            grasps = Path(scene_file).parent / "grasps"
            t0 = time.perf_counter()
            result = BenchmarkRun(scenes, out, pipeline, grasp_dir=grasps).run(progress=False)
            wall = time.perf_counter() - t0
            report = write_report(out)
            model_based = get_pipeline(pipeline).grasps == "model_based"  # a model-free run estimates no pose
            poses = write_pose_report(out) if model_based else None
            summary["runs"][f"{set_name}_{pipeline}"] = {"picks": result["picks"], "wall_s": round(wall, 1),
                                                          "stage_s": result["timing"]["seconds"], "table2": report["table2"],
                                                          "poses_all": poses["table"][-1] if poses else None}
            print(set_name, pipeline, json.dumps(report["table2"]), f"{wall:.0f} s", flush=True)
    (RESULTS / "bench_reports.json").write_text(json.dumps(summary, indent=1) + "\n")


if __name__ == "__main__":
    main()

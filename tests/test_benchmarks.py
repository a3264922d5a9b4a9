"""The GPU benchmark script runs on the CPU at a tiny batch, so it cannot rot."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _tiny_gpu_run(tmp_path, workloads: str) -> dict:
    out = tmp_path / "gpu.json"
    proc = subprocess.run([sys.executable, str(REPO / "benchmarks" / "bench_gpu.py"), "--tiny", "--workloads", workloads, "--out", str(out)],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    report = json.loads(out.read_text())
    assert report["tiny"] and report["device"]["backend"] == "cpu"
    return report


def test_gpu_benchmark_runs_tiny_on_the_cpu(tmp_path):
    report = _tiny_gpu_run(tmp_path, "trials,settle")
    for workload in ("trials", "settle"):
        assert report[workload]["mjx"]["8"]["env_steps_per_s"] > 0
        assert report[workload]["native_cpu"]["env_steps_per_s"] > 0


@pytest.mark.slow
def test_gpu_benchmarks_execution_workload_runs_tiny_on_the_cpu(tmp_path):
    """The whole-robot execution workload (one more robot-world MJX compile: 48 s with a warm cache;
    the MJX execution path itself is tested in ``tests/bench/test_execution.py``)."""
    report = _tiny_gpu_run(tmp_path, "execution")
    assert report["execution"]["mjx"]["8"]["env_steps_per_s"] > 0 and report["execution"]["steps_per_pick"] == 3

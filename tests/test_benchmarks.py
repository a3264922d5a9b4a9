"""The GPU benchmark script runs on the CPU at a tiny batch, so it cannot rot."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_gpu_benchmark_runs_tiny_on_the_cpu(tmp_path):
    out = tmp_path / "gpu.json"
    proc = subprocess.run([sys.executable, str(REPO / "benchmarks" / "bench_gpu.py"), "--tiny", "--out", str(out)],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    report = json.loads(out.read_text())
    assert report["tiny"] and report["device"]["backend"] == "cpu"
    for workload in ("trials", "settle"):
        assert report[workload]["mjx"]["8"]["env_steps_per_s"] > 0
        assert report[workload]["native_cpu"]["env_steps_per_s"] > 0
    assert report["execution"]["mjx"]["8"]["env_steps_per_s"] > 0 and report["execution"]["steps_per_pick"] == 3

"""scripts/bench_env.py runs (smoke: --quick = fast fidelity, one step per measurement)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_bench_env_quick_runs_and_writes_json(tmp_path):
    out = tmp_path / "bench.json"
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / "bench_env.py"), "--quick", "--json", str(out)],
                          capture_output=True, text=True, timeout=900, cwd=REPO)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "steps/s" in proc.stdout and "speed-up" in proc.stdout
    data = json.loads(out.read_text())
    assert {"wing_rail", "pad_stiffness", "both", "vector", "maintenance"} <= set(data)
    assert all(len(v["step_s"]) == 2 and v["reset_s"] > 0 for v in data["maintenance"].values())
    assert data["vector"]["speedup"] > 0

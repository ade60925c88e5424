"""scripts/maintenance_baselines.py end to end on a tiny configuration (two steps of 10 MGT, one evaluation episode,
one threshold candidate per action, A2C with 2 timesteps), then resumed: every sub-run is skipped."""

from __future__ import annotations

import csv
import json

import pytest

from .test_track_cli import REPO, _run

pytest.importorskip("stable_baselines3")

TINY = {"step_mgt": 10, "horizon_mgt": 20, "samples": 2, "max_updates": 1, "pad_levels_kn_mm": [120.0],
        "eval_episodes": 1, "tune_episodes": 1, "weld_grid_mm": [0.5], "grind_grid_mm": [None],
        "tamp_grid_mm": [0.5, 50.0], "algos": ["a2c"], "train_seeds": [0], "timesteps": 2,
        "workers": 1}  # fmt: skip  (one process: its imports once, on one core)
SCRIPT = str(REPO / "scripts" / "maintenance_baselines.py")


def test_maintenance_baselines_tiny_study_and_resume(tmp_path):
    cfg = tmp_path / "tiny.json"
    cfg.write_text(json.dumps(TINY))
    out = tmp_path / "study"
    r = _run([SCRIPT, "--config", str(cfg), "--out", str(out)], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "[maintenance baselines] 7 sub-runs" in r.stderr and "eval/threshold: done" in r.stderr
    with (out / "results.csv").open() as fh:
        rows = {row["policy"]: row for row in csv.DictReader(fh)}
    assert list(rows) == ["never", "interval", "threshold", "a2c", "a2c-seed0"]
    for row in rows.values():
        parts = sum(float(row[k]) for k in ("maintenance_mean_keur", "traffic_mean_keur", "failure_mean_keur"))
        assert float(row["cost_mean_keur"]) == pytest.approx(parts, rel=1e-12) and int(row["episodes"]) == 1
    assert float(rows["never"]["maintenance_mean_keur"]) == 0.0
    # the tuned policy is the cheaper candidate on the tuning episode: tamping at 0.5 mm (it tamps) or never at 50
    tune = list(csv.DictReader((out / "tune.csv").open()))
    best = min(tune, key=lambda t: float(t["cost_mean_keur"]))
    tuned = json.loads((out / "best_threshold.json").read_text())
    assert tuned == {"policy": "threshold", "weld_at_mm": 0.5, "grind_at_mm": None,
                     "tamp_at_mm": float(best["tamp_at_mm"])}  # fmt: skip
    ev = list(csv.DictReader((out / "runs" / "eval" / "threshold" / "episodes.csv").open()))
    assert ev[0]["seed"] == "1000" and ev[0]["weld"] == "1"  # the evaluation seed, not the tuning seed (500)
    md = (out / "results.md").read_text()
    assert "| never |" in md and "threshold (tuned: weld ≥ 0.5 mm, grind off" in md and "A2C (1 seeds" in md
    assert (out / "baselines.png").stat().st_size > 10_000
    assert json.loads((out / "config.json").read_text())["timesteps"] == 2
    # a second run refuses the folder; --resume skips every complete sub-run and writes the same table
    r = _run([SCRIPT, "--config", str(cfg), "--out", str(out)], tmp_path)
    assert r.returncode == 2 and "already holds results" in r.stderr
    r = _run([SCRIPT, "--resume", str(out)], tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("complete with the same configuration, skipped") == 7 and "started" not in r.stderr
    assert (out / "results.md").read_text() == md
    r = _run([SCRIPT, "--resume", str(out), "--timesteps", "4"], tmp_path)
    assert r.returncode == 2 and "differs from the saved one in timesteps (2 saved, 4 now)" in r.stderr

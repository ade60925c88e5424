"""The study CLIs and scripts run end to end in a subprocess with tiny budgets and write what they promise."""

from __future__ import annotations

import json

import pytest

from .test_track_cli import REPO, _run


def test_simulate_command(tmp_path):
    out = tmp_path / "ref"
    r = _run(["-m", "sim_core.cli", "simulate", "--out", str(out), "--fidelity", "fast", "--x-start", "46.8",
              "--distance", "1.2", "--no-progress"], tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "impact load" in r.stdout
    for name in ("passage.png", "passage.csv", "result.npz", "result.json", "summary.json", "config.json"):
        assert (out / name).stat().st_size > 0, name
    s = json.loads((out / "summary.json").read_text())
    assert s["impact_load_N"] > 98.1e3
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["config"]["fidelity"] == "fast" and cfg["scenario"]["x_start"] == 46.8


def test_simulate_bad_arguments(tmp_path):
    r = _run(["-m", "sim_core.cli", "simulate", "--out", str(tmp_path / "x"), "--wheel", "square"], tmp_path)
    assert r.returncode == 2 and "invalid choice: 'square'" in r.stderr and "hollow_4mm" in r.stderr
    r = _run(["-m", "sim_core.cli", "simulate", "--out", str(tmp_path / "x"), "--speed", "1000"], tmp_path)
    assert r.returncode == 2 and "--speed must lie in" in r.stderr and "speed_kmh" not in r.stderr


@pytest.mark.slow
def test_paper_study_quick(tmp_path):
    out = tmp_path / "paper"
    r = _run(["-m", "sim_core.cli", "paper", "--out", str(out), "--quick", "--workers", "2", "--no-progress"], tmp_path)
    assert r.returncode == 0, r.stderr
    for name in ("fig5_reference.png", "fig6_contact_paper_positions.png", "fig6_contact_transition.png",
                 "fig7_speed.png", "fig8_pad_stiffness.png", "fig9_lateral_offset.png", "fig10_wheels.png",
                 "fig10a_wheel_profiles.png", "summary.csv", "findings.json", "fig7_speed.csv"):
        assert (out / name).stat().st_size > 0, name  # fmt: skip
    rows = (out / "summary.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 15  # header + reference + 4 speeds + 4 pads + 3 offsets + 3 wheels


@pytest.mark.slow
def test_convergence_and_bench_simulate_quick(tmp_path):
    r = _run([str(REPO / "scripts" / "convergence_study.py"), "--out", str(tmp_path / "conv"), "--quick",
              "--workers", "1", "--no-progress"], tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    data = json.loads((tmp_path / "conv" / "convergence.json").read_text())
    assert set(data["summary"]) == {"fast", "default", "paper"}
    r = _run([str(REPO / "scripts" / "bench_simulate.py"), "--quick", "--repeats", "1", "--out", str(tmp_path / "b.json")],
             tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "b.json").read_text())["fast"]["n_steps"] > 100


@pytest.mark.slow
def test_bench_contact_quick(tmp_path):
    """scripts/bench_contact.py --quick (≈ 30 s) runs every section and prints its target lines."""
    r = _run([str(REPO / "scripts" / "bench_contact.py"), "--quick"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "## Targets (issue 3)" in r.stdout
    assert r.stdout.count("warm 64x64") >= 1 and "subset" in r.stdout


def test_maintenance_env_check_quick_writes_rows_and_resumes(tmp_path):
    import csv

    out = tmp_path / "check"
    cmd = [str(REPO / "scripts" / "maintenance_env_check.py"), "--out", str(out), "--quick", "--mgt", "1"]
    r = _run(cmd, tmp_path)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((out / "check.csv").open()))
    assert [(x["setting"], x["seed"]) for x in rows] == [("env defaults", "0"), ("baseline study", "0")]
    assert all(float(x["mgt"]) == 1.0 and float(x["nose_loss_mm"]) > 0 and x["nose_vs_reference_pct"] == ""
               for x in rows)  # no reference row at 1 MGT: no comparison made up
    assert json.loads((out / "config.json").read_text())["quick"] is True
    before = (out / "check.csv").read_text()
    r = _run(cmd, tmp_path)  # a re-run skips what is done
    assert r.returncode == 0 and "without maintenance" not in r.stderr and (out / "check.csv").read_text() == before
    r = _run([str(REPO / "scripts" / "maintenance_env_check.py"), "--out", str(out), "--quick", "--mgt", "2"], tmp_path)
    assert r.returncode != 0 and "another configuration" in r.stderr

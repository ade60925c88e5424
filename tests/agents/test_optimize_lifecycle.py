"""``agents.optimize --objective lifecycle`` (issue 18) on a tiny budget: 1 MGT, 2 sampled passages per update
(≈ 2–4 s an evaluation warm), in this process (``--workers 1``) — the history says what each evaluation
computed, best.json the lifecycle terms, an interrupted run resumes to the uninterrupted history, and the
passage objective's flags are refused with it, naming them."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from agents import optimize

LIFECYCLE = ["--objective", "lifecycle", "--mgt", "1", "--damage-samples", "2", "--fidelity", "fast"]
RUN = ["--method", "random", "--budget", "2", "--seed", "4", "--workers", "1", "--no-plots", *LIFECYCLE]


def _rows(path: Path, drop=("wall_time_s",)) -> list[dict]:
    with path.open() as fh:
        return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(fh)]


@pytest.fixture(scope="module")
def lifecycle_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("lifecycle") / "full"
    assert optimize.main([*RUN, "--out", str(out)]) == 0
    return out


def test_history_and_best_say_what_was_computed(lifecycle_run, capsys):
    rows = _rows(lifecycle_run / "history.csv")
    assert len(rows) == 2
    for r in rows:
        terms = sum(float(r[k]) for k in ("traffic_cost", "restoration_cost", "manufacturability_penalty",
                                          "validity_penalty"))  # fmt: skip
        assert float(r["value"]) == pytest.approx(terms, rel=1e-8)
        assert r["mgt"] == "1" and int(r["updates"]) >= 1 and int(r["passages"]) == 2 * (int(r["updates"]) + 1)
        assert r["valid"] in ("True", "False") and r["invalid_passages"] != ""
        assert float(r["wing_height_loss_mm"]) > 0 and float(r["impact_ratio_first"]) > 1.0
        assert "impact_ratios" not in r  # the passage objective's columns are not there
    best = json.loads((lifecycle_run / "best.json").read_text())
    assert best["complete"] is True and best["objective"] == "lifecycle" and best["objective_unit"] == "kEUR/MGT"
    assert best["best_objective"] == pytest.approx(min(float(r["value"]) for r in rows), rel=1e-12)
    assert best["nominal_info"]["mgt"] == 1.0 and best["nominal_objective"] == pytest.approx(
        best["nominal_info"]["traffic_cost"] + best["nominal_info"]["restoration_cost"], rel=1e-12)  # fmt: skip
    assert best["comparison"]["n_passages"] == 1  # the first passage, reference case
    cfg = json.loads((lifecycle_run / "config.json").read_text())
    assert (cfg["objective"], cfg["mgt"], cfg["damage_samples"], cfg["scenarios"], cfg["stretch"]) == (
        "lifecycle", 1.0, 2, None, None)  # fmt: skip


def test_an_interrupted_lifecycle_run_resumes_to_the_same_history(lifecycle_run, tmp_path, monkeypatch, capsys):
    real = optimize.objective_for

    class FailSecond:
        def __init__(self, obj):
            self.obj, self.calls = obj, 0

        def __getattr__(self, name):
            return getattr(self.obj, name)

        def __call__(self, x):
            self.calls += 1
            if self.calls == 2:
                raise FloatingPointError("contact solver: no convergence")
            return self.obj(x)

    monkeypatch.setattr(optimize, "objective_for", lambda cfg: FailSecond(real(cfg)))
    out = tmp_path / "run"
    assert optimize.main([*RUN, "--out", str(out)]) == 1
    assert "1 of 2 evaluations kept" in capsys.readouterr().err
    assert len(_rows(out / "history.csv")) == 1
    monkeypatch.setattr(optimize, "objective_for", real)
    assert optimize.main(["--resume", str(out), "--mgt", "2"]) == 2  # another horizon: another history
    assert "mgt (1.0 saved, 2.0 now)" in capsys.readouterr().err
    assert optimize.main(["--resume", str(out)]) == 0
    err = capsys.readouterr().err
    assert "2 evaluations of a 1-MGT life each" in err and "1 replayed" in err
    assert _rows(out / "history.csv") == _rows(lifecycle_run / "history.csv")
    best, full = (json.loads((d / "best.json").read_text()) for d in (out, lifecycle_run))
    assert best["replayed_evaluations"] == 1 and best["best_objective"] == full["best_objective"]


@pytest.mark.parametrize("argv, message", [
    (["--objective", "lifecycle", "--scenarios", "robust"], "--scenarios 'robust' is for objective 'passage'"),
    (["--objective", "lifecycle", "--stretch", "short"], "--stretch 'short' is for objective 'passage'"),
    (["--objective", "lifecycle", "--aggregate", "worst"], "--aggregate 'worst' is for objective 'passage'"),
    (["--objective", "lifecycle", "--impact", "peak"], "--impact 'peak' is for objective 'passage'"),
    (["--objective", "lifecycle", "--mgt", "0"], "--mgt must lie in (0, 2000] MGT, got 0 MGT"),
    (["--objective", "lifecycle", "--mgt", "2500"], "--mgt must lie in (0, 2000] MGT, got 2500 MGT"),
    (["--objective", "lifecycle", "--mgt", "nan"], "--mgt must be finite"),
    (["--objective", "lifecycle", "--damage-samples", "1"], "--damage-samples must be >= 2, got 1"),
    (["--mgt", "30"], "--mgt is for objective 'lifecycle'"),
    (["--damage-samples", "4"], "--damage-samples is for objective 'lifecycle'"),
])  # fmt: skip
def test_bad_lifecycle_arguments_exit_2_naming_the_flag(argv, message, tmp_path, capsys):
    out = tmp_path / "x"
    assert optimize.main(["--method", "random", "--budget", "2", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert not out.exists()


def test_objective_choices_are_crossing_envs():
    from crossing_env import OBJECTIVES

    action = next(a for a in optimize.build_parser()._actions if a.dest == "objective")
    assert tuple(action.choices) == OBJECTIVES == optimize.OBJECTIVE_CHOICES
    assert optimize.OptimizeConfig().scenarios == "robust" and optimize.OptimizeConfig().stretch == "paper"
    assert optimize.OptimizeConfig(objective="lifecycle").mgt == optimize.DEFAULT_MGT


def test_config_flag_rereads_a_saved_lifecycle_configuration(lifecycle_run, tmp_path):
    from agents._cli import config_from_args, parse_arguments
    from sim_core.serialize import to_data

    parser = optimize.build_parser()
    args = parse_arguments(parser, ["--config", str(lifecycle_run / "config.json"), "--out", str(tmp_path / "new"),
                                    "--mgt", "2"], optimize.OptimizeConfig, {"plots": "no_plots"})  # fmt: skip
    cfg = config_from_args(optimize.OptimizeConfig, args, plots=not args.no_plots)
    saved = json.loads((lifecycle_run / "config.json").read_text())
    assert to_data(cfg, tag=False) == {**saved, "out": str(tmp_path / "new"), "mgt": 2.0}

"""Crash-safe, resumable optimisation (issue 16): every evaluation is in history.csv as soon as it finishes; an
evaluation error or SIGINT keeps all finished work (and best.json so far); --resume continues to exactly the
history of an uninterrupted run — the optimiser logic on a cheap stand-in objective, then the CLI end to end."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from agents.optimizers import Bounds, EvaluationError, HistoryFile, ReplayError, make_optimizer

ROOT = Path(__file__).resolve().parents[2]
TARGET = np.array([0.3, -0.5, 0.1])
BOUNDS = Bounds((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0), ("a", "b", "c"))
NAMES = ("a", "b", "c")


def sphere(x):
    x = np.asarray(x, float)
    return float(np.sum((x - TARGET) ** 2)), {"norm": float(np.linalg.norm(x)), "per_axis": list(map(float, x)),
                                               "feasible": bool(x[0] < 0.5)}  # fmt: skip


class FailAt:
    """The stand-in objective, raising (or interrupting) at its ``n``-th call (1-based)."""

    def __init__(self, n: int, exc: BaseException):
        self.n, self.exc, self.calls = n, exc, 0

    def __call__(self, x):
        self.calls += 1
        if self.calls == self.n:
            raise self.exc
        return sphere(x)


def _rows(path: Path, drop=("wall_time_s",)) -> list[dict]:
    with path.open() as fh:
        return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(fh)]


def _physical(x):
    return [1e3 * v for v in x]  # a stand-in for the design in physical units


def _history_file(path):
    return HistoryFile(path, NAMES, ("a [mm]", "b [mm]", "c [mm]"), _physical)


BUDGET, BATCH = 22, 4  # 5 full batches and a short last one (CMA-ES: its own population, 6 for 3-D)


@pytest.mark.parametrize("method", ["cma", "optuna", "de", "random"])
@pytest.mark.parametrize("stop", ["error", "sigint"])
def test_resume_gives_the_history_of_an_uninterrupted_run(tmp_path, method, stop):
    batch = None if method == "cma" else BATCH
    full_file = _history_file(tmp_path / "full.csv").start()
    full = make_optimizer(method).run(sphere, BOUNDS, BUDGET, seed=5, batch_size=batch,
                                      on_evaluation=full_file.append)  # fmt: skip
    # stopped in the middle of a batch at evaluation 10: the 9 before it are on disk at once
    exc = RuntimeError("solver diverged") if stop == "error" else KeyboardInterrupt()
    part = _history_file(tmp_path / "run.csv").start()
    with pytest.raises(EvaluationError if stop == "error" else KeyboardInterrupt) as info:
        make_optimizer(method).run(FailAt(10, exc), BOUNDS, BUDGET, seed=5, batch_size=batch,
                                   on_evaluation=part.append)  # fmt: skip
    if stop == "error":
        assert info.value.index == 9 and "evaluation 10" in str(info.value) and "solver diverged" in str(info.value)
    assert len(_rows(tmp_path / "run.csv")) == 9
    assert _rows(tmp_path / "run.csv") == _rows(tmp_path / "full.csv")[:9]
    # resumed: the 9 recorded evaluations are replayed (not evaluated again), the other 13 evaluated
    again = _history_file(tmp_path / "run.csv")
    replay = again.load()
    assert len(replay) == 9 and replay[3].info["per_axis"] == pytest.approx(list(full.evaluations[3].x), rel=1e-8)
    counting = FailAt(10**9, RuntimeError())
    resumed = make_optimizer(method).run(counting, BOUNDS, BUDGET, seed=5, batch_size=batch, replay=replay,
                                         on_evaluation=again.append)  # fmt: skip
    assert counting.calls == BUDGET - 9
    assert np.array_equal(resumed.points, full.points) and np.array_equal(resumed.values, full.values)
    assert [e.batch for e in resumed.evaluations] == [e.batch for e in full.evaluations]
    assert _rows(tmp_path / "run.csv") == _rows(tmp_path / "full.csv")  # row by row, wall times aside
    assert len(_rows(tmp_path / "run.csv")) == BUDGET


def test_replay_of_another_seed_or_batch_size_is_refused(tmp_path):
    f = _history_file(tmp_path / "h.csv").start()
    make_optimizer("random").run(sphere, BOUNDS, 6, seed=1, batch_size=3, on_evaluation=f.append)
    replay = _history_file(tmp_path / "h.csv").load()
    with pytest.raises(ReplayError, match="not the point the optimiser proposes"):
        make_optimizer("random").run(sphere, BOUNDS, 8, seed=2, batch_size=3, replay=replay)
    with pytest.raises(ReplayError, match="more than the budget"):
        make_optimizer("random").run(sphere, BOUNDS, 4, seed=1, batch_size=3, replay=replay)


def test_history_file_writes_every_info_key_and_survives_a_torn_last_line(tmp_path):
    path = tmp_path / "h.csv"
    f = _history_file(path).start()
    make_optimizer("random").run(sphere, BOUNDS, 3, seed=0, batch_size=3, on_evaluation=f.append)
    from agents.optimizers import Evaluation

    f.append(Evaluation(3, 1, np.zeros(3), 0.5, {"norm": 0.0, "infeasible": True, "why": {"flange": 1}}, 0.1))
    rows = _rows(path)
    header = path.read_text().splitlines()[0].split(",")
    assert header[:8] == ["index", "batch", "a", "b", "c", "a [mm]", "b [mm]", "c [mm]"]
    assert header[8:11] == ["value", "best_so_far", "wall_time_s"]
    assert header[11:] == ["norm", "per_axis", "feasible", "infeasible", "why"]  # a key met later widens it
    assert rows[0]["infeasible"] == "" and rows[3]["infeasible"] == "True" and json.loads(rows[3]["why"]) == {"flange": 1}
    assert float(rows[1]["a [mm]"]) == pytest.approx(1e3 * float(rows[1]["a"]), rel=1e-12)
    assert rows[3]["best_so_far"] == repr(min(0.5, *(float(r["value"]) for r in rows[:3])))
    with path.open("a") as fh:
        fh.write("4,1,0.1,0.2")  # killed while writing a row
    back = _history_file(path).load()
    assert len(back) == 4 and back[3].info["infeasible"] is True and back[1].info["feasible"] in (True, False)
    assert path.read_text().endswith("\n") and len(_rows(path)) == 4  # the torn line is gone
    with pytest.raises(ReplayError, match="columns"):
        HistoryFile(path, ("a", "b")).load()


# ---- the command line, end to end --------------------------------------------------------------------------

TINY = ["--fidelity", "fast", "--stretch", "short", "--scenarios", "reference", "--no-plots"]


def _cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "agents.optimize", *args]


def _env() -> dict:
    return {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}


def _run(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run(_cmd(*args), cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=timeout)


def _n_rows(path: Path) -> int:
    try:
        return max(0, len(path.read_text().splitlines()) - 1)
    except OSError:
        return 0


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("opt") / "full"
    p = _run("--method", "random", "--budget", "8", "--seed", "2", "--out", str(out), "--workers", "1", *TINY)
    assert p.returncode == 0, p.stderr
    assert "[optimize random] 8/8 evaluations, best" in p.stderr and " elapsed" in p.stderr  # progress on stderr
    return out


def test_cli_sigint_keeps_the_work_and_resume_completes_the_same_history(uninterrupted, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(_cmd("--method", "random", "--budget", "8", "--seed", "2", "--out", str(out),
                                 "--workers", "2", *TINY), cwd=ROOT, env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    t0 = time.time()
    # interrupt at the first recorded evaluation: the later ones take well under a second on a quiet machine
    while _n_rows(out / "history.csv") < 1 and proc.poll() is None and time.time() - t0 < 300:
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    kept = _n_rows(out / "history.csv")
    assert 1 <= kept < 8, err
    assert "interrupted" in err and f"{kept} of 8 evaluations kept" in err and f"--resume {out}" in err
    assert "Traceback" not in err
    best = json.loads((out / "best.json").read_text())
    assert best["complete"] is False and best["stopped"] == "interrupted" and best["evaluations"] == kept
    # a resume with another seed is refused naming the field, and changes nothing
    before = (out / "history.csv").read_text()
    p = _run("--resume", str(out), "--seed", "3", *TINY)
    assert p.returncode == 2 and "seed (2 saved, 3 now)" in p.stderr
    assert (out / "history.csv").read_text() == before
    p = _run("--resume", str(out), "--workers", "1", "--quiet")  # the saved configuration; workers may differ
    assert p.returncode == 0, p.stderr
    assert p.stderr == ""  # --quiet
    assert _rows(out / "history.csv") == _rows(uninterrupted / "history.csv")
    best = json.loads((out / "best.json").read_text())
    assert best["complete"] is True and best["replayed_evaluations"] == kept and best["evaluations"] == 8
    full = json.loads((uninterrupted / "best.json").read_text())
    assert full["replayed_evaluations"] == 0  # a fresh run replays nothing
    assert best["best_objective"] == full["best_objective"] and best["best_unit"] == full["best_unit"]


def test_cli_history_has_physical_units_and_every_info_key(uninterrupted):
    rows = _rows(uninterrupted / "history.csv")
    from crossing_env import DesignSpace

    space = DesignSpace("wing_rail")
    names = [f"{n} [mm]" for n in space.names()]
    for r in rows:
        u = np.array([float(r[f"u{i}"]) for i in range(6)])
        assert [float(r[n]) for n in names] == pytest.approx(list(1e3 * np.array(space.to_design(u).wing_offsets)))
    assert {"impact_ratio_mean", "feasible", "violation", "reward", "impact_ratio", "pressure_penalty"} <= set(rows[0])
    assert "design" not in rows[0]  # the design is in the unit and physical columns


def test_cli_config_reruns_a_saved_configuration(uninterrupted, tmp_path):
    out = tmp_path / "again"
    p = _run("--config", str(uninterrupted / "config.json"), "--out", str(out), "--budget", "2", "--quiet")
    assert p.returncode == 0, p.stderr
    old, new = (json.loads((d / "config.json").read_text()) for d in (uninterrupted, out))
    assert new["budget"] == 2 and new["out"] == str(out)
    assert {k: v for k, v in new.items() if k not in ("budget", "out")} == {k: v for k, v in old.items()
                                                                            if k not in ("budget", "out")}  # fmt: skip
    assert _rows(out / "history.csv") == _rows(uninterrupted / "history.csv")[:2]  # random search: a prefix
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**old, "temperature": 3}))
    p = _run("--config", str(bad), "--out", str(tmp_path / "b"))
    assert p.returncode == 2 and "unknown field(s) ['temperature']" in p.stderr and not (tmp_path / "b").exists()
    p = _run("--config", str(uninterrupted / "config.json"))  # its own folder again: refused, not overwritten
    assert p.returncode == 2 and "--overwrite" in p.stderr


def test_cli_rejected_run_leaves_an_existing_folder_alone(uninterrupted):
    before = {f.name: f.read_bytes() for f in uninterrupted.iterdir()}
    p = _run("--method", "random", "--budget", "2", "--out", str(uninterrupted), "--n-control", "30", "--overwrite",
             *TINY)  # fmt: skip
    assert p.returncode == 2 and "--n-control" in p.stderr
    assert {f.name: f.read_bytes() for f in uninterrupted.iterdir()} == before


def test_evaluation_error_writes_best_so_far_and_exits_1(tmp_path, monkeypatch, capsys):
    """An evaluation that raises: the finished ones stay, best.json holds the best so far, exit status 1."""
    from agents import optimize

    class Flaky:
        dim = 3

        def __init__(self, real):
            self.real, self.calls = real, 0

        def __getattr__(self, name):
            return getattr(self.real, name)

        def __call__(self, x):
            self.calls += 1
            if self.calls == 4:
                raise FloatingPointError("contact solver: no convergence")
            return 1.0 + float(np.sum(np.asarray(x) ** 2)), {"feasible": True}

    real = optimize.objective_for

    def flaky(cfg):
        obj = real(cfg)
        wrapped = Flaky(obj)
        wrapped.dim = obj.dim
        return wrapped

    monkeypatch.setattr(optimize, "objective_for", flaky)
    out = tmp_path / "o"
    rc = optimize.main(["--method", "de", "--budget", "8", "--out", str(out), "--workers", "1", *TINY])
    err = capsys.readouterr().err
    assert rc == 1
    assert "evaluation 4" in err and "no convergence" in err and "3 of 8 evaluations kept" in err
    best = json.loads((out / "best.json").read_text())
    assert best["complete"] is False and best["stopped"].startswith("error: evaluation 4") and best["evaluations"] == 3
    assert len(_rows(out / "history.csv")) == 3


# ---- the headline study and the other commands --------------------------------------------------------------


class _Cheap:
    """A stand-in for the crossing objective (same space and settings), failing at call ``fail_at``."""

    fail_at = 0
    calls = 0

    def __init__(self, real):
        self.real, self.dim, self.space, self.scenarios, self.settings = (real, real.dim, real.space, real.scenarios,
                                                                          real.settings)  # fmt: skip

    def __call__(self, x):
        type(self).calls += 1
        if type(self).calls == type(self).fail_at:
            raise FloatingPointError("no convergence")
        return 1.0 + float(np.sum((np.asarray(x) - 0.2) ** 2)), {"feasible": True}


class _FakeComparison:
    def to_csv(self, path):
        Path(path).write_text("scenario\n")

    def summary(self):
        return {}


@pytest.fixture
def cheap_optimize(monkeypatch):
    from agents import evaluation, optimize

    real = optimize.objective_for
    monkeypatch.setattr(optimize, "objective_for", lambda cfg: _Cheap(real(cfg)))
    monkeypatch.setattr(evaluation, "compare", lambda *a, **k: _FakeComparison())
    for name in ("plot_history", "plot_profiles", "plot_force_traces"):
        monkeypatch.setattr(evaluation, name, lambda *a, **k: None)
    _Cheap.calls, _Cheap.fail_at = 0, 0
    return optimize


def test_headline_reuse_resumes_an_interrupted_optimiser_run(tmp_path, cheap_optimize):
    from agents import headline
    from agents._cli import RunFailed

    cfg = headline.HeadlineConfig(out=str(tmp_path / "h"), budget=7, seeds=(0,), methods=("de",), algos=(),
                                  fidelity="fast", stretch="short", workers=1, reuse=True)  # fmt: skip
    full = headline.HeadlineConfig(**{**vars(cfg), "out": str(tmp_path / "full"), "reuse": False})
    ref = headline._run_optimiser(full, "de", 0, quiet=True)
    _Cheap.calls, _Cheap.fail_at = 0, 5
    with pytest.raises(RunFailed, match="evaluation 5 .*no convergence"):
        headline._run_optimiser(cfg, "de", 0, quiet=True)
    sub = tmp_path / "h" / "de" / "seed0"
    assert len(_rows(sub / "history.csv")) == 4 and json.loads((sub / "best.json").read_text())["complete"] is False
    _Cheap.calls, _Cheap.fail_at = 0, 0
    found = headline._run_optimiser(cfg, "de", 0, quiet=True)  # --reuse: resumed, not run again
    assert _Cheap.calls == 7 - 4 + 1  # the 3 missing evaluations and the nominal design
    assert _rows(sub / "history.csv") == _rows(tmp_path / "full" / "de" / "seed0" / "history.csv")
    assert found.search_objective == ref.search_objective and np.array_equal(found.curve, ref.curve)
    _Cheap.calls = 0
    again = headline._run_optimiser(cfg, "de", 0, quiet=True)  # complete now: kept as it is
    assert _Cheap.calls == 0 and again.search_objective == ref.search_objective


def test_headline_reuse_says_which_run_is_run_again_and_why(tmp_path, cheap_optimize, capsys, monkeypatch):
    from agents import headline, train
    from sim_core.serialize import dumps

    cfg = headline.HeadlineConfig(out=str(tmp_path / "h"), budget=5, seeds=(0,), methods=("de",), algos=(),
                                  fidelity="fast", stretch="short", workers=1, reuse=True)  # fmt: skip
    sub = tmp_path / "h" / "de" / "seed0"
    headline._run_optimiser(cfg, "de", 0)  # a new run: nothing to say
    headline._run_optimiser(cfg, "de", 0)  # the same, complete: kept
    assert "--reuse: running" not in capsys.readouterr().err
    _Cheap.calls = 0
    headline._run_optimiser(headline.HeadlineConfig(**{**vars(cfg), "budget": 6}), "de", 0)
    assert f"[headline] --reuse: running {sub} again: its configuration differs in budget (5 saved, 6 now)" \
        in capsys.readouterr().err and _Cheap.calls > 0  # fmt: skip
    (sub / "history.csv").unlink()
    headline._run_optimiser(headline.HeadlineConfig(**{**vars(cfg), "budget": 6}), "de", 0)
    assert f"[headline] --reuse: running {sub} again: incomplete (no history.csv)" in capsys.readouterr().err
    (sub / "history.csv").unlink()
    headline._run_optimiser(headline.HeadlineConfig(**{**vars(cfg), "budget": 6}), "de", 0, quiet=True)
    assert "--reuse" not in capsys.readouterr().err  # --quiet: no progress lines at all

    # an RL agent's folder: said before it is trained again (the training itself stubbed out)
    class Stop(Exception):
        pass

    def stop(tc, **kw):
        raise Stop

    monkeypatch.setattr(train, "run", stop)
    rl = headline.HeadlineConfig(**{**vars(cfg), "methods": (), "algos": ("ppo",), "budget": 4})
    folder = tmp_path / "h" / "ppo" / "seed0"
    folder.mkdir(parents=True)
    tc = train.TrainConfig(algo="ppo", design="wing_rail", total_timesteps=8, seed=0, out=str(folder), n_envs=1,
                           vec="subproc", scenarios="robust", fidelity="fast", stretch="short", progress_bar=False)  # fmt: skip
    (folder / "config.json").write_text(dumps(tc, tag=False))
    with pytest.raises(Stop):
        headline._run_rl(rl, "ppo", 0)
    assert f"[headline] --reuse: running {folder} again: its configuration differs in total_timesteps (8 saved, 4 now)" \
        in capsys.readouterr().err  # fmt: skip
    (folder / "config.json").write_text(json.dumps({**json.loads((folder / "config.json").read_text()),
                                                    "total_timesteps": 4}))  # fmt: skip
    with pytest.raises(Stop):
        headline._run_rl(rl, "ppo", 0)
    assert (f"[headline] --reuse: running {folder} again: incomplete (no model.zip, vecnormalize.pkl, best_design.json, "
            f"summary.json)") in capsys.readouterr().err  # fmt: skip


def test_config_flag_of_train_rollout_and_headline(tmp_path, monkeypatch):
    from agents import headline, rollout, train
    from sim_core.serialize import dumps

    from sim_core.validate import ParameterError

    seen = {}

    def stub(cfg, **kw):  # the configuration is what is checked: stop there
        seen["cfg"] = cfg
        raise ParameterError("stopped by the test")

    for mod in (train, rollout, headline):
        monkeypatch.setattr(mod, "run", stub)
    f = tmp_path / "config.json"
    f.write_text(dumps(train.TrainConfig(algo="sac", total_timesteps=12, seed=4, progress_bar=False, vec="dummy"),
                       tag=False))  # fmt: skip
    assert train.main(["--config", str(f), "--seed", "5"]) == 2
    c = seen.pop("cfg")
    assert (c.algo, c.total_timesteps, c.seed, c.progress_bar, c.vec) == ("sac", 12, 5, False, "dummy")
    f.write_text(dumps(headline.HeadlineConfig(seeds=(4, 5), methods=("cma",), algos=(), budget=3), tag=False))
    assert headline.main(["--config", str(f), "--budget", "5"]) == 2
    c = seen.pop("cfg")
    assert (c.seeds, c.methods, c.algos, c.budget) == ((4, 5), ("cma",), (), 5)
    f.write_text(json.dumps({"policy": "random", "episodes": 3, "horizon": 2}))
    assert rollout.main(["--config", str(f), "--out", str(tmp_path / "r")]) == 2
    c = seen.pop("cfg")
    assert (c.policy, c.episodes, c.horizon) == ("random", 3, 2)


def test_progress_lines_say_done_total_best_and_time():
    import io

    from agents.optimize import Progress
    from agents.optimizers import Evaluation

    buf = io.StringIO()
    done = [Evaluation(0, 0, np.zeros(2), 1.5, {}, 0.1)]  # one replayed evaluation
    p = Progress("optimize cma", 5, done, stream=buf, interval=3600)
    for i, v in enumerate((1.2, 1.4, 0.9, 1.0), start=1):
        p(Evaluation(i, 0, np.zeros(2), v, {}, 0.1))
    lines = buf.getvalue().splitlines()
    # the first new evaluation and the last; the others fall inside the interval
    assert len(lines) == 2
    assert lines[0].startswith("[optimize cma] 2/5 evaluations, best 1.2000 (evaluation 2), ") and "elapsed" in lines[0]
    assert lines[1].startswith("[optimize cma] 5/5 evaluations, best 0.9000 (evaluation 4), ")
    quiet = io.StringIO()
    q = Progress("x", 2, [], stream=quiet, enabled=False)
    q(Evaluation(0, 0, np.zeros(2), 1.0, {}, 0.1))
    q.say("hello")
    assert quiet.getvalue() == ""



def test_headline_reuse_keeps_an_rl_run_reached_by_another_spelling_of_out(tmp_path, monkeypatch, capsys):
    """--reuse with the same folder named otherwise (relative, then absolute; or the folder moved): the optimiser
    runs are kept (``out`` is a resume-free field there); an RL run — the longest — must be kept too, not trained
    again because its saved ``out`` string differs."""
    import crossing_env

    from agents import headline, train
    from sim_core.serialize import dumps

    class Retrained(Exception):
        pass

    class Kept(Exception):
        pass

    def retrain(tc, **kw):
        raise Retrained

    def kept(**kw):
        raise Kept

    monkeypatch.setattr(train, "run", retrain)
    monkeypatch.setattr(crossing_env, "CrossingDesignEnv", kept)  # what _run_rl does next with a kept run
    monkeypatch.chdir(tmp_path)
    folder = tmp_path / "h" / "ppo" / "seed0"
    folder.mkdir(parents=True)
    tc = train.TrainConfig(algo="ppo", design="wing_rail", total_timesteps=4, seed=0, out=str(Path("h") / "ppo" / "seed0"),
                           n_envs=1, vec="subproc", scenarios="robust", fidelity="fast", stretch="short",
                           progress_bar=False)  # fmt: skip
    (folder / "config.json").write_text(dumps(tc, tag=False))  # written by a run with --out h
    for f in ("model.zip", "vecnormalize.pkl", "best_design.json", "summary.json"):
        (folder / f).write_text("{}")
    rel = headline.HeadlineConfig(out="h", budget=4, seeds=(0,), methods=(), algos=("ppo",), fidelity="fast",
                                  stretch="short", workers=1, reuse=True)  # fmt: skip
    with pytest.raises(Kept):
        headline._run_rl(rel, "ppo", 0)
    with pytest.raises(Kept):  # the same folder, named absolutely
        headline._run_rl(headline.HeadlineConfig(**{**vars(rel), "out": str(tmp_path / "h")}), "ppo", 0)
    assert "--reuse: running" not in capsys.readouterr().err

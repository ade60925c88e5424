"""The maintenance baselines study (issue 18): never, fixed interval, a tuned threshold policy, PPO and A2C on
``crossing_env:CrossingMaintenance-v0``, each evaluated on the same episodes (``scripts/maintenance_baselines.py``).

What it does (:func:`run`, :class:`BaselinesConfig`):

1. tunes the threshold policy by a grid search (:func:`agents.maintain.threshold_grid`) on ``tune_episodes``
   episodes from seed ``tune_seed`` — seeds distinct from the evaluation seeds (checked);
2. trains PPO and A2C (``agents.train --env maintenance``) with ``timesteps`` each on every seed of
   ``train_seeds``;
3. evaluates never, the interval policy, the tuned threshold policy and every trained model on the same
   ``eval_episodes`` episodes from seed ``eval_seed`` (``agents.maintain``);
4. writes ``results.csv`` (one row per policy and one per trained model: mean ± sd of the lifecycle cost [k€] over
   the episodes, its parts, failures, mean action counts), ``results.md`` (the README's table), ``tune.csv``,
   ``best_threshold.json`` and ``baselines.png``.

Every sub-run has its own folder under ``out/runs/`` (``tune/<label>``, ``train/<algo>-seed<k>``,
``eval/<policy>``) and is skipped when it is complete with the same configuration (an incomplete one with the same
configuration resumes, one with another configuration is redone; an evaluation's configuration includes the
model's digest ``policy_sha256``, so that the evaluation of a model re-trained since is redone, never reused); ``workers`` processes run them, longest first
(training runs and tuning in parallel, each evaluation once what it needs is done). Progress goes to stderr.
"""

from __future__ import annotations

import csv
import io
import json
import multiprocessing
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from sim_core.outputs import output_folder, write_atomic
from sim_core.serialize import dumps, to_data
from sim_core.validate import ParameterError, require_in_range, require_int

from ._cli import MAINTENANCE_FIELDS, MaintenanceEnvFields, read_saved_config, validate_maintenance_fields
from .maintain import ACTIONS, MaintainConfig, config_for, policy_label, read_episodes, summarize, threshold_grid
from .maintenance_policies import Interval, Never

__all__ = ["BaselinesConfig", "run"]

ALGOS = ("ppo", "a2c")


def _grid(name: str, values) -> tuple:
    if not isinstance(values, (list, tuple)) or not values:
        raise ParameterError(f"{name} must be a non-empty list of thresholds in mm (null: that action off)")
    return tuple(None if v is None else require_in_range(f"{name}[{k}]", v, 0.01, 100.0, unit="mm")
                 for k, v in enumerate(values))  # fmt: skip


@dataclass(frozen=True)
class BaselinesConfig(MaintenanceEnvFields):
    """The study (module docstring). The env settings are the maintenance env's (``agents.maintain`` flags);
    the defaults fit the 75-minute budget on a 2-core machine (README, "Maintenance baselines")."""

    out: str = "docs/figures/maintenance"
    workers: int = 2
    step_mgt: float = 10.0  # coarser than the env's 5 MGT and 4 passages: the study's budget (README)
    samples: int = 2
    fidelity: str = "fast"
    eval_seed: int = 1000
    eval_episodes: int = 3
    tune_seed: int = 500
    tune_episodes: int = 1
    weld_grid_mm: tuple = (3.0, 4.5)
    grind_grid_mm: tuple = (None, 2.0)
    tamp_grid_mm: tuple = (4.0, 7.0)
    interval_grind_mgt: float | None = 30.0
    interval_weld_mgt: float | None = 90.0
    interval_tamp_mgt: float | None = 60.0
    algos: tuple = ALGOS
    train_seeds: tuple = (0, 1, 2)
    timesteps: int = 256

    def __post_init__(self):
        require_int("workers", self.workers, minimum=1)
        validate_maintenance_fields(self)
        for f in ("eval_seed", "tune_seed"):
            require_int(f, getattr(self, f), minimum=0)
        require_int("eval_episodes", self.eval_episodes, minimum=1)
        require_int("tune_episodes", self.tune_episodes, minimum=1)
        tune = set(range(self.tune_seed, self.tune_seed + self.tune_episodes))
        if tune & set(range(self.eval_seed, self.eval_seed + self.eval_episodes)):
            raise ParameterError(f"tune_seed: the tuning seeds {self.tune_seed}–{self.tune_seed + self.tune_episodes - 1} "
                                 f"overlap the evaluation seeds {self.eval_seed}–{self.eval_seed + self.eval_episodes - 1}")
        evals = set(range(self.eval_seed, self.eval_seed + self.eval_episodes))
        seeds = self.train_seeds if isinstance(self.train_seeds, (list, tuple)) else (self.train_seeds,)
        if any(isinstance(k, int) and k in evals for k in seeds):  # a training env resets with its seed first
            raise ParameterError(f"train_seeds {list(seeds)} overlap the evaluation seeds {min(evals)}–{max(evals)} "
                                 "(the agents would train on the evaluation episodes)")  # fmt: skip
        for f in ("weld_grid_mm", "grind_grid_mm", "tamp_grid_mm"):
            object.__setattr__(self, f, _grid(f, getattr(self, f)))
        if not threshold_grid(self.weld_grid_mm, self.grind_grid_mm, self.tamp_grid_mm):
            raise ParameterError("weld_grid_mm, grind_grid_mm, tamp_grid_mm: the grid holds no threshold policy")
        Interval(self.interval_grind_mgt, self.interval_weld_mgt, self.interval_tamp_mgt)
        algos = tuple(self.algos) if isinstance(self.algos, (list, tuple)) else (self.algos,)
        for a in algos:
            if a not in ALGOS:
                raise ParameterError(f"algos must be a list of {list(ALGOS)}, got {a!r}")
        object.__setattr__(self, "algos", algos)
        seeds = tuple(self.train_seeds) if isinstance(self.train_seeds, (list, tuple)) else (self.train_seeds,)
        for k, s in enumerate(seeds):
            require_int(f"train_seeds[{k}]", s, minimum=0)
        if len(set(seeds)) != len(seeds):
            raise ParameterError(f"train_seeds must not repeat a seed, got {list(seeds)}")
        object.__setattr__(self, "train_seeds", seeds)
        require_int("timesteps", self.timesteps, minimum=1)


# -- sub-runs -----------------------------------------------------------------------------------------------
def _base(cfg: BaselinesConfig) -> MaintainConfig:
    env = {f: getattr(cfg, f) for f in (*MAINTENANCE_FIELDS, "fidelity")}
    return MaintainConfig(policy="never", episodes=cfg.eval_episodes, seed=cfg.eval_seed, out="", **env)


def _train_config(cfg: BaselinesConfig, algo: str, seed: int, out: Path):
    from .train import TrainConfig

    env = {f: getattr(cfg, f) for f in (*MAINTENANCE_FIELDS, "fidelity")}
    return TrainConfig(env="maintenance", algo=algo, total_timesteps=cfg.timesteps, seed=seed, out=str(out), n_envs=1,
                       vec="dummy", progress_bar=False, **env)  # fmt: skip


def _differences(saved: dict, cfg, free: Sequence[str]) -> list[str]:
    """The fields in which ``cfg`` differs from a saved config.json's ``saved`` (but ``free``), with both values."""
    new = to_data(cfg, tag=False)
    return [f"{k} ({saved.get(k)!r} saved, {v!r} now)" for k, v in new.items() if k not in free and saved.get(k) != v]


def _saved(folder: Path, cls) -> tuple[dict | None, str]:
    """(the saved config of a sub-run folder, '') or (None, why there is none to reuse; '' if no folder)."""
    if not (folder / "config.json").exists():
        return None, (f"{folder} holds no config.json" if folder.is_dir() and any(folder.iterdir()) else "")
    try:
        return read_saved_config(folder / "config.json", cls), ""
    except ParameterError as exc:
        return None, f"its config.json cannot be used ({exc})"


def _maintain_state(mcfg: MaintainConfig) -> tuple[str, str]:
    """('done' | 'resume' | 'new', why) for a maintain sub-run (module docstring): another configuration — also
    the same policy file with other content (``policy_sha256``; a saved config.json without it counts as
    another) — is 'new'; ``why`` says why an existing folder is not kept as it is ('' otherwise)."""
    folder = Path(mcfg.out)
    saved, why = _saved(folder, MaintainConfig)
    if saved is None:
        return "new", why
    diff = _differences(saved, mcfg, ("out", "workers"))
    if diff:
        return "new", f"its configuration differs in {'; '.join(diff)}"
    path = folder / "episodes.csv"
    n = len(read_episodes(path)) if path.is_file() else 0
    return ("done", "") if n == mcfg.episodes else ("resume", f"{n} of {mcfg.episodes} episodes there")


def _train_state(tcfg) -> tuple[str, str]:
    """('done' | 'new', why) for a training sub-run, as :func:`_maintain_state`."""
    from .train import TrainConfig

    folder = Path(tcfg.out)
    saved, why = _saved(folder, TrainConfig)
    if saved is None:
        return "new", why
    diff = _differences(saved, tcfg, ("out",))
    if diff:
        return "new", f"its configuration differs in {'; '.join(diff)}"
    missing = [f for f in ("summary.json", "model.zip") if not (folder / f).is_file()]
    if missing:
        return "new", f"incomplete (no {', '.join(missing)})"
    return "done", ""


def _maintain_job(mcfg: MaintainConfig, state: str) -> dict:
    from sim_core.progress import QUIET_ENV_VAR
    import os

    from . import maintain

    os.environ[QUIET_ENV_VAR] = "1"
    return maintain.run(mcfg, overwrite=state == "new", resume=state == "resume", quiet=True)


def _train_job(tcfg) -> dict:
    from sim_core.progress import QUIET_ENV_VAR
    import os

    from . import train

    os.environ[QUIET_ENV_VAR] = "1"
    return train.run(tcfg, overwrite=True)


@dataclass
class _Job:
    name: str
    kind: str  # "maintain" | "train"
    config: Any  # the sub-run's config, or a function of the results of ``needs`` giving it
    cost: float  # estimated env steps
    needs: tuple = ()


def _say(quiet: bool, text: str) -> None:
    if not quiet:
        print(f"[maintenance baselines] {text}", file=sys.stderr, flush=True)


def _elapsed(s: float) -> str:
    s = int(round(s))
    return f"{s // 60} min {s % 60:02d} s" if s >= 60 else f"{s} s"


class _Scheduler:
    """Runs jobs in ``workers`` processes, longest first, each once the jobs it needs are done."""

    def __init__(self, workers: int, quiet: bool):
        self.workers, self.quiet = workers, quiet
        self.jobs: dict[str, _Job] = {}
        self.results: dict[str, dict] = {}
        self.total_cost = 0.0

    def add(self, job: _Job) -> None:
        self.jobs[job.name] = job

    def _state(self, job: _Job) -> tuple[str, str]:
        return _maintain_state(job.config) if job.kind == "maintain" else _train_state(job.config)

    def _finish_skipped(self, job: _Job) -> None:
        if job.kind == "maintain":
            self.results[job.name] = summarize(read_episodes(Path(job.config.out) / "episodes.csv"))
        else:
            self.results[job.name] = json.loads((Path(job.config.out) / "summary.json").read_text())

    def run(self) -> dict[str, dict]:
        pending = dict(self.jobs)
        total = sum(j.cost for j in pending.values())
        done_cost, t0 = 0.0, time.perf_counter()
        running: dict = {}
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(self.workers, mp_context=ctx) as ex:
            while pending or running:
                ready = sorted((j for j in pending.values() if all(n in self.results for n in j.needs)),
                               key=lambda j: -j.cost)  # fmt: skip
                for job in ready:
                    if len(running) >= self.workers:
                        break
                    del pending[job.name]
                    if callable(job.config):
                        job.config = job.config(self.results)
                    state, why = self._state(job)
                    if state == "done":
                        self._finish_skipped(job)
                        total -= job.cost
                        _say(self.quiet, f"{job.name}: complete with the same configuration, skipped")
                        continue
                    fn = _maintain_job if job.kind == "maintain" else _train_job
                    args = (job.config, state) if job.kind == "maintain" else (job.config,)
                    running[ex.submit(fn, *args)] = job
                    note = f" (resuming: {why})" if state == "resume" else (f" again: {why}" if why else "")
                    _say(self.quiet, f"{job.name}: started{note}")
                if not running:
                    if pending and not any(all(n in self.results for n in j.needs) for j in pending.values()):
                        raise RuntimeError(f"maintenance baselines: jobs wait for nothing that runs: {sorted(pending)}")
                    continue
                finished, _ = wait(list(running), return_when=FIRST_COMPLETED)
                for fut in finished:
                    job = running.pop(fut)
                    self.results[job.name] = fut.result()
                    done_cost += job.cost
                    el = time.perf_counter() - t0
                    left = f", about {_elapsed(el / done_cost * (total - done_cost))} left" if 0 < done_cost < total else ""
                    _say(self.quiet, f"{job.name}: done; {len(self.results)}/{len(self.jobs)} sub-runs, "
                                     f"{_elapsed(el)} elapsed{left}")  # fmt: skip
        return self.results


# -- the study ----------------------------------------------------------------------------------------------
RESULT_COLUMNS = ("policy", "kind", "train_seeds", "episodes", "cost_mean_keur", "cost_std_keur", "seed_spread_keur",
                  "cost_per_mgt_keur",
                  "maintenance_mean_keur", "traffic_mean_keur", "failure_mean_keur", "failures", "failure_rate",
                  *(f"{a}_mean" for a in ACTIONS), "mgt_reached_mean", "invalid_steps")  # fmt: skip
STUDY_FILES = ("config.json", "results.csv", "results.md", "tune.csv", "best_threshold.json", "baselines.png", "runs")
RESUME_FREE = ("out", "workers")


def _aggregate(name: str, kind: str, groups: Sequence[list[dict]], seeds: Sequence[int] = ()) -> dict:
    rows = [r for g in groups for r in g]
    s = summarize(rows)
    mean = lambda k: float(np.mean([float(r[k]) for r in rows]))  # noqa: E731
    per_seed = [float(np.mean([float(r["lifecycle_cost_keur"]) for r in g])) for g in groups]
    return {"policy": name, "kind": kind, "train_seeds": " ".join(map(str, seeds)), "episodes": len(rows),
            "cost_mean_keur": s["cost_mean_keur"], "cost_std_keur": s["cost_std_keur"],
            "seed_spread_keur": float(np.std(per_seed, ddof=1)) if len(per_seed) > 1 else 0.0,
            "cost_per_mgt_keur": float(np.mean([float(r["lifecycle_cost_keur"]) / float(r["mgt_reached"]) for r in rows])),
            "maintenance_mean_keur": mean("maintenance_keur"), "traffic_mean_keur": mean("traffic_keur"),
            "failure_mean_keur": mean("failure_keur"), "failures": s["failures"],
            "failure_rate": s["failures"] / len(rows), **{f"{a}_mean": s[f"{a}_mean"] for a in ACTIONS},
            "mgt_reached_mean": mean("mgt_reached"), "invalid_steps": int(sum(int(r["invalid_steps"]) for r in rows))}  # fmt: skip


def _csv(rows: Sequence[dict], columns: Sequence[str]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def _markdown(cfg: BaselinesConfig, rows: Sequence[dict], tuned: dict) -> str:
    head = ("| policy | lifecycle cost [k€] (mean ± sd) | per MGT reached [k€/MGT] | failures | MGT reached | grind | weld "
            "| tamp | pads |\n|---|---|---|---|---|---|---|---|---|\n")  # fmt: skip
    lines = []
    for r in rows:
        if r["kind"] == "model":
            continue
        label = r["policy"]
        if label == "threshold":
            label += f" (tuned: weld {_mm(tuned['weld_at_mm'])}, grind {_mm(tuned['grind_at_mm'])}, tamp {_mm(tuned['tamp_at_mm'])})"
        elif label == "interval":
            label += (f" (grind {_mgt(cfg.interval_grind_mgt)}, weld {_mgt(cfg.interval_weld_mgt)}, tamp "
                      f"{_mgt(cfg.interval_tamp_mgt)})")  # fmt: skip
        elif r["kind"] == "rl":
            label = f"{label.upper()} ({len(cfg.train_seeds)} seeds × {cfg.timesteps} steps; seed spread ± {r['seed_spread_keur']:.1f})"
        lines.append(f"| {label} | {r['cost_mean_keur']:.1f} ± {r['cost_std_keur']:.1f} | {r['cost_per_mgt_keur']:.2f} | "
                     f"{r['failures']}/{r['episodes']} | {r['mgt_reached_mean']:.0f} | "
                     f"{r['grind_mean']:.1f} | {r['weld_mean']:.1f} | {r['tamp_mean']:.1f} | {r['pads_mean']:.1f} |")  # fmt: skip
    foot = (f"\n{cfg.eval_episodes} evaluation episodes (seeds {cfg.eval_seed}–{cfg.eval_seed + cfg.eval_episodes - 1}) of "
            f"{cfg.horizon_mgt:g} MGT in steps of {cfg.step_mgt:g} MGT ({cfg.samples} sampled passages per update, "
            f"at most {cfg.max_updates} update(s) per step, {cfg.fidelity} fidelity); action counts are means per "
            f"episode; a failure ends the episode (its cost: the unplanned renewal, its possession, a penalty and 1 k€ per "
            f"MGT left to the horizon, CostModel.failure_cost); thresholds tuned on {cfg.tune_episodes} other episodes (seeds {cfg.tune_seed}–"
            f"{cfg.tune_seed + cfg.tune_episodes - 1}).\n")  # fmt: skip
    return head + "\n".join(lines) + "\n" + foot


def _mm(v) -> str:
    return "off" if v is None else f"≥ {v:g} mm"


def _mgt(v) -> str:
    return "off" if v is None else f"every {v:g} MGT"


def _plot(rows: Sequence[dict], episodes: dict[str, list[dict]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    main = [r for r in rows if r["kind"] != "model"]
    names = [r["policy"] for r in main]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    x = np.arange(len(main))
    ax.bar(x, [r["cost_mean_keur"] for r in main], yerr=[r["cost_std_keur"] for r in main], capsize=4,
           color="#9ab", edgecolor="k", label="mean ± sd")  # fmt: skip
    for i, n in enumerate(names):
        pts = [float(e["lifecycle_cost_keur"]) for e in episodes[n]]
        ax.plot(i + np.linspace(-0.2, 0.2, len(pts)), pts, "k.", ms=5, label="episodes" if i == 0 else None)
    ax.set_xticks(x, names)
    ax.set_ylabel("lifecycle cost [k€]")
    ax.set_title("Lifecycle cost per policy (evaluation episodes)")
    ax.legend()
    bottom = np.zeros(len(main))
    for part, color in (("maintenance", "#4a7"), ("traffic", "#48c"), ("failure", "#c54")):
        v = np.array([r[f"{part}_mean_keur"] for r in main])
        bx.bar(x, v, bottom=bottom, color=color, edgecolor="k", label=part)
        bottom += v
    bx.set_xticks(x, names)
    bx.set_ylabel("mean cost per episode [k€]")
    bx.set_title("Cost parts")
    bx.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(cfg: BaselinesConfig, *, overwrite: bool = False, resume: bool = False, quiet: bool = False) -> dict:
    """Run the study (module docstring); returns ``{"rows": results.csv's rows, "tuned": the tuned policy}``."""
    if resume:
        saved = read_saved_config(Path(cfg.out) / "config.json", BaselinesConfig, "--resume")
        new = to_data(cfg, tag=False)
        diff = [f"{k} ({saved.get(k)!r} saved, {v!r} now)" for k, v in new.items()
                if k not in RESUME_FREE and saved.get(k) != v]  # fmt: skip
        if diff:
            raise ParameterError(f"--resume {cfg.out}: the configuration differs from the saved one in {'; '.join(diff)}")
    with output_folder(cfg.out, overwrite=overwrite, resume=resume, files=STUDY_FILES) as out:
        write_atomic(out / "config.json", dumps(cfg, tag=False, indent=2))
        runs = out / "runs"
        base = _base(cfg)
        n_steps = int(np.ceil(cfg.horizon_mgt / cfg.step_mgt - 1e-9))
        sched = _Scheduler(cfg.workers, quiet)
        grid = threshold_grid(cfg.weld_grid_mm, cfg.grind_grid_mm, cfg.tamp_grid_mm)
        tune_names = []
        for p in grid:
            name = f"tune/{policy_label(p)}"
            tune_names.append((name, p))
            sched.add(_Job(name, "maintain", config_for(p, base, runs / name, episodes=cfg.tune_episodes,
                                                        seed=cfg.tune_seed), cfg.tune_episodes * n_steps))  # fmt: skip
        for algo in cfg.algos:
            for seed in cfg.train_seeds:
                t = f"train/{algo}-seed{seed}"
                sched.add(_Job(t, "train", _train_config(cfg, algo, seed, runs / t), cfg.timesteps))
                e = f"eval/{algo}-seed{seed}"
                sched.add(_Job(e, "maintain", lambda _, t=t, e=e: config_for(runs / t, base, runs / e),
                               cfg.eval_episodes * n_steps, (t,)))  # fmt: skip
        interval = Interval(cfg.interval_grind_mgt, cfg.interval_weld_mgt, cfg.interval_tamp_mgt)
        sched.add(_Job("eval/never", "maintain", config_for(Never(), base, runs / "eval/never"), cfg.eval_episodes * 5))
        sched.add(_Job("eval/interval", "maintain", config_for(interval, base, runs / "eval/interval"),
                       cfg.eval_episodes * n_steps))  # fmt: skip
        tuned_box: dict = {}

        def tuned_config(results: dict) -> MaintainConfig:
            tuned_box["policy"] = min((p for _, p in tune_names),  # the lowest mean cost, the first of equals
                                      key=lambda p: results[f"tune/{policy_label(p)}"]["cost_mean_keur"])  # fmt: skip
            return config_for(tuned_box["policy"], base, runs / "eval/threshold")

        sched.add(_Job("eval/threshold", "maintain", tuned_config, cfg.eval_episodes * n_steps,
                       tuple(n for n, _ in tune_names)))  # fmt: skip

        _say(quiet, f"{len(sched.jobs)} sub-runs in {runs} with {cfg.workers} process(es): {len(grid)} threshold "
                    f"candidates × {cfg.tune_episodes} episodes, {len(cfg.algos)} algorithms × {len(cfg.train_seeds)} "
                    f"seeds × {cfg.timesteps} steps, {3 + len(cfg.algos) * len(cfg.train_seeds)} evaluations × "
                    f"{cfg.eval_episodes} episodes of ≤ {n_steps} steps")  # fmt: skip
        results = sched.run()
        tune_rows = [{"candidate": n.split("/", 1)[1], **p.to_dict(), **results[n]} for n, p in tune_names]
        write_atomic(out / "tune.csv", _csv(tune_rows, list(tune_rows[0])))
        tuned = tuned_box["policy"].to_dict()
        write_atomic(out / "best_threshold.json", json.dumps(tuned, indent=2, allow_nan=False))
        episodes = {n: read_episodes(runs / "eval" / n / "episodes.csv") for n in ("never", "interval", "threshold")}
        rows = [_aggregate(n, "baseline", [episodes[n]]) for n in ("never", "interval", "threshold")]
        for algo in cfg.algos:
            groups = [read_episodes(runs / "eval" / f"{algo}-seed{s}" / "episodes.csv") for s in cfg.train_seeds]
            rows.append(_aggregate(algo, "rl", groups, cfg.train_seeds))
            episodes[algo] = [r for g in groups for r in g]
            for s, g in zip(cfg.train_seeds, groups):
                rows.append(_aggregate(f"{algo}-seed{s}", "model", [g], (s,)))
        write_atomic(out / "results.csv", _csv(rows, RESULT_COLUMNS))
        write_atomic(out / "results.md", _markdown(cfg, rows, tuned))
        _plot(rows, episodes, out / "baselines.png")
    return {"rows": rows, "tuned": tuned}

"""Black-box optimisation of the crossing design.

    python -m agents.optimize --method {cma,optuna,de,random} --design {wing_rail,pad_stiffness,both,nose,...}
                              --budget N --seed S --out DIR [--scenarios robust|reference] [--fidelity default]
                              [--stretch paper|short] [--impact nose|peak] [--workers 2 | --dask [ADDRESS]]
                              [--n-control 6] [--precompute-pads] [--overwrite] [--quiet]
                              [--objective passage|lifecycle [--mgt 30] [--damage-samples 4]]
    python -m agents.optimize --resume DIR          # continue an interrupted run
    python -m agents.optimize --config FILE [...]   # re-run a saved config.json (flags override)

Writes ``DIR/history.csv`` (every evaluation, appended as it finishes: the design in the unit box and in
physical units — offsets in mm, pad stiffness in kN/mm — objective, best so far, and every entry of the
objective's info: impact ratios, feasibility, ...), ``DIR/best.json`` (the best design in SI units, its objective
and the nominal design's, the comparison table; ``"complete": false`` and the best so far when the run was
stopped), ``DIR/comparison.csv``, ``DIR/history.png``, ``DIR/profiles.png``, ``DIR/force_traces.png`` and
``DIR/config.json``. An existing non-empty ``DIR`` is refused unless ``--overwrite``. Ctrl-C (exit status 130)
or a failing evaluation (exit status 1) keeps every finished evaluation; ``--resume DIR`` continues the run
(the recorded evaluations are replayed through the optimiser, not evaluated again) to the same history as an
uninterrupted one. Progress (evaluations, best so far, time) goes to stderr unless ``--quiet``. The objective
is :class:`crossing_env.DesignObjective` — exactly the env's −reward — evaluated in parallel local processes (default), or on a Dask cluster (``--dask``; a local cluster when no
address is given). Same seed, same history.

``--objective lifecycle`` scores each design by its life instead of its first passage
(:mod:`crossing_env.lifecycle`): ``--mgt`` MGT (default 30) of the damage loop without maintenance, priced by
:class:`crossing_env.costs.CostModel`, in k€/MGT; its passages come from the damage loop's traffic and stretch,
so ``--scenarios``, ``--stretch``, ``--aggregate worst`` and ``--impact peak`` are refused with it. One
evaluation takes tens of seconds at ``fast`` (12–14 updates of ``--damage-samples`` passages at 30 MGT); the history
records each one's terms, the MGT, updates and passages it computed. ``comparison.csv`` then compares the first
passage of the best and the nominal design in the reference case.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import ExitStack
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from sim_core.outputs import output_folder
from sim_core.progress import QUIET_ENV_VAR, quiet as no_notices
from sim_core.serialize import dumps, to_data
from sim_core.validate import ParameterError, require_choice, require_finite, require_int

from crossing_env.evaluate import IMPACT_LOADS

from .optimizers import OPTIMIZERS, Bounds, EvaluationError, HistoryFile, OptimizerError, make_optimizer
from .optimizers.base import jsonable

from ._cli import (
    RunFailed,
    RunInterrupted,
    add_output_arguments,
    add_simulation_arguments,
    config_from_args,
    new_parser,
    precompute_pads_if_asked,
    run_main,
    validate_simulation_fields,
)

SCENARIOS = ("robust", "reference")
OBJECTIVE_CHOICES = ("passage", "lifecycle")  # crossing_env.evaluate.OBJECTIVES (tested equal)
DEFAULT_MGT = 30.0  # the lifecycle objective's horizon unless --mgt (crossing_env.LifecycleSettings' default)
DEFAULT_DAMAGE_SAMPLES = 4  # sampled passages per damage update unless --damage-samples


@dataclass(frozen=True)
class OptimizeConfig:
    method: str = "cma"
    design: str = "wing_rail"
    budget: int = 60
    seed: int = 0
    out: str = "results/optimize"
    scenarios: str | None = None  # None: "robust" for the passage objective, none for the lifecycle one
    aggregate: str = "mean"
    impact: str = "nose"  # the load scored: the nose impact, or "peak" (wing-rail peaks included)
    fidelity: str = "default"
    stretch: str | None = None  # None: "paper" for the passage objective, the damage loop's for the lifecycle one
    n_control: int = 6
    batch_size: int | None = None
    workers: int = 2
    dask: str | None = None  # "" = local cluster, else a scheduler address
    plots: bool = True
    precompute_pads: bool = False
    objective: str = "passage"  # or "lifecycle" (crossing_env.lifecycle)
    mgt: float | None = None  # lifecycle: the horizon [MGT] (None: DEFAULT_MGT); passage: must be None
    damage_samples: int | None = None  # lifecycle: passages per damage update (None: DEFAULT_DAMAGE_SAMPLES)

    def __post_init__(self):
        from crossing_env.evaluate import OBJECTIVES

        require_choice("method", self.method, tuple(sorted(OPTIMIZERS)))
        require_int("budget", self.budget, minimum=1)
        require_choice("objective", self.objective, OBJECTIVES)
        if self.objective == "passage":
            for name in ("mgt", "damage_samples"):
                if getattr(self, name) is not None:
                    raise ParameterError(f"{name} is for objective 'lifecycle' (the passage objective scores the first "
                                         f"passage), got {getattr(self, name)!r}")  # fmt: skip
            if self.scenarios is None:
                object.__setattr__(self, "scenarios", "robust")
            if self.stretch is None:
                object.__setattr__(self, "stretch", "paper")
            validate_simulation_fields(self, SCENARIOS)
        else:
            why = "the lifecycle objective's passages come from the damage loop's traffic and stretch"
            for name, value, allowed in (("scenarios", self.scenarios, None), ("stretch", self.stretch, None),
                                         ("aggregate", self.aggregate, "mean"), ("impact", self.impact, "nose")):
                if value != allowed:
                    raise ParameterError(f"{name} {value!r} is for objective 'passage' ({why}); leave it out with "
                                         f"objective 'lifecycle'")  # fmt: skip
            object.__setattr__(self, "mgt", DEFAULT_MGT if self.mgt is None else self.mgt)
            object.__setattr__(self, "damage_samples", DEFAULT_DAMAGE_SAMPLES if self.damage_samples is None
                               else self.damage_samples)  # fmt: skip
            mgt = require_finite("mgt", self.mgt)
            if not 0.0 < mgt <= 2000.0:
                raise ParameterError(f"mgt must lie in (0, 2000] MGT, got {mgt:g} MGT")
            require_int("damage_samples", self.damage_samples, minimum=2)
            require_choice("fidelity", self.fidelity, ("fast", "default", "paper"))
            validate_simulation_fields(dataclasses.replace(self, objective="passage", mgt=None, damage_samples=None,
                                                           scenarios="robust", stretch="paper"), SCENARIOS)  # fmt: skip
        require_choice("aggregate", self.aggregate, ("mean", "worst"))
        require_choice("impact", self.impact, IMPACT_LOADS)
        require_int("workers", self.workers, minimum=1)
        if self.batch_size is not None:
            require_int("batch_size", self.batch_size, minimum=1)


def objective_for(cfg: OptimizeConfig):
    from crossing_env import DesignObjective, DesignSpace, LifecycleSettings, PassageSettings, RewardWeights
    from crossing_env.evaluate import STRETCHES

    space = DesignSpace(cfg.design, n_control=cfg.n_control)
    if cfg.objective == "lifecycle":
        # the damage samples' seed stays LifecycleSettings' (0): every optimiser seed minimises the same function
        lc = LifecycleSettings(mgt=cfg.mgt, samples=cfg.damage_samples, fidelity=cfg.fidelity)
        return DesignObjective(space, objective="lifecycle", lifecycle=lc)
    x0, dist = STRETCHES[cfg.stretch]
    return DesignObjective(space, scenarios=cfg.scenarios, settings=PassageSettings(cfg.fidelity, x0, dist),
                           aggregate=cfg.aggregate, weights=RewardWeights(impact=cfg.impact))  # fmt: skip


#: Fields of the configuration that do not change the history: a run may be resumed with other values.
RESUME_FREE_FIELDS = ("out", "workers", "dask", "plots", "precompute_pads")
#: The files a run writes in its folder (removed first by ``--overwrite``).
OUTPUT_FILES = ("config.json", "history.csv", "history.csv.tmp", "best.json", "comparison.csv", "history.png",
                "profiles.png", "force_traces.png")  # fmt: skip


def batch_size_of(cfg: OptimizeConfig) -> int | None:
    """The evaluations per batch: ``batch_size`` if given; CMA-ES: its own population size (None); the others:
    enough to keep every worker busy (at least 4)."""
    if cfg.batch_size is not None:
        return cfg.batch_size
    return None if cfg.method == "cma" else max(cfg.workers, 4)


def design_columns(space) -> tuple[tuple[str, ...], Callable[[np.ndarray], list[float]]]:
    """The history's columns of a design in physical units, lever by lever (:mod:`crossing_env.levers`): height
    offsets in mm (``"<lever coordinate name> [mm]"``), the pad stiffness in kN/mm; and the function giving
    them for a point of the unit box."""
    names: list[str] = []
    getters: list[Callable] = []
    for lv in space.levers:
        field_name = getattr(lv, "offsets_field", "")
        if field_name:  # a height lever (wing rail, nose): offsets [m]
            for k, n in enumerate(lv.names()):
                names.append(f"{n} [mm]")
                getters.append(lambda d, f=field_name, k=k, dim=lv.dim: 1e3 * (getattr(d, f) or (0.0,) * dim)[k])
        elif lv.name == "pad_stiffness":
            names.append("pad_stiffness [kN/mm]")
            getters.append(lambda d: d.pad_stiffness / 1e6)
        else:  # pragma: no cover - a new lever must say its unit here
            raise TypeError(f"design_columns: no physical unit known for the lever {lv.name!r}")

    def values(x: np.ndarray) -> list[float]:
        d = space.to_design(np.asarray(x, float))
        return [float(g(d)) for g in getters]

    return tuple(names), values


def resume_differences(saved: dict, cfg: OptimizeConfig) -> list[str]:
    """The fields in which ``cfg`` differs from a saved configuration in a way that changes the history
    (everything but :data:`RESUME_FREE_FIELDS`; the effective batch size counts, not ``workers``)."""
    new = to_data(cfg, tag=False)
    diff = [f"{k} ({saved.get(k)!r} saved, {new[k]!r} now)" for k in new
            if k not in RESUME_FREE_FIELDS and k != "batch_size" and saved.get(k, new[k]) != new[k]]  # fmt: skip
    try:
        old_batch = batch_size_of(OptimizeConfig(**{**new, **{k: v for k, v in saved.items() if k in new}}))
    except (ParameterError, TypeError):
        old_batch = saved.get("batch_size")
    if old_batch != batch_size_of(cfg):
        diff.append(f"batch size ({old_batch!r} saved, {batch_size_of(cfg)!r} now; it follows --workers unless "
                    f"--batch-size is given)")  # fmt: skip
    return diff


def _elapsed(seconds: float) -> str:
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    return f"{s // 60} min {s % 60:02d} s" if s < 3600 else f"{s // 3600} h {s % 3600 // 60:02d} min"


class Progress:
    """Progress lines on ``stream`` (stderr): evaluations done / total, the best so far, the time elapsed and
    an estimate of the time left — after the first evaluation, then at most one line every ``interval``
    seconds, and after the last."""

    def __init__(self, label: str, total: int, done: list, *, stream=None, enabled: bool = True,
                 interval: float = 10.0):  # fmt: skip
        self.label, self.total, self.enabled, self.interval = label, total, enabled, interval
        self.stream = stream if stream is not None else sys.stderr
        self.replayed = len(done)
        self.done = len(done)
        self.best = min(done, key=lambda e: (e.value, e.index)) if done else None
        self.t0 = time.perf_counter()
        self._last = -math.inf

    def say(self, text: str) -> None:
        if self.enabled:
            print(f"[{self.label}] {text}", file=self.stream, flush=True)

    def __call__(self, e) -> None:
        self.done += 1
        if self.best is None or (e.value, e.index) < (self.best.value, self.best.index):
            self.best = e
        now = time.perf_counter()
        if now - self._last < self.interval and self.done < self.total and self.done > self.replayed + 1:
            return
        self._last = now
        el = now - self.t0
        new = self.done - self.replayed
        left = ""
        if self.done < self.total and new >= 3:  # an estimate once a few evaluations are timed
            left = f", about {_elapsed(el / new * (self.total - self.done))} left"
        self.say(f"{self.done}/{self.total} evaluations, best {self.best.value:.4f} (evaluation "
                 f"{self.best.index + 1}), {_elapsed(el)} elapsed{left}")  # fmt: skip


def _ignore_sigint(quiet: bool = False) -> None:  # worker processes: Ctrl-C is for the main process, which stops them
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if quiet:  # --quiet: no cold-model notices from the workers either
        os.environ[QUIET_ENV_VAR] = "1"


def _stop_workers(ex) -> None:
    """Stop a process pool now: cancel what has not started, terminate the running evaluations."""
    ex.shutdown(wait=False, cancel_futures=True)
    for proc in list((getattr(ex, "_processes", None) or {}).values()):
        proc.terminate()


def _best_payload(cfg: OptimizeConfig, obj, evaluations, wall: float) -> dict:
    best = min(evaluations, key=lambda e: (e.value, e.index))
    return {"method": cfg.method, "design_mode": cfg.design, "seed": cfg.seed, "budget": cfg.budget,
            "evaluations": len(evaluations), "best_index": best.index, "best_objective": best.value,
            "best_unit": list(map(float, best.x)), "best_design": obj.space.to_design(best.x).to_dict(),
            "best_info": jsonable({k: v for k, v in best.info.items() if k != "design"}), "wall_time_s": wall,
            "evaluations_to_best": best.index + 1}  # fmt: skip


def _what_is_evaluated(cfg: OptimizeConfig, obj) -> str:
    """What one evaluation computes, for the progress line."""
    if cfg.objective == "lifecycle":
        lc = obj.lifecycle
        return (f"a {lc.mgt:g}-MGT life each (the damage loop without maintenance: updates of {lc.samples} sampled "
                f"passages, each a few seconds; tens of seconds per evaluation)")  # fmt: skip
    return f"{len(obj.scenarios)} passage(s) each"


def _comparison_scenarios(cfg: OptimizeConfig, obj):
    """The operating points of ``comparison.csv``: the objective's; the lifecycle objective has none, its best
    design's first passage is compared in the paper's reference case."""
    return obj.scenarios if cfg.objective == "passage" else "reference"


def _comparison_settings(cfg: OptimizeConfig, obj):
    from crossing_env import PassageSettings

    return obj.settings if cfg.objective == "passage" else PassageSettings(cfg.fidelity)


def _earlier_wall_time(best_json: Path) -> float:
    """The wall time [s] an interrupted run had spent (its best.json), 0 when it wrote none."""
    try:
        return float(json.loads(best_json.read_text()).get("wall_time_s") or 0.0)
    except (OSError, ValueError, TypeError, AttributeError):
        return 0.0


def _write_json(path: Path, payload: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(dumps(payload, tag=False, indent=2))
    tmp.replace(path)


def _stopped(cfg, obj, out: Path, evaluations, wall: float, why: str) -> str:
    """Write best.json of a stopped run (``complete: false``) and say what was kept."""
    kept = f"{len(evaluations)} of {cfg.budget} evaluations kept in {out / 'history.csv'}"
    if evaluations:
        payload = {"complete": False, "stopped": why, **_best_payload(cfg, obj, evaluations, wall)}
        _write_json(out / "best.json", payload)
        kept += f", the best so far ({payload['best_objective']:.4f}) in {out / 'best.json'}"
    return f"{kept}; continue with: python -m agents.optimize --resume {out}"


def run(cfg: OptimizeConfig, *, overwrite: bool = False, resume: bool = False, quiet: bool = False) -> dict:
    """Run the optimisation and write its files; returns the content of ``best.json``.

    Every evaluation is appended to ``history.csv`` as it finishes. ``overwrite``: an existing non-empty
    ``cfg.out`` is replaced (else refused, :mod:`sim_core.outputs`). ``resume``: continue the run in ``cfg.out``
    — its ``config.json`` must agree with ``cfg`` (:func:`resume_differences`, refused naming the fields) and
    its recorded evaluations are replayed through the optimiser, not evaluated again, so the history is the one
    of an uninterrupted run. SIGINT → ``best.json`` of the evaluations so far (``complete: false``) and
    :class:`RunInterrupted`; an evaluation that raises → the same and :class:`RunFailed`. ``quiet``: no
    progress lines on stderr.
    """
    from crossing_env import Design

    from . import evaluation
    from .distributed import dask_executor

    obj = objective_for(cfg)  # every argument is checked before the folder is touched
    names = tuple(f"u{i}" for i in range(obj.dim))
    bounds = Bounds(tuple(-np.ones(obj.dim)), tuple(np.ones(obj.dim)), names)
    batch = batch_size_of(cfg)
    if resume:
        from ._cli import read_saved_config

        saved = read_saved_config(Path(cfg.out) / "config.json", OptimizeConfig, "--resume")
        diff = resume_differences(saved, cfg)
        if diff:
            raise ParameterError(f"--resume {cfg.out}: the configuration differs from the saved one in "
                                 f"{'; '.join(diff)}")  # fmt: skip
    physical_names, physical = design_columns(obj.space)
    with no_notices(quiet), output_folder(cfg.out, overwrite=overwrite, resume=resume, files=OUTPUT_FILES) as out:
        hist = HistoryFile(out / "history.csv", names, physical_names, physical, skip_info=("design",))
        earlier_wall = 0.0  # a resumed run's wall time counts the interrupted part too (its best.json says it)
        if resume:
            replay = list(hist.load())
            earlier_wall = _earlier_wall_time(out / "best.json")
        else:
            (out / "config.json").write_text(dumps(cfg, tag=False, indent=2))
            replay = list(hist.start().evaluations)  # a copy: the history file's list grows as evaluations finish
        progress = Progress(f"optimize {cfg.method}", cfg.budget, replay, enabled=not quiet)
        progress.say(f"{cfg.budget} evaluations of {_what_is_evaluated(cfg, obj)} at {cfg.fidelity} fidelity"
                     + (f"; {len(replay)} replayed from {hist.path}" if resume else "") + f"; history in {hist.path}")
        precompute_pads_if_asked(cfg, workers=cfg.workers)

        def record(e):
            hist.append(e)
            progress(e)

        t0 = time.perf_counter() - earlier_wall
        with ExitStack() as stack:
            if cfg.dask is not None:
                ex = stack.enter_context(dask_executor(cfg.dask or None, n_workers=cfg.workers))
            elif cfg.workers > 1:
                ex = stack.enter_context(ProcessPoolExecutor(cfg.workers, initializer=_ignore_sigint,
                                                             initargs=(quiet,)))  # fmt: skip
            else:
                ex = None
            try:
                history = make_optimizer(cfg.method).run(obj, bounds, cfg.budget, seed=cfg.seed, executor=ex,
                                                         batch_size=batch, replay=replay,
                                                         on_evaluation=record)  # fmt: skip
            except KeyboardInterrupt:
                if isinstance(ex, ProcessPoolExecutor):
                    _stop_workers(ex)
                raise RunInterrupted(_stopped(cfg, obj, out, hist.evaluations, time.perf_counter() - t0,
                                              "interrupted")) from None  # fmt: skip
            except EvaluationError as exc:
                if isinstance(ex, ProcessPoolExecutor):
                    _stop_workers(ex)
                msg = _stopped(cfg, obj, out, hist.evaluations, time.perf_counter() - t0, f"error: {exc}")
                raise RunFailed(f"{exc}\n{msg}") from exc
        wall = time.perf_counter() - t0
        try:
            best = history.best
            best_design = obj.space.to_design(best.x)
            nominal = Design()
            nominal_value, nominal_info = obj(obj.space.to_unit(nominal))
            cmp = evaluation.compare(best_design, _comparison_scenarios(cfg, obj),
                                     settings=_comparison_settings(cfg, obj), nominal=nominal)  # fmt: skip
            cmp.to_csv(out / "comparison.csv")
            payload = {
                "complete": True, **_best_payload(cfg, obj, history.evaluations, wall),
                "replayed_evaluations": len(replay),
                "nominal_objective": float(nominal_value),
                "objective_change_percent": 100 * (best.value / nominal_value - 1),
                "comparison": cmp.summary(),
            }  # fmt: skip
            if cfg.objective == "lifecycle":
                payload["objective"] = "lifecycle"
                payload["objective_unit"] = "kEUR/MGT"
                payload["nominal_info"] = jsonable({k: v for k, v in nominal_info.items() if k != "design"})
            _write_json(out / "best.json", payload)
            if cfg.plots:
                designs = {"nominal": nominal, f"best ({cfg.method})": best_design}
                evaluation.plot_history(history.values, out / "history.png",
                                        f"{cfg.method} on {cfg.design} ({cfg.scenarios} scenarios)"
                                        if cfg.objective == "passage" else
                                        f"{cfg.method} on {cfg.design} (lifecycle, {cfg.mgt:g} MGT)",
                                        nominal_value, **({} if cfg.objective == "passage" else
                                                          {"ylabel": "lifecycle cost [kEUR/MGT]"}))  # fmt: skip
                evaluation.plot_profiles(designs, out / "profiles.png")
                evaluation.plot_force_traces(designs, out / "force_traces.png", settings=_comparison_settings(cfg, obj))
        except KeyboardInterrupt:  # all evaluations are done: only the comparison and the figures are missing
            raise RunInterrupted(_stopped(cfg, obj, out, history.evaluations, wall, "interrupted after the last "
                                          "evaluation")) from None  # fmt: skip
    return payload


def build_parser(prog: str = "python -m agents.optimize") -> argparse.ArgumentParser:
    ap = new_parser(prog, __doc__)
    ap.add_argument("--method", required=True, choices=sorted(OPTIMIZERS),
                    help="optimiser: CMA-ES (cma), TPE (optuna), differential evolution (de) or random search")
    ap.add_argument("--budget", type=int, required=True, help="number of design evaluations")
    ap.add_argument("--out", required=True, help="output folder")
    add_simulation_arguments(ap, scenarios=SCENARIOS, default_scenarios="robust")
    ap.add_argument("--objective", default="passage", choices=OBJECTIVE_CHOICES,
                    help="what a design is judged by: its first passage (the impact over the scenarios) or its life "
                         "(--mgt MGT of damage without maintenance, priced in kEUR/MGT: crossing_env.lifecycle)")
    ap.add_argument("--mgt", type=float, default=None,
                    help="lifecycle objective: the horizon in MGT, above 0 and at most 2000 (default: 30)")
    ap.add_argument("--damage-samples", type=int, default=None,
                    help="lifecycle objective: sampled passages per damage update, >= 2 (default: 4)")
    for action in ap._actions:  # the passage objective's defaults; the lifecycle objective has none
        if action.dest in ("scenarios", "stretch"):
            action.help += (f" (default: {action.default}; not with --objective lifecycle, whose passages come from "
                            f"the damage loop's traffic and stretch)")  # fmt: skip
            action.default = None
    ap.add_argument("--aggregate", default="mean", choices=("mean", "worst"),
                    help="objective over the scenarios: their mean or the worst one")
    ap.add_argument("--impact", default="nose", choices=IMPACT_LOADS,
                    help="the load scored: the nose impact or the zone's peak (wing-rail peaks included)")
    ap.add_argument("--batch-size", type=int, default=None,
                    help="evaluations per batch (default: CMA-ES its population, the others max(workers, 4))")
    ap.add_argument("--workers", type=int, default=2, help="parallel processes (local) or Dask workers")
    ap.add_argument("--dask", nargs="?", const="", default=None, metavar="ADDRESS",
                    help="evaluate on a Dask cluster (a local one when no address is given; default: local processes)")
    ap.add_argument("--no-plots", action="store_true", help="write no figures")
    add_output_arguments(ap, resume=True, quiet=True)
    return ap


def main(argv=None, prog: str = "python -m agents.optimize") -> int:
    def report(cfg, res):
        return (f"{cfg.method}: best objective {res['best_objective']:.4f} (nominal {res['nominal_objective']:.4f}, "
                f"{res['objective_change_percent']:+.1f} %) after {res['evaluations']} evaluations in "
                f"{res['wall_time_s']:.0f} s; files in {cfg.out}")  # fmt: skip

    return run_main("agents.optimize", build_parser(prog), argv,
                    lambda a: config_from_args(OptimizeConfig, a, plots=not a.no_plots), run, report,
                    (ParameterError, OptimizerError), config_cls=OptimizeConfig, inverse={"plots": "no_plots"},
                    options=lambda a: {"overwrite": a.overwrite, "resume": a.resume is not None,
                                       "quiet": a.quiet})  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())

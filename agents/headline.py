"""The project's headline study: every optimiser and RL agent redesigns the wing rail for the representative
scenario set at the same simulation budget, and the designs found are verified at a higher fidelity.

    python -m agents.headline --out results/headline [--budget 80] [--seeds 0,1,2] [--rl-seeds 0]
                              [--fidelity fast] [--verify-fidelity default] [--methods cma,optuna,de,random]
                              [--algos ppo,sac] [--workers 2 | --dask [ADDRESS]] [--reuse] [--overwrite]
                              [--config FILE] [--quiet]

Protocol (multi-fidelity, as design offices do: search cheaply, confirm carefully):

1. Search. Each black-box optimiser (``agents.optimize``), once per seed of ``seeds``, gets ``budget`` evaluations of
   :class:`crossing_env.DesignObjective` — the mean over :data:`crossing_env.ROBUST_SET` (9 passages: 80 / 100 /
   120 km/h × S1002 / hollow 2 mm / hollow 4 mm × Δy in a Latin square) of impact load / static load, plus the
   manufacturability penalty — at ``fidelity``. Each RL agent (``agents.train``) trains on the one-shot env with
   ``scenarios="robust"`` for ``budget`` timesteps, once per seed of ``rl_seeds``: every timestep is one design
   scored on the same 9 passages, so the simulation budget is equal (``9 × budget`` passages per run). For RL
   two designs are reported: the final policy's deterministic action, and the best design it tried while
   training.
2. Verify. The nominal crossing and every design found are simulated on the 9 scenarios at
   ``verify_fidelity``; the table reports, per agent and kind of design, the mean ± standard deviation over the
   seeds (and the range) of the mean and worst-case nose impact and their change vs nominal.

Writes, under ``DIR``: one sub-folder per agent and seed (``cma/seed1/``: its own history/model files),
``headline.csv`` (one row per run), ``headline.md`` (the table over seeds), ``scenarios.md`` (per-scenario impact
loads of the best design and the nominal one), ``history.png`` (best objective so far vs simulated passages:
the mean over seeds and its range, every agent), ``profiles.png`` (the wing-rail corrections found),
``force_traces.png`` (nominal vs best design, reference case, verify fidelity), ``headline.json`` and
``config.json``. Same seeds → same numbers (wall times aside). An existing non-empty ``DIR`` is refused unless
``--overwrite`` or ``--reuse`` (keep finished agent runs of the same configuration, resume an interrupted
optimiser run; an agent's sub-folder of another configuration or incomplete is run again, saying so on stderr
with the fields that differ, saved vs now); ``--config FILE`` re-runs a saved ``config.json``. Progress goes to
stderr unless ``--quiet``.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim_core.outputs import output_folder
from sim_core.serialize import dumps, to_data
from sim_core.validate import ParameterError, require_choice, require_int
from sim_core.fidelity import FIDELITY

from ._cli import STRETCH_NAMES, RunInterrupted, add_output_arguments, comma_list, new_parser, run_main
from .optimizers import OPTIMIZERS
from .rl.factory import ALGOS


@dataclass(frozen=True)
class HeadlineConfig:
    out: str = "results/headline"
    budget: int = 80  # design evaluations per run, each over the 9 robust scenarios
    seeds: tuple[int, ...] = (0, 1, 2)  # of every optimiser
    rl_seeds: tuple[int, ...] = (0,)  # of every RL agent
    fidelity: str = "fast"  # of the search
    verify_fidelity: str = "default"
    methods: tuple[str, ...] = ("cma", "optuna", "de", "random")
    algos: tuple[str, ...] = ("ppo", "sac")
    stretch: str = "paper"
    n_control: int = 6
    workers: int = 2
    dask: str | None = None
    reuse: bool = False  # keep an agent's earlier search in DIR when its configuration is the same

    def __post_init__(self):
        require_int("budget", self.budget, minimum=2)
        for name in ("seeds", "rl_seeds"):
            vals = getattr(self, name)
            for v in vals:
                require_int(name, v, minimum=0)
            if len(set(vals)) != len(vals):
                raise ParameterError(f"{name} must not repeat a seed, got {vals}")
        if self.methods and not self.seeds:
            raise ParameterError("seeds: give at least one seed for the optimisers")
        if self.algos and not self.rl_seeds:
            raise ParameterError("rl_seeds: give at least one seed for the RL agents")
        require_choice("fidelity", self.fidelity, tuple(sorted(FIDELITY)))
        require_choice("verify_fidelity", self.verify_fidelity, tuple(sorted(FIDELITY)))
        for m in self.methods:
            require_choice("methods", m, tuple(sorted(OPTIMIZERS)))
        for a in self.algos:
            require_choice("algos", a, ALGOS)
        for name in ("methods", "algos"):  # each agent once: a repeat would map onto the same runs' folders
            vals = getattr(self, name)
            if len(set(vals)) != len(vals):
                raise ParameterError(f"{name} must not repeat an agent, got {vals}")
        if not (self.methods or self.algos):
            raise ParameterError("methods/algos: give at least one agent")
        require_choice("stretch", self.stretch, ("paper", "short"))
        require_int("n_control", self.n_control, minimum=1)
        require_int("workers", self.workers, minimum=1)


@dataclass
class _Found:
    agent: str
    seed: int
    kind: str  # "optimiser best", "policy", "best tried"
    unit: np.ndarray
    search_objective: float
    evaluations_to_best: int | None
    wall_time_s: float
    curve: np.ndarray  # best objective so far after each design evaluation
    evaluations: int = 0  # design evaluations actually spent (PPO collects whole rollouts)


def _not_reusable(sub: Path, config, files: tuple[str, ...], ignore: tuple[str, ...] = ()) -> str | None:
    """Why the earlier run in ``sub`` cannot be kept — no readable config.json, the fields whose saved values
    differ from ``config``'s (apart from ``ignore``: ``field (saved, now)``), or the files it lacks — or None when
    it has the same configuration and all its ``files``."""
    try:
        old = json.loads((sub / "config.json").read_text())
    except (OSError, json.JSONDecodeError):
        return "incomplete (no readable config.json)"
    if not isinstance(old, dict):
        return "incomplete (no readable config.json)"
    new = to_data(config, tag=False)
    diff = [f"{k} ({old.get(k)!r} saved, {new.get(k)!r} now)" for k in sorted(set(old) | set(new))
            if k not in ignore and old.get(k) != new.get(k)]  # fmt: skip
    if diff:
        return f"its configuration differs in {'; '.join(diff)}"
    missing = [f for f in files if not (sub / f).exists()]
    return f"incomplete (no {', '.join(missing)})" if missing else None


def _rerun_notice(quiet: bool, sub: Path, why: str) -> None:
    """With --reuse: say on stderr which earlier sub-run is run again and why (never silently)."""
    _say(quiet, f"--reuse: running {sub} again: {why}")


def _run_optimiser(cfg: HeadlineConfig, method: str, seed: int, *, overwrite: bool = False,
                   quiet: bool = False) -> _Found:  # fmt: skip
    from .optimize import OptimizeConfig, resume_differences, run

    sub = Path(cfg.out) / method / f"seed{seed}"
    oc = OptimizeConfig(method=method, design="wing_rail", budget=cfg.budget, seed=seed, out=str(sub),
                        scenarios="robust", fidelity=cfg.fidelity, stretch=cfg.stretch, n_control=cfg.n_control,
                        workers=cfg.workers, dask=cfg.dask, plots=True)  # fmt: skip
    p = None
    try:
        diff = resume_differences(json.loads((sub / "config.json").read_text()), oc)
        why = f"its configuration differs in {'; '.join(diff)}" if diff else None
    except (OSError, ValueError, AttributeError):
        diff, why = None, "incomplete (no readable config.json)"
    same = diff == []
    if same and not (sub / "history.csv").exists():
        why = "incomplete (no history.csv)"
    if cfg.reuse and why is not None and sub.exists():
        _rerun_notice(quiet, sub, why)
    if cfg.reuse and same and (sub / "history.csv").exists():  # the same history: keep it, or continue it
        done = json.loads((sub / "best.json").read_text()) if (sub / "best.json").exists() else {"complete": False}
        if done.get("complete", True):
            p = done
        else:  # a stopped run: continue it to the same history
            try:
                p = run(oc, resume=True, quiet=quiet)
            except ParameterError as exc:  # e.g. another batch size now: run it again
                _say(quiet, f"cannot resume {sub} ({exc}); running it again")
    if p is None:  # with --reuse, a sub-folder of another configuration is run again
        p = run(oc, overwrite=overwrite or cfg.reuse, quiet=quiet)
    with (sub / "history.csv").open() as fh:
        curve = np.array([float(r["best_so_far"]) for r in csv.DictReader(fh)])
    return _Found(method, seed, "optimiser best", np.asarray(p["best_unit"]), p["best_objective"],
                  p["evaluations_to_best"], p["wall_time_s"], curve, p["evaluations"])  # fmt: skip


def _monitor_curve(logs: Path) -> np.ndarray:
    """Best objective (−reward) so far over the training episodes of all envs, in wall-clock order."""
    eps = []
    for f in sorted(logs.glob("monitor_*.monitor.csv")):
        lines = f.read_text().splitlines()[1:]  # a JSON header line first
        eps += [(float(r["t"]), -float(r["r"])) for r in csv.DictReader(lines)]
    eps.sort()
    return np.minimum.accumulate(np.array([v for _, v in eps])) if eps else np.array([])


def _run_rl(cfg: HeadlineConfig, algo: str, seed: int, *, overwrite: bool = False, quiet: bool = False) -> list[_Found]:
    from crossing_env import CrossingDesignEnv

    from .rl.policy import act, load_policy
    from .train import TrainConfig, env_kwargs, run

    sub = Path(cfg.out) / algo / f"seed{seed}"
    tc = TrainConfig(algo=algo, design="wing_rail", total_timesteps=cfg.budget, seed=seed, out=str(sub),
                     n_envs=min(cfg.workers, 2) if cfg.dask is None else 2, vec="subproc", scenarios="robust",
                     fidelity=cfg.fidelity, stretch=cfg.stretch, n_control=cfg.n_control, progress_bar=False)  # fmt: skip
    why = _not_reusable(sub, tc, ("model.zip", "vecnormalize.pkl", "best_design.json", "summary.json"),
                        ignore=("out",)) if cfg.reuse else "not --reuse"  # out: where it is, not what it is
    if why is None:
        s = json.loads((sub / "summary.json").read_text())
    else:
        if cfg.reuse and sub.exists():
            _rerun_notice(quiet, sub, why)
        s = run(tc, overwrite=overwrite or cfg.reuse)
    env = CrossingDesignEnv(**env_kwargs(tc))
    obs, _ = env.reset(seed=seed)
    model, norm = load_policy(sub / "model.zip", env)
    u_policy = np.clip(act(model, norm, obs).astype(float), -1, 1)
    policy_obj = float(-env.step(u_policy)[1])  # scored at the search fidelity like everything else
    env.close()
    best = json.loads((sub / "best_design.json").read_text())
    curve = _monitor_curve(sub / "logs")
    return [
        _Found(algo, seed, "policy", u_policy, policy_obj, None, s["wall_time_s"], curve, s["total_timesteps"]),
        _Found(algo, seed, "best tried", np.asarray(best["design_unit"]), -best["reward"], best["timestep"],
               s["wall_time_s"], curve, s["total_timesteps"]),
    ]  # fmt: skip


def _evaluate(args):
    from crossing_env import evaluate

    design, points, settings = args
    return evaluate(design, points, settings=settings)


#: What the study writes in its folder (removed first by ``--overwrite``): its tables and figures and one
#: sub-folder per agent.
OUTPUT_FILES = ("config.json", "headline.csv", "headline.md", "scenarios.md", "history.png", "profiles.png",
                "force_traces.png", "headline.json", *sorted(OPTIMIZERS), *ALGOS)  # fmt: skip


def run(cfg: HeadlineConfig = HeadlineConfig(), *, overwrite: bool = False, quiet: bool = False) -> dict:
    """Run the study and write its files in ``cfg.out``; returns the content of ``headline.json``.

    An existing non-empty ``cfg.out`` is refused unless ``overwrite`` or ``cfg.reuse`` (:mod:`sim_core.outputs`).
    With ``reuse``, a finished agent run with the same configuration is kept, an interrupted optimiser run with
    the same configuration is resumed (``agents.optimize --resume``: the same history), any other is run again.
    Progress lines (runs done, evaluations, best so far, time) go to stderr unless ``quiet``.
    """
    from crossing_env import DesignSpace

    DesignSpace("wing_rail", n_control=cfg.n_control)  # every argument is checked before the folder is touched
    keep = cfg.reuse and Path(cfg.out).exists()
    with output_folder(cfg.out, overwrite=overwrite, resume=keep, files=OUTPUT_FILES) as out:
        return _run(cfg, out, overwrite=overwrite, quiet=quiet)


def _say(quiet: bool, text: str) -> None:
    if not quiet:
        print(f"[headline] {text}", file=sys.stderr, flush=True)


def _run(cfg: HeadlineConfig, out: Path, *, overwrite: bool, quiet: bool) -> dict:
    from crossing_env import ROBUST_SET, DesignSpace, PassageSettings
    from crossing_env.evaluate import STRETCHES

    from . import evaluation
    from .optimize import _elapsed

    (out / "config.json").write_text(dumps(cfg, tag=False, indent=2))
    t0 = time.perf_counter()
    found: list[_Found] = []
    runs = [("opt", m, sd) for m in cfg.methods for sd in cfg.seeds] + [("rl", a, sd) for a in cfg.algos
                                                                         for sd in cfg.rl_seeds]  # fmt: skip
    for i, (kind, agent, sd) in enumerate(runs):
        best = min(found, key=lambda f: f.search_objective) if found else None
        so_far = f"; best so far {best.search_objective:.4f} ({best.agent}, seed {best.seed})" if best else ""
        _say(quiet, f"run {i + 1}/{len(runs)}: {agent}, seed {sd}, {cfg.budget} designs x 9 passages at "
                    f"{cfg.fidelity}; {i} runs done in {_elapsed(time.perf_counter() - t0)}{so_far}")  # fmt: skip
        try:
            if kind == "opt":
                found.append(_run_optimiser(cfg, agent, sd, overwrite=overwrite, quiet=quiet))
            else:
                found += _run_rl(cfg, agent, sd, overwrite=overwrite, quiet=quiet)
        except KeyboardInterrupt as exc:
            raise RunInterrupted(f"during {agent}, seed {sd} ({exc or 'no evaluation kept'}); the {i} finished runs "
                                 f"are kept in {out}: run again with --reuse to keep them and resume the "
                                 f"interrupted optimiser") from None  # fmt: skip
    _say(quiet, f"verifying {len(found) + 1} designs on 9 passages at {cfg.verify_fidelity} "
                f"({_elapsed(time.perf_counter() - t0)} so far)")  # fmt: skip

    # ---- verification at the higher fidelity ----------------------------------------------------------
    space = DesignSpace("wing_rail", n_control=cfg.n_control)
    x0, dist = STRETCHES[cfg.stretch]
    vset = PassageSettings(cfg.verify_fidelity, x0, dist)
    nominal = space.nominal_design()
    designs = [nominal] + [space.to_design(f.unit) for f in found]
    jobs = [(d, ROBUST_SET, vset) for d in designs]
    if cfg.workers > 1:
        with ProcessPoolExecutor(cfg.workers) as pool:
            results = list(pool.map(_evaluate, jobs))
    else:
        results = [_evaluate(j) for j in jobs]
    rn, rds = results[0], results[1:]
    nominal_search = _evaluate((nominal, ROBUST_SET, PassageSettings(cfg.fidelity, x0, dist))).objective
    comps = [evaluation.comparison(r, rn) for r in rds]

    passages_per_eval = len(ROBUST_SET)
    rows = []
    for f, c, r in zip(found, comps, rds):
        s = c.summary()
        rows.append({
            "agent": f.agent, "design": f.kind, "seed": f.seed, "evaluations": f.evaluations,
            "passages": f.evaluations * passages_per_eval,
            "evaluations_to_best": "" if f.evaluations_to_best is None else f.evaluations_to_best,
            "wall_time_s": round(f.wall_time_s, 1), "search_objective": f.search_objective,
            "nominal_search_objective": nominal_search, "verified_objective": r.objective,
            "nominal_objective": rn.objective,
            "mean_impact_kN": s["mean_impact_design_kN"], "mean_change_percent": s["mean_change_percent"],
            "worst_impact_kN": s["worst_impact_design_kN"], "worst_change_percent": s["worst_change_percent"],
            "mean_max_pressure_MPa": r.max_contact_pressure / 1e6 if r.aggregate == "mean" else None,
            "worst_max_pressure_MPa": max(q.max_contact_pressure for q in r.passages) / 1e6,
            "feasible": r.feasible, "valid": r.valid is not False, "invalid_passages": c.n_invalid,
            "validity_reasons": " | ".join(r.validity_reasons),
            "wing_offsets_mm": [round(1e3 * v, 3) for v in c.design.wing_offsets],
        })  # fmt: skip
    with (out / "headline.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    ibest = int(np.argmin([r.objective for r in rds]))
    sn = comps[0].summary()
    groups = _groups(rows)
    md = [f"Nominal crossing at `{cfg.verify_fidelity}`: mean nose impact {sn['mean_impact_nominal_kN']:.1f} kN, worst "
          f"{sn['worst_impact_nominal_kN']:.1f} kN over the 9 scenarios (objective {rn.objective:.4f}).", "",
          f"Nominal max contact pressure: mean {rn.max_contact_pressure / 1e6:.0f} MPa, highest "
          f"{max(q.max_contact_pressure for q in rn.passages) / 1e6:.0f} MPa (elastic half-space).", "",
          "Mean ± standard deviation over the seeds [range]; evaluations per run (passages).", "",
          *_validity_lines(rn, groups, len(ROBUST_SET)),
          "| agent | design | seeds | evaluations (passages) | best found after | wall time / run | mean impact | "
          "vs nominal | worst case | vs nominal | invalid passages (per seed) | feasible | best seed's offsets [mm] |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for g in groups:
        md.append(f"| {g['agent']} | {g['design']} | {g['seeds']} | {g['evaluations']} ({g['passages']}) | "
                  f"{g['evaluations_to_best']} | {g['wall_time_min']:.0f} min | {_pm(g['mean_impact_kN'], ' kN')} | "
                  f"{_pm(g['mean_change_percent'], ' %', signed=True)} | {_pm(g['worst_impact_kN'], ' kN')} | "
                  f"{_pm(g['worst_change_percent'], ' %', signed=True)} | {_invalid_cell(g, len(ROBUST_SET))} | "
                  f"{'yes' if g['all_feasible'] else 'NO'} | "
                  f"{' / '.join(f'{v:+.2f}' for v in g['best_offsets_mm'])} |")  # fmt: skip
    (out / "headline.md").write_text("\n".join(md) + "\n")
    cb = comps[ibest]
    vb = ("all passages inside the model's validity envelope" if cb.valid else
          f"{evaluation.INVALID_MARK}: {cb.n_invalid} of {len(cb.rows)} design and {cb.n_invalid_nominal} nominal "
          f"passages outside the model's validity envelope")  # fmt: skip
    (out / "scenarios.md").write_text(f"Best design: {rows[ibest]['agent']} ({rows[ibest]['design']}, seed "
                                      f"{rows[ibest]['seed']}); {vb}\n\n" + cb.to_markdown() + "\n")  # fmt: skip

    # ---- plots ---------------------------------------------------------------------------------------------
    plt = evaluation._plt()
    fig, ax = plt.subplots(figsize=(7.5, 3.8))
    for k, agent in enumerate(dict.fromkeys(f.agent for f in found)):
        curves = {f.seed: f.curve for f in found if f.agent == agent and f.curve.size}  # one per seed
        if not curves:
            continue
        n = min(c.size for c in curves.values())
        c = np.array([v[:n] for v in curves.values()])
        xs = np.arange(1, n + 1) * passages_per_eval
        label = f"{agent} (mean of {len(curves)} seeds)" if len(curves) > 1 else agent
        ax.step(xs, c.mean(axis=0), where="post", color=f"C{k}", label=label)
        if len(curves) > 1:
            ax.fill_between(xs, c.min(axis=0), c.max(axis=0), step="post", color=f"C{k}", alpha=0.15, lw=0)
    ax.axhline(nominal_search, color="0.3", ls=":", label="nominal crossing")
    evaluation._finish(plt, fig, ax, out / "history.png", "simulated passages", f"best objective so far ({cfg.fidelity})")
    best_of = {(g["agent"], g["design"]): g["best_seed"] for g in groups}  # one curve per agent: its best seed
    evaluation.plot_profiles({"nominal": nominal, **{f"{f.agent} ({f.kind}, seed {f.seed})": d
                                                     for f, d in zip(found, designs[1:])
                                                     if best_of[(f.agent, f.kind)] == f.seed}}, out / "profiles.png")  # fmt: skip
    evaluation.plot_force_traces({"nominal": nominal, f"{rows[ibest]['agent']} ({rows[ibest]['design']})":
                                  designs[1 + ibest]}, out / "force_traces.png", settings=vset)  # fmt: skip
    payload = {"config": to_data(cfg, tag=False), "rows": rows, "groups": groups, "best": rows[ibest],
               "nominal": {"objective": rn.objective, **{k: v for k, v in sn.items() if "nominal" in k}},
               "wall_time_s": time.perf_counter() - t0}  # fmt: skip
    (out / "headline.json").write_text(dumps(payload, tag=False, indent=2))
    return payload


def _invalid_cell(g: dict, n: int) -> str:
    """'0 / 9' per seed (passages outside the validity envelope at verification), marked when any."""
    cell = ", ".join(f"{k} / {n}" for k in g["invalid_passages"])
    return cell if not any(g["invalid_passages"]) else f"⚠ {cell}"


def _validity_lines(rn, groups: list[dict], n: int) -> list[str]:
    """The table's preamble on validity at verification: the nominal crossing's, the designs with passages
    outside the model's validity envelope and the designs not feasible (manufacturable and valid)."""
    out = []
    if rn.valid is False:
        out += [f"⚠ The nominal crossing has {sum(p.valid is False for p in rn.passages)} of {n} passages outside "
                f"the model's validity envelope at verification.", ""]  # fmt: skip
    bad = []
    for g in groups:
        seeds = [str(sd) for sd, k in zip(g["seed_list"], g["invalid_passages"]) if k]
        if seeds:
            bad.append(f"{g['agent']} ({g['design']}, seed {', '.join(seeds)})")
    out += [("⚠ Designs with passages outside the model's validity envelope at verification (their impacts are "
             "what the model computed there, not trusted): " + "; ".join(bad) + ".") if bad else
            "Every design's passages at verification are inside the model's validity envelope.", ""]  # fmt: skip
    infeasible = [f"{g['agent']} ({g['design']})" for g in groups if not g["all_feasible"]]
    out += [("Not feasible (manufacturable and valid) for every seed: " + "; ".join(infeasible) + ".") if infeasible
            else "Every design is feasible (manufacturable and valid) at verification.", ""]  # fmt: skip
    return out


def _pm(stats: dict, unit: str, signed: bool = False) -> str:
    """'mean ± sd [min, max]' of a quantity over seeds (just the value for one seed)."""
    f = "{:+.1f}" if signed else "{:.1f}"
    if stats["n"] == 1:
        return f.format(stats["mean"]) + unit
    return (f"{f.format(stats['mean'])} ± {stats['sd']:.1f}{unit} "
            f"[{f.format(stats['min'])}, {f.format(stats['max'])}]")  # fmt: skip


def _stats(values) -> dict:
    v = np.asarray(values, dtype=float)
    return {"mean": float(v.mean()), "sd": float(v.std(ddof=1)) if v.size > 1 else 0.0, "min": float(v.min()),
            "max": float(v.max()), "n": int(v.size)}  # fmt: skip


def _groups(rows: list[dict]) -> list[dict]:
    """The runs' rows summarised per (agent, design kind) over their seeds."""
    out = []
    for key in dict.fromkeys((r["agent"], r["design"]) for r in rows):
        rs = [r for r in rows if (r["agent"], r["design"]) == key]
        best = min(rs, key=lambda r: r["verified_objective"])
        etb = [r["evaluations_to_best"] for r in rs if r["evaluations_to_best"] != ""]
        out.append({
            "agent": key[0], "design": key[1], "seeds": ", ".join(str(r["seed"]) for r in rs),
            "evaluations": rs[0]["evaluations"], "passages": rs[0]["passages"],
            "evaluations_to_best": " / ".join(str(v) for v in etb) if etb else "–",
            "wall_time_min": float(np.mean([r["wall_time_s"] for r in rs])) / 60,
            **{k: _stats([r[k] for r in rs]) for k in ("mean_impact_kN", "mean_change_percent", "worst_impact_kN",
                                                      "worst_change_percent", "verified_objective")},
            "best_seed": best["seed"], "best_offsets_mm": best["wing_offsets_mm"],
            "all_feasible": all(r["feasible"] for r in rs),
            "seed_list": [r["seed"] for r in rs], "invalid_passages": [r.get("invalid_passages", 0) for r in rs],
            "all_valid": all(r.get("valid", True) for r in rs),
        })  # fmt: skip
    return out


def build_parser(prog: str = "python -m agents.headline") -> argparse.ArgumentParser:
    ap = new_parser(prog, __doc__)
    ap.add_argument("--out", default="results/headline", help="output folder")
    ap.add_argument("--budget", type=int, default=80, help="design evaluations per run (9 passages each)")
    ap.add_argument("--seeds", default="0,1,2", type=comma_list(item=int),
                    help="comma-separated seeds of every optimiser")
    ap.add_argument("--rl-seeds", default="0", type=comma_list(item=int),
                    help="comma-separated seeds of every RL agent")
    ap.add_argument("--fidelity", default="fast", choices=sorted(FIDELITY), help="numerical preset of the search")
    ap.add_argument("--verify-fidelity", default="default", choices=sorted(FIDELITY),
                    help="numerical preset of the verification")
    ap.add_argument("--methods", default="cma,optuna,de,random", type=comma_list(sorted(OPTIMIZERS)),
                    help="comma-separated optimisers ('' for none)")
    ap.add_argument("--algos", default="ppo,sac", type=comma_list(ALGOS),
                    help="comma-separated RL algorithms ('' for none)")
    ap.add_argument("--stretch", default="paper", choices=STRETCH_NAMES,
                    help="simulated stretch: paper = 37.2-57.2 m, short = 45-50 m")
    ap.add_argument("--n-control", type=int, default=6, help="control points of the wing-rail height profile")
    ap.add_argument("--workers", type=int, default=2, help="parallel processes (local) or Dask workers")
    ap.add_argument("--dask", nargs="?", const="", default=None, metavar="ADDRESS",
                    help="evaluate on a Dask cluster (a local one when no address is given; default: local processes)")
    ap.add_argument("--reuse", action="store_true",
                    help="keep each agent's earlier search in --out when its configuration is unchanged (and resume "
                         "an interrupted optimiser run); one of another configuration or incomplete is run again, "
                         "saying so and why on stderr")  # fmt: skip
    add_output_arguments(ap, quiet=True)
    return ap


def _joined(values) -> str:
    return ",".join(str(v) for v in values)


def _config(a) -> HeadlineConfig:
    split = lambda s: tuple(v for v in s.split(",") if v)  # noqa: E731
    try:
        seeds, rl_seeds = (tuple(int(v) for v in split(x)) for x in (a.seeds, a.rl_seeds))
    except ValueError:
        raise ParameterError(f"--seeds / --rl-seeds must be comma-separated integers, "
                             f"got {a.seeds!r} / {a.rl_seeds!r}")  # fmt: skip
    return HeadlineConfig(out=a.out, budget=a.budget, seeds=seeds, rl_seeds=rl_seeds, fidelity=a.fidelity,
                          verify_fidelity=a.verify_fidelity, methods=split(a.methods), algos=split(a.algos),
                          stretch=a.stretch, n_control=a.n_control, workers=a.workers, dask=a.dask,
                          reuse=a.reuse)  # fmt: skip


def _report(cfg: HeadlineConfig, p: dict) -> str:
    b = p["best"]
    return (f"best: {b['agent']} ({b['design']}, seed {b['seed']}): mean impact {b['mean_impact_kN']:.1f} kN "
            f"({b['mean_change_percent']:+.1f} %), worst {b['worst_impact_kN']:.1f} kN "
            f"({b['worst_change_percent']:+.1f} %); table in {cfg.out}/headline.md")  # fmt: skip


def main(argv=None, prog: str = "python -m agents.headline") -> int:
    return run_main("agents.headline", build_parser(prog), argv, _config, run, _report, config_cls=HeadlineConfig,
                    convert={k: _joined for k in ("seeds", "rl_seeds", "methods", "algos")},
                    options=lambda a: {"overwrite": a.overwrite, "quiet": a.quiet})  # fmt: skip

if __name__ == "__main__":
    sys.exit(main())

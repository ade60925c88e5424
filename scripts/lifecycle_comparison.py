#!/usr/bin/env python3
"""The best first-passage design against the best lifecycle design (issue 18, item 3; README "Lifecycle design
objective").

    python scripts/lifecycle_comparison.py --out docs/figures/lifecycle              # the README's numbers
    python scripts/lifecycle_comparison.py --out /tmp/lc --budget 2 --mgt 1 --damage-samples 2 \\
        --scenarios reference --method random                                         # a smoke test

Two ``agents.optimize`` runs on the wing rail at ``--fidelity`` (default ``fast``) with the same method, seed and
budget — one with the passage objective (mean nose impact / static load over ``--scenarios``, default the 9
robust passages), one with the lifecycle objective (``--mgt`` MGT of damage without maintenance, k€/MGT:
``crossing_env.lifecycle``) — in ``OUT/passage`` and ``OUT/lifecycle``; then the nominal crossing and both best
designs are scored under **both** objectives. Writes ``OUT/comparison.csv``, ``OUT/comparison.md`` (the
README's table), ``OUT/comparison.json``, ``OUT/profiles.png`` and ``OUT/config.json`` (this script's
:class:`LifecycleComparisonConfig`).

**How far the lifecycle scores can be trusted** (``OUT/sensitivity.csv``, ``OUT/sensitivity.md``): the three
designs' lifecycle costs again with the damage loop's passages drawn from other seeds (``--check-seeds``, default
1,2: the sampling noise of 4 passages per update) and at the 65-MGT reference run's finer settings
(``--fine-samples`` 8 passages per update at ``--fine-change-mm`` 0.1 mm; ``--fine-samples 0``: skipped) —
whether the order of the designs holds. Every score is written to ``OUT/scores/`` as it finishes (a JSON file
named by a digest of the design and its settings).

Run the same command again after an interruption: a finished optimiser run whose configuration is unchanged is
kept, an unfinished one resumed (``agents.optimize --resume``), and every score already in ``OUT/scores/`` kept.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim_core.serialize import dumps  # noqa: E402
from sim_core.validate import ParameterError, require_choice, require_int  # noqa: E402

FILES = ("config.json", "comparison.csv", "comparison.md", "comparison.json", "profiles.png", "sensitivity.csv",
         "sensitivity.md", "scores/")
DESIGNS = ("nominal", "best first-passage design", "best lifecycle design")


@dataclass(frozen=True)
class LifecycleComparisonConfig:
    """out: the results folder; method, budget, seed: of both optimiser runs; fidelity of every passage;
    scenarios: the passage objective's operating points (``robust`` or ``reference``); mgt [MGT] and
    damage_samples: the lifecycle objective's horizon and passages per damage update; check_seeds: the other
    passage seeds the three designs' lifecycle costs are checked with; fine_samples, fine_change_mm [mm]: the
    finer damage settings of the check (fine_samples 0: no fine check); workers: processes."""

    out: str = "docs/figures/lifecycle"
    method: str = "cma"
    budget: int = 18
    seed: int = 0
    fidelity: str = "fast"
    scenarios: str = "robust"
    mgt: float = 30.0
    damage_samples: int = 4
    check_seeds: tuple = (1, 2)
    fine_samples: int = 8
    fine_change_mm: float = 0.1
    workers: int = 2

    def __post_init__(self):
        # every field is checked by the optimiser's own configuration (naming it) before anything runs
        for objective in ("passage", "lifecycle"):
            self.optimize_config(objective)
        require_int("workers", self.workers, minimum=1)
        object.__setattr__(self, "check_seeds", tuple(self.check_seeds))
        for s in self.check_seeds:
            require_int("check_seeds", s, minimum=0)
        objective_seed = self.lifecycle_settings().seed  # the optimiser's lifecycle objective draws with it
        if objective_seed in self.check_seeds or len(set(self.check_seeds)) != len(self.check_seeds):
            raise ParameterError(f"check_seeds must be distinct and differ from the lifecycle objective's passage "
                                 f"seed {objective_seed}, got {list(self.check_seeds)}")  # fmt: skip
        require_int("fine_samples", self.fine_samples, minimum=0)
        for settings in self.check_settings().values():
            settings()  # LifecycleSettings checks the seeds, samples and change (naming its field)
        require_choice("scenarios", self.scenarios, ("robust", "reference"))

    def optimize_config(self, objective: str):
        from agents.optimize import OptimizeConfig

        common = dict(method=self.method, design="wing_rail", budget=self.budget, seed=self.seed,
                      out=str(Path(self.out) / objective), fidelity=self.fidelity, workers=self.workers,
                      objective=objective)  # fmt: skip
        if objective == "passage":
            return OptimizeConfig(**common, scenarios=self.scenarios)
        return OptimizeConfig(**common, mgt=self.mgt, damage_samples=self.damage_samples)

    def lifecycle_settings(self, **changes):
        """The :class:`crossing_env.LifecycleSettings` of the lifecycle objective (``changes``: of the check)."""
        from crossing_env import LifecycleSettings

        return LifecycleSettings(**{"mgt": self.mgt, "samples": self.damage_samples, "fidelity": self.fidelity,
                                    **changes})  # fmt: skip

    def check_settings(self) -> dict:
        """The checks' settings by label: ``seed N`` per check seed, ``fine`` (unless ``fine_samples`` is 0) —
        functions, so that a config is cheap to build."""
        out = {f"seed {s}": (lambda s=s: self.lifecycle_settings(seed=s)) for s in self.check_seeds}
        if self.fine_samples:
            out["fine"] = lambda: self.lifecycle_settings(samples=self.fine_samples,
                                                          max_change_m=self.fine_change_mm * 1e-3)  # fmt: skip
        return out


def _optimize(cfg, quiet: bool) -> dict:
    """One optimiser run: kept when finished with this configuration, resumed when unfinished, else new."""
    from agents import optimize
    from sim_core.serialize import to_data

    out = Path(cfg.out)
    saved = out / "config.json"
    if saved.is_file():
        same = json.loads(saved.read_text()) == to_data(cfg, tag=False)
        best = out / "best.json"
        if same and best.is_file() and json.loads(best.read_text()).get("complete"):
            return json.loads(best.read_text())
        if same:
            return optimize.run(cfg, resume=True, quiet=quiet)
        return optimize.run(cfg, overwrite=True, quiet=quiet)
    return optimize.run(cfg, quiet=quiet)


def _score(task):
    """(design, objective, settings) → the design's score as plain data (in a worker process); settings:
    ``{"scenarios", "fidelity"}`` (passage) or the :class:`LifecycleSettings` (lifecycle)."""
    from crossing_env import Design, PassageSettings, evaluate

    design, objective, cfg = task
    d = Design.from_dict(design)
    if objective == "passage":
        r = evaluate(d, cfg["scenarios"], settings=PassageSettings(cfg["fidelity"]))
        return {"impact_ratio_mean": r.impact_ratio_mean, "impact_ratio_worst": r.impact_ratio_worst,
                "passage_objective": r.objective, "passage_valid": r.valid}  # fmt: skip
    r = evaluate(d, objective="lifecycle", lifecycle=cfg)
    return {"lifecycle_cost": r.objective, "traffic_cost": r.traffic_cost, "restoration_cost": r.restoration_cost,
            "nose_height_loss_mm": 1e3 * r.nose_height_loss_m, "wing_height_loss_mm": 1e3 * r.wing_height_loss_m,
            "settlement_differential_mm": 1e3 * r.settlement_differential_m,
            "lifecycle_impact_ratio_first": r.impact_ratio_first, "lifecycle_impact_ratio_mean": r.impact_ratio_mean,
            "lifecycle_impact_ratio_final": r.impact_ratio_final,
            "lifecycle_valid": r.valid, "invalid_passages": r.invalid_passages, "updates": r.updates}  # fmt: skip


COLUMNS = ("design", "wing_offsets_mm", "impact_ratio_mean", "impact_ratio_worst", "passage_objective",
           "passage_valid", "lifecycle_cost", "traffic_cost", "restoration_cost", "nose_height_loss_mm",
           "wing_height_loss_mm", "settlement_differential_mm", "lifecycle_impact_ratio_first",
           "lifecycle_impact_ratio_mean", "lifecycle_impact_ratio_final", "lifecycle_valid", "invalid_passages",
           "updates")  # fmt: skip


def _markdown(rows: list[dict], cfg: LifecycleComparisonConfig) -> str:
    head = (f"| design | wing-rail offsets [mm] | first passage: mean impact / static ({cfg.scenarios}) | worst | "
            f"lifecycle cost [k€/MGT] (traffic + restoration) | nose loss after {cfg.mgt:g} MGT [mm] | "
            f"wing-rail loss [mm] | differential settlement [mm] | traffic impact / static: first update, mean over "
            f"the life, last update | valid |")
    lines = [head, "|" + "---|" * 10]
    for r in rows:
        valid = "yes" if r["passage_valid"] and r["lifecycle_valid"] else (
            f"no ({r['invalid_passages']} damage passage(s) outside the envelope)" if r["passage_valid"] else "no")
        lines.append(f"| {r['design']} | {r['wing_offsets_mm']} | {r['impact_ratio_mean']:.3f} | "
                     f"{r['impact_ratio_worst']:.3f} | {r['lifecycle_cost']:.3f} ({r['traffic_cost']:.3f} + "
                     f"{r['restoration_cost']:.3f}) | {r['nose_height_loss_mm']:.2f} | "
                     f"{r['wing_height_loss_mm']:.2f} | {r['settlement_differential_mm']:.2f} | "
                     f"{r['lifecycle_impact_ratio_first']:.3f}, {r['lifecycle_impact_ratio_mean']:.3f}, "
                     f"{r['lifecycle_impact_ratio_final']:.3f} | {valid} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def _write_csv(path: Path, rows: list[dict], columns) -> None:
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, columns)
        w.writeheader()
        w.writerows(rows)


def _task_key(task) -> str:
    """A digest of what a score depends on: the design, the objective and its settings (plain data)."""
    import hashlib

    from sim_core.serialize import to_data

    design, objective, settings = task
    text = json.dumps({"design": design, "objective": objective, "settings": to_data(settings, tag=False)},
                      sort_keys=True, allow_nan=False)  # fmt: skip
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def _scores(tasks: list, folder: Path, workers: int, quiet: bool) -> list[dict]:
    """The score of every task, each written to ``folder/<key>.json`` (atomically) as it finishes; a score
    already there (a digest of the same design and settings, readable) is kept."""
    from sim_core.outputs import write_atomic

    folder.mkdir(exist_ok=True)
    keys = [_task_key(t) for t in tasks]
    scores: list = [None] * len(tasks)
    for k, key in enumerate(keys):
        try:
            scores[k] = json.loads((folder / f"{key}.json").read_text())["score"]
        except (OSError, ValueError, KeyError, TypeError):
            pass
    todo = [k for k, s in enumerate(scores) if s is None and keys.index(keys[k]) == k]  # each missing key once
    if not quiet:
        kept = sum(s is not None for s in scores)
        print(f"[lifecycle_comparison] scoring {len(todo)} design evaluation(s) ({kept} of {len(tasks)} scores kept "
              f"from {folder})", file=sys.stderr, flush=True)  # fmt: skip

    def keep(k: int, score: dict) -> None:
        for j, key in enumerate(keys):
            if key == keys[k]:
                scores[j] = score
        write_atomic(folder / f"{keys[k]}.json", json.dumps({"score": score}, indent=1, allow_nan=False))
        if not quiet:
            done = sum(s is not None for s in scores)
            print(f"[lifecycle_comparison] {done}/{len(tasks)} scores", file=sys.stderr, flush=True)

    if workers > 1 and len(todo) > 1:
        with ProcessPoolExecutor(min(workers, len(todo))) as ex:
            for k, score in zip(todo, ex.map(_score, [tasks[k] for k in todo])):
                keep(k, score)
    else:
        for k in todo:
            keep(k, _score(tasks[k]))
    return scores


def _sensitivity(rows: list[dict], checks: dict, scores: list[dict]) -> list[dict]:
    """Per design: its lifecycle cost at the objective's settings and under each check, and its rank (1: the
    cheapest of the three) under each."""
    n = len(rows)
    table = [{"design": r["design"], "lifecycle_cost": r["lifecycle_cost"]} for r in rows]
    for j, label in enumerate(checks):
        for i in range(n):
            table[i][f"lifecycle_cost {label}"] = scores[j * n + i]["lifecycle_cost"]
            table[i][f"valid {label}"] = scores[j * n + i]["lifecycle_valid"]
    for col in [c for c in table[0] if c.startswith("lifecycle_cost")]:
        for i in range(n):  # equal costs share a rank
            table[i][col.replace("lifecycle_cost", "rank")] = 1 + sum(t[col] < table[i][col] for t in table)
    return table


def _sensitivity_markdown(table: list[dict], cfg: LifecycleComparisonConfig, checks: dict) -> str:
    labels = ["", *[f" {label}" for label in checks]]
    base = cfg.lifecycle_settings()
    names = [f"the objective's ({base.samples} passages, {base.max_change_m * 1e3:g} mm, seed {base.seed})"]
    for label, settings in checks.items():
        s = settings
        names.append(f"{label} ({s.samples} passages, {s.max_change_m * 1e3:g} mm, seed {s.seed})")
    head = "| design | " + " | ".join(f"lifecycle cost [k€/MGT], {n}" for n in names) + " |"
    lines = [head, "|" + "---|" * (1 + len(names))]
    for r in table:
        cells = []
        for lab in labels:
            flag = "" if lab == "" or r[f"valid{lab}"] else " (invalid passages)"
            cells.append(f"{r['lifecycle_cost' + lab]:.3f} (rank {r['rank' + lab]}){flag}")
        lines.append(f"| {r['design']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def run(cfg: LifecycleComparisonConfig, *, quiet: bool = False) -> dict:
    from agents import evaluation
    from crossing_env import Design

    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(dumps(cfg, tag=False, indent=2))
    best = {objective: _optimize(cfg.optimize_config(objective), quiet) for objective in ("passage", "lifecycle")}
    designs = {"nominal": Design().to_dict(), "best first-passage design": best["passage"]["best_design"],
               "best lifecycle design": best["lifecycle"]["best_design"]}  # fmt: skip
    checks = {label: make() for label, make in cfg.check_settings().items()}
    passage = {"scenarios": cfg.scenarios, "fidelity": cfg.fidelity}
    tasks = [(d, objective, passage if objective == "passage" else cfg.lifecycle_settings())
             for d in designs.values() for objective in ("passage", "lifecycle")]  # fmt: skip
    tasks += [(d, "lifecycle", settings) for settings in checks.values() for d in designs.values()]
    scores = _scores(tasks, out / "scores", cfg.workers, quiet)
    rows = []
    for k, (label, d) in enumerate(designs.items()):
        offsets = " / ".join(f"{1e3 * v:+.2f}" for v in d["wing_offsets"]) or "0 (nominal)"
        rows.append({"design": label, "wing_offsets_mm": offsets, **scores[2 * k], **scores[2 * k + 1]})
    sensitivity = _sensitivity(rows, checks, scores[2 * len(designs):])
    _write_csv(out / "sensitivity.csv", sensitivity, list(sensitivity[0]))
    (out / "sensitivity.md").write_text(_sensitivity_markdown(sensitivity, cfg, checks))
    _write_csv(out / "comparison.csv", rows, COLUMNS)
    (out / "comparison.md").write_text(_markdown(rows, cfg))
    summary = {"config": asdict(cfg), "rows": rows,
               "evaluations_to_best": {k: v["evaluations_to_best"] for k, v in best.items()},
               "sensitivity": sensitivity, "wall_time_s": {k: v["wall_time_s"] for k, v in best.items()}}  # fmt: skip
    (out / "comparison.json").write_text(json.dumps(summary, indent=2, allow_nan=False))
    evaluation.plot_profiles({k: Design.from_dict(v) for k, v in designs.items()}, out / "profiles.png")
    return summary


def main(argv=None) -> int:
    d = LifecycleComparisonConfig()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=d.out, help=f"results folder (default: {d.out})")
    ap.add_argument("--method", default=d.method, help=f"optimiser of both runs (default: {d.method})")
    ap.add_argument("--budget", type=int, default=d.budget, help=f"evaluations per run (default: {d.budget})")
    ap.add_argument("--seed", type=int, default=d.seed, help=f"seed of both runs (default: {d.seed})")
    ap.add_argument("--fidelity", default=d.fidelity, help=f"fidelity of every passage (default: {d.fidelity})")
    ap.add_argument("--scenarios", default=d.scenarios, choices=("robust", "reference"),
                    help=f"the passage objective's operating points (default: {d.scenarios})")
    ap.add_argument("--mgt", type=float, default=d.mgt, help=f"the lifecycle horizon [MGT] (default: {d.mgt:g})")
    ap.add_argument("--damage-samples", type=int, default=d.damage_samples,
                    help=f"passages per damage update (default: {d.damage_samples})")
    ap.add_argument("--check-seeds", default=",".join(map(str, d.check_seeds)),
                    help="other passage seeds of the lifecycle check, comma-separated ('' none; default: "
                         f"{','.join(map(str, d.check_seeds))})")  # fmt: skip
    ap.add_argument("--fine-samples", type=int, default=d.fine_samples,
                    help=f"passages per update of the fine check (0: none; default: {d.fine_samples})")
    ap.add_argument("--fine-change-mm", type=float, default=d.fine_change_mm,
                    help=f"largest height change per update of the fine check [mm] (default: {d.fine_change_mm:g})")
    ap.add_argument("--workers", type=int, default=d.workers, help=f"processes (default: {d.workers})")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    a = ap.parse_args(argv)
    try:
        try:
            seeds = tuple(int(v) for v in a.check_seeds.split(",") if v.strip())
        except ValueError:
            raise ParameterError(f"--check-seeds must be comma-separated integers, got {a.check_seeds!r}") from None
        cfg = LifecycleComparisonConfig(out=a.out, method=a.method, budget=a.budget, seed=a.seed, fidelity=a.fidelity,
                                        scenarios=a.scenarios, mgt=a.mgt, damage_samples=a.damage_samples,
                                        check_seeds=seeds, fine_samples=a.fine_samples,
                                        fine_change_mm=a.fine_change_mm, workers=a.workers)  # fmt: skip
        summary = run(cfg, quiet=a.quiet)
    except ParameterError as exc:
        ap.error(str(exc))
    print((Path(cfg.out) / "comparison.md").read_text(), end="")
    print((Path(cfg.out) / "sensitivity.md").read_text(), end="")
    print(f"files in {cfg.out}: {', '.join(FILES)}, passage/, lifecycle/ "
          f"(wall time {sum(summary['wall_time_s'].values()):.0f} s of optimisation)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

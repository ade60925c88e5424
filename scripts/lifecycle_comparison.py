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
:class:`LifecycleComparisonConfig`). Run the same command again after an interruption: a finished optimiser run
whose configuration is unchanged is kept, an unfinished one resumed (``agents.optimize --resume``).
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

FILES = ("config.json", "comparison.csv", "comparison.md", "comparison.json", "profiles.png")


@dataclass(frozen=True)
class LifecycleComparisonConfig:
    """out: the results folder; method, budget, seed: of both optimiser runs; fidelity of every passage;
    scenarios: the passage objective's operating points (``robust`` or ``reference``); mgt [MGT] and
    damage_samples: the lifecycle objective's horizon and passages per damage update; workers: processes."""

    out: str = "docs/figures/lifecycle"
    method: str = "cma"
    budget: int = 18
    seed: int = 0
    fidelity: str = "fast"
    scenarios: str = "robust"
    mgt: float = 30.0
    damage_samples: int = 4
    workers: int = 2

    def __post_init__(self):
        # every field is checked by the optimiser's own configuration (naming it) before anything runs
        for objective in ("passage", "lifecycle"):
            self.optimize_config(objective)
        require_int("workers", self.workers, minimum=1)
        require_choice("scenarios", self.scenarios, ("robust", "reference"))

    def optimize_config(self, objective: str):
        from agents.optimize import OptimizeConfig

        common = dict(method=self.method, design="wing_rail", budget=self.budget, seed=self.seed,
                      out=str(Path(self.out) / objective), fidelity=self.fidelity, workers=self.workers,
                      objective=objective)  # fmt: skip
        if objective == "passage":
            return OptimizeConfig(**common, scenarios=self.scenarios)
        return OptimizeConfig(**common, mgt=self.mgt, damage_samples=self.damage_samples)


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
    """(label, objective) → the design's score as plain data (in a worker process)."""
    from crossing_env import Design, PassageSettings, evaluate

    design, objective, cfg = task
    d = Design.from_dict(design)
    if objective == "passage":
        r = evaluate(d, cfg.scenarios, settings=PassageSettings(cfg.fidelity))
        return {"impact_ratio_mean": r.impact_ratio_mean, "impact_ratio_worst": r.impact_ratio_worst,
                "passage_objective": r.objective, "passage_valid": r.valid}  # fmt: skip
    from crossing_env import LifecycleSettings

    r = evaluate(d, objective="lifecycle", lifecycle=LifecycleSettings(mgt=cfg.mgt, samples=cfg.damage_samples,
                                                                       fidelity=cfg.fidelity))  # fmt: skip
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


def run(cfg: LifecycleComparisonConfig, *, quiet: bool = False) -> dict:
    from agents import evaluation
    from crossing_env import Design

    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(dumps(cfg, tag=False, indent=2))
    best = {objective: _optimize(cfg.optimize_config(objective), quiet) for objective in ("passage", "lifecycle")}
    designs = {"nominal": Design().to_dict(), "best first-passage design": best["passage"]["best_design"],
               "best lifecycle design": best["lifecycle"]["best_design"]}  # fmt: skip
    tasks = [(d, objective, cfg) for d in designs.values() for objective in ("passage", "lifecycle")]
    if cfg.workers > 1:
        with ProcessPoolExecutor(cfg.workers) as ex:
            scores = list(ex.map(_score, tasks))
    else:
        scores = [_score(t) for t in tasks]
    rows = []
    for k, (label, d) in enumerate(designs.items()):
        offsets = " / ".join(f"{1e3 * v:+.2f}" for v in d["wing_offsets"]) or "0 (nominal)"
        rows.append({"design": label, "wing_offsets_mm": offsets, **scores[2 * k], **scores[2 * k + 1]})
    with (out / "comparison.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, COLUMNS)
        w.writeheader()
        w.writerows(rows)
    (out / "comparison.md").write_text(_markdown(rows, cfg))
    summary = {"config": asdict(cfg), "rows": rows,
               "evaluations_to_best": {k: v["evaluations_to_best"] for k, v in best.items()},
               "wall_time_s": {k: v["wall_time_s"] for k, v in best.items()}}  # fmt: skip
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
    ap.add_argument("--workers", type=int, default=d.workers, help=f"processes (default: {d.workers})")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    a = ap.parse_args(argv)
    try:
        cfg = LifecycleComparisonConfig(out=a.out, method=a.method, budget=a.budget, seed=a.seed, fidelity=a.fidelity,
                                        scenarios=a.scenarios, mgt=a.mgt, damage_samples=a.damage_samples,
                                        workers=a.workers)  # fmt: skip
        summary = run(cfg, quiet=a.quiet)
    except ParameterError as exc:
        ap.error(str(exc))
    print((Path(cfg.out) / "comparison.md").read_text(), end="")
    print(f"files in {cfg.out}: {', '.join(FILES)}, passage/, lifecycle/ "
          f"(wall time {sum(summary['wall_time_s'].values()):.0f} s of optimisation)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

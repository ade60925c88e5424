#!/usr/bin/env python3
"""How far CrossingMaintenance-v0's coarse damage settings are from the reference damage run (issue 18).

The env advances the damage loop with fewer passages per update, a larger height change per update and at most a
few updates per step (its docstring) — an env step must stay ≤ 5 s. This runs the env doing nothing for
``--mgt`` MGT (default 65, the reference run's tonnage) on several episode seeds, for each setting, and compares
the condition at the end with the reference run (``docs/figures/damage/evolution_65mgt.csv``: 8 passages an
update, ≤ 0.1 mm an update, seed 0).

    python scripts/maintenance_env_check.py --out results/maintenance_env_check          # ≈ 4 min
    python scripts/maintenance_env_check.py --out DIR --quick                             # smoke test (seconds)

Writes ``DIR/config.json`` and ``DIR/check.csv`` (one row per setting and seed, as it goes; a re-run skips rows
already there with the same configuration; a folder holding another configuration is refused).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
REFERENCE = REPO / "docs" / "figures" / "damage" / "evolution_65mgt.csv"
COLUMNS = ("setting", "seed", "mgt", "steps", "updates", "wall_time_s", "nose_loss_mm", "wing_loss_mm",
           "settlement_differential_mm", "impact_ratio", "nose_vs_reference_pct", "wing_vs_reference_pct",
           "settlement_vs_reference_pct")  # fmt: skip


@dataclass(frozen=True)
class CheckConfig:
    out: str = "results/maintenance_env_check"
    mgt: float = 65.0
    seeds: tuple = (0, 1, 2)
    settings: dict = field(default_factory=lambda: {
        "env defaults": {},
        "baseline study": {"step_mgt": 10.0, "samples": 2, "max_updates": 2},  # BaselinesConfig's settings
    })  # fmt: skip
    quick: bool = False

    def __post_init__(self):
        from sim_core.validate import require_in_range

        require_in_range("mgt", self.mgt, 0.01, 300.0, unit="MGT")
        if not self.seeds:
            raise ValueError("seeds: at least one")


def _reference(mgt: float) -> dict | None:
    if not REFERENCE.is_file():
        return None
    rows = list(csv.DictReader(REFERENCE.open()))
    row = min(rows, key=lambda r: abs(float(r["mgt"]) - mgt))
    if abs(float(row["mgt"]) - mgt) > 1e-6:
        return None
    return {"nose": float(row["nose_height_loss_m"]) * 1e3, "wing": float(row["wing_height_loss_m"]) * 1e3,
            "settlement": float(row["settlement_differential_m"]) * 1e3}  # fmt: skip


def _pct(v: float, ref: float | None) -> str:
    return "" if ref is None or ref == 0 else f"{100 * (v / ref - 1):.2f}"


def run(cfg: CheckConfig) -> list[dict]:
    import time

    from crossing_env.maintenance import CrossingMaintenanceEnv

    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    saved = out / "config.json"
    payload = json.dumps(dataclasses.asdict(cfg), indent=2, allow_nan=False)
    if saved.is_file() and saved.read_text() != payload:
        raise SystemExit(f"{out} holds a check with another configuration ({saved}); choose another --out")
    saved.write_text(payload)
    path = out / "check.csv"
    rows = list(csv.DictReader(path.open())) if path.is_file() else []
    done = {(r["setting"], int(r["seed"])) for r in rows}
    ref = _reference(cfg.mgt)
    for name, kw in cfg.settings.items():
        for seed in cfg.seeds:
            if (name, seed) in done:
                continue
            kw2 = {**kw, "horizon_mgt": cfg.mgt}
            if cfg.quick:
                kw2.update(step_mgt=cfg.mgt, samples=2, max_updates=1)
            env = CrossingMaintenanceEnv(**kw2)
            print(f"{name}, seed {seed}: {cfg.mgt:g} MGT without maintenance ...", file=sys.stderr, flush=True)
            t0 = time.perf_counter()
            env.reset(seed=seed)
            steps = updates = 0
            while True:
                _, _, term, trunc, info = env.step(np.array([0, 0, 0]))
                steps += 1
                updates += info["updates"]
                if term or trunc:
                    break
            c = info["condition"]
            nose, wing, st = c["nose_loss_m"] * 1e3, c["wing_loss_m"] * 1e3, c["settlement_differential_m"] * 1e3
            row = {"setting": name, "seed": seed, "mgt": info["mgt"], "steps": steps, "updates": updates,
                   "wall_time_s": f"{time.perf_counter() - t0:.1f}", "nose_loss_mm": f"{nose:.4f}",
                   "wing_loss_mm": f"{wing:.4f}", "settlement_differential_mm": f"{st:.4f}",
                   "impact_ratio": f"{c['impact_ratio']:.4f}",
                   "nose_vs_reference_pct": _pct(nose, ref and ref["nose"]),
                   "wing_vs_reference_pct": _pct(wing, ref and ref["wing"]),
                   "settlement_vs_reference_pct": _pct(st, ref and ref["settlement"])}  # fmt: skip
            rows.append(row)
            tmp = path.with_suffix(".tmp")
            with tmp.open("w", newline="") as f:
                w = csv.DictWriter(f, COLUMNS)
                w.writeheader()
                w.writerows(rows)
            tmp.replace(path)
            print("  " + ", ".join(f"{k} {row[k]}" for k in COLUMNS[6:]), file=sys.stderr, flush=True)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/maintenance_env_check")
    ap.add_argument("--mgt", type=float, default=65.0, help="traffic without maintenance [MGT] (default 65)")
    ap.add_argument("--seeds", default="0,1,2", help="episode seeds, comma-separated")
    ap.add_argument("--quick", action="store_true", help="smoke test: one step, 2 passages, one seed")
    a = ap.parse_args(argv)
    try:
        seeds = tuple(int(s) for s in a.seeds.split(","))
        cfg = CheckConfig(out=a.out, mgt=a.mgt, seeds=seeds[:1] if a.quick else seeds, quick=a.quick)
    except ValueError as exc:
        ap.error(f"--mgt/--seeds: {exc}")
    rows = run(cfg)
    for r in rows:
        print(", ".join(f"{k} {r[k]}" for k in COLUMNS))
    return 0


if __name__ == "__main__":
    sys.exit(main())

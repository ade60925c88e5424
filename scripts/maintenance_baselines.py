#!/usr/bin/env python3
"""The maintenance baselines of the README: never, interval, tuned threshold, PPO and A2C (issue 18, item 4).

    python scripts/maintenance_baselines.py --out docs/figures/maintenance            # the README's table (≤ 75 min)
    python scripts/maintenance_baselines.py --resume docs/figures/maintenance         # continue after an interruption
    python scripts/maintenance_baselines.py --config FILE --out DIR                   # another configuration

Writes results.csv, results.md (the README's table), baselines.png, tune.csv, best_threshold.json and
config.json in --out, every sub-run under --out/runs/ (agents.maintenance_study: what is run, in which order).
A sub-run complete with the same configuration is skipped, so --resume only runs what is missing. The fields of
agents.maintenance_study.BaselinesConfig without a flag here are set with --config (a JSON object of them; a
run's config.json).
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from agents._cli import add_output_arguments, config_from_args, new_parser, run_main  # noqa: E402
from agents.maintenance_study import BaselinesConfig, run  # noqa: E402

D = BaselinesConfig()


def build_parser():
    ap = new_parser("scripts/maintenance_baselines.py", __doc__)
    ap.add_argument("--out", default=D.out, help="output folder")
    ap.add_argument("--workers", type=int, default=D.workers, help="parallel processes")
    ap.add_argument("--timesteps", type=int, default=D.timesteps, help="training timesteps of each RL run")
    ap.add_argument("--eval-episodes", type=int, default=D.eval_episodes, help="evaluation episodes of every policy")
    ap.add_argument("--tune-episodes", type=int, default=D.tune_episodes, help="episodes of every threshold candidate")
    add_output_arguments(ap, resume=True, quiet=True)
    return ap


def main(argv=None) -> int:
    def report(cfg, res):
        lines = [f"{r['policy']}: {r['cost_mean_keur']:.1f} ± {r['cost_std_keur']:.1f} k€, {r['failures']}/{r['episodes']} "
                 f"failed" for r in res["rows"] if r["kind"] != "model"]  # fmt: skip
        return "\n".join(lines + [f"files in {cfg.out}"])

    return run_main("maintenance_baselines", build_parser(), argv, lambda a: config_from_args(BaselinesConfig, a), run,
                    report, config_cls=BaselinesConfig,
                    options=lambda a: {"overwrite": a.overwrite, "resume": a.resume is not None, "quiet": a.quiet})  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())

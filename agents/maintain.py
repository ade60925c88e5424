"""Maintenance policies run on the degrading crossing (crossing_env:CrossingMaintenance-v0), episode by episode.

    python -m agents.maintain --policy {never,interval,threshold,FILE} --episodes N --seed S --out DIR
                              [--interval-grind-mgt X] [--interval-weld-mgt Y] [--interval-tamp-mgt Z]
                              [--grind-at-mm B] [--weld-at-mm A] [--tamp-at-mm C]
                              [--step-mgt 5] [--horizon-mgt 300] [--samples 4] [--max-updates 2] [--fidelity fast]
                              [--inspection-interval 1] [--height-noise 0] [--settlement-noise 0] [--workers 1]
    python -m agents.maintain --resume DIR          # continue an interrupted run
    python -m agents.maintain --config FILE [...]   # re-run a saved config.json (flags override)

Policies (agents.maintenance_policies): never; interval (grind every X MGT since the last rail work, weld-restore
every Y, tamp every Z — each optional); threshold (on the observed condition: weld-restore when the worst height
loss of nose and wing rail ≥ A mm, else grind when ≥ B mm; tamp when the differential settlement ≥ C mm);
FILE: a JSON file naming one of those with its parameters ({"policy": "threshold", "weld_at_mm": 4, ...}) or a
trained model folder of ``agents.train --env maintenance`` (model.zip + vecnormalize.pkl), run
deterministically. Episode ``e`` is reset with seed ``S + e``.

Writes ``DIR/episodes.csv`` (one row per episode, rewritten as each finishes: its seed, the lifecycle cost [k€]
— minus the episode's return — and its parts maintenance, traffic and failure [k€], failed (1/0), the failure's
MGT and criteria, the MGT reached, the count of each action, the possession time [h], the invalid passages and
steps, the wall time [s]) and ``DIR/config.json``. An existing non-empty ``DIR`` is refused unless
``--overwrite``; Ctrl-C (exit status 130) keeps the finished episodes and ``--resume DIR`` continues to the same
episodes.csv as an uninterrupted run (more ``--episodes`` extend it). Progress goes to stderr unless ``--quiet``.

A FILE policy is identified by its content too: config.json records ``policy_sha256`` (of the JSON file; of a
model's model.zip and vecnormalize.pkl), and ``--resume DIR`` refuses a policy file edited or a model re-trained
since the run started (naming both digests: one episodes.csv never mixes two policies), as does ``--config FILE``
(restore the file, or remove ``policy_sha256`` from FILE to run the policy as it is now).
"""

from __future__ import annotations

import argparse
import csv
import io
import itertools
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from sim_core.outputs import output_folder, write_atomic
from sim_core.progress import quiet as no_notices
from sim_core.serialize import dumps, to_data
from sim_core.validate import ParameterError, require_int

from ._cli import (
    MaintenanceEnvFields,
    RunFailed,
    RunInterrupted,
    add_maintenance_arguments,
    add_output_arguments,
    config_from_args,
    maintenance_env_kwargs,
    new_parser,
    read_saved_config,
    run_main,
    validate_maintenance_fields,
)
from .maintenance_policies import POLICIES, Never, Threshold, observation_dict, policy_from_file, policy_sha256

ENV_ID = "crossing_env:CrossingMaintenance-v0"
ACTIONS = ("grind", "weld", "tamp", "pads")
#: Policy parameters: config field -> (the policy it belongs to, the policy's field).
POLICY_FIELDS = {"interval_grind_mgt": ("interval", "grind_every_mgt"), "interval_weld_mgt": ("interval", "weld_every_mgt"),
                 "interval_tamp_mgt": ("interval", "tamp_every_mgt"), "weld_at_mm": ("threshold", "weld_at_mm"),
                 "grind_at_mm": ("threshold", "grind_at_mm"), "tamp_at_mm": ("threshold", "tamp_at_mm")}  # fmt: skip
#: The columns of episodes.csv.
COLUMNS = ("episode", "seed", "policy", "lifecycle_cost_keur", "maintenance_keur", "traffic_keur", "failure_keur",
           "failed", "failure_mgt", "failure", "mgt_reached", "steps", *ACTIONS, "possession_h", "invalid_passages",
           "invalid_steps", "wall_time_s")  # fmt: skip


@dataclass(frozen=True)
class MaintainConfig(MaintenanceEnvFields):
    policy: str = "never"
    episodes: int = 1
    seed: int = 0
    out: str = "results/maintain"
    workers: int = 1
    fidelity: str = "fast"
    interval_grind_mgt: float | None = None
    interval_weld_mgt: float | None = None
    interval_tamp_mgt: float | None = None
    weld_at_mm: float | None = None
    grind_at_mm: float | None = None
    tamp_at_mm: float | None = None
    #: The content digest of a policy file (:func:`agents.maintenance_policies.policy_sha256`; None for never,
    #: interval, threshold). Derived: None is filled in with the file's digest; a given one (a saved config.json)
    #: must still be the file's, else :class:`PolicyChanged` — the file was edited or the model re-trained.
    policy_sha256: str | None = None

    def __post_init__(self):
        require_int("episodes", self.episodes, minimum=1)
        require_int("seed", self.seed, minimum=0)
        require_int("workers", self.workers, minimum=1)
        validate_maintenance_fields(self)
        for field, (policy, _) in POLICY_FIELDS.items():
            if getattr(self, field) is not None and self.policy != policy:
                raise ParameterError(f"{field} is a parameter of the {policy} policy, not of policy {self.policy!r}")
        policy_of(self)  # the policy's own checks (ranges, at least one parameter, the file)
        digest = None if self.policy in POLICIES else policy_sha256(self.policy)
        if self.policy_sha256 is None:
            object.__setattr__(self, "policy_sha256", digest)
        elif digest is None:
            raise ParameterError(f"policy_sha256 is the digest of a policy file, not of policy {self.policy!r} "
                                 f"(give None)")  # fmt: skip
        elif self.policy_sha256 != digest:
            raise PolicyChanged(self.policy, self.policy_sha256, digest)


def short_digest(digest) -> str:
    """A digest as shown in messages: its first 12 hex digits (None: ``None``)."""
    return repr(digest) if digest is None else f"{digest[:12]}…"


class PolicyChanged(ParameterError):
    """A saved configuration's ``policy_sha256`` is not the policy file's digest any more: the file was edited or
    the model re-trained since (``policy``, ``saved``, ``now``: the path and both digests)."""

    def __init__(self, policy: str, saved: str, now: str):
        self.policy, self.saved, self.now = policy, saved, now
        super().__init__(f"policy_sha256 ({short_digest(saved)} saved, {short_digest(now)} now): the policy file "
                         f"{policy} changed since the configuration was saved")  # fmt: skip

    def __reduce__(self):  # pickled by its arguments (a worker process sends it back), not by its message
        return type(self), (self.policy, self.saved, self.now)


def policy_of(cfg: MaintainConfig):
    """The policy object a config names (:mod:`agents.maintenance_policies`); errors name the config field."""
    if cfg.policy == "never":
        return Never()
    if cfg.policy in ("interval", "threshold"):
        params = {f: getattr(cfg, c) for c, (p, f) in POLICY_FIELDS.items() if p == cfg.policy}
        try:
            return POLICIES[cfg.policy](**params)
        except ParameterError as exc:  # the policy's field names -> the config's (so that the CLI names the flag)
            msg = str(exc)
            for c, (p, f) in POLICY_FIELDS.items():
                if p == cfg.policy:
                    msg = msg.replace(f, c)
            raise ParameterError(msg) from None
    return policy_from_file(cfg.policy)


def make_env(cfg):
    """The maintenance env of a config with the :func:`agents._cli.add_maintenance_arguments` fields."""
    import gymnasium as gym

    import crossing_env  # noqa: F401  (registers the id)

    return gym.make(ENV_ID, **maintenance_env_kwargs(cfg))


def run_episode(env, policy, seed: int) -> dict:
    """One episode of ``policy`` on ``env`` reset with ``seed``: the row of episodes.csv (without ``episode``)."""
    t0 = time.perf_counter()
    names = env.unwrapped.observation_names()
    obs, info = env.reset(seed=int(seed))
    parts = {"maintenance": 0.0, "traffic": 0.0, "failure": 0.0, "total": 0.0}
    counts = dict.fromkeys(ACTIONS, 0)
    ret, steps, possession, invalid, invalid_steps = 0.0, 0, 0.0, 0, 0
    failure, failure_mgt = "", ""
    done = False
    while not done:
        action = np.asarray(policy.act(observation_dict(names, obs), info), dtype=np.int64)
        obs, reward, terminated, truncated, info = env.step(action)
        steps += 1
        ret += float(reward)
        for k in parts:
            parts[k] += float(info["costs"][k])
        for a in info["actions"]:
            counts[a] += 1
        possession += float(info["possession_h"])
        invalid += int(info["invalid_passages"])
        invalid_steps += int(not info["valid"])
        if info["failure"]:
            failure, failure_mgt = "; ".join(info["failure"]), float(info["mgt"])
        done = terminated or truncated
    row = {"seed": int(seed), "policy": policy.name, "lifecycle_cost_keur": parts["total"] / 1e3,
           "maintenance_keur": parts["maintenance"] / 1e3, "traffic_keur": parts["traffic"] / 1e3,
           "failure_keur": parts["failure"] / 1e3, "failed": int(bool(failure)), "failure_mgt": failure_mgt,
           "failure": failure, "mgt_reached": float(info["mgt"]), "steps": steps, **counts,
           "possession_h": possession, "invalid_passages": invalid, "invalid_steps": invalid_steps,
           "wall_time_s": time.perf_counter() - t0}  # fmt: skip
    if not math.isclose(-ret, row["lifecycle_cost_keur"], rel_tol=1e-9, abs_tol=1e-9):
        raise RunFailed(f"episode of seed {seed}: the return {ret!r} is not minus the cost {row['lifecycle_cost_keur']!r} k€")
    return row


# -- workers (one env per process) ---------------------------------------------------------------------------
_WORKER: dict = {}


def _worker_init(cfg: MaintainConfig, quiet: bool) -> None:
    import signal

    from sim_core.progress import QUIET_ENV_VAR

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if quiet:
        import os

        os.environ[QUIET_ENV_VAR] = "1"
    _WORKER["env"], _WORKER["policy"] = make_env(cfg), policy_of(cfg)


def _worker_episode(seed: int) -> dict:
    return run_episode(_WORKER["env"], _WORKER["policy"], seed)


def _csv_text(rows: Sequence[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def read_episodes(path: str | Path) -> list[dict]:
    """The rows of an episodes.csv (as strings)."""
    with Path(path).open(newline="") as fh:
        return list(csv.DictReader(fh))


#: Fields that do not change the episodes: a run may be resumed with other values (episodes: more extend it).
RESUME_FREE_FIELDS = ("out", "workers", "episodes")
OUTPUT_FILES = ("config.json", "episodes.csv")


def resume_differences(saved: dict, cfg: MaintainConfig) -> list[str]:
    """The fields (but :data:`RESUME_FREE_FIELDS`) in which ``cfg`` differs from a saved configuration, each as
    ``field (saved, now)``; a changed ``policy_sha256`` of the same policy file says that the file changed (a
    saved config.json without the field, from before digests were recorded, is not compared)."""
    new = to_data(cfg, tag=False)
    diff = []
    for k in new:
        if k in RESUME_FREE_FIELDS or saved.get(k, new[k]) == new[k]:
            continue
        if k == "policy_sha256":
            why = " — the policy file changed since the run started" if saved.get("policy") == new["policy"] else ""
            diff.append(f"policy_sha256 ({short_digest(saved[k])} saved, {short_digest(new[k])} now){why}")
        else:
            diff.append(f"{k} ({saved.get(k)!r} saved, {new[k]!r} now)")
    return diff


def summarize(rows: Sequence[dict]) -> dict:
    """Mean and sample standard deviation of the lifecycle cost [k€], the failures and the action counts."""
    cost = np.array([float(r["lifecycle_cost_keur"]) for r in rows])
    out = {"episodes": len(rows), "cost_mean_keur": float(cost.mean()) if len(rows) else 0.0,
           "cost_std_keur": float(cost.std(ddof=1)) if len(rows) > 1 else 0.0,
           "failures": int(sum(int(r["failed"]) for r in rows))}  # fmt: skip
    for a in ACTIONS:
        out[f"{a}_mean"] = float(np.mean([float(r[a]) for r in rows])) if len(rows) else 0.0
    return out


def run(cfg: MaintainConfig, *, overwrite: bool = False, resume: bool = False, quiet: bool = False) -> dict:
    """Run ``cfg.episodes`` episodes of the policy and write ``episodes.csv`` and ``config.json`` in ``cfg.out``
    (module docstring); returns :func:`summarize` of the episodes. ``resume``: continue the run in ``cfg.out``
    (its config.json must agree but for :data:`RESUME_FREE_FIELDS`, refused naming the fields)."""
    policy = policy_of(cfg)
    env = make_env(cfg)  # every argument is checked before the folder is touched
    if hasattr(policy, "check"):
        policy.check(env.observation_space, env.action_space)
    done: list[dict] = []
    if resume:
        saved = read_saved_config(Path(cfg.out) / "config.json", MaintainConfig, "--resume")
        diff = resume_differences(saved, cfg)
        if diff:
            raise ParameterError(f"--resume {cfg.out}: the configuration differs from the saved one in {'; '.join(diff)}")
        path = Path(cfg.out) / "episodes.csv"
        done = read_episodes(path) if path.is_file() else []
        if len(done) > cfg.episodes:
            raise ParameterError(f"episodes: {cfg.out} already holds {len(done)} episodes, more than {cfg.episodes}")
        if [int(r["seed"]) for r in done] != [cfg.seed + e for e in range(len(done))]:
            raise ParameterError(f"--resume {cfg.out}: its episodes.csv is not this run's (seeds differ)")
    label = f"[maintain {policy.name}]"
    with no_notices(quiet), output_folder(cfg.out, overwrite=overwrite, resume=resume, files=OUTPUT_FILES) as out:
        write_atomic(out / "config.json", dumps(cfg, tag=False, indent=2))
        rows = [dict(r) for r in done]
        write_atomic(out / "episodes.csv", _csv_text(rows))
        seeds = [cfg.seed + e for e in range(len(rows), cfg.episodes)]
        if not quiet:
            print(f"{label} {cfg.episodes} episodes of {cfg.horizon_mgt:g} MGT in steps of {cfg.step_mgt:g} MGT"
                  + (f", {len(rows)} already in {out / 'episodes.csv'}" if rows else ""), file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        ex = None
        try:
            if cfg.workers > 1 and len(seeds) > 1:
                import multiprocessing

                ex = ProcessPoolExecutor(min(cfg.workers, len(seeds)), mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_worker_init, initargs=(cfg, quiet))  # fmt: skip
                results = ex.map(_worker_episode, seeds)
            else:
                results = (run_episode(env, policy, s) for s in seeds)
            for s, row in zip(seeds, results):
                rows.append({"episode": s - cfg.seed, **row})
                write_atomic(out / "episodes.csv", _csv_text(rows))
                if not quiet:
                    fail = f"failed at {row['failure_mgt']:g} MGT" if row["failed"] else f"{row['mgt_reached']:g} MGT"
                    print(f"{label} episode {len(rows)}/{cfg.episodes} (seed {s}): {row['lifecycle_cost_keur']:.1f} k€, "
                          f"{fail}, {time.perf_counter() - t0:.0f} s elapsed", file=sys.stderr, flush=True)  # fmt: skip
        except KeyboardInterrupt:
            raise RunInterrupted(f"{len(rows)} of {cfg.episodes} episodes kept in {out / 'episodes.csv'}; continue "
                                 f"with: python -m agents.maintain --resume {out}") from None  # fmt: skip
        except (ParameterError, FloatingPointError, RuntimeError) as exc:
            if isinstance(exc, RunFailed):
                raise
            raise RunFailed(f"{exc}\n{len(rows)} of {cfg.episodes} episodes kept in {out / 'episodes.csv'}") from exc
        finally:
            if ex is not None:
                ex.shutdown(wait=False, cancel_futures=True)
            env.close()
    return summarize(rows)


# -- tuning the threshold policy -----------------------------------------------------------------------------
def threshold_grid(weld_at_mm: Sequence, grind_at_mm: Sequence, tamp_at_mm: Sequence) -> list[Threshold]:
    """The threshold policies of a grid (None in a list: that action off); combinations that would grind at
    or above the weld threshold (grinding never triggers) are left out, as is the all-None one."""
    out = []
    for w, g, t in itertools.product(weld_at_mm, grind_at_mm, tamp_at_mm):
        if g is not None and w is not None and g >= w:
            continue
        if w is None and g is None and t is None:
            continue
        out.append(Threshold(weld_at_mm=w, grind_at_mm=g, tamp_at_mm=t))
    return out


def policy_label(p) -> str:
    """A short folder-safe label of a threshold/interval policy: ``w4-g2-t6`` (``x`` = off)."""
    d = p.to_dict()
    f = lambda v: "x" if v is None else f"{v:g}"  # noqa: E731
    if d["policy"] == "threshold":
        return f"w{f(d['weld_at_mm'])}-g{f(d['grind_at_mm'])}-t{f(d['tamp_at_mm'])}"
    if d["policy"] == "interval":
        return f"g{f(d['grind_every_mgt'])}-w{f(d['weld_every_mgt'])}-t{f(d['tamp_every_mgt'])}"
    return d["policy"]


def config_for(policy, base: MaintainConfig, out: str, **changes) -> MaintainConfig:
    """A :class:`MaintainConfig` running ``policy`` (a Never/Interval/Threshold or a model path) with the env
    settings of ``base``; its ``policy_sha256`` is the policy's own, as it is now (never ``base``'s)."""
    import dataclasses

    fields = {c: None for c in POLICY_FIELDS}
    if isinstance(policy, (str, Path)):
        name = str(policy)
    else:
        name = policy.name
        d = policy.to_dict()
        for c, (p, f) in POLICY_FIELDS.items():
            if p == name:
                fields[c] = d[f]
    return dataclasses.replace(base, policy=name, out=str(out), **{"policy_sha256": None, **fields, **changes})


def best_of(results: Sequence[tuple], key: str = "cost_mean_keur"):
    """The (policy, summary) pair of the lowest mean cost (ties: the first)."""
    return min(results, key=lambda r: r[1][key])


def build_parser(prog: str = "python -m agents.maintain") -> argparse.ArgumentParser:
    ap = new_parser(prog, __doc__)
    ap.add_argument("--policy", required=True,
                    help="never, interval, threshold, a policy JSON file or a model folder of agents.train --env "
                         "maintenance")  # fmt: skip
    ap.add_argument("--episodes", type=int, required=True, help="episodes to run")
    ap.add_argument("--seed", type=int, default=0, help="episode e is reset with seed S + e")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--workers", type=int, default=1, help="parallel processes (one env each)")
    g = ap.add_argument_group("interval policy (each optional, at least one)")
    g.add_argument("--interval-grind-mgt", type=float, default=None,
                   help="grind every X MGT since the last rail work (default: no grinding)")
    g.add_argument("--interval-weld-mgt", type=float, default=None,
                   help="weld-restore every Y MGT since the last weld (default: no welding)")
    g.add_argument("--interval-tamp-mgt", type=float, default=None,
                   help="tamp every Z MGT since the last tamping (default: no tamping)")
    g = ap.add_argument_group("threshold policy on the observed condition (each optional, at least one)")
    g.add_argument("--weld-at-mm", type=float, default=None,
                   help="weld-restore when the worst height loss reaches A mm (default: no welding)")
    g.add_argument("--grind-at-mm", type=float, default=None,
                   help="grind when the worst height loss reaches B mm (below A; default: no grinding)")
    g.add_argument("--tamp-at-mm", type=float, default=None,
                   help="tamp when the differential settlement reaches C mm (default: no tamping)")
    add_maintenance_arguments(ap)
    add_output_arguments(ap, resume=True, quiet=True)
    return ap


def _config(args: argparse.Namespace) -> MaintainConfig:
    """The config of the parsed flags. A saved ``policy_sha256`` (``--config FILE``, ``--resume DIR``) is the
    saved policy's: with another ``--policy`` the new one's digest is taken; when the saved policy file changed
    since, the run is refused saying what to do (the saved configuration is not the policy as it is now)."""
    saved = getattr(args, "saved_fields", {})
    values = {"policy_sha256": None} if saved.get("policy") != args.policy else {}
    try:
        return config_from_args(MaintainConfig, args, **values)
    except PolicyChanged as exc:
        digests = f"policy_sha256 {short_digest(exc.saved)} saved, {short_digest(exc.now)} now"
        if getattr(args, "resume", None) is not None:
            raise ParameterError(f"--resume {args.resume}: the policy file {exc.policy} changed since the run started "
                                 f"({digests}); its episodes.csv holds episodes of the policy as it was: restore the "
                                 f"file to continue, or run the changed policy in a new --out folder") from None
        raise ParameterError(f"--config {args.config}: the policy file {exc.policy} changed since that configuration "
                             f"was saved ({digests}); restore the file to re-run it, or remove policy_sha256 from "
                             f"{args.config} to run the policy as it is now") from None  # fmt: skip


def main(argv=None, prog: str = "python -m agents.maintain") -> int:
    def report(cfg, s):
        return (f"{cfg.policy}: lifecycle cost {s['cost_mean_keur']:.1f} ± {s['cost_std_keur']:.1f} k€ over "
                f"{s['episodes']} episodes, {s['failures']} failed; files in {cfg.out}")  # fmt: skip

    return run_main("agents.maintain", build_parser(prog), argv, _config, run, report, config_cls=MaintainConfig,
                    options=lambda a: {"overwrite": a.overwrite, "resume": a.resume is not None,
                                       "quiet": a.quiet})  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())

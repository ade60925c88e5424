"""Reinforcement learning of crossing designs with stable-baselines3.

    python -m agents.train --algo {ppo,sac} --design {wing_rail,pad_stiffness,both} --total-timesteps N
                           --seed S --out DIR [--n-envs 2] [--scenarios random|reference|robust]
                           [--fidelity default] [--stretch paper|short] [--eval-freq 0] [--checkpoint-freq 0]
                           [--precompute-pads]
    python -m agents.train --env maintenance --algo {ppo,a2c} --total-timesteps N --seed S --out DIR
                           [--step-mgt 5] [--horizon-mgt 300] [--samples 4] [--max-updates 2] [--fidelity fast]
                           [--inspection-interval 1] [--height-noise 0] [--n-envs 2] [--vec subproc]

``--env maintenance`` trains a maintenance policy on crossing_env:CrossingMaintenance-v0 (sequential: gamma
0.99; MultiDiscrete actions, so PPO or A2C; observations and rewards normalised by VecNormalize; every timestep
one env step of --step-mgt MGT); the design flags (--design, --scenarios, --stretch, --n-control) do not apply.
The model folder runs with ``python -m agents.maintain --policy DIR``.

Writes ``DIR/model.zip``, ``DIR/vecnormalize.pkl`` (observation normalisation statistics, needed to run the
policy), ``DIR/logs/`` (CSV ``progress.csv``, TensorBoard events, ``monitor_*.csv`` episode records),
``DIR/best_design.json`` (the best design any env met during training, with its reward), ``DIR/summary.json``,
``DIR/checkpoints/`` and ``DIR/eval/`` when those callbacks are on, and ``DIR/config.json``. Ctrl-C (exit
status 130) says what was kept: the model as it was in ``DIR/interrupted/`` (model.zip, vecnormalize.pkl,
config.json naming the algorithm; no ``DIR/model.zip`` nor ``summary.json``, which mean a complete run), the
latest checkpoint, the logs. An existing
non-empty ``DIR`` is refused unless ``--overwrite``; ``--config FILE`` re-runs a saved ``config.json`` (flags
given beside it override its values). The one-shot env
(``horizon=1``) makes every timestep one design evaluation, so ``--total-timesteps`` is the simulation budget.
Same seed → same training (single process; with subprocess envs the schedule can differ in wall time only).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from sim_core.outputs import output_folder, write_atomic
from sim_core.serialize import dumps
from sim_core.validate import ParameterError, require_choice, require_int

from ._cli import (
    MaintenanceEnvFields,
    RunInterrupted,
    add_maintenance_arguments,
    add_output_arguments,
    add_simulation_arguments,
    config_from_args,
    new_parser,
    precompute_pads_if_asked,
    maintenance_env_kwargs,
    run_main,
    validate_maintenance_fields,
    validate_simulation_fields,
)

SCENARIOS = ("random", "reference", "robust")
ENVS = ("design", "maintenance")
MAINTENANCE_ENV_ID = "crossing_env:CrossingMaintenance-v0"
from .rl.factory import ALGOS, ALL_ALGOS, MAINTENANCE_ALGOS, make_vec_env


@dataclass(frozen=True)
class TrainConfig(MaintenanceEnvFields):
    algo: str = "ppo"
    design: str = "wing_rail"
    total_timesteps: int = 256
    seed: int = 0
    out: str = "results/train"
    n_envs: int = 2
    vec: str = "subproc"
    scenarios: str = "random"
    fidelity: str | None = None  # None: the env's own ("default" for design, "fast" for maintenance)
    stretch: str = "paper"
    n_control: int = 6
    eval_freq: int = 0
    eval_episodes: int = 3
    checkpoint_freq: int = 0
    progress_bar: bool = True
    precompute_pads: bool = False
    env: str = "design"

    def __post_init__(self):
        require_choice("env", self.env, ENVS)
        if self.fidelity is None:  # the flag's default: each env's own
            object.__setattr__(self, "fidelity", "fast" if self.env == "maintenance" else "default")
        validate_simulation_fields(self, SCENARIOS)
        validate_maintenance_fields(self)  # their defaults are valid: only flags given for the maintenance env can fail
        if self.env == "maintenance":
            if self.algo not in MAINTENANCE_ALGOS:
                raise ParameterError(f"algo must be one of {list(MAINTENANCE_ALGOS)} for --env maintenance (its "
                                     f"actions are MultiDiscrete), got {self.algo!r}")  # fmt: skip
        elif self.algo not in ALGOS:
            raise ParameterError(f"algo must be one of {list(ALGOS)} for --env design, got {self.algo!r}")
        require_int("total_timesteps", self.total_timesteps, minimum=1)
        require_int("n_envs", self.n_envs, minimum=1)
        require_choice("vec", self.vec, ("dummy", "subproc"))
        require_int("eval_freq", self.eval_freq, minimum=0)
        require_int("checkpoint_freq", self.checkpoint_freq, minimum=0)


def env_kwargs(cfg: TrainConfig) -> dict:
    return {"design": cfg.design, "n_control": cfg.n_control, "scenarios": cfg.scenarios, "fidelity": cfg.fidelity,
            "stretch": cfg.stretch}  # fmt: skip


def _rollout_length(total: int, n_envs: int, most: int) -> int:
    """Steps per env between updates: at least ~4 updates within the budget, at most ``most``, dividing the
    budget per env (whole rollouts: no silent overshoot)."""
    per_env = -(-total // max(1, n_envs))
    return next((n for n in range(max(2, min(most, per_env // 4)), 1, -1) if per_env % n == 0), 2)


def _maintenance_hyperparameters(cfg: TrainConfig, n_envs: int) -> dict:
    """Sequential decisions (gamma 0.99 over the episode's ~horizon/step steps), a little entropy to explore the
    MultiDiscrete actions; small rollouts because every timestep is a damage-loop update."""
    if cfg.algo == "ppo":
        n_steps = _rollout_length(cfg.total_timesteps, n_envs, 64)
        batch = n_steps * n_envs
        while batch > 32 and batch % 2 == 0:
            batch //= 2
        return {"n_steps": n_steps, "batch_size": max(2, batch), "n_epochs": 10, "gamma": 0.99, "gae_lambda": 0.95,
                "learning_rate": 3e-4, "ent_coef": 0.01}  # fmt: skip
    return {"n_steps": _rollout_length(cfg.total_timesteps, n_envs, 8), "gamma": 0.99, "gae_lambda": 0.95,
            "learning_rate": 7e-4, "ent_coef": 0.01}  # fmt: skip


def _hyperparameters(cfg: TrainConfig, n_envs: int) -> dict:
    """Small, sample-efficient settings: every timestep is a full passage simulation."""
    if cfg.env == "maintenance":
        return _maintenance_hyperparameters(cfg, n_envs)
    if cfg.algo == "ppo":
        # at least ~4 policy updates within the budget, at most 64 steps per env between updates, and a
        # rollout length that divides the budget (PPO collects whole rollouts: no silent overshoot)
        per_env = -(-cfg.total_timesteps // max(1, n_envs))
        n_steps = next((n for n in range(max(2, min(64, per_env // 4)), 1, -1) if per_env % n == 0), 2)
        batch = n_steps * n_envs
        while batch > 64 and batch % 2 == 0:
            batch //= 2
        return {"n_steps": n_steps, "batch_size": max(2, batch), "n_epochs": 10, "gamma": 0.0, "gae_lambda": 1.0,
                "learning_rate": 3e-4, "ent_coef": 0.0}  # fmt: skip
    return {"learning_starts": min(32, cfg.total_timesteps // 2), "batch_size": 32, "gamma": 0.0, "train_freq": 1,
            "gradient_steps": 1, "learning_rate": 3e-4, "buffer_size": 100_000}  # fmt: skip


#: What a run writes in its folder (removed first by ``--overwrite``, so no earlier episode log is mixed in).
OUTPUT_FILES = ("config.json", "model.zip", "vecnormalize.pkl", "best_design.json", "summary.json", "logs",
                "checkpoints", "eval", "interrupted")  # fmt: skip
#: Where an interrupted run saves its model as it was (a model folder of its own: model.zip + vecnormalize.pkl,
#: runnable as it is; the run folder's own model.zip and summary.json mean a complete run and are not written).
INTERRUPTED = "interrupted"


def run(cfg: TrainConfig, *, overwrite: bool = False) -> dict:
    """Train and write the run's files in ``cfg.out`` (an existing non-empty folder is refused unless
    ``overwrite``: :mod:`sim_core.outputs`); returns the content of ``summary.json``."""
    from crossing_env import DesignSpace

    if cfg.env == "maintenance":
        import gymnasium as gym

        gym.make(MAINTENANCE_ENV_ID, **maintenance_env_kwargs(cfg)).close()  # the env's own checks, before the folder
    else:
        DesignSpace(cfg.design, n_control=cfg.n_control)  # every argument is checked before the folder is touched
    with output_folder(cfg.out, overwrite=overwrite, files=OUTPUT_FILES) as out:
        (out / "logs").mkdir(parents=True, exist_ok=True)
        (out / "config.json").write_text(dumps(cfg, tag=False, indent=2))
        return _train_maintenance(cfg, out) if cfg.env == "maintenance" else _train(cfg, out)


def _eval_callback(cfg: TrainConfig, out: Path, venv, eval_venv):
    """An EvalCallback on ``eval_venv`` every ``cfg.eval_freq`` timesteps, normalised with the training statistics
    (frozen), writing to ``out/eval``."""
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.vec_env import VecNormalize

    eval_env = VecNormalize(eval_venv, norm_obs=True, norm_reward=False, training=False)
    eval_env.obs_rms = venv.obs_rms
    return EvalCallback(eval_env, n_eval_episodes=cfg.eval_episodes, eval_freq=max(1, cfg.eval_freq // cfg.n_envs),
                        log_path=str(out / "eval"), best_model_save_path=str(out / "eval"), deterministic=True)


def _latest_checkpoint(folder: Path) -> Path | None:
    """The checkpoint of the most timesteps in ``folder`` (CheckpointCallback's ``<algo>_<n>_steps.zip``)."""
    import re

    found = [(int(m.group(1)), f) for f in folder.glob("*_steps.zip") if (m := re.search(r"_(\d+)_steps\.zip$", f.name))]
    return max(found)[1] if found else None


def _save_model(model, venv, folder: Path) -> None:
    """``folder/model.zip`` and ``folder/vecnormalize.pkl``, each written aside and then renamed (the statistics
    first): a save cut short (Ctrl-C, a full disk) leaves no torn model.zip that would pass for a runnable model."""
    tmp = (folder / "model.zip.tmp.zip", folder / "vecnormalize.pkl.tmp")
    try:
        model.save(tmp[0])
        venv.save(str(tmp[1]))
        os.replace(tmp[1], folder / "vecnormalize.pkl")
        os.replace(tmp[0], folder / "model.zip")
    finally:
        for f in tmp:
            f.unlink(missing_ok=True)


def _interrupted(model, venv, cfg: TrainConfig, out: Path) -> RunInterrupted:
    """Save the partly trained model in ``out/interrupted/`` and say what the interrupted run kept and how to go
    on (the message of :class:`RunInterrupted`, exit status 130)."""
    kept, folder = [], out / INTERRUPTED
    try:
        folder.mkdir(exist_ok=True)
        _save_model(model, venv, folder)
        # its algorithm beside it, as for a complete run (ModelPolicy loads the class the config names)
        write_atomic(folder / "config.json", json.dumps({"algo": cfg.algo, "env": cfg.env,
                                                         "timesteps": int(model.num_timesteps)}, indent=2))
        kept.append(f"the model as it was in {folder} (model.zip, vecnormalize.pkl)")
    except (Exception, KeyboardInterrupt) as exc:  # noqa: BLE001 - say so and keep the rest
        why = "interrupted again while saving it" if isinstance(exc, KeyboardInterrupt) else f"{type(exc).__name__}: {exc}"
        kept.append(f"no partial model ({why})")
    ckpt = _latest_checkpoint(out / "checkpoints") if cfg.checkpoint_freq else None
    if ckpt is not None:
        kept.append(f"the latest checkpoint {ckpt}")
    if (out / "eval" / "best_model.zip").is_file():
        kept.append(f"the best evaluated model {out / 'eval' / 'best_model.zip'}")
    if (out / "best_design.json").is_file():
        kept.append(f"the best design tried {out / 'best_design.json'}")
    kept.append(f"the logs in {out / 'logs'}")
    return RunInterrupted(f"training stopped at timestep {int(model.num_timesteps)} of {cfg.total_timesteps}, no "
                          f"model.zip nor summary.json (they mean a complete run); kept: {'; '.join(kept)}. Train "
                          f"again with: python -m agents.train --config {out / 'config.json'} --out NEW (or "
                          f"--overwrite, which removes what was kept here)")  # fmt: skip


def _learn_and_save(model, venv, callbacks: list, cfg: TrainConfig, out: Path) -> float:
    """Train, save the model and the normalisation statistics, and return the wall time in s. The logger's
    files (``progress.csv``, TensorBoard events) and every environment are closed whatever happens, so that an
    interrupted or failed run leaves no open file behind; closing an env whose process is gone (Ctrl-C reaches
    subprocess envs too) does not hide the run's own error. Ctrl-C raises :class:`RunInterrupted` saying what was
    kept, the partly trained model saved in ``out/interrupted/`` (:func:`_interrupted`)."""
    from stable_baselines3.common.callbacks import CallbackList, EvalCallback

    finished = False
    try:
        t0 = time.perf_counter()
        try:
            model.learn(total_timesteps=cfg.total_timesteps, callback=CallbackList(callbacks),
                        progress_bar=cfg.progress_bar)  # fmt: skip
            wall = time.perf_counter() - t0
            _save_model(model, venv, out)
        except KeyboardInterrupt:  # while training, or while saving the trained model
            raise _interrupted(model, venv, cfg, out) from None
        finished = True
        return wall
    finally:
        model.logger.close()
        for env in [venv] + [cb.eval_env for cb in callbacks if isinstance(cb, EvalCallback)]:
            try:
                env.close()
            except (EOFError, OSError):  # a subprocess env already gone: only a finished run reports it
                if finished:
                    raise


def _train_maintenance(cfg: TrainConfig, out: Path) -> dict:
    """PPO or A2C on the maintenance env (module docstring); writes the same files as the design path but
    best_design.json (there is no design)."""
    import torch
    from stable_baselines3 import A2C, PPO
    from stable_baselines3.common.callbacks import CheckpointCallback
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(1)  # tiny networks: one thread each, so that parallel runs do not compete
    set_random_seed(cfg.seed)
    kwargs = maintenance_env_kwargs(cfg)
    hyper = _hyperparameters(cfg, cfg.n_envs)
    venv = make_vec_env(cfg.n_envs, seed=cfg.seed, vec=cfg.vec, monitor_dir=out / "logs", env_id=MAINTENANCE_ENV_ID,
                        info_keywords=("mgt",), **kwargs)  # fmt: skip
    venv = VecNormalize(venv, norm_obs=True, norm_reward=True, gamma=hyper["gamma"])
    cls = PPO if cfg.algo == "ppo" else A2C
    model = cls("MlpPolicy", venv, seed=cfg.seed, verbose=0, device="cpu", **hyper)
    model.set_logger(configure(str(out / "logs"), ["csv", "tensorboard"]))
    callbacks = []
    if cfg.checkpoint_freq:
        callbacks.append(CheckpointCallback(max(1, cfg.checkpoint_freq // cfg.n_envs), str(out / "checkpoints"),
                                            name_prefix=cfg.algo, save_vecnormalize=True))  # fmt: skip
    if cfg.eval_freq:
        callbacks.append(_eval_callback(cfg, out, venv, make_vec_env(1, seed=cfg.seed + 10_000, vec="dummy",
                                                                     env_id=MAINTENANCE_ENV_ID,
                                                                     info_keywords=("mgt",), **kwargs)))  # fmt: skip
    wall = _learn_and_save(model, venv, callbacks, cfg, out)
    summary = {"algo": cfg.algo, "env": cfg.env, "requested_timesteps": cfg.total_timesteps,
               "total_timesteps": int(model.num_timesteps), "env_steps_mgt": cfg.step_mgt, "wall_time_s": wall,
               "hyperparameters": hyper}  # fmt: skip
    (out / "summary.json").write_text(dumps(summary, tag=False, indent=2))
    return summary


def _train(cfg: TrainConfig, out: Path) -> dict:
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CheckpointCallback
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    precompute_pads_if_asked(cfg, workers=cfg.n_envs)
    set_random_seed(cfg.seed)
    venv = make_vec_env(cfg.n_envs, seed=cfg.seed, vec=cfg.vec, monitor_dir=out / "logs", **env_kwargs(cfg))
    venv = VecNormalize(venv, norm_obs=True, norm_reward=False)
    cls = PPO if cfg.algo == "ppo" else SAC
    model = cls("MlpPolicy", venv, seed=cfg.seed, verbose=0, device="cpu", **_hyperparameters(cfg, cfg.n_envs))
    model.set_logger(configure(str(out / "logs"), ["csv", "tensorboard"]))
    from .rl.callbacks import BestDesignCallback

    callbacks = [BestDesignCallback(out / "best_design.json")]
    if cfg.checkpoint_freq:
        callbacks.append(CheckpointCallback(max(1, cfg.checkpoint_freq // cfg.n_envs), str(out / "checkpoints"),
                                            name_prefix=cfg.algo, save_vecnormalize=True))  # fmt: skip
    if cfg.eval_freq:
        callbacks.append(_eval_callback(cfg, out, venv, make_vec_env(1, seed=cfg.seed + 10_000, vec="dummy",
                                                                     **{**env_kwargs(cfg), "scenarios": "reference"})))
    wall = _learn_and_save(model, venv, callbacks, cfg, out)
    from crossing_env.evaluate import resolve_scenarios

    per_step = len(resolve_scenarios("robust")) if cfg.scenarios == "robust" else 1
    summary = {"algo": cfg.algo, "requested_timesteps": cfg.total_timesteps, "total_timesteps": int(model.num_timesteps),
               "simulated_passages": int(model.num_timesteps) * per_step, "wall_time_s": wall,
               "hyperparameters": _hyperparameters(cfg, cfg.n_envs)}  # fmt: skip
    (out / "summary.json").write_text(dumps(summary, tag=False, indent=2))
    return summary


def build_parser(prog: str = "python -m agents.train") -> argparse.ArgumentParser:
    ap = new_parser(prog, __doc__)
    ap.add_argument("--algo", required=True, choices=ALL_ALGOS,
                    help="stable-baselines3 algorithm: ppo or sac for the design env, ppo or a2c for the maintenance env")
    ap.add_argument("--total-timesteps", type=int, required=True,
                    help="training timesteps, each one design evaluation or one maintenance step (the simulation budget)")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--env", default="design", choices=ENVS,
                    help="design: the crossing-design env (CrossingDesign-v1); maintenance: CrossingMaintenance-v0")
    add_simulation_arguments(ap, scenarios=SCENARIOS, default_scenarios="random")
    fidelity = next(a for a in ap._actions if a.dest == "fidelity")
    fidelity.default = None
    fidelity.help = "numerical preset of every passage (sim_core.FIDELITY; default: default for --env design, fast " \
                    "for --env maintenance)"  # fmt: skip
    add_maintenance_arguments(ap, fidelity=False)
    ap.add_argument("--n-envs", type=int, default=2, help="parallel environments")
    ap.add_argument("--vec", default="subproc", choices=("dummy", "subproc"),
                    help="vector env: subproc (one process per env) or dummy (all in this process)")
    ap.add_argument("--eval-freq", type=int, default=0, help="evaluate every N timesteps (0: off)")
    ap.add_argument("--eval-episodes", type=int, default=3, help="episodes per evaluation (with --eval-freq)")
    ap.add_argument("--checkpoint-freq", type=int, default=0, help="checkpoint every N timesteps (0: off)")
    ap.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    add_output_arguments(ap)
    return ap


def main(argv=None, prog: str = "python -m agents.train") -> int:
    return run_main("agents.train", build_parser(prog), argv,
                    lambda a: config_from_args(TrainConfig, a, progress_bar=not a.no_progress), run,
                    lambda cfg, s: f"{cfg.algo}: {s['total_timesteps']} timesteps in {s['wall_time_s']:.0f} s; "
                                   f"model in {cfg.out}/model.zip",
                    config_cls=TrainConfig, inverse={"progress_bar": "no_progress"})  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())

"""Env factories for stable-baselines3: one monitored env, or a vectorised batch (dummy or subprocess)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

from crossing_env import DEFAULT_ENV_ID

ALGOS = ("ppo", "sac")
#: The algorithms for the maintenance env (MultiDiscrete actions: SAC cannot act on them).
MAINTENANCE_ALGOS = ("ppo", "a2c")
ALL_ALGOS = ("ppo", "sac", "a2c")


def make_env(env_id: str = DEFAULT_ENV_ID, *, seed: int = 0, rank: int = 0,
             monitor_dir: str | Path | None = None, info_keywords: tuple = ("impact_load_N",),
             **env_kwargs: Any) -> Callable[[], Any]:  # fmt: skip
    """A thunk creating the env ``env_id`` (registered by ``import crossing_env`` in any process), wrapped in
    SB3's ``Monitor`` (episode returns/lengths to ``monitor_dir``, with the last info's ``info_keywords``),
    seeded with ``seed + rank``."""

    def _init():
        import gymnasium as gym
        from stable_baselines3.common.monitor import Monitor

        import crossing_env  # noqa: F401  (registers the ids in subprocess workers too)

        env = gym.make(env_id, **env_kwargs)
        path = None if monitor_dir is None else str(Path(monitor_dir) / f"monitor_{rank}")
        env = Monitor(env, filename=path, info_keywords=tuple(info_keywords))
        env.reset(seed=seed + rank)
        env.action_space.seed(seed + rank)
        return env

    return _init


def make_vec_env(n_envs: int = 1, *, seed: int = 0, vec: str = "dummy", monitor_dir: str | Path | None = None,
                 env_id: str = DEFAULT_ENV_ID, info_keywords: tuple = ("impact_load_N",), **env_kwargs: Any):  # fmt: skip
    """``n_envs`` envs as an SB3 VecEnv: ``vec="dummy"`` (one process) or ``"subproc"`` (one process each)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if vec not in ("dummy", "subproc"):
        raise ValueError(f"vec must be 'dummy' or 'subproc', got {vec!r}")
    fns = [make_env(env_id, seed=seed, rank=i, monitor_dir=monitor_dir, info_keywords=info_keywords, **env_kwargs)
           for i in range(n_envs)]
    if vec == "subproc" and n_envs > 1:
        return SubprocVecEnv(fns, start_method="spawn")
    return DummyVecEnv(fns)

"""Loading a trained policy (stable-baselines3 model + the observation normalisation saved beside it)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from sim_core.validate import ParameterError


def normalisation_file(model_file: str | Path) -> Path:
    """The observation normalisation saved with a model file: ``vecnormalize.pkl`` beside ``model.zip`` (and
    beside any other name), ``<prefix>_vecnormalize_<n>_steps.pkl`` beside a checkpoint ``<prefix>_<n>_steps.zip``
    (stable-baselines3's ``CheckpointCallback(save_vecnormalize=True)``, ``agents.train --checkpoint-freq``): a
    checkpoint run with the final statistics would act on wrongly scaled observations."""
    p = Path(model_file)
    m = re.fullmatch(r"(.+)_(\d+)_steps\.zip", p.name)
    return p.with_name(f"{m.group(1)}_vecnormalize_{m.group(2)}_steps.pkl" if m else "vecnormalize.pkl")


def load_policy(path: str | Path, env):
    """``(model, normaliser)`` of an ``agents.train`` output: a PPO or SAC ``model.zip`` and, when present, the
    ``vecnormalize.pkl`` beside it (in evaluation mode; ``None`` otherwise). ``env`` is any env with the
    model's spaces (the normaliser needs one to wrap)."""
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    path = Path(path)
    model = None
    for cls in (PPO, SAC):
        try:
            model = cls.load(path, device="cpu")
            break
        except Exception:  # noqa: BLE001 - not this algorithm's file; try the other
            continue
    if model is None:
        raise ParameterError(f"{path}: not a stable-baselines3 PPO or SAC model")
    stats = normalisation_file(path)
    norm = None
    if stats.exists():
        norm = VecNormalize.load(str(stats), DummyVecEnv([lambda: env]))
        norm.training = False
        norm.norm_reward = False
    return model, norm


def act(model, norm, obs) -> np.ndarray:
    """The policy's deterministic action for one observation (normalised first when a normaliser is given)."""
    o = obs if norm is None else norm.normalize_obs(obs)
    a, _ = model.predict(o, deterministic=True)
    return np.asarray(a, dtype=np.float32)

"""Run in a spawn/forkserver child: make the env by its ``crossing_env:`` id with crossing_env not yet imported.

Kept free of crossing_env and pytest imports, so that the child proves that ``gymnasium.make`` alone imports
and registers the package.
"""

from __future__ import annotations

import sys


def make_and_step(queue, env_id: str, kwargs: dict, seed: int, action) -> None:
    try:
        already = "crossing_env" in sys.modules
        import gymnasium as gym

        env = gym.make(env_id, **kwargs)
        obs, info = env.reset(seed=seed)
        obs2, reward, terminated, truncated, info2 = env.step(action)
        queue.put({"imported_before_make": already, "obs": obs, "scenario": info["scenario"], "obs2": obs2,
                   "reward": reward, "terminated": terminated, "evaluation": info2["evaluation"]})  # fmt: skip
    except BaseException as exc:  # report, never hang the parent
        queue.put({"error": repr(exc)})


def make_and_step_plain(queue, env_id: str, kwargs: dict, seed: int, action) -> None:
    """As :func:`make_and_step` for an env whose info has no scenario (the maintenance env)."""
    try:
        already = "crossing_env" in sys.modules
        import gymnasium as gym

        env = gym.make(env_id, **kwargs)
        obs, info = env.reset(seed=seed)
        obs2, reward, terminated, truncated, info2 = env.step(action)
        queue.put({"imported_before_make": already, "obs": obs, "obs2": obs2, "reward": reward,
                   "terminated": terminated})  # fmt: skip
    except BaseException as exc:  # report, never hang the parent
        queue.put({"error": repr(exc)})

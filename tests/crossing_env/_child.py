"""Run in a spawn/forkserver child: make the env by its ``crossing_env:`` id with crossing_env not yet imported.

Kept free of crossing_env and pytest imports, so that the child proves that ``gymnasium.make`` alone imports
and registers the package.
"""

from __future__ import annotations

import sys


def make_and_step(queue, env_id: str, kwargs: dict, seed: int, action, design_info: bool = True) -> None:
    """Make ``env_id``, reset with ``seed``, step ``action`` and put what the parent compares on ``queue``;
    ``design_info``: also the design env's ``info["scenario"]`` and ``info["evaluation"]``."""
    try:
        already = "crossing_env" in sys.modules
        import gymnasium as gym

        env = gym.make(env_id, **kwargs)
        obs, info = env.reset(seed=seed)
        obs2, reward, terminated, truncated, info2 = env.step(action)
        out = {"imported_before_make": already, "obs": obs, "obs2": obs2, "reward": reward, "terminated": terminated}
        if design_info:
            out.update(scenario=info["scenario"], evaluation=info2["evaluation"])
        queue.put(out)
    except BaseException as exc:  # report, never hang the parent
        queue.put({"error": repr(exc)})

"""Vectorised and multi-process use: AsyncVectorEnv with 2 workers, spawn/forkserver children making the env by id."""

from __future__ import annotations

import multiprocessing as mp

import gymnasium as gym
import numpy as np
import pytest

from ._child import make_and_step
from .common import ENV_ID, TEST_KW

ACTIONS = [np.array([[0.2, -0.1, 0.4, 0.0, 0.3, 0.6], [-0.5, 0.5, 0.0, 0.2, -0.2, 0.1]], dtype=np.float32),
           np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0], [1.0, 0.2, -0.3, 0.0, 0.0, -0.6]], dtype=np.float32)]  # fmt: skip


def _run(vec):
    out = [vec.reset(seed=[21, 22])[0]]
    for a in ACTIONS:
        obs, rew, term, trunc, info = vec.step(a)
        out += [obs, rew, term, trunc]
    vec.close()
    return out


def test_async_vector_env_with_two_workers_matches_the_sync_one():
    async_vec = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="async", **TEST_KW)
    assert isinstance(async_vec, gym.vector.AsyncVectorEnv)
    assert async_vec.single_action_space.shape == (6,)
    a = _run(async_vec)
    s = _run(gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", **TEST_KW))
    for x, y in zip(a, s):
        assert np.array_equal(x, y)
    assert a[2].dtype == np.float64 and np.all(a[3])  # rewards; one-shot episodes terminate
    assert not np.array_equal(a[0][0], a[0][1])  # the two workers draw different scenarios


@pytest.mark.parametrize("method", ["spawn", "forkserver"])
def test_child_process_makes_the_env_by_its_crossing_env_id(method):
    ctx = mp.get_context(method)
    q = ctx.Queue()
    action = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.5], dtype=np.float32)
    p = ctx.Process(target=make_and_step, args=(q, ENV_ID, TEST_KW, 4, action))
    p.start()
    try:
        res = q.get(timeout=240)
    finally:
        p.join(timeout=60)
    assert "error" not in res, res.get("error")
    assert res["imported_before_make"] is False
    local = gym.make(ENV_ID, **TEST_KW)
    obs, info = local.reset(seed=4)
    obs2, reward, terminated, _, info2 = local.step(action)
    assert np.array_equal(res["obs"], obs) and res["scenario"] == info["scenario"]
    assert np.array_equal(res["obs2"], obs2) and res["reward"] == reward and res["terminated"] is terminated
    assert res["evaluation"] == info2["evaluation"]


@pytest.mark.slow
def test_async_vector_env_with_spawn_workers():
    vec = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="async", vector_kwargs={"context": "spawn"}, **TEST_KW)
    a = _run(vec)
    s = _run(gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", **TEST_KW))
    for x, y in zip(a, s):
        assert np.array_equal(x, y)

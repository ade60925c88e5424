"""Scaling out: optimiser batches on a local Dask cluster (skip without the extra)."""

from __future__ import annotations

import numpy as np
import pytest

from agents.optimizers import Bounds, make_optimizer

from .test_optimizers import BOUNDS, sphere


@pytest.mark.slow
def test_optimizer_on_a_local_dask_cluster_matches_the_serial_history():
    pytest.importorskip("dask.distributed")
    from agents.distributed import dask_executor

    ref = make_optimizer("cma").run(sphere, BOUNDS, 16, seed=2, batch_size=4)
    with dask_executor(n_workers=2) as ex:
        h = make_optimizer("cma").run(sphere, BOUNDS, 16, seed=2, batch_size=4, executor=ex)
    assert np.array_equal(h.points, ref.points) and np.array_equal(h.values, ref.values)
    assert isinstance(BOUNDS, Bounds)


@pytest.mark.slow
def test_rllib_ppo_trains_through_the_env_creator_on_a_local_ray_cluster():
    """Ray RLlib (own extra, ``pip install -e ".[ray]"``): one PPO iteration with one remote env runner, which
    builds the env through ``rllib_env_creator`` in its own process. Skipped when Ray is not installed (it pins
    its own gymnasium, so the dev extra leaves it out)."""
    ray = pytest.importorskip("ray")
    pytest.importorskip("ray.rllib")
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.tune.registry import register_env

    from agents.distributed import rllib_env_creator

    ray.init(num_cpus=2, include_dashboard=False, ignore_reinit_error=True, log_to_driver=False)
    try:
        register_env("crossing_design", rllib_env_creator)
        env_config = {"design": "wing_rail", "fidelity": "fast", "stretch": "short", "scenarios": "reference"}
        config = (
            PPOConfig()
            .environment("crossing_design", env_config=env_config)
            .env_runners(num_env_runners=1, rollout_fragment_length=4)
            .training(train_batch_size_per_learner=8, minibatch_size=4, num_epochs=1)
        )
        algo = config.build_algo() if hasattr(config, "build_algo") else config.build()
        try:
            result = algo.train()
        finally:
            algo.stop()
        assert result["training_iteration"] == 1
        runners = result.get("env_runners", {})
        steps = (result.get("num_env_steps_sampled_lifetime") or runners.get("num_env_steps_sampled_lifetime")
                 or result.get("timesteps_total", 0))  # the key moved between Ray versions
        assert steps >= 8
    finally:
        ray.shutdown()

"""CrossingDesignEnv: both env checkers on every design mode, determinism, pickling, bad input, options, render."""

from __future__ import annotations

import gc
import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

from sim_core.validate import ParameterError

import crossing_env
from crossing_env import ENV_IDS, CrossingDesignEnv, Design, EvaluationResult, OperatingPoint

from .common import ENV_ID, MODES, TEST_KW

HOLLOW = OperatingPoint(90 / 3.6, "hollow_4mm", 1e-3)


def make(**kw):
    return gym.make(ENV_ID, **{**TEST_KW, **kw})


def _no_warnings(record) -> list[str]:
    return [f"{w.category.__name__}: {w.message}" for w in record]


def test_ids_are_registered_idempotently_and_make_every_mode():
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        assert crossing_env.register_envs() and crossing_env.register_envs()
    assert _no_warnings(rec) == []  # no "Overriding environment" warning
    for env_id, kwargs in ENV_IDS.items():
        assert env_id in gym.registry and gym.registry[env_id].entry_point == crossing_env.ENTRY_POINT
        env = gym.make(f"crossing_env:{env_id}", **TEST_KW)
        assert env.spec.id == env_id
        assert env.unwrapped.design_space.mode == kwargs.get("design", "wing_rail")
    assert gym.make(ENV_ID, design="both", **TEST_KW).action_space.shape == (7,)
    assert gym.make(ENV_ID, design="pad_stiffness", **TEST_KW).action_space.shape == (1,)
    robust = gym.make("crossing_env:CrossingDesignRobust-v1", **TEST_KW).unwrapped
    assert robust.fixed_scenarios == crossing_env.ROBUST_SET


@pytest.mark.parametrize("mode", MODES)
def test_gymnasium_and_sb3_env_checkers_pass_without_warnings(mode):
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    gc.collect()  # earlier tests' garbage warns (if at all) before recording: only the checkers' warnings count here
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        gym_check(make(design=mode, render_mode="rgb_array").unwrapped, skip_render_check=False)
        sb3_check(make(design=mode).unwrapped, warn=True)
    assert _no_warnings(rec) == []


def test_env_checkers_on_iterative_redesign():
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    gc.collect()  # earlier tests' garbage warns (if at all) before recording: only the checkers' warnings count here
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        gym_check(make(design="both", horizon=3).unwrapped)
        sb3_check(make(design="wing_rail", horizon=2, reset_passage=False).unwrapped, warn=True)
    assert _no_warnings(rec) == []


def _rollout(env, seed: int, episodes: int = 2):
    env.action_space.seed(seed)
    out = []
    obs, info = env.reset(seed=seed)
    out.append((obs, info["scenario"]))
    for _ in range(episodes):
        done = False
        while not done:
            obs, rew, term, trunc, info = env.step(env.action_space.sample())
            out.append((obs, rew, term, trunc, info["evaluation"]))
            done = term or trunc
        obs, info = env.reset()
        out.append((obs, info["scenario"]))
    return out


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b)
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def test_same_seed_gives_identical_rollouts_and_other_seeds_differ():
    a = _rollout(make(horizon=2, reset_passage=False), 11)
    b = _rollout(make(horizon=2, reset_passage=False), 11)
    assert _same(a, b)
    c = make(horizon=2, reset_passage=False)
    assert not _same(c.reset(seed=12)[1]["scenario"], a[0][1])
    # the rewards are Python floats
    assert all(type(step[1]) is float for step in a if len(step) == 5)


def test_pickle_round_trip_mid_episode_continues_identically():
    env = make(horizon=3, render_mode="rgb_array")
    env.reset(seed=3, options={"scenario": HOLLOW})
    env.step(np.full(6, 0.4, dtype=np.float32))
    clone = pickle.loads(pickle.dumps(env))
    assert clone.unwrapped._sim is None  # the simulator is not pickled; it is rebuilt lazily
    assert clone.unwrapped.current_design == env.unwrapped.current_design
    action = np.array([0.1, -0.2, 0.3, 0.5, -1.0, 1.0], dtype=np.float32)
    r1, r2 = env.step(action), clone.step(action)
    assert _same(r1[:4], r2[:4]) and r1[4]["evaluation"] == r2[4]["evaluation"]
    assert clone.render().shape == (540, 720, 3)
    # the np_random stream survives the round trip too
    assert _same(pickle.loads(pickle.dumps(env)).unwrapped.np_random.random(3), env.unwrapped.np_random.random(3))


@pytest.mark.parametrize("kw, name", [
    ({"design": "rails"}, "design"), ({"n_control": 0}, "n_control"), ({"n_control": 3.0}, "n_control"),
    ({"max_offset": 0.5}, "max_offset"), ({"wing_zone": (47.5, 47.4)}, "wing_zone"),
    ({"pad_range": (60e6, 1e9)}, "pad_range"), ({"pad_levels": 0}, "pad_levels"), ({"horizon": 0}, "horizon"),
    ({"horizon": 2.5}, "horizon"), ({"redesign_step": 0.0}, "redesign_step"), ({"scenarios": "typical"}, "scenarios"),
    ({"scenarios": []}, "scenarios"), ({"scenarios": {"speed_range": (1.0, 2.0)}}, "speed_range"),
    ({"aggregate": "median"}, "aggregate"), ({"fidelity": "ultra"}, "fidelity"), ({"stretch": "long"}, "stretch"),
    ({"stretch": (30.0, 20.0)}, "x_start"), ({"stretch": (46.8, 1.0)}, "wing_zone"),
    ({"manufacturability_weight": -1.0}, "manufacturability_weight"),
    ({"pressure_weight": math.nan}, "pressure_weight"),
    ({"render_mode": "ansi"}, "render_mode"), ({"reset_passage": "yes"}, "reset_passage"), ({"cache": 3}, "cache"),
])  # fmt: skip
def test_invalid_constructor_arguments_raise_at_construction_naming_the_argument(kw, name):
    with pytest.raises(ParameterError, match=name):
        CrossingDesignEnv(**{**TEST_KW, **kw})


def test_bad_and_out_of_range_actions():
    env = CrossingDesignEnv(**TEST_KW)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(6))
    env.reset(seed=0)
    for bad in ([math.nan] + [0.0] * 5, [0.0] * 5 + [math.inf], [-math.inf] * 6):
        with pytest.raises(ParameterError, match="NaN or inf"):
            env.step(np.array(bad, dtype=np.float32))
    with pytest.raises(ParameterError, match="shape"):
        env.step(np.zeros(5))
    with pytest.raises(ParameterError, match="action"):
        env.step("up")
    obs, rew, term, trunc, info = env.step(np.array([3.0, -2.0, 0.5, 0.0, 0.0, 1.0]))
    assert info["action_clipped"] is True and term and not trunc
    assert info["design"]["wing_offsets"] == pytest.approx([3e-3, -3e-3, 1.5e-3, 0.0, 0.0, 3e-3])
    assert env.observation_space.contains(obs)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(6))  # the one-shot episode is over
    with pytest.raises(ParameterError, match="unknown option"):
        env.reset(options={"wheel": "S1002"})
    with pytest.raises(ParameterError, match="OperatingPoint.wheel"):
        env.reset(options={"scenario": {"wheel": "P8"}})
    env.reset(seed=1)
    _, _, _, _, info = env.step(np.full(6, 0.5))
    assert info["action_clipped"] is False


def test_info_holds_every_reward_term_and_the_raw_impact_load():
    env = make(design="both")
    obs, info = env.reset(seed=5, options={"scenario": HOLLOW})
    assert info["scenario"] == HOLLOW.to_dict() and "impact_load_N" not in info
    obs, rew, term, trunc, info = env.step(np.array([0.0] * 6 + [1.0], dtype=np.float32))
    t = info["reward_terms"]
    assert rew == t["reward"] == -(t["impact_ratio"] + t["manufacturability_penalty"] + t["pressure_penalty"])
    assert info["impact_load_N"] == info["impact_loads_N"][0] == pytest.approx(t["impact_ratio"] * 98.1e3)
    assert info["impact_load_N"] > 98.1e3
    assert info["design"]["pad_stiffness"] == 240e6  # the top of the test pad range
    r = info["evaluation"]
    assert isinstance(r, EvaluationResult) and r.design == Design.from_dict(info["design"])
    d = info["diagnostics"]
    assert set(d["passages"][0]) >= {"impact_position", "transition_position", "max_contact_pressure", "flight_steps"}
    assert {"feasible", "violation", "max_slope", "max_curvature", "fidelity"} <= set(d)
    feats = dict(zip(env.unwrapped.observation_layout.names(), obs))
    assert feats["has_passage"] == 1.0 and feats["impact_ratio"] == pytest.approx(t["impact_ratio"], rel=1e-6)
    assert feats["wheel=hollow_4mm"] == 1.0 and feats["design[6]"] == 1.0


def test_iterative_redesign_moves_the_design_and_truncates_at_the_horizon():
    env = make(design="wing_rail", horizon=3, redesign_step=0.5)
    start = Design(wing_offsets=(0.0,) * 5 + (2e-3,))
    obs, info = env.reset(seed=2, options={"scenario": "reference", "design": start})
    assert "impact_load_N" in info  # the initial design was simulated at reset (auto for horizon > 1)
    assert obs[5] == pytest.approx(2 / 3, rel=1e-6)
    a = np.array([0, 0, 0, 0, 1.0, 1.0], dtype=np.float32)
    obs, _, term, trunc, info = env.step(a)
    assert obs[4] == pytest.approx(0.5) and obs[5] == 1.0 and info["design_clipped"] is True
    assert not term and not trunc
    _, _, term, trunc, _ = env.step(a)
    assert not term and not trunc
    obs, _, term, trunc, _ = env.step(a)
    assert not term and trunc and obs[-1] == 1.0


def test_fixed_scenario_sets_and_the_robust_flag():
    env = make(scenarios=[crossing_env.REFERENCE, HOLLOW], aggregate="worst")
    obs, info = env.reset(seed=0)
    assert len(info["scenario"]) == 2
    _, rew, _, _, info = env.step(np.zeros(6, dtype=np.float32))
    assert len(info["impact_loads_N"]) == 2 and info["impact_load_N"] == max(info["impact_loads_N"])
    assert rew == -max(p.impact_ratio for p in info["evaluation"].passages)
    feats = dict(zip(env.unwrapped.observation_layout.names(), obs))
    assert feats["scenario_set"] == 1.0 and feats["wheel=hollow_4mm"] == 0.5


def test_rgb_array_render_and_no_render_mode():
    env = make(render_mode="rgb_array")
    env.reset(seed=0)
    before = env.render()
    assert before.shape == (540, 720, 3) and before.dtype == np.uint8
    env.step(np.full(6, 0.3, dtype=np.float32))
    after = env.render()
    assert after.shape == before.shape and not np.array_equal(after, before) and after.std() > 5
    plain = CrossingDesignEnv(**TEST_KW)
    plain.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert plain.render() is None


def test_human_render_mode_through_gymnasiums_wrapper(monkeypatch):
    pytest.importorskip("pygame")
    from gymnasium.wrappers import HumanRendering

    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    with pytest.warns(UserWarning, match="HumanRendering"):
        env = make(render_mode="human")
    assert isinstance(env, HumanRendering) and env.render_mode == "human"
    env.reset(seed=0)
    env.step(np.zeros(6, dtype=np.float32))
    env.close()

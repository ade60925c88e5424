"""CrossingMaintenance-v0: Gymnasium conventions, the maintenance actions' effects and costs, failure, inspections."""

from __future__ import annotations

import multiprocessing as mp
import pickle

import gymnasium as gym
import numpy as np
import pytest

from crossing_env import CostModel, Design
from crossing_env.maintenance import CrossingMaintenanceEnv
from sim_core.validate import ParameterError

from ._child import make_and_step

ID = "crossing_env:CrossingMaintenance-v0"
# two 1-MGT steps, two passages per update (one per traffic class), one update per step (≈ 0.6 s a step at fast)
TINY = {"step_mgt": 1.0, "horizon_mgt": 2.0, "samples": 2, "max_updates": 1}
NOTHING = np.array([0, 0, 0])


def _episode(env, seed, actions):
    obs, info = env.reset(seed=seed)
    out = [(obs, info["episode_seed"])]
    for a in actions:
        obs, r, term, trunc, info = env.step(np.array(a))
        out.append((obs, r, term, trunc, info["costs"]["total"]))
    return out


def _same(a, b) -> bool:
    return all(all(np.array_equal(x, y) for x, y in zip(p, q)) for p, q in zip(a, b))


CONFIGS = {
    "default-tiny": TINY,
    "designs+noisy-inspections": {**TINY, "designs": (Design(wing_offsets=(0, 0, 0, 0, 0, 1e-3)),),
                                  "inspection": {"interval": 2, "height_sd_m": 2e-4, "settlement_sd_m": 2e-4,
                                                 "impact_sd": 0.02}},
    "one-pad-level+render": {**TINY, "pad_levels": (120e6,), "initial_pad": 0, "render_mode": "rgb_array"},
}  # fmt: skip


@pytest.mark.parametrize("name", [pytest.param(n, marks=() if n == "default-tiny" else pytest.mark.slow)
                                  for n in CONFIGS])  # fmt: skip
def test_both_checkers_pass(name):
    """Gymnasium's and stable-baselines3's checkers (≈ 30 s a configuration: the others in the slow suite)."""
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    kw = CONFIGS[name]
    env = gym.make(ID, **kw)
    gym_check(env.unwrapped, skip_render_check=True)
    sb3_check(CrossingMaintenanceEnv(**kw), warn=True)
    assert env.spec.max_episode_steps == 2


def test_spaces_bounds_names_and_episode_length():
    assert gym.make(ID).spec.max_episode_steps == 60  # the defaults: 300 MGT in 5-MGT steps
    env = gym.make(ID, step_mgt=2.0, horizon_mgt=5.0, samples=2, max_updates=1)
    assert env.spec.max_episode_steps == 3  # 2 + 2 + 1 MGT
    u = env.unwrapped
    assert u.action_space.nvec.tolist() == [3, 2, 4]
    names = u.observation_names()
    assert len(names) == u.observation_space.shape[0]
    assert np.all(np.isfinite(u.observation_space.low)) and np.all(np.isfinite(u.observation_space.high))
    assert [n for n, *_ in names[:5]] == ["nose_loss_mm@47.10", "nose_loss_mm@47.20", "nose_loss_mm@47.30",
                                          "nose_loss_mm@47.50", "nose_loss_max_mm"]  # fmt: skip
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32 and u.observation_space.contains(obs)
    steps, mgt = 0, []
    while True:
        obs, r, term, trunc, info = env.step(NOTHING)
        steps += 1
        mgt.append(info["mgt"])
        assert u.observation_space.contains(obs) and isinstance(r, float) and np.isfinite(r)
        if term or trunc:
            break
    assert (steps, trunc, term) == (3, True, False)
    assert mgt == pytest.approx([2.0, 4.0, 5.0])
    assert obs[[n for n, *_ in names].index("progress")] == pytest.approx(1.0)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(NOTHING)


def test_seeded_episodes_are_identical_and_seeds_differ():
    actions = [(0, 0, 0), (1, 1, 0)]
    a = _episode(CrossingMaintenanceEnv(**TINY), 5, actions)
    b = _episode(CrossingMaintenanceEnv(**TINY), 5, actions)
    c = _episode(CrossingMaintenanceEnv(**TINY), 6, actions)
    assert _same(a, b)
    assert a[0][1] != c[0][1] and not np.array_equal(a[1][0], c[1][0])


def test_child_process_makes_the_env_by_id_and_matches():
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=make_and_step, args=(q, ID, TINY, 11, NOTHING, False))
    p.start()
    try:
        res = q.get(timeout=240)
    finally:
        p.join(timeout=60)
    assert "error" not in res, res.get("error")
    assert res["imported_before_make"] is False
    env = gym.make(ID, **TINY)
    obs, _ = env.reset(seed=11)
    obs2, reward, terminated, _, _ = env.step(NOTHING)
    assert np.array_equal(res["obs"], obs) and np.array_equal(res["obs2"], obs2) and res["reward"] == reward


@pytest.mark.parametrize("when", ["after a tamping", "right after reset, noisy inspections"])
def test_pickled_env_continues_identically(when):
    noisy = when.startswith("right")
    env = CrossingMaintenanceEnv(**TINY, inspection={"height_sd_m": 1e-4, "impact_sd": 0.05} if noisy else None)
    env.reset(seed=2)
    if not noisy:
        env.step(np.array([0, 1, 0]))
    else:
        assert env._pending is not None  # the reset's evaluation travels with the env and serves the first update
    clone = pickle.loads(pickle.dumps(env))
    assert clone._sim is None
    r1 = env.step(NOTHING)
    r2 = clone.step(NOTHING)
    assert np.array_equal(r1[0], r2[0]) and r1[1:4] == r2[1:4]
    assert env.history == clone.history


def test_sync_vector_env_matches_single_envs():
    vec = gym.make_vec(ID, num_envs=2, vectorization_mode="sync", **TINY)
    obs, _ = vec.reset(seed=[1, 2])
    o2, r2, *_ = vec.step(np.array([[0, 0, 0], [1, 0, 0]]))
    vec.close()
    for k, (seed, act) in enumerate(((1, (0, 0, 0)), (2, (1, 0, 0)))):
        e = CrossingMaintenanceEnv(**TINY)
        o, _ = e.reset(seed=seed)
        assert np.array_equal(o, obs[k])
        o, r, *_ = e.step(np.array(act))
        assert np.array_equal(o, o2[k]) and r == r2[k]


def test_actions_change_the_condition_as_documented_and_cost_what_the_model_says():
    costs = CostModel()
    env = CrossingMaintenanceEnv(**{**TINY, "horizon_mgt": 4.0})
    env.reset(seed=0)
    _, r, _, _, info = env.step(NOTHING)
    before = info["condition"]
    assert before["nose_loss_m"] > 0 and before["wing_loss_m"] > 0 and before["settlement_differential_m"] > 0
    assert info["costs"]["maintenance"] == 0.0 and info["actions"] == ()
    assert r == pytest.approx(-info["costs"]["total"] / 1e3)
    assert info["costs"]["total"] == pytest.approx(info["costs"]["traffic"])
    # the update is priced on the crossing it starts from: as built, at the impact measured at reset
    reset_ratio = env.history[0]["impact_ratio"]
    assert info["costs"]["traffic"] == pytest.approx(costs.traffic_cost(1.0, reset_ratio, 0.0, 0.0, 0.0), rel=1e-12)
    # grinding halves the height loss, tamping leaves 30 % of the settlement (MaintenanceEffects' defaults):
    # check on the state right after the maintenance, before the step's traffic
    state = env._state
    env._maintain(1, 1, 0)
    s = env._state
    assert np.allclose(s.height_loss("nose"), 0.5 * state.height_loss("nose"))
    assert np.allclose(s.settlement, 0.3 * state.settlement) and not s.cycles.any()
    env._state = state  # undo: the step below does the same through the public API
    env._since = {k: 1.0 for k in env._since}
    totals = [env.history[1]["cost"]]
    _, r, _, _, info = env.step(np.array([1, 1, 0]))
    totals.append(info["costs"]["total"])
    assert info["actions"] == ("grind", "tamp") and info["possession_h"] == 5.0
    assert info["costs"]["maintenance"] == pytest.approx(costs.action_cost("grind") + costs.action_cost("tamp"))
    assert info["costs"]["maintenance"] == pytest.approx(1500 + 3000 + 2000 * (2 + 3))
    assert info["costs"]["total"] == pytest.approx(info["costs"]["maintenance"] + info["costs"]["traffic"])
    names = [n for n, *_ in env.observation_names()]
    obs = env._obs()
    assert obs[names.index("mgt_since_grind_100")] == pytest.approx(0.01)  # 1 MGT since the grinding
    assert obs[names.index("mgt_since_weld_100")] == pytest.approx(0.02)
    # weld restoration: the crossing as built again (height loss from this step's traffic only), new pads
    _, _, _, _, info = env.step(np.array([2, 0, 3]))
    assert info["actions"] == ("weld", "pads") and info["pad_stiffness"] == 240e6
    totals.append(info["costs"]["total"])
    assert env.history[-1]["cumulative_cost"] == pytest.approx(sum(totals))
    assert info["condition"]["nose_loss_m"] < before["nose_loss_m"] * 1.5  # one MGT of fresh wear
    assert obs[names.index("pad_level")] == 0.5 and env._obs()[names.index("pad_level")] == 1.0


def test_weld_to_a_new_design_changes_the_profile():
    d = Design(wing_offsets=(0, 0, 0, 0, 0, 2e-3))
    env = CrossingMaintenanceEnv(**TINY, designs=(d,))
    assert env.action_space.nvec.tolist() == [4, 2, 4]
    env.reset(seed=1)
    _, _, _, _, info = env.step(np.array([3, 0, 0]))
    assert info["target"] == 1 and env._config.wing_design == d.height_design()
    names = [n for n, *_ in env.observation_names()]
    assert env._obs()[names.index("target")] == 1.0


def test_failure_terminates_with_its_cost_and_names_the_criterion():
    env = CrossingMaintenanceEnv(**TINY, costs={"height_loss_limit_m": 1e-4})
    env.reset(seed=0)
    _, r, term, trunc, info = env.step(NOTHING)
    assert term and not trunc
    assert any("height loss" in f and "0.10 mm" in f for f in info["failure"])
    # the renewal, its possession, the penalty and 1 MGT of lost service (the horizon is 2 MGT)
    assert info["costs"]["failure"] == pytest.approx(CostModel().failure_cost(1.0)) == pytest.approx(161_000.0)
    assert r == pytest.approx(-info["costs"]["total"] / 1e3) and r < -160.0
    assert env.history[-1]["failure"]
    free = CrossingMaintenanceEnv(**TINY, costs={"height_loss_limit_m": 1e-4, "renewal_cost": 0.0, "failure_penalty": 0.0,
                                                 "renewal_possession_h": 0.0, "lost_service_cost_per_mgt": 0.0})  # fmt: skip
    free.reset(seed=0)
    *_, term, _, info = free.step(NOTHING)
    assert term and info["costs"]["failure"] == 0.0 and free.history[-1]["failure"]  # failed, though it cost nothing


def test_an_update_without_a_valid_passage_is_priced_at_the_limit_and_fails_nothing(monkeypatch):
    """As the lifecycle objective: no valid passage, no physical impact — the traffic is charged at
    CostModel.impact_ratio_limit and the (non-physical, here 10× too large) ratio ends nothing; flagged."""
    import dataclasses

    from sim_core.damage import loop

    real = loop.evaluate

    def invalid(*args, **kwargs):
        ev = real(*args, **kwargs)
        return dataclasses.replace(ev, valid=np.zeros_like(ev.valid), impact=10.0 * ev.impact, weights=None)

    monkeypatch.setattr(loop, "evaluate", invalid)
    env = CrossingMaintenanceEnv(**TINY)
    env.reset(seed=0)
    cond = env._condition()
    assert cond["impact_ratio"] > env.costs.impact_ratio_limit  # what the observation shows
    _, r, term, _, info = env.step(NOTHING)
    assert not term and info["failure"] == () and info["valid"] is False and info["invalid_passages"] == 2
    c = env.costs
    expected = c.traffic_cost(1.0, c.impact_ratio_limit, cond["nose_loss_m"], cond["wing_loss_m"],
                              cond["settlement_differential_m"])  # fmt: skip
    assert info["costs"]["traffic"] == pytest.approx(expected, rel=1e-12) and info["updates"] == 1


def test_inspections_every_k_steps_hold_the_measurement_and_noise_is_seeded():
    kw = {**TINY, "horizon_mgt": 3.0, "inspection": {"interval": 2}}
    env = CrossingMaintenanceEnv(**kw)
    names = [n for n, *_ in env.observation_names()]
    i_max, i_since = names.index("nose_loss_max_mm"), names.index("steps_since_inspection")
    o0, _ = env.reset(seed=4)
    o1, *_, info1 = env.step(NOTHING)
    assert not info1["inspected"] and o1[i_max] == o0[i_max] == 0.0 and o1[i_since] == 1.0
    assert info1["condition"]["nose_loss_m"] > 0  # the truth moved on
    o2, *_, info2 = env.step(NOTHING)
    assert info2["inspected"] and o2[i_since] == 0.0
    assert o2[i_max] == pytest.approx(info2["condition"]["nose_loss_m"] * 1e3, rel=1e-6)
    # a step with maintenance is measured (else a held reading of the crossing before the work asks for it again)
    kw = {**TINY, "horizon_mgt": 4.0, "inspection": {"interval": 3}}
    env = CrossingMaintenanceEnv(**kw)
    env.reset(seed=4)
    env.step(NOTHING)
    o, *_, info = env.step(np.array([2, 0, 0]))
    assert info["inspected"] and o[i_since] == 0.0
    assert o[i_max] == pytest.approx(info["condition"]["nose_loss_m"] * 1e3, rel=1e-6)
    noisy = {**TINY, "inspection": {"height_sd_m": 1e-4}}
    a, b = CrossingMaintenanceEnv(**noisy), CrossingMaintenanceEnv(**noisy)
    a.reset(seed=9), b.reset(seed=9)
    oa, *_, ia = a.step(NOTHING)
    ob, *_ = b.step(NOTHING)
    assert np.array_equal(oa, ob)
    assert oa[i_max] != pytest.approx(ia["condition"]["nose_loss_m"] * 1e3, rel=1e-3)


def test_render_draws_condition_and_cost_history():
    env = CrossingMaintenanceEnv(**TINY, render_mode="rgb_array")
    assert env.render().shape == (540, 720, 3)  # before any episode: empty axes, no error
    env.reset(seed=0)
    first = env.render()
    env.step(np.array([1, 1, 0]))
    frame = env.render()
    assert frame.shape == (540, 720, 3) and frame.dtype == np.uint8
    assert not np.array_equal(first, frame) and frame.std() > 10
    assert CrossingMaintenanceEnv(**TINY).render() is None


@pytest.mark.parametrize("kw, match", [
    ({"step_mgt": 0.0}, r"step_mgt must lie in \[0.01, 100\] MGT"),
    ({"step_mgt": 5.0, "horizon_mgt": 2.0}, r"horizon_mgt must lie in \[5, 2000\] MGT"),
    ({"samples": 0}, "samples must be >= 1"),
    ({"samples": 1}, r"samples must be at least the number of traffic classes with a share \(2 in"),
    ({"max_updates": 0}, "max_updates must be >= 1"),
    ({"max_updates": 10**9}, "max_updates must be at most 100"),
    ({"step_mgt": True}, "step_mgt must be a number"),
    ({"fidelity": "coarse"}, "fidelity must be"),
    ({"pad_levels": (120e6, 1e6)}, r"pad_levels\[1\] must lie in \[1e\+07, 5e\+09\] N/m"),
    ({"pad_levels": ()}, "at least one pad stiffness"),
    ({"initial_pad": 3}, r"initial_pad must index pad_levels \(0–2\)"),
    ({"nose_stations": (46.0,)}, r"nose_stations\[0\] must lie in \[46.95, 47.65\] m"),
    ({"inspection": {"interval": 0}}, "inspection.interval must be >= 1"),
    ({"inspection": {"every": 2}}, "inspection: .*fields"),
    ({"costs": {"weld_cost": -1.0}}, r"CostModel.weld_cost must lie in \[0, 1e\+08\] EUR"),
    ({"effects": {"tamp_residual": 1.5}}, r"MaintenanceEffects.tamp_residual must lie in \[0, 1\]"),
    ({"traffic": 3}, "traffic must be 'default'"),
    ({"designs": ("wing",)}, "designs a sequence of them"),
    ({"render_mode": "human"}, "render_mode must be None or one of"),
])  # fmt: skip
def test_bad_arguments_are_refused_by_name(kw, match):
    with pytest.raises(ParameterError, match=match):
        CrossingMaintenanceEnv(**{**TINY, **kw})


@pytest.mark.parametrize("action", [[0, 0], [3, 0, 0], [0, 2, 0], [0, 0, -1], [0.5, 0, 0], [np.nan, 0, 0], "x",
                                    ["1", "0", "0"], [True, False, False]])
def test_bad_actions_are_refused(action):
    env = CrossingMaintenanceEnv(**TINY)
    env.reset(seed=0)
    with pytest.raises(ParameterError, match=r"action must be 3 integers within \[3, 2, 4\]"):
        env.step(action)
    with pytest.raises(ParameterError, match="takes no options"):
        env.reset(options={"design": 1})

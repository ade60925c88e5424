"""The lifecycle design objective (issue 18): ``evaluate(design, objective="lifecycle", mgt=...)`` on a tiny
budget (1 MGT, 2 sampled passages per update: one update and the final state, ≈ 2 s a design warm)."""

from __future__ import annotations

import dataclasses
import json
import math
import pickle

import numpy as np
import pytest

from crossing_env import (
    OBJECTIVES,
    Design,
    DesignObjective,
    DesignSpace,
    LifecycleResult,
    LifecycleSettings,
    PassageSettings,
    evaluate,
    evaluate_lifecycle,
)
from crossing_env.costs import CostModel
from crossing_env.lifecycle import score_rows
from sim_core.damage.loop import EVOLUTION_COLUMNS
from sim_core.validate import ParameterError

TINY = LifecycleSettings(mgt=1.0, samples=2)
#: the wing rail raised by 3 mm over the middle of the zone: the wheel climbs onto it and drops at the nose
RAISED = Design(wing_offsets=(0.0, 3e-3, 3e-3, 3e-3, 3e-3, 0.0))


@pytest.fixture(scope="module")
def nominal() -> LifecycleResult:
    return evaluate(Design(), objective="lifecycle", lifecycle=TINY)


@pytest.fixture(scope="module")
def raised() -> LifecycleResult:
    return evaluate(RAISED, objective="lifecycle", mgt=1.0, lifecycle=LifecycleSettings(samples=2))


def test_same_arguments_same_result_on_a_fresh_simulator(nominal):
    from sim_core.simulator import Simulator

    again = evaluate_lifecycle(Design(), TINY, simulator=Simulator())
    assert again == nominal  # every field (wall time excluded)
    assert again.to_json() != "" and json.loads(again.to_json())["objective"] == nominal.objective
    assert nominal.updates == 1 and len(nominal.rows) == 2 and nominal.passages == 4  # one update + the final state
    assert nominal.rows[0].step_mgt == 1.0 and nominal.rows[-1].step_mgt == 0.0 and nominal.mgt == 1.0


def test_terms_sum_to_the_objective_and_follow_the_cost_model(nominal, raised):
    for r in (nominal, raised):
        c = r.lifecycle.costs
        assert r.objective == pytest.approx(r.traffic_cost + r.restoration_cost + r.manufacturability_penalty
                                            + r.validity_penalty, rel=1e-12)  # fmt: skip
        assert r.reward == -r.objective and r.reward_terms()["reward"] == r.reward
        # the traffic: each update charged at the condition it starts from, for its ΔMGT, per MGT of the horizon
        for row in r.rows:
            expected = c.traffic_cost(row.step_mgt, row.impact_ratio, row.nose_height_loss_m, row.wing_height_loss_m,
                                      row.settlement_differential_m)  # fmt: skip
            assert row.traffic_cost == pytest.approx(expected, rel=1e-12)
        assert r.traffic_cost == pytest.approx(sum(x.traffic_cost for x in r.rows) / r.mgt / 1e3, rel=1e-12)
        assert r.traffic_cost > 0.0 and r.rows[-1].traffic_cost == 0.0  # the final state spans no traffic
        # the restoration the end state calls for, pro rata (no failure after 1 MGT)
        assert r.failures == ()
        weld = c.action_cost("weld") * max(r.nose_height_loss_m, r.wing_height_loss_m) / c.height_loss_limit_m
        tamp = c.action_cost("tamp") * r.settlement_differential_m / c.settlement_limit_m
        assert r.restoration_cost == pytest.approx((weld + tamp) / r.mgt / 1e3, rel=1e-12)
        assert r.nose_height_loss_m > 0.0 and r.wing_height_loss_m > 0.0 and r.settlement_differential_m > 0.0
        assert r.impact_ratio_first == r.rows[0].impact_ratio and r.impact_ratio_final == r.rows[-1].impact_ratio
    assert nominal.manufacturability_penalty == 0.0 and nominal.violation == 0.0


def test_the_impact_ratio_is_the_damage_loops_one_definition(nominal):
    """The first row's ratio is :meth:`UpdateEvaluation.impact_ratio` of the loop's evaluation of the crossing
    as built (each passage over its own class's static load) — the number the maintenance env observes."""
    from sim_core.damage import loop
    from sim_core.damage.run import influence_of
    from sim_core.simulator import Simulator

    cfg = TINY.damage_config(Design())
    sim = Simulator()
    state = loop.init_damage(cfg, influence_of(cfg, sim).sleeper_x)
    ev = loop.evaluate(cfg, state, sim, influence_of(cfg, sim))
    assert nominal.rows[0].impact_ratio == pytest.approx(ev.impact_ratio(), rel=1e-12)
    assert 1.0 < ev.impact_ratio() < 3.0


def test_a_raised_wing_rail_scores_differently(nominal, raised):
    assert raised.objective != pytest.approx(nominal.objective, rel=1e-3)
    assert raised.impact_ratio_first != pytest.approx(nominal.impact_ratio_first, rel=1e-3)
    assert raised.wing_height_loss_m != pytest.approx(nominal.wing_height_loss_m, rel=1e-3)
    assert raised.design == RAISED and raised.lifecycle == TINY


def test_strict_json_round_trip(nominal):
    text = nominal.to_json()
    data = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-finite {c} in the JSON"))
    assert {"traffic_cost", "restoration_cost", "nose_height_loss_m", "wing_height_loss_m", "settlement_differential_m",
            "impact_ratio_mean", "impact_ratio_final", "valid", "invalid_passages", "failures"} <= set(data)
    back = LifecycleResult.from_json(text)
    assert back == nominal and isinstance(back.rows[0], type(nominal.rows[0]))
    assert LifecycleSettings.from_json(TINY.to_json()) == TINY


def _row(update, mgt, step, ratio, invalid, passages=2, loss=1e-4):
    r = {c: 0.0 for c in EVOLUTION_COLUMNS}
    r.update(update=update, mgt=mgt, step_mgt=step, impact_ratio=ratio, impact_load_N=ratio * 98.1e3, nose_height_loss_m=loss,
             wing_height_loss_m=2 * loss, settlement_differential_m=3 * loss, passages=passages,
             invalid_passages=invalid)  # fmt: skip
    return r


def test_invalid_passages_are_flagged_penalised_and_stay_strict_json():
    """score_rows (pure): an update with a passage outside the validity envelope flags the result and costs
    LifecycleSettings.validity × the invalid share; one without any valid passage (no impact: NaN in the row)
    is charged at the cost model's impact-ratio limit, and its ratio is None in the JSON."""
    lc = LifecycleSettings(mgt=2.0, samples=2)
    rows = [_row(0, 0.0, 1.0, 1.5, 0), _row(1, 1.0, 1.0, math.nan, 2), _row(2, 2.0, 0.0, 1.4, 1)]
    r = score_rows(Design(), lc, rows)
    assert r.valid is False and r.feasible is False and r.invalid_passages == 3 and r.passages == 6
    assert r.validity_penalty == pytest.approx(10.0 * 3 / 6)
    assert r.rows[1].impact_ratio is None
    c = lc.costs
    assert r.rows[1].traffic_cost == pytest.approx(c.traffic_cost(1.0, c.impact_ratio_limit, 1e-4, 2e-4, 3e-4))
    assert len(r.validity_reasons) == 2 and "update 1 at 1 MGT: 2 of 2 sampled passages" in r.validity_reasons[0]
    assert "impact-ratio limit" in r.validity_reasons[0]
    assert r.impact_ratio_mean == pytest.approx(1.5) and r.impact_ratio_final == pytest.approx(1.4)
    data = json.loads(r.to_json(), parse_constant=lambda c: pytest.fail(c))
    assert data["rows"][1]["impact_ratio"] is None and data["valid"] is False
    valid = score_rows(Design(), lc, [_row(0, 0.0, 2.0, 1.5, 0), _row(1, 2.0, 0.0, 1.5, 0)])
    assert valid.valid is True and valid.validity_penalty == 0.0 and valid.objective < r.objective


def test_a_failed_end_state_costs_a_renewal():
    lc = LifecycleSettings(mgt=2.0, samples=2, costs=CostModel(height_loss_limit_m=1e-4))
    r = score_rows(Design(), lc, [_row(0, 0.0, 2.0, 1.5, 0, loss=0.0), _row(1, 2.0, 0.0, 1.5, 0, loss=1e-4)])
    assert r.failures == ("nose height loss 0.10 mm >= 0.10 mm", "wing-rail height loss 0.20 mm >= 0.10 mm")
    assert r.restoration_cost == pytest.approx(lc.costs.failure_cost() / 2.0 / 1e3)


@pytest.mark.parametrize("kwargs, message", [
    ({"objective": "lifetime"}, "evaluate: objective must be one of ['passage', 'lifecycle'], got 'lifetime'"),
    ({"objective": "lifecycle", "mgt": 0.0}, "LifecycleSettings.mgt must lie in (0, 2000] MGT, got 0 MGT"),
    ({"objective": "lifecycle", "mgt": 2001}, "LifecycleSettings.mgt must lie in (0, 2000] MGT, got 2001 MGT"),
    ({"objective": "lifecycle", "mgt": -3.0}, "LifecycleSettings.mgt must lie in (0, 2000] MGT"),
    ({"objective": "lifecycle", "mgt": math.nan}, "LifecycleSettings.mgt must be finite"),
    ({"objective": "lifecycle", "mgt": "30"}, "evaluate: mgt must be a number of MGT in (0, 2000], got '30'"),
    ({"objective": "lifecycle", "scenarios": "robust"}, "evaluate: scenarios is for objective='passage'"),
    ({"objective": "lifecycle", "settings": PassageSettings("fast")}, "evaluate: settings is for objective='passage'"),
    ({"objective": "lifecycle", "aggregate": "worst"}, "evaluate: aggregate is for objective='passage'"),
    ({"objective": "lifecycle", "traces": True}, "evaluate: traces is for objective='passage'"),
    ({"objective": "lifecycle", "lifecycle": {"mgt": 3}}, "evaluate: lifecycle must be a crossing_env.Lifecycle"),
    ({"mgt": 30.0}, "evaluate: mgt is for objective='lifecycle'"),
    ({"lifecycle": TINY}, "evaluate: lifecycle is for objective='lifecycle'"),
])  # fmt: skip
def test_bad_arguments_are_refused_naming_them(kwargs, message):
    with pytest.raises(ParameterError) as e:
        evaluate(Design(), **kwargs)
    assert message in str(e.value)


@pytest.mark.parametrize("kwargs, message", [
    ({"samples": 1}, "LifecycleSettings.samples must be >= 2 (one per traffic class), got 1"),
    ({"samples": 2.5}, "LifecycleSettings.samples must be an integer"),
    ({"max_change_m": 0.0}, "LifecycleSettings.max_change_m must lie in [1e-07, 0.005] m"),
    ({"fidelity": "ultra"}, "LifecycleSettings.fidelity must be one of ['fast', 'default', 'paper'], got 'ultra'"),
    ({"seed": -1}, "LifecycleSettings.seed must be >= 0"),
    ({"reference_passage": 1}, "LifecycleSettings.reference_passage must be True or False"),
    ({"costs": {}}, "LifecycleSettings.costs must be a crossing_env.costs.CostModel"),
    ({"validity": -1.0}, "LifecycleSettings.validity"),
])  # fmt: skip
def test_lifecycle_settings_refuse_bad_fields(kwargs, message):
    with pytest.raises(ParameterError) as e:
        LifecycleSettings(**kwargs)
    assert message in str(e.value)


def test_design_objective_with_the_lifecycle_objective_pickles_and_scores_as_evaluate(nominal):
    obj = DesignObjective(DesignSpace("wing_rail"), objective="lifecycle", lifecycle=TINY)
    assert obj.scenarios == () and obj.objective in OBJECTIVES
    back = pickle.loads(pickle.dumps(obj))
    assert back == obj
    value, info = back(obj.space.to_unit(Design()))
    assert value == nominal.objective
    assert info["valid"] is True and info["feasible"] is True and info["invalid_passages"] == 0
    assert info["traffic_cost"] == nominal.traffic_cost and info["restoration_cost"] == nominal.restoration_cost
    assert info["mgt"] == 1.0 and info["updates"] == 1 and info["passages"] == 4
    assert info["wing_height_loss_mm"] == pytest.approx(1e3 * nominal.wing_height_loss_m, rel=1e-12)
    json.dumps({k: v for k, v in info.items()}, allow_nan=False)  # strict JSON as the history writes it
    # the default objective is still the passage one
    assert DesignObjective().objective == "passage" and len(DesignObjective().scenarios) == 1


@pytest.mark.parametrize("kwargs, message", [
    ({"objective": "lifecycle", "scenarios": "robust"}, "DesignObjective.scenarios must be None with objective="),
    ({"objective": "lifecycle", "settings": PassageSettings("fast")}, "DesignObjective.settings is for objective="),
    ({"objective": "lifecycle", "aggregate": "worst"}, "DesignObjective.aggregate is for objective="),
    ({"objective": "lifecycle", "lifecycle": 30}, "DesignObjective.lifecycle must be a LifecycleSettings"),
    ({"lifecycle": TINY}, "DesignObjective.lifecycle is for objective='lifecycle'"),
    ({"objective": "cost"}, "DesignObjective.objective must be one of ['passage', 'lifecycle'], got 'cost'"),
])  # fmt: skip
def test_design_objective_refuses_what_the_lifecycle_does_not_use(kwargs, message):
    with pytest.raises(ParameterError) as e:
        DesignObjective(DesignSpace("wing_rail"), **kwargs)
    assert message in str(e.value)


def test_damage_config_carries_the_design():
    d = dataclasses.replace(RAISED, pad_stiffness=240e6, nose_offsets=(0.0, -1e-3, 0.0))
    cfg = TINY.damage_config(d)
    assert cfg.wing_design == d.height_design() and cfg.nose_design == d.nose_height_design()
    assert cfg.pad_stiffness == 240e6 and cfg.mgt == 1.0 and cfg.samples == 2 and cfg.reference_passage is False
    assert cfg.max_change_m == TINY.max_change_m and cfg.fidelity == "fast" and cfg.seed == 0
    assert np.isclose(cfg.x_start, 41.2) and np.isclose(cfg.distance, 9.0)

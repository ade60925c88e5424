"""sim_core.damage.maintenance: maintenance as pure functions on the damage state."""

from __future__ import annotations

import numpy as np
import pytest

from sim_core.damage import DamageConfig, DamageState
from sim_core.damage.maintenance import MaintenanceEffects, grind, tamp, weld_restore, with_design, with_pads
from sim_core.geometry.design import HeightDesign
from sim_core.validate import ParameterError


def _state() -> DamageState:
    rng = np.random.default_rng(0)
    maps = {n: rng.uniform(0, 1e-3, (5, 4)) for n in ("wing", "nose")}
    plastic = {n: 0.2 * v for n, v in maps.items()}
    hard = {n: 0.5 * v for n, v in maps.items()}
    return DamageState(7, 12.5, maps, plastic, np.linspace(40, 55, 6), rng.uniform(0, 3e-3, 6),
                       np.full(6, 1e6), hard)  # fmt: skip


def test_grind_scales_height_loss_and_hardening_and_keeps_the_rest():
    s = _state()
    g = grind(s, MaintenanceEffects(grind_residual=0.4, grind_hardening_kept=0.9))
    for n in ("wing", "nose"):
        assert np.allclose(g.height_loss(n), 0.4 * s.height_loss(n))
        assert np.allclose(g.hardening[n], 0.9 * s.hardening[n])
    assert np.array_equal(g.settlement, s.settlement) and np.array_equal(g.cycles, s.cycles)
    assert (g.mgt, g.update) == (s.mgt, s.update)
    assert np.allclose(s.wear["nose"], _state().wear["nose"])  # the input is not modified


def test_weld_restore_resets_height_loss_and_hardening():
    s = _state()
    w = weld_restore(s)
    for n in ("wing", "nose"):
        assert not w.height_loss(n).any() and not w.hardening[n].any()
        assert w.wear[n].shape == s.wear[n].shape
    assert np.array_equal(w.settlement, s.settlement)


def test_tamp_leaves_the_residual_settlement_and_restarts_the_cycles():
    s = _state()
    t = tamp(s, MaintenanceEffects(tamp_residual=0.25))
    assert np.allclose(t.settlement, 0.25 * s.settlement) and not t.cycles.any()
    assert np.array_equal(t.wear["wing"], s.wear["wing"])


def test_config_changes_for_a_new_design_and_new_pads():
    c = DamageConfig(mgt=1.0)
    d = HeightDesign(offsets=(0, 0, 0, 0, 0, 1e-3), x_start=46.0, x_end=47.7)
    assert with_design(c, d).wing_design == d and with_design(c, d).pad_stiffness == c.pad_stiffness
    assert with_pads(c, 240e6).pad_stiffness == 240e6
    with pytest.raises(ParameterError, match=r"pad_stiffness must lie in \[1e\+07, 5e\+09\] N/m"):
        with_pads(c, 1e6)
    with pytest.raises(ParameterError, match=r"MaintenanceEffects.grind_residual must lie in \[0, 1\]"):
        MaintenanceEffects(grind_residual=-0.1)


def test_without_the_reference_passage_the_damage_is_the_same_and_its_columns_nan():
    """DamageConfig.reference_passage=False (the maintenance env's setting): one passage fewer, the same update."""
    import math

    from sim_core import Simulator
    from sim_core.damage import init_damage, step
    from sim_core.damage.run import influence_of

    sim = Simulator(notices=False)
    tiny = dict(samples=2, x_start=44.6, distance=5.0, mgt=0.2, max_step_mgt=0.1, min_step_mgt=0.05, max_change_m=1e-3)
    rows, states = [], []
    for ref in (True, False):
        cfg = DamageConfig(**tiny, reference_passage=ref)
        s0 = init_damage(cfg, influence_of(cfg, sim).sleeper_x)
        new, row, _ = step(cfg, s0, sim, influence_of(cfg, sim))
        rows.append(row)
        states.append(new)
    assert rows[0]["reference_impact_load_N"] > 50e3 and math.isnan(rows[1]["reference_impact_load_N"])
    assert math.isnan(rows[1]["reference_wing_peak_N"])
    for n in ("wing", "nose"):
        assert np.array_equal(states[0].height_loss(n), states[1].height_loss(n)) and states[0].height_loss(n).any()
    assert np.array_equal(states[0].settlement, states[1].settlement)
    assert rows[0]["impact_load_N"] == rows[1]["impact_load_N"]
    with pytest.raises(ParameterError, match="DamageConfig.reference_passage must be True or False"):
        DamageConfig(reference_passage=1)

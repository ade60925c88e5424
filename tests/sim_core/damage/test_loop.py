"""The damage loop: adaptive ΔMGT, smoothing, settlement bookkeeping, the evolving surface, determinism, resume."""

from __future__ import annotations

import dataclasses
import json
import math
import os

import numpy as np
import pytest

from sim_core.damage import DamageConfig, SettlementLaw, run_damage
from sim_core.damage.loop import (
    RAILS, DamageState, UpdateEvaluation, _differential, advance, init_damage, smooth_increment, surface_of,
)  # fmt: skip
from sim_core.damage.run import DAMAGE_FILES, load_result
from sim_core.damage.traffic import TrafficClass, TrafficMix, sample_passages
from sim_core.geometry import RailLabel
from sim_core.geometry.surfaces import build_surface
from sim_core.validate import ParameterError

#: A short loop (5 m stretch over the crossing, 2 passages per update) for the tests that run passages.
TINY = dict(samples=2, x_start=44.6, distance=5.0, mgt=0.2, max_step_mgt=0.1, min_step_mgt=0.05, max_change_m=1e-3)


def _bump(grid, peak: float, width: float = 0.1) -> np.ndarray:
    """A smooth bump (n_x, n_y) of height ``peak`` over the middle of ``grid``, much wider than the smoothing."""
    x = (grid.x - grid.x.mean()) / width
    y = (grid.y - grid.y.mean()) / 0.02
    return peak * np.exp(-x[:, None] ** 2 - y[None, :] ** 2)


def _evaluation(config, state, rate_nose=0.0, peaks=None, traffic=None):
    grids = config.grids()
    zero = {n: np.zeros(grids[n].shape) for n in RAILS}
    wear = dict(zero)
    wear["nose"] = _bump(grids["nose"], rate_nose)
    samples = tuple(sample_passages(traffic or config.traffic, config.samples, config.seed, state.update))
    return UpdateEvaluation(samples, np.full(len(samples), 1e5), np.ones(len(samples), bool), wear, dict(zero),
                            peaks, 1e5, 1e5, 0.0, 1e9)  # fmt: skip


def test_the_step_is_the_largest_whose_surface_change_stays_at_the_limit():
    cfg = DamageConfig(settlement=None, mgt=65.0, max_change_m=0.1e-3, max_step_mgt=50.0)
    st = init_damage(cfg, np.zeros(0))
    rate = 2e-4  # m per MGT at the bump's top
    new, dmgt, change = advance(cfg, st, _evaluation(cfg, st, rate))
    smoothed_peak = float(smooth_increment(cfg, "nose", _bump(cfg.grids()["nose"], rate)).max())
    assert dmgt == pytest.approx(0.1e-3 / smoothed_peak, rel=1e-12)
    assert change == pytest.approx(0.1e-3, rel=1e-12)
    assert new.height_loss("nose").max() == pytest.approx(0.1e-3, rel=1e-12)
    assert new.mgt == pytest.approx(dmgt, rel=1e-15) and new.update == 1
    assert np.all(new.height_loss("wing") == 0.0)


def test_the_step_respects_its_bounds_and_ends_exactly_at_the_tonnage():
    cfg = DamageConfig(settlement=None, mgt=1.0, max_change_m=1e-3, max_step_mgt=0.3, min_step_mgt=0.01)
    st = init_damage(cfg, np.zeros(0))
    steps = []
    while st.mgt < cfg.mgt:  # a tiny rate: the step is max_step until the remainder
        st, dmgt, _ = advance(cfg, st, _evaluation(cfg, st, 1e-9))
        steps.append(dmgt)
    assert steps[:3] == [0.3, 0.3, 0.3] and steps[3] == pytest.approx(0.1, rel=1e-12) and st.mgt == 1.0
    assert advance(cfg, st, _evaluation(cfg, st, 1e-9))[1:] == (0.0, 0.0)
    # a huge rate: the floor min_step_mgt wins, and the update says how far the limit was exceeded
    st0 = init_damage(cfg, np.zeros(0))
    new, dmgt, change = advance(cfg, st0, _evaluation(cfg, st0, 10.0))
    assert dmgt == 0.01 and change > 10 * cfg.max_change_m


def test_smoothing_keeps_the_volume_of_an_interior_increment_and_ends_at_zero():
    cfg = DamageConfig(settlement=None)
    g = cfg.grids()["nose"]
    inc = np.zeros(g.shape)
    i, j = g.x.size // 2, g.y.size // 2
    inc[i, j] = 1e-6
    out = smooth_increment(cfg, "nose", inc)
    assert out.sum() == pytest.approx(1e-6, rel=1e-12)
    assert out[i, j] < 0.2e-6  # spread over σx = 10 mm, σy = 1 mm
    # damage of the running rail that reaches the grid's ends is far field, not crossing damage: a uniform
    # increment, or one that varies linearly along the rail, is no height loss of the crossing
    assert np.max(smooth_increment(cfg, "nose", np.full(g.shape, 1e-6))) < 1e-18
    ramp = np.broadcast_to(1e-6 * (1 + (g.x - g.x[0]))[:, None], g.shape)
    assert np.max(smooth_increment(cfg, "nose", ramp)) < 1e-3 * ramp.max()  # the Gaussian's end padding: ~0.1 %
    # a bump on top of far-field damage keeps its height, and the result ends at zero (no step at the grid end)
    both = _bump(g, 5e-6, width=0.05) + 1e-6
    out = smooth_increment(cfg, "nose", both)
    assert out.max() == pytest.approx(smooth_increment(cfg, "nose", _bump(g, 5e-6, width=0.05)).max(), rel=1e-6)
    assert np.all(out[0] == 0.0) and np.all(out[-1] == 0.0)


def test_settlement_over_many_steps_sums_to_the_closed_form_of_the_law():
    law = SettlementLaw(gamma0=1.5e-3, alpha=1e-5, beta0=2e-9, f0=50e3, exponent=1.6)
    traffic = TrafficMix((TrafficClass("only"),))
    cfg = DamageConfig(settlement=law, traffic=traffic, samples=2, mgt=3.0, max_change_m=1e-4, max_step_mgt=0.7)
    sleeper_x = np.linspace(40.8, 54.6, 24)
    st = init_damage(cfg, sleeper_x)
    force = np.linspace(30e3, 70e3, sleeper_x.size)  # the same peaks every passage
    total_steps = 0
    while st.mgt < cfg.mgt:
        ev = _evaluation(cfg, st, 0.0, peaks=np.array([force, force]), traffic=traffic)
        st, dmgt, change = advance(cfg, st, ev)
        assert change <= cfg.max_change_m * (1 + 1e-9)  # the irregularity's change, not the uniform settlement
        total_steps += 1
    n = cfg.mgt * traffic.axles_per_mgt
    assert np.allclose(st.cycles, n, rtol=1e-12)
    assert np.allclose(st.settlement, [law.settlement(f, n) for f in force], rtol=1e-10, atol=0)
    assert total_steps > 4  # the differential settlement limited the step


def test_uniform_or_linear_settlement_does_not_limit_the_step():
    cfg = DamageConfig()
    x = np.linspace(40.8, 54.6, 24)
    assert _differential(cfg, x, np.full(x.size, 2e-3)) == 0.0
    assert _differential(cfg, x, 1e-3 + 1e-4 * (x - 40.8)) == pytest.approx(0.0, abs=1e-18)
    dip = np.zeros(x.size)
    dip[12] = 3e-4
    assert _differential(cfg, x, dip) == pytest.approx(3e-4, rel=1e-12)


def test_the_surface_of_a_state_loses_the_height_on_its_own_rail_only():
    cfg = DamageConfig(settlement=None)
    st = init_damage(cfg, np.zeros(0))
    g = cfg.grids()["nose"]
    loss = _bump(g, 0.5e-3, width=0.05)
    worn = DamageState(1, 1.0, {"wing": np.zeros(cfg.grids()["wing"].shape), "nose": np.zeros(g.shape)},
                       {"wing": np.zeros(cfg.grids()["wing"].shape), "nose": loss}, st.sleeper_x, st.settlement,
                       st.cycles)  # fmt: skip
    before = build_surface(cfg.rail_surface, cfg.layout)
    after = build_surface(surface_of(cfg, worn), cfg.layout)
    x0 = float(g.x[g.x.size // 2])
    yb, zb, lab = before.profile(x0)
    ya, za, _ = after.profile(x0)
    above_floor = zb > before.floor_z + 1e-3  # the surface is kept above the floor
    on_nose = (lab == int(RailLabel.NOSE)) & (ya >= g.y[0]) & (ya <= g.y[-1]) & above_floor
    expected = np.interp(ya[on_nose], g.y, loss[g.x.size // 2])
    assert np.allclose(zb[on_nose] - za[on_nose], expected, rtol=1e-9, atol=1e-12)
    other = lab == int(RailLabel.WING)
    assert other.any() and np.array_equal(za[other], zb[other])
    assert surface_of(cfg, st) == cfg.rail_surface  # nothing worn: the surface as built


def test_bad_configurations_are_refused_by_field():
    with pytest.raises(ParameterError, match=r"DamageConfig\.mgt must lie in \[0, 2000\] MGT"):
        DamageConfig(mgt=-1.0)
    with pytest.raises(ParameterError, match=r"DamageConfig\.samples"):
        DamageConfig(samples=0)
    with pytest.raises(ParameterError, match=r"DamageConfig\.max_step_mgt must lie in"):
        DamageConfig(min_step_mgt=1.0, max_step_mgt=0.5)
    with pytest.raises(ParameterError, match=r"DamageConfig\.smoothing_m\[1\]"):
        DamageConfig(smoothing_m=(0.01, 0.5))
    with pytest.raises(ParameterError, match=r"DamageConfig\.x_start|DamageConfig\.distance"):
        DamageConfig(x_start=48.0, distance=3.0)  # misses the nose zone
    with pytest.raises(ParameterError, match=r"reference_wheel must be one of the first traffic class's wheels"):
        DamageConfig(reference_wheel="hollow_9mm")


def _rows(folder):
    lines = (folder / "evolution.csv").read_text().splitlines()
    head = lines[0].split(",")
    keep = [i for i, h in enumerate(head) if h != "wall_time_s"]
    return [[ln.split(",")[i] for i in keep] for ln in lines]


def test_a_run_is_deterministic_and_an_interrupted_run_resumes_to_the_same_result(tmp_path):
    cfg = DamageConfig(**TINY)
    a = run_damage(cfg, out=tmp_path / "a", figures=False)
    assert len(a.rows) >= 3 and a.rows[-1]["mgt"] == cfg.mgt
    assert a.rows[-1]["nose_height_loss_m"] > 0 and a.rows[-1]["settlement_max_m"] > 0
    seen = []

    def stop(row):
        seen.append(row)
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_damage(cfg, out=tmp_path / "b", figures=False, on_update=stop)
    assert len(_rows(tmp_path / "b")) == 3  # header + the two finished updates were kept
    with pytest.raises(ParameterError, match="already holds results"):
        run_damage(cfg, out=tmp_path / "b", figures=False)
    with pytest.raises(ParameterError, match=r"configuration differs .* in config\.samples"):
        run_damage(dataclasses.replace(cfg, samples=3), out=tmp_path / "b", resume=True, figures=False)
    b = run_damage(cfg, out=tmp_path / "b", resume=True, figures=False)
    assert _rows(tmp_path / "a") == _rows(tmp_path / "b")
    for n in RAILS:
        assert np.array_equal(a.state.wear[n], b.state.wear[n]) and np.array_equal(a.state.plastic[n], b.state.plastic[n])
        assert np.array_equal(a.loss_history[n], load_result(tmp_path / "b").loss_history[n])
    assert np.array_equal(a.state.settlement, b.state.settlement)
    # the saved config re-runs the same loop, and the files are strict JSON / finite
    mask = os.umask(0)
    os.umask(mask)
    for name in ("config.json", "evolution.csv", "checkpoint.npz", "surfaces.npz"):  # atomic, yet not private
        assert (tmp_path / "a" / name).stat().st_mode & 0o777 == 0o666 & ~mask, name
    saved = json.loads((tmp_path / "a" / "config.json").read_text())
    assert saved["config"]["__type__"] == "DamageConfig"
    with np.load(tmp_path / "a" / "surfaces.npz") as z:
        assert all(np.all(np.isfinite(z[k])) for k in z.files if z[k].dtype.kind == "f")
        assert z["nose_loss_history"].shape == (len(a.rows),) + cfg.grids()["nose"].shape
        dz = z["surface_z_initial"] - z["surface_z_final"]  # the tabulated surface before / after, over the grids
        assert dz.shape == (z["surface_x"].size, z["surface_y"].size) == z["surface_labels"].shape
        loss = max(a.rows[-1]["nose_height_loss_m"], a.rows[-1]["wing_height_loss_m"])
        assert 0.5 * loss < dz.max() < loss + 1.1 * a.rows[-1]["settlement_differential_m"]  # spline: ≤ 10 % overshoot


@pytest.mark.slow
def test_worker_processes_give_the_serial_result(tmp_path):
    cfg = DamageConfig(**{**TINY, "mgt": 0.1})
    a = run_damage(cfg, out=tmp_path / "a", figures=False, workers=1)
    b = run_damage(cfg, out=tmp_path / "b", figures=True, workers=2)
    assert _rows(tmp_path / "a") == _rows(tmp_path / "b")
    for n in RAILS:
        assert np.array_equal(a.state.height_loss(n), b.state.height_loss(n))
    names = sorted(p.name for p in (tmp_path / "b").iterdir())
    assert names == ["checkpoint.npz", "config.json", "damage_evolution.png", "damage_sections.png",
                     "damage_surface.png", "evolution.csv", "history", "surfaces.npz"]  # fmt: skip
    assert all(any(p.match(f) for f in DAMAGE_FILES) for p in (tmp_path / "b").iterdir())
    assert math.isclose(b.rows[-1]["mgt"], 0.1)


def test_resume_refuses_a_folder_without_a_run_and_mends_a_torn_last_write(tmp_path):
    cfg = DamageConfig(**{**TINY, "mgt": 0.1})
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "evolution.csv").write_text("my data\n")
    with pytest.raises(ParameterError, match=r"holds files \(evolution\.csv\) but no crossing-sim damage run"):
        run_damage(cfg, out=foreign, resume=True, figures=False)
    assert (foreign / "evolution.csv").read_text() == "my data\n"  # untouched
    with pytest.raises(ParameterError, match="overwrite and resume exclude each other"):
        run_damage(cfg, out=foreign, resume=True, overwrite=True, figures=False)
    run = tmp_path / "run"
    a = run_damage(cfg, out=run, figures=False)
    lines = (run / "evolution.csv").read_text().splitlines()
    (run / "evolution.csv").write_text("\n".join(lines[:-1]) + "\n")  # interrupted between the two last writes
    b = run_damage(cfg, out=run, resume=True, figures=False)
    assert (run / "evolution.csv").read_text().splitlines() == lines and len(b.rows) == len(a.rows)
    with np.load(run / "checkpoint.npz", allow_pickle=False) as z:  # a checkpoint of a version without a column
        arrays = {k: z[k] for k in z.files}
    old = [{k: v for k, v in r.items() if k != "impact_ratio"} for r in json.loads(str(arrays["rows_json"]))]
    arrays["rows_json"] = np.array(json.dumps(old))
    np.savez(run / "checkpoint.npz", **arrays)
    with pytest.raises(ParameterError, match=r"older crossing-sim whose rows lack \['impact_ratio'\]: it cannot be "
                                             r"continued or read; run it again into another folder"):  # fmt: skip
        run_damage(cfg, out=run, resume=True, figures=False)


def test_a_settlement_window_that_does_not_fit_the_sleepers_is_refused_before_any_work(tmp_path):
    cfg = DamageConfig(**{**TINY, "settlement_window_m": (0.0, 500.0)})
    with pytest.raises(ParameterError, match=r"DamageConfig\.settlement_window_m = \(0\.0, 500\.0\) does not fit"):
        run_damage(cfg, out=tmp_path / "w", figures=False)
    assert not (tmp_path / "w").exists()  # a rejected run writes nothing


def test_hardening_is_the_absolute_plastic_deformation_not_the_relative_height_loss():
    cfg = DamageConfig(settlement=None, mgt=65.0, max_change_m=1e-3, max_step_mgt=1.0)
    st = init_damage(cfg, np.zeros(0))
    g = cfg.grids()["nose"]
    ev = _evaluation(cfg, st, 0.0)
    uniform = {n: np.full(cfg.grids()[n].shape, 1e-6) for n in RAILS}  # far-field plastic flow everywhere
    ev = dataclasses.replace(ev, plastic_rate=uniform)
    new, dmgt, _ = advance(cfg, st, ev)
    assert np.max(new.plastic["nose"]) < 1e-15  # no height loss of the crossing relative to its running rails
    assert np.allclose(new.hardening["nose"], 1e-6 * dmgt, rtol=1e-9)  # but the material has hardened
    assert g.shape == new.hardening["nose"].shape


def test_sleepers_outside_the_stretch_carry_the_plain_track_load_as_a_full_stretch_shows():
    """The loop's 9 m stretch gives the sleeper peaks of the layout's 20 m stretch: inside, exactly the passage's
    quasi-static peaks; outside, the static wheel load's plain-track peak — within 3 % of what the long stretch's
    passage puts on them (it runs over them)."""
    from sim_core import Scenario, Simulator
    from sim_core.damage.loop import sleeper_peaks
    from sim_core.damage.run import influence_of

    cfg = DamageConfig(settlement_window_m=(40.0, 55.0))
    sim = Simulator()
    inf = influence_of(cfg, sim)
    c = cfg.traffic.classes[0]
    sc = cfg.scenario(c, "S1002", 0.0, cfg.rail_surface)
    short = sim.simulate(sc)
    pk = sleeper_peaks(inf, short.series["x"], short.series["contact_force"], sc.vehicle.static_load)
    inside = (inf.sleeper_x >= short.series["x"][0]) & (inf.sleeper_x <= short.series["x"][-1])
    raw = inf.forces(short.series["x"], short.series["contact_force"]).max(axis=1)
    assert np.array_equal(pk[inside], np.maximum(raw[inside], 0.0))
    assert np.allclose(pk[~inside], sc.vehicle.static_load * inf.fraction[~inside].max(axis=1), rtol=1e-12)
    long = sim.simulate(Scenario(fidelity="fast", speed=sc.speed, vehicle=sc.vehicle))
    full = inf.forces(long.series["x"], long.series["contact_force"]).max(axis=1)
    near = (inf.sleeper_x > 39.5) & (inf.sleeper_x < 56.0)
    assert np.allclose(pk[near], full[near], rtol=0.03)


def test_a_passage_outside_the_validity_envelope_stands_for_nothing():
    from sim_core.damage.loop import _valid_weights, record

    cfg = DamageConfig(settlement=None, samples=4, traffic=TrafficMix((TrafficClass("a", share=1.0),
                                                                       TrafficClass("b", share=1.0))))  # fmt: skip
    samples = sample_passages(cfg.traffic, 4, 0, 0)  # two per class
    valid = [True, False, True, True]
    w = _valid_weights(samples, valid)
    assert w[1] == 0.0 and w[0] == pytest.approx(2 * samples[0].axles_per_mgt, rel=1e-15)
    assert w.sum() == pytest.approx(cfg.traffic.axles_per_mgt, rel=1e-12)  # the tonnage is kept
    st = init_damage(cfg, np.zeros(0))
    ev = _evaluation(cfg, st)
    ev = dataclasses.replace(ev, samples=tuple(samples), valid=np.array(valid),
                             impact=np.array([1e5, 9e5, 1e5, 2e5]), weights=None)  # fmt: skip
    row = record(cfg, st, ev, 0.0, 0.0)
    assert row["impact_load_N"] == pytest.approx((2 * 1e5 + 1e5 + 2e5) / 4, rel=1e-12)  # the 900 kN one is out
    assert row["impact_load_max_N"] == 2e5 and row["invalid_passages"] == 1


def test_the_impact_ratio_divides_each_passage_by_its_own_classs_static_load():
    """The one impact-ratio definition (env and lifecycle objective): Σ w_i F_i / P_i / Σ w_i, P_i = m_i g / 2 of
    the sample's class; here the ratio of the traffic means would differ by 4 % (a bug would show)."""
    cfg = DamageConfig(settlement=None, samples=4, traffic=TrafficMix((TrafficClass("light", share=3.0, axle_load_t=15.0),
                                                                       TrafficClass("heavy", share=1.0, axle_load_t=25.0))))  # fmt: skip
    samples = sample_passages(cfg.traffic, 4, 0, 0)
    st = init_damage(cfg, np.zeros(0))
    impact = np.array([1.2e5 if s.traffic_class.name == "light" else 2.6e5 for s in samples])
    valid = np.array([True, True, True, True])
    ev = dataclasses.replace(_evaluation(cfg, st), samples=tuple(samples), valid=valid, impact=impact, weights=None)
    w = np.array([s.axles_per_mgt for s in samples])
    p = np.array([s.traffic_class.axle_load_t * 1e3 * 9.81 / 2 for s in samples])
    expected = float(np.sum(w * impact / p) / w.sum())
    assert ev.impact_ratio() == pytest.approx(expected, rel=1e-12)
    ratio_of_means = ev.impact_load() / float(np.sum(w * p) / w.sum())
    assert abs(ratio_of_means / expected - 1.0) > 0.02  # the two definitions are told apart by this test
    from sim_core.damage.loop import record

    row = record(cfg, st, ev, 0.0, 0.0)
    assert row["impact_ratio"] == pytest.approx(expected, rel=1e-12)
    none = dataclasses.replace(ev, valid=np.zeros(4, bool), weights=None)
    assert math.isnan(none.impact_ratio()) and math.isnan(record(cfg, st, none, 0.0, 0.0)["impact_ratio"])
    assert none.impact_ratio(all_samples=True) == pytest.approx(expected, rel=1e-12)


def test_a_non_finite_impact_of_an_invalid_passage_does_not_poison_the_traffic_mean():
    """An invalid passage stands for nothing (weight 0) and its numbers are not physical — NaN among them (no
    step in the impact zone, a diverged passage) must not turn the valid passages' mean into NaN (0 × NaN is NaN):
    the lifecycle would charge the update at the failure limit, the maintenance env would stop."""
    cfg = DamageConfig(settlement=None, samples=4)
    st = init_damage(cfg, np.zeros(0))
    ev = _evaluation(cfg, st)
    impact = np.array([1.2e5, 1.3e5, 1.1e5, math.nan])
    ev = dataclasses.replace(ev, impact=impact, valid=np.array([True, True, True, False]), weights=None)
    w = np.asarray(ev.weights)
    assert w[3] == 0.0 and w[:3].sum() > 0.0
    expected = float(np.dot(w[:3], impact[:3]) / w[:3].sum())
    assert ev.impact_load() == pytest.approx(expected, rel=1e-12)
    from sim_core.damage.loop import record, static_wheel_loads

    ratio = float(np.dot(w[:3], impact[:3] / static_wheel_loads(ev.samples)[:3]) / w[:3].sum())
    assert ev.impact_ratio() == pytest.approx(ratio, rel=1e-12)
    row = record(cfg, st, ev, 0.0, 0.0)
    assert row["impact_load_N"] == pytest.approx(expected, rel=1e-12) and math.isfinite(row["impact_ratio"])


def test_resume_refuses_a_wheel_profile_file_changed_since_the_run_started(tmp_path):
    from sim_core.geometry import WHEELS
    from sim_core.geometry.profiles_io import write_profile

    wheel = tmp_path / "measured.csv"
    write_profile(wheel, WHEELS.profile("S1002"))
    traffic = TrafficMix((TrafficClass("measured", wheels=((str(wheel), 1.0),)),))
    cfg = DamageConfig(**{**TINY, "mgt": 0.1, "traffic": traffic})
    run = tmp_path / "run"
    a = run_damage(cfg, out=run, figures=False)
    import hashlib

    saved = json.loads((run / "config.json").read_text())
    assert saved["wheel_files"] == {str(wheel.resolve()): hashlib.sha256(wheel.read_bytes()).hexdigest()}
    assert len(run_damage(cfg, out=run, resume=True, figures=False).rows) == len(a.rows)  # unchanged: resumes
    wheel.write_text(wheel.read_text() + "# measured again\n")
    with pytest.raises(ParameterError, match=r"--resume: the wheel profile file\(s\) .*measured\.csv \(sha256 [0-9a-f]{12}… "
                                             r"saved, [0-9a-f]{12}… now\) changed since the run in .* started"):  # fmt: skip
        run_damage(cfg, out=run, resume=True, figures=False)

"""The long-term loop: traffic over MGT wears, deforms and settles the crossing, and later passages feel it.

One update of the loop (explicit state + ``step``, like the passage loop):

1. **sample** ``samples`` passages of the traffic (:func:`sim_core.damage.traffic.sample_passages`: deterministic
   per seed and update) and simulate each on the *current* crossing (:class:`~sim_core.Simulator`, the rail
   surface of :func:`surface_of`) with a damage recorder observing the crossing zone
   (:class:`sim_core.damage.recorder.PassageDamageRecorder`: rolling contact by FASTSIM per patch, wear,
   ratcheting, Ekberg's FI_surf, deposited on rail grids of the wing rail and of the nose);
2. **rates**: each sample's per-passage height loss (wear + plastic deformation) and sleeper–ballast peak forces
   (:mod:`sim_core.damage.ballast`) times the axles per MGT it stands for;
3. **adaptive ΔMGT**: the largest step (≤ ``max_step_mgt``, ≥ ``min_step_mgt``, ≤ what remains) whose largest
   height change — of the smoothed surface increment on either rail and of the rail's settlement irregularity
   (the sleepers' settlement increment less its straight line across the settlement window) — stays below
   ``max_change_m`` (an explicit Euler step in tonnage with step-size control: the rates are those of the
   surface at the start of the step, so halving ``max_change_m`` must not change the result much —
   ``scripts/damage_convergence.py``);
4. **update**: the increments are smoothed (a Gaussian of ``smoothing_m`` along and across the rail, per rail:
   the nose and the wing rail separately, so nothing is smeared across the flangeway), taken relative to the
   running rail's far-field damage at the grid ends and tapered to zero there, so the surface has no step at
   a grid's end (:func:`smooth_increment`), and added to the accumulated wear and plastic maps; the
   sleepers settle (:class:`~sim_core.damage.laws.SettlementLaw`, cycles counted per sleeper).

The crossing of the next update is the scenario's surface plus three height deviations
(:class:`~sim_core.geometry.HeightDeviations`): the wing rail's and the nose's height loss (labelled, acting on
their rail only) and the differential settlement as a vertical irregularity of every rail
(:func:`sim_core.damage.ballast.settlement_irregularity`). Each update evaluates the surface it starts from and
records it (:data:`EVOLUTION_COLUMNS`); the last row evaluates the final surface without stepping.

The loop is a pure function of its :class:`DamageConfig` (given the package version): :func:`run_damage` with
``out`` checkpoints after every update (atomically) and ``resume=True`` continues an interrupted run to the
result an uninterrupted one gives (tested).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from scipy.ndimage import gaussian_filter

from ..geometry import RailLabel
from ..geometry.design import HeightDesign
from ..geometry.surfaces import HeightDeviations, ParametricSurface, RailSurfaceSpec
from ..layout import LAYOUT, CrossingLayout
from ..scenario import REFERENCE_PAD_STIFFNESS, Scenario
from ..serialize import serializable
from ..validate import ParameterError, require_in_range, require_int
from ..vehicle import WheelParameters
from .laws import SettlementLaw, mixed_settlement_increment
from .recorder import GRID_LABELS
from .traffic import PassageSample, TrafficMix, default_traffic, sample_passages

__all__ = ["sleeper_peaks", "static_wheel_loads", "DAMAGE_STRETCH", "DamageConfig", "DamageState", "EVOLUTION_COLUMNS", "PassageOutcome", "UpdateEvaluation",
           "advance", "default_settlement", "evaluate", "init_damage", "simulate_passage", "step", "surface_of"]  # fmt: skip

#: The rails whose surfaces evolve, by name → their :class:`~sim_core.geometry.RailLabel` (the recorder's grid
#: labels, :data:`sim_core.damage.recorder.GRID_LABELS`).
RAILS = {name: int(RailLabel[name.upper()]) for name in GRID_LABELS}

#: Columns of ``evolution.csv`` (one row per update; lengths m, forces N, pressures Pa).
EVOLUTION_COLUMNS = (
    "update", "mgt", "step_mgt", "impact_load_N", "impact_load_max_N", "impact_ratio", "reference_impact_load_N",
    "reference_wing_peak_N", "nose_height_loss_m", "nose_loss_position_m", "wing_height_loss_m",
    "wing_loss_position_m", "nose_wear_m", "nose_plastic_m", "wing_wear_m", "wing_plastic_m", "settlement_max_m",
    "settlement_differential_m", "max_change_m", "fi_surf_max", "max_pressure_Pa", "passages", "invalid_passages",
    "wall_time_s",
)  # fmt: skip


#: The default stretch of the loop's passages: (start [m from the TCP], length [m]) — 6 m before the TCP to 3 m
#: after it. Against the layout's 20 m stretch (10 m before the TCP) the nose impact and the wing-rail peak change
#: by at most 0.03 % (``fast``, S1002 and hollow_4mm at Δy = 0 and +2 mm; 3 m before: up to 1.7 %), at less
#: than half the steps — which matters once settlement makes every step of the stretch a direct contact solve.
DAMAGE_STRETCH = (-6.0, 9.0)


def default_settlement() -> SettlementLaw:
    """The settlement law of the default loop: Sato's form (:class:`SettlementLaw`) with ``docs/design/damage-
    literature.md`` §5's values — γ0 = 1.5 mm of initial consolidation, α = 10⁻⁵ per cycle (consolidated over
    ≈ 10⁵ cycles ≈ 2 MGT), β0 = 2·10⁻⁹ m per cycle (0.1 mm/MGT at 50 000 axles per MGT), F0 = 50 kN, force
    exponent 1.6 (as in Varandas' F^(α+1) with ROSE's α = 0.6 and Hettler's F^1.6). **A GUESS sized to the
    order of magnitude of ROSE's Varandas defaults** (≈ 8 vs ≈ 12 mm per sleeper at 50 kN over 65 MGT), not a
    calibration: only the form is verified (as implemented in ROSE)."""
    return SettlementLaw(gamma0=1.5e-3, alpha=1.0e-5, beta0=2.0e-9, f0=50e3, exponent=1.6)


@serializable
@dataclass(frozen=True)
class DamageConfig:
    """Everything the loop's result depends on (module docstring).

    mgt [MGT]: the tonnage to run; traffic (:class:`~sim_core.damage.traffic.TrafficMix`); fidelity of the
    passages; samples: passages per update; seed; max_change_m [m]: the largest height change of a rail surface
    or a sleeper per update (adaptive ΔMGT); min_step_mgt, max_step_mgt [MGT]: the step's bounds;
    smoothing_m (σ_x, σ_y) [m]: Gaussian smoothing of each update's increment along / across the rail;
    model: the damage laws per rail (:class:`~sim_core.damage.recorder.DamageModel`); settlement: the sleepers'
    settlement law (``None``: no settlement); settlement_window_m (x0, x1) [m]: the sleepers that settle and the
    stretch of the irregularity (``None``: the crossing block ± 3 m); the crossing as built: pad_stiffness
    [N/m], wing_design / nose_design, rail_surface, layout; x_start, distance [m]: the simulated stretch (``None``:
    :data:`DAMAGE_STRETCH`, 6 m before the TCP to 3 m after it); reference_wheel: the wheel of the reference passage recorded per update (the first class's
    speed, axle load and mean offset; ``None``: its first wheel); reference_passage: simulate the reference
    passage (False: its columns are NaN — one passage fewer per update, as the maintenance environment runs;
    the damage does not depend on it).
    """

    mgt: float = 65.0
    traffic: TrafficMix = field(default_factory=default_traffic)
    fidelity: str = "fast"
    samples: int = 8
    seed: int = 0
    max_change_m: float = 0.1e-3
    min_step_mgt: float = 0.02
    max_step_mgt: float = 5.0
    smoothing_m: tuple = (0.01, 1.0e-3)
    model: Any = None
    settlement: SettlementLaw | None = field(default_factory=default_settlement)
    settlement_window_m: tuple | None = None
    pad_stiffness: float = REFERENCE_PAD_STIFFNESS
    wing_design: HeightDesign | None = None
    nose_design: HeightDesign | None = None
    rail_surface: RailSurfaceSpec = field(default_factory=ParametricSurface)
    layout: CrossingLayout = LAYOUT
    x_start: float | None = None
    distance: float | None = None
    reference_wheel: str | None = None
    reference_passage: bool = True

    def __post_init__(self):
        from .recorder import DamageModel

        require_in_range("DamageConfig.mgt", self.mgt, 0.0, 2000.0, unit="MGT")
        if not isinstance(self.traffic, TrafficMix):
            raise ParameterError(f"DamageConfig.traffic must be a TrafficMix, got {type(self.traffic).__name__}")
        if self.fidelity not in ("fast", "default", "paper"):
            raise ParameterError(f"DamageConfig.fidelity must be 'fast', 'default' or 'paper', got {self.fidelity!r}")
        require_int("DamageConfig.samples", self.samples, minimum=1)
        if self.samples > 10_000:
            raise ParameterError(f"DamageConfig.samples must be at most 10000, got {self.samples}")
        require_int("DamageConfig.seed", self.seed, minimum=0)
        require_in_range("DamageConfig.max_change_m", self.max_change_m, 1e-7, 5e-3, unit="m")
        require_in_range("DamageConfig.min_step_mgt", self.min_step_mgt, 1e-6, 100.0, unit="MGT")
        require_in_range("DamageConfig.max_step_mgt", self.max_step_mgt, self.min_step_mgt, 500.0, unit="MGT")
        try:
            sx, sy = (float(v) for v in self.smoothing_m)
        except (TypeError, ValueError):
            raise ParameterError(f"DamageConfig.smoothing_m must be (sigma_x, sigma_y) in m, got "
                                 f"{self.smoothing_m!r}") from None  # fmt: skip
        require_in_range("DamageConfig.smoothing_m[0]", sx, 0.0, 0.2, unit="m")
        require_in_range("DamageConfig.smoothing_m[1]", sy, 0.0, 0.02, unit="m")
        object.__setattr__(self, "smoothing_m", (sx, sy))
        if self.model is None:
            object.__setattr__(self, "model", DamageModel())
        if not isinstance(self.model, DamageModel):
            raise ParameterError(f"DamageConfig.model must be a DamageModel, got {type(self.model).__name__}")
        if self.settlement is not None and not isinstance(self.settlement, SettlementLaw):
            raise ParameterError(f"DamageConfig.settlement must be a SettlementLaw or None, got {self.settlement!r}")
        if self.settlement_window_m is None:
            lay = self.layout
            object.__setattr__(self, "settlement_window_m", (lay.at(lay.crossing_front) - 3.0,
                                                             lay.at(lay.crossing_heel) + 3.0))  # fmt: skip
        try:
            w0, w1 = (float(v) for v in self.settlement_window_m)
        except (TypeError, ValueError):
            raise ParameterError(f"DamageConfig.settlement_window_m must be (x0, x1) in m, got "
                                 f"{self.settlement_window_m!r}") from None  # fmt: skip
        if not w0 < w1:
            raise ParameterError(f"DamageConfig.settlement_window_m must have x0 < x1, got {(w0, w1)}")
        object.__setattr__(self, "settlement_window_m", (w0, w1))
        if self.x_start is None:
            object.__setattr__(self, "x_start", self.layout.at(DAMAGE_STRETCH[0]))
        if self.distance is None:
            object.__setattr__(self, "distance", DAMAGE_STRETCH[1])
        if not isinstance(self.reference_passage, bool):
            raise ParameterError(f"DamageConfig.reference_passage must be True or False, got {self.reference_passage!r}")
        if self.reference_wheel is not None:
            names = [w for w, _ in self.traffic.classes[0].wheels]
            if self.reference_wheel not in names:
                raise ParameterError(f"DamageConfig.reference_wheel must be one of the first traffic class's wheels "
                                     f"{names}, got {self.reference_wheel!r}")  # fmt: skip
        self.scenario(self.traffic.classes[0], self.traffic.classes[0].wheels[0][0], 0.0,
                      self.rail_surface).check_impact_zone(("DamageConfig.x_start", "DamageConfig.distance"))

    def scenario(self, traffic_class, wheel, lateral_offset: float, surface: RailSurfaceSpec) -> Scenario:
        """The scenario of one passage of ``traffic_class`` on ``wheel`` at ``lateral_offset`` [m] over ``surface``."""
        return Scenario(speed=traffic_class.speed, pad_stiffness=self.pad_stiffness, wheel=_wheel(wheel),
                        lateral_offset=lateral_offset, fidelity=self.fidelity, wing_design=self.wing_design,
                        nose_design=self.nose_design, rail_surface=surface,
                        vehicle=WheelParameters(axle_load=traffic_class.axle_load), x_start=self.x_start,
                        distance=self.distance, layout=self.layout)  # fmt: skip

    def grids(self) -> dict:
        """The rail grids the damage is recorded on, by rail name (:data:`RAILS`;
        :meth:`~sim_core.damage.recorder.RailGrid.crossing` of the layout)."""
        return _grids(self.layout)


@functools.lru_cache(maxsize=8)
def _grids(layout: CrossingLayout) -> dict:
    from .recorder import RailGrid

    grids = RailGrid.crossing(layout)
    return {name: grids[name] for name in RAILS}


_WHEEL_FILES: dict[str, Any] = {}


def _wheel(wheel: str):
    """A registered wheel name as it is, a profile file as its WheelProfile (read once per process)."""
    from ..geometry import WHEELS

    if wheel in WHEELS:
        return wheel
    prof = _WHEEL_FILES.get(wheel)
    if prof is None:
        from ..geometry.profiles_io import wheel_from_file

        prof = _WHEEL_FILES[wheel] = wheel_from_file(wheel)
    return prof


@dataclass(frozen=True, eq=False)
class DamageState:
    """The crossing after ``mgt`` MGT (``update`` updates): accumulated ``wear`` and ``plastic`` height loss [m]
    per rail name on its grid (n_x, n_y) — relative to the running rails (:func:`smooth_increment`) —,
    ``settlement`` [m] and load ``cycles`` per sleeper (n_s,), the sleepers' positions ``sleeper_x`` [m], and
    ``hardening``: the plastic deformation each rail point has undergone, absolute (smoothed, not relative to
    the running rails and not tapered: what work-hardens the material; default: ``plastic``)."""

    update: int
    mgt: float
    wear: dict
    plastic: dict
    sleeper_x: np.ndarray
    settlement: np.ndarray
    cycles: np.ndarray
    hardening: dict | None = None

    def __post_init__(self):
        if self.hardening is None:
            object.__setattr__(self, "hardening", {k: np.array(v) for k, v in self.plastic.items()})

    def height_loss(self, rail: str) -> np.ndarray:
        return self.wear[rail] + self.plastic[rail]


def init_damage(config: DamageConfig, sleeper_x: np.ndarray) -> DamageState:
    """The crossing as built: nothing worn, deformed or settled."""
    grids = config.grids()
    zeros = {name: np.zeros((g.x.size, g.y.size)) for name, g in grids.items()}
    n = np.asarray(sleeper_x, float)
    return DamageState(0, 0.0, zeros, {k: v.copy() for k, v in zeros.items()}, n, np.zeros(n.size), np.zeros(n.size))


def surface_of(config: DamageConfig, state: DamageState) -> RailSurfaceSpec:
    """The rail surface of ``state``: the crossing as built plus its height loss per rail and the settlement."""
    from .ballast import settlement_irregularity

    surface = config.rail_surface
    for name, g in config.grids().items():
        loss = state.height_loss(name)
        if np.any(loss > 0.0):
            surface = surface.with_deviations(HeightDeviations(g.x, g.y, -loss, label=RAILS[name]))
    if config.settlement is not None and np.any(state.settlement != 0.0):
        # less a constant (the irregularity is linear in the settlement and a uniform one is none): only the
        # differential part is bounded by the irregularity's range, not the total
        lo, hi = config.settlement_window_m
        inside = (state.sleeper_x >= lo) & (state.sleeper_x <= hi)
        level = float(state.settlement[inside].mean()) if inside.any() else 0.0
        dev = settlement_irregularity(state.sleeper_x, state.settlement - level, x_range=config.settlement_window_m)
        if dev is not None:
            surface = surface.with_deviations(dev)
    return surface


@dataclass(frozen=True, eq=False)
class UpdateEvaluation:
    """What the samples of one update measured on the surface of its state.

    ``samples`` (:class:`PassageSample`); per sample: ``impact`` nose impact load [N], ``valid``; rates per MGT of
    the height loss: ``wear_rate``, ``plastic_rate`` per rail name [m/MGT] (n_x, n_y); ``peaks`` (n_samples, n_s)
    sleeper–ballast peak forces [N]; the reference passage's nose impact ``reference_impact`` [N] and wing-rail
    peak ``reference_wing_peak`` [N]; ``fi_surf_max``, ``max_pressure`` [Pa] over the valid samples;
    ``weights``: the axles per MGT each sample stands for, zero for a passage outside the validity envelope
    (:func:`_valid_weights`) — the rates, the settlement and the traffic-mean impact use them.
    """

    samples: tuple
    impact: np.ndarray
    valid: np.ndarray
    wear_rate: dict
    plastic_rate: dict
    peaks: np.ndarray | None
    reference_impact: float
    reference_wing_peak: float
    fi_surf_max: float
    max_pressure: float
    weights: np.ndarray | None = None

    def __post_init__(self):
        if self.weights is None:
            object.__setattr__(self, "weights", _valid_weights(self.samples, self.valid))

    def _mean(self, values: np.ndarray, all_samples: bool) -> float:
        w = np.array([s.axles_per_mgt for s in self.samples], float) if all_samples else np.asarray(self.weights)
        kept = w > 0.0  # a passage that stands for nothing adds nothing, even a non-finite number (0 × NaN is NaN)
        return float(np.dot(w[kept], np.asarray(values)[kept]) / w[kept].sum()) if kept.any() else math.nan

    def impact_load(self, *, all_samples: bool = False) -> float:
        """The traffic-mean nose impact load [N]: the samples' impacts weighted by the axles each stands for
        (:attr:`weights`: the valid passages only; NaN when none is valid). ``all_samples``: every sample by its
        ``axles_per_mgt``, valid or not — a number to show for an update that is flagged invalid anyway."""
        return self._mean(self.impact, all_samples)

    def impact_ratio(self, *, all_samples: bool = False) -> float:
        """The traffic-mean dynamic factor [-]: each sample's nose impact over its own class's static wheel load
        (:func:`static_wheel_loads`), weighted as :meth:`impact_load` (NaN when no passage is valid, unless
        ``all_samples``). The one definition of the impact ratio that the maintenance env and the lifecycle
        objective score (``crossing_env.costs.CostModel``): a heavy class's impact counts against its own static
        load, not against the traffic's mean load."""
        return self._mean(self.impact / static_wheel_loads(self.samples), all_samples)


def static_wheel_loads(samples) -> np.ndarray:
    """The static wheel load [N] of each sample's traffic class: ``WheelParameters(axle_load).static_load``, the
    vehicle :meth:`DamageConfig.scenario` simulates the class with."""
    return np.array([WheelParameters(axle_load=s.traffic_class.axle_load).static_load for s in samples], float)


@dataclass(frozen=True, eq=False)
class PassageOutcome:
    """What the loop keeps of one simulated passage: its nose ``impact`` load and ``wing_peak`` [N], ``valid``,
    the largest contact pressure ``max_pressure`` [Pa], the per-passage height loss ``wear`` / ``plastic`` per
    rail name (n_x, n_y) [m] (None for the reference passage), ``fi_surf`` its largest FI_surf, ``peaks`` the
    sleeper–ballast peak forces (n_s,) [N] or None."""

    impact: float
    wing_peak: float
    valid: bool
    max_pressure: float
    wear: dict | None = None
    plastic: dict | None = None
    fi_surf: float = 0.0
    peaks: np.ndarray | None = None


def sleeper_peaks(influence, x, force, static_load: float) -> np.ndarray:
    """Peak sleeper–ballast force [N] per sleeper of one passage (the quasi-static forces of
    :meth:`~sim_core.damage.ballast.BallastInfluence.forces`, uplift counted as zero). A sleeper the wheel does
    not pass over in the simulated stretch carries the same traffic in reality, on plain track: it gets the static
    wheel load's peak (``static_load`` × its largest influence fraction) — else the settlement would stop at
    the stretch's ends and make a step in the rail there."""
    x = np.asarray(x, float)
    peaks = np.maximum(influence.forces(x, force).max(axis=1), 0.0)
    outside = (influence.sleeper_x < x[0]) | (influence.sleeper_x > x[-1])
    if outside.any():
        peaks[outside] = np.maximum(peaks[outside], static_load * influence.fraction[outside].max(axis=1))
    return peaks


def simulate_passage(config: DamageConfig, simulator, traffic_class, wheel, lateral_offset: float,
                     surface: RailSurfaceSpec, plastic: dict | None, influence=None,
                     record: bool = True) -> PassageOutcome:  # fmt: skip
    """One passage of the loop on ``surface`` (with its damage recorded unless ``record`` is False) — a pure
    function of its arguments (the simulator only caches)."""
    from .recorder import PassageDamageRecorder

    sc = config.scenario(traffic_class, wheel, lateral_offset, surface)
    rec = None
    if record:
        rec = PassageDamageRecorder(config.model, config.grids(), speed=sc.speed, friction=traffic_class.friction,
                                    lateral_creepage=traffic_class.lateral_creepage, plastic_so_far=plastic)  # fmt: skip
    res = simulator.simulate(sc, observer=rec)
    summary = res.summary()
    out = dict(impact=float(summary["impact_load_N"]), wing_peak=float(summary["wing_peak_load_N"]),
               valid=bool(summary["valid"]), max_pressure=float(summary["max_contact_pressure_Pa"]))  # fmt: skip
    if rec is not None:
        dmg = rec.result()
        out.update(wear={n: np.array(dmg.wear[n]) for n in RAILS}, plastic={n: np.array(dmg.plastic[n]) for n in RAILS},
                   fi_surf=max(float(dmg.fi_surf[n].max()) for n in RAILS))  # fmt: skip
        if influence is not None:
            out["peaks"] = sleeper_peaks(influence, res.series["x"], res.series["contact_force"],
                                         sc.vehicle.static_load)  # fmt: skip
    return PassageOutcome(**out)


def _serial_map(simulator):
    def run(tasks):
        for t in tasks:
            yield simulate_passage(*t[:1], simulator, *t[1:])

    return run


def evaluate(config: DamageConfig, state: DamageState, simulator, influence=None,
             progress: Callable[[int, int], None] | None = None, map_passages=None) -> UpdateEvaluation:  # fmt: skip
    """Simulate the update's samples and the reference passage on the surface of ``state`` (module docstring).
    ``map_passages``: runs an iterable of :func:`simulate_passage` argument tuples (without the simulator) and
    yields their outcomes in order — serially on ``simulator`` by default, or in worker processes
    (:func:`sim_core.damage.run.run_damage`'s ``workers``); the result does not depend on it."""
    surface = surface_of(config, state)
    samples = sample_passages(config.traffic, config.samples, config.seed, state.update)
    c0 = config.traffic.classes[0]
    ref_wheel = config.reference_wheel or c0.wheels[0][0]
    tasks = [(config, s.traffic_class, s.wheel, s.lateral_offset, surface, state.hardening, influence)
             for s in samples]  # fmt: skip
    if config.reference_passage:
        tasks.append((config, c0, ref_wheel, c0.lateral_offset_mm * 1e-3, surface, None, None, False))
    run = map_passages if map_passages is not None else _serial_map(simulator)
    outcomes = []
    try:
        for k, o in enumerate(run(tasks)):
            outcomes.append(o)
            if progress is not None:
                progress(k + 1, len(tasks))
    except ParameterError as exc:
        k = len(outcomes)
        what = (f"sample {k} ({samples[k].traffic_class.name}, {samples[k].wheel}, Δy = "
                f"{samples[k].lateral_offset * 1e3:.3f} mm)" if k < len(samples) else "the reference passage")
        raise ParameterError(f"damage update {state.update} at {state.mgt:.4g} MGT, {what}: {exc}") from None
    if config.reference_passage:
        *done, ref = outcomes
    else:
        done, ref = outcomes, PassageOutcome(math.nan, math.nan, True, math.nan)
    weights = _valid_weights(samples, [o.valid for o in done])
    wear = {n: np.zeros_like(state.wear[n]) for n in RAILS}
    plastic = {n: np.zeros_like(state.plastic[n]) for n in RAILS}
    for w, o in zip(weights, done):  # in sample order: the sums do not depend on how the passages ran
        if w > 0.0:
            for n in RAILS:
                wear[n] += w * o.wear[n]
                plastic[n] += w * o.plastic[n]
    peaks = [o.peaks for o in done if o.peaks is not None]
    ok = [o for w, o in zip(weights, done) if w > 0.0]
    return UpdateEvaluation(tuple(samples), np.array([o.impact for o in done]), np.array([o.valid for o in done]),
                            wear, plastic, np.array(peaks) if len(peaks) == len(done) else None, ref.impact,
                            ref.wing_peak, max((o.fi_surf for o in ok), default=0.0),
                            max((o.max_pressure for o in ok), default=0.0), weights)  # fmt: skip


def _valid_weights(samples, valid) -> np.ndarray:
    """Axles per MGT each sample stands for once the passages that left the validity envelope are left out: an
    invalid passage's numbers are not physical (:mod:`sim_core.validity`), so it stands for nothing and the
    valid samples of its traffic class stand for the class's axles (a class without a valid sample is missing
    from the update, which its row's ``invalid_passages`` says)."""
    w = np.array([s.axles_per_mgt if v else 0.0 for s, v in zip(samples, valid)])
    for c in {s.class_index for s in samples}:
        idx = [k for k, s in enumerate(samples) if s.class_index == c]
        kept = w[idx].sum()
        if kept > 0.0:
            w[idx] *= sum(samples[k].axles_per_mgt for k in idx) / kept
    return w


def _taper(n: int, width: int) -> np.ndarray:
    """1 inside, a raised-cosine ramp to 0 over ``width`` points at each end (the increment ends at zero)."""
    w = np.ones(n)
    if width > 0 and n > 2 * width:
        ramp = 0.5 - 0.5 * np.cos(np.pi * (np.arange(width) + 0.5) / width)
        w[:width], w[n - width:] = ramp, ramp[::-1]
    return w


#: Share of a grid's stations at each end whose mean increment is the running rail's far-field damage, and over
#: which the increment is tapered to zero (:func:`smooth_increment`).
END_SHARE = 0.05


def smooth_increment(config: DamageConfig, rail: str, increment: np.ndarray) -> np.ndarray:
    """``increment`` (n_x, n_y) on the rail's grid as the crossing's height loss: smoothed by a Gaussian of
    ``config.smoothing_m``; less the far-field damage of the running rail — per lateral row, the straight line
    through the mean increments of the first and the last :data:`END_SHARE` of the stations (at their centres),
    the result clipped at zero —
    and tapered to zero over those stations (≥ 0, finite).

    Why the far field goes: the wheel runs on over the nose (and onto the wing rail) as on plain rail, and
    plain rail wears and deforms too (a hollow-worn wheel, 0.8 nm of plastic flow a passage on the nose 1.3 m
    after the TCP); a grid that ended with that damage in it would leave a step at its end, and the surface
    would grow a ridge there. Height loss is therefore the crossing's *relative to its running rails* — as a
    crossing is measured (nose height against a straight edge on the adjacent rails) — and uniform damage of
    plain rail, which the wheel does not feel, is not in it."""
    g = config.grids()[rail]
    out = _smoothed(config, rail, increment)
    m = max(1, int(round(END_SHARE * g.x.size)))
    if g.x.size > 2 * m:
        start, end = out[:m].mean(axis=0), out[-m:].mean(axis=0)  # at the end blocks' centre stations
        xa, xb = float(g.x[:m].mean()), float(g.x[-m:].mean())
        s = (g.x - xa) / (xb - xa)
        out = out - ((1.0 - s)[:, None] * start[None, :] + s[:, None] * end[None, :])
    out *= _taper(g.x.size, m)[:, None]
    return np.maximum(out, 0.0)


def smooth_absolute(config: DamageConfig, rail: str, increment: np.ndarray) -> np.ndarray:
    """``increment`` smoothed as :func:`smooth_increment` does, but absolute (≥ 0): the plastic deformation a rail
    point has undergone, for the material's hardening."""
    return np.maximum(_smoothed(config, rail, increment), 0.0)


def _smoothed(config: DamageConfig, rail: str, increment: np.ndarray) -> np.ndarray:
    """The Gaussian of ``config.smoothing_m`` on the rail's grid (edges: nearest value)."""
    g = config.grids()[rail]
    sx, sy = config.smoothing_m
    dxg = float(g.x[1] - g.x[0]) if g.x.size > 1 else 1.0
    dyg = float(g.y[1] - g.y[0]) if g.y.size > 1 else 1.0
    return gaussian_filter(increment, sigma=(sx / dxg, sy / dyg), mode="nearest") if (sx or sy) else increment.copy()


def _settle(law: SettlementLaw, state: DamageState, ev: UpdateEvaluation, dmgt: float):
    """(settlement increment, new cycles) per sleeper over ``dmgt`` MGT: the samples' peaks, each carrying its
    axles, as an interleaved mix (:func:`~sim_core.damage.laws.mixed_settlement_increment`: the order of the
    traffic classes does not matter)."""
    if ev.peaks is None:
        return np.zeros_like(state.settlement), state.cycles.copy()
    m = np.asarray(ev.weights) * dmgt
    ds = mixed_settlement_increment(law, ev.peaks, m, state.cycles)
    return ds, state.cycles + float(m.sum())


def _differential(config: DamageConfig, sleeper_x: np.ndarray, ds: np.ndarray) -> float:
    """The largest change [m] a settlement increment ``ds`` makes to the rail's vertical irregularity: its
    deviation from the straight line between the settlement window's end sleepers (what is uniform or linear
    along the window the wheel does not feel, :func:`sim_core.damage.ballast.settlement_irregularity`)."""
    lo, hi = config.settlement_window_m
    inside = (sleeper_x >= lo) & (sleeper_x <= hi)
    if np.count_nonzero(inside) < 2:
        return 0.0
    x, d = sleeper_x[inside], ds[inside]
    line = d[0] + (d[-1] - d[0]) * (x - x[0]) / (x[-1] - x[0])
    return float(np.max(np.abs(d - line)))


def advance(config: DamageConfig, state: DamageState, ev: UpdateEvaluation) -> tuple[DamageState, float, float]:
    """(the state after the update's adaptive step ΔMGT (module docstring), ΔMGT, the largest height change [m]
    of a rail point or a sleeper in it — above ``max_change_m`` only where ``min_step_mgt`` forced the step)."""
    remaining = config.mgt - state.mgt
    if remaining <= 0.0:
        return state, 0.0, 0.0
    rate = max(float(np.max(smooth_increment(config, n, ev.wear_rate[n]) + smooth_increment(config, n, ev.plastic_rate[n])))
               for n in RAILS)  # fmt: skip  (exactly what is applied below, per unit ΔMGT: smoothing is linear)
    dmgt = min(config.max_step_mgt, remaining)
    if rate > 0.0:
        dmgt = min(dmgt, config.max_change_m / rate)
    if config.settlement is not None and ev.peaks is not None:
        for _ in range(20):  # the settlement is concave in ΔMGT: shrinking by the excess converges from above
            ds, _ = _settle(config.settlement, state, ev, dmgt)
            top = _differential(config, state.sleeper_x, ds)
            if top <= config.max_change_m * (1 + 1e-9) or dmgt <= config.min_step_mgt:
                break
            dmgt *= 0.98 * config.max_change_m / top
    dmgt = min(max(dmgt, config.min_step_mgt), remaining)
    if remaining - dmgt < 1e-9 * max(1.0, config.mgt):
        dmgt = remaining
    dw = {n: smooth_increment(config, n, ev.wear_rate[n] * dmgt) for n in RAILS}
    dp = {n: smooth_increment(config, n, ev.plastic_rate[n] * dmgt) for n in RAILS}
    change = max(float(np.max(dw[n] + dp[n])) for n in RAILS)
    settlement, cycles = state.settlement, state.cycles
    if config.settlement is not None:
        ds, cycles = _settle(config.settlement, state, ev, dmgt)
        settlement = settlement + ds
        change = max(change, _differential(config, state.sleeper_x, ds))
    mgt = config.mgt if dmgt == remaining else state.mgt + dmgt
    wear = {n: state.wear[n] + dw[n] for n in RAILS}
    plastic = {n: state.plastic[n] + dp[n] for n in RAILS}
    hardening = {n: state.hardening[n] + smooth_absolute(config, n, ev.plastic_rate[n] * dmgt) for n in RAILS}
    new = DamageState(state.update + 1, mgt, wear, plastic, state.sleeper_x, settlement, cycles, hardening)
    return new, dmgt, change


def _loss(config: DamageConfig, state: DamageState, rail: str) -> tuple[float, float]:
    """(largest height loss [m], its station [m]) on ``rail``."""
    h = state.height_loss(rail)
    if not h.size or not np.any(h > 0):
        return 0.0, math.nan
    i = int(np.argmax(h.max(axis=1)))
    return float(h[i].max()), float(config.grids()[rail].x[i])


def record(config: DamageConfig, state: DamageState, ev: UpdateEvaluation, dmgt: float, wall: float,
           change: float = 0.0) -> dict:
    """The row of ``evolution.csv`` for ``state`` and its evaluation (:data:`EVOLUTION_COLUMNS`)."""
    valid_impact = ev.impact[np.asarray(ev.weights) > 0.0]
    nose, nose_x = _loss(config, state, "nose")
    wing, wing_x = _loss(config, state, "wing")
    lo, hi = config.settlement_window_m
    inside = (state.sleeper_x >= lo) & (state.sleeper_x <= hi)
    st = state.settlement[inside]
    row = {
        "update": state.update, "mgt": state.mgt, "step_mgt": dmgt,
        "impact_load_N": ev.impact_load(), "impact_load_max_N": float(valid_impact.max()) if valid_impact.size else math.nan,
        "impact_ratio": ev.impact_ratio(),
        "reference_impact_load_N": ev.reference_impact, "reference_wing_peak_N": ev.reference_wing_peak,
        "nose_height_loss_m": nose, "nose_loss_position_m": nose_x, "wing_height_loss_m": wing,
        "wing_loss_position_m": wing_x,
        "nose_wear_m": float(state.wear["nose"].max()), "nose_plastic_m": float(state.plastic["nose"].max()),
        "wing_wear_m": float(state.wear["wing"].max()), "wing_plastic_m": float(state.plastic["wing"].max()),
        "settlement_max_m": float(st.max()) if st.size else 0.0,
        "settlement_differential_m": float(st.max() - st.min()) if st.size else 0.0, "max_change_m": change,
        "fi_surf_max": ev.fi_surf_max, "max_pressure_Pa": ev.max_pressure, "passages": len(ev.samples),
        "invalid_passages": int(np.count_nonzero(~ev.valid)), "wall_time_s": wall,
    }  # fmt: skip
    return row


def step(config: DamageConfig, state: DamageState, simulator, influence=None,
         progress: Callable[[int, int], None] | None = None,
         map_passages=None) -> tuple[DamageState, dict, UpdateEvaluation]:  # fmt: skip
    """One update: evaluate ``state`` and advance it; returns (next state, its row, the evaluation). At the
    end of the tonnage the state is evaluated and returned unchanged (``step_mgt`` 0). ``map_passages``: as in
    :func:`evaluate`."""
    t0 = time.perf_counter()
    ev = evaluate(config, state, simulator, influence, progress, map_passages)
    new, dmgt, change = advance(config, state, ev)
    return new, record(config, state, ev, dmgt, time.perf_counter() - t0, change), ev

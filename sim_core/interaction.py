"""Time-domain wheel–crossing interaction (paper §3): ``Scenario`` → ``simulate`` → ``SimulationResult``.

At every time step t_k (wheel at x_k = x_start + v t_k, lateral wheelset offset prescribed):

1. the known rail and wheel displacements from all earlier contact forces, by convolution with the moving
   Green's functions of the crossing panel (eq. 8) and the wheel's Green's function (eq. 9)
   (:mod:`sim_core.convolution`);
2. the undeformed gap on the potential contact area from the 3-D wheel and crossing geometry
   (:mod:`sim_core.geometry`; contact positions are found, not prescribed);
3. the total approach of eq. 11, δ = z*_c(x_k) − z_ref + ξ_W − ξ_R, where z*_c is the wheel-centre height at
   rigid first contact and z_ref the static-equilibrium reference; the track's quasi-static residual R(x_k)
   acts instantaneously and enters the contact solve as a compliance in series;
4. Kalker's normal contact for that approach (eqs. 10–13; several patches in one solve) → Q_k, which is
   pushed into both convolutions.

The passage starts from static equilibrium: the force history before t = 0 is the static wheel load moving
at the same speed, and z_ref is set so that Q_0 equals it. Loss of contact (δ below the smallest gap) gives
zero force and is counted (``SimulationResult.flight_steps``).

The loop is an explicit state + step function pair (:func:`init_passage`, :func:`step`) shared by
:func:`simulate`, the tests and batch evaluators. :class:`Simulator` holds the expensive, reusable objects
(track models per pad stiffness, contact geometries per wheel/design/offset) for repeated scenarios.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from time import perf_counter as _clock
from typing import Any, Sequence

import numpy as np

from ._progress import progress_bar
from ._threads import single_threaded_blas
from ._validate import ParameterError, require_finite, require_in_range
from .cache import BoundedCache, to_jsonable
from .contact import solve_normal
from .contact.table import ContactTable, gap_key
from .convolution import GreenRailConvolution, ModalRailConvolution, WheelConvolution
from .fidelity import FIDELITY, Fidelity, resolve_fidelity
from .geometry import (
    ContactGap,
    ContactGeometry,
    CrossingParameters,
    GridSpec,
    HeightDesign,
    ManufacturingLimits,
    ParametricCrossing,
    RailLabel,
    WheelProfile,
)
from .track import CrossingPanel, ModalSettings, ModalTrack
from .vehicle import WheelParameters

WHEEL_NAMES = ("S1002", "hollow_2mm", "hollow_4mm")
REFERENCE_PAD_STIFFNESS = 120e6  # N/m, transition-zone pads of the paper's panel


def wheel_profile(wheel: "str | WheelProfile", nominal_radius: float = 0.46) -> WheelProfile:
    """The named wheel (``"S1002"``, ``"hollow_2mm"``, ``"hollow_4mm"``) or the given profile."""
    if isinstance(wheel, WheelProfile):
        return wheel
    if wheel == "S1002":
        return WheelProfile.s1002(nominal_radius)
    if wheel == "hollow_2mm":
        return WheelProfile.hollow_worn_s1002(0.002, nominal_radius=nominal_radius)
    if wheel == "hollow_4mm":
        return WheelProfile.hollow_worn_s1002(0.004, nominal_radius=nominal_radius)
    raise ParameterError(f"wheel must be one of {list(WHEEL_NAMES)} or a WheelProfile, got {wheel!r}")


@dataclass(frozen=True)
class Scenario:
    """One passage of a wheel over the crossing (SI units; defaults = the paper's reference case).

    speed [m/s] (100 km/h); pad_stiffness [N/m]: rail pads of the transition zone (120 kN/mm), the rest of the
    panel scaled in proportion and damping proportional (paper §4.2); wheel: ``"S1002"``, ``"hollow_2mm"``,
    ``"hollow_4mm"`` or a :class:`~sim_core.geometry.WheelProfile`; lateral_offset Δy [m] (negative towards
    the track centre); fidelity: a :data:`~sim_core.fidelity.FIDELITY` name or a
    :class:`~sim_core.fidelity.Fidelity`; wing_design / nose_design: the crossing design levers
    (:class:`~sim_core.geometry.HeightDesign`, ``None`` = nominal); crossing: the parametric crossing's
    dimensions; vehicle: :class:`~sim_core.vehicle.WheelParameters` (20 t axle load); x_start [m] and
    distance [m]: the simulated stretch (paper: from 10 m before the TCP for 0.72 s at 100 km/h = 20 m);
    impact_zone [m from the TCP]: where the impact load is sought.
    """

    speed: float = 100.0 / 3.6
    pad_stiffness: float = REFERENCE_PAD_STIFFNESS
    wheel: Any = "S1002"
    lateral_offset: float = 0.0
    fidelity: Any = "default"
    wing_design: HeightDesign | None = None
    nose_design: HeightDesign | None = None
    crossing: CrossingParameters = field(default_factory=CrossingParameters)
    vehicle: WheelParameters = field(default_factory=WheelParameters)
    x_start: float = 37.2
    distance: float = 20.0
    impact_zone: tuple[float, float] = (-1.0, 2.5)

    def __post_init__(self):
        require_in_range("Scenario.speed", self.speed, 0.5, 100.0, unit="m/s")
        require_in_range("Scenario.pad_stiffness", self.pad_stiffness, 10e6, 5e9, unit="N/m")
        if not isinstance(self.wheel, WheelProfile) and self.wheel not in WHEEL_NAMES:
            raise ParameterError(f"Scenario.wheel must be one of {list(WHEEL_NAMES)} or a WheelProfile, got {self.wheel!r}")
        require_in_range("Scenario.lateral_offset", self.lateral_offset, -0.015, 0.015, unit="m")
        resolve_fidelity(self.fidelity)
        if self.wing_design is not None and not isinstance(self.wing_design, HeightDesign):
            raise ParameterError(f"Scenario.wing_design must be a HeightDesign or None, got {type(self.wing_design).__name__}")
        if self.nose_design is not None and not isinstance(self.nose_design, HeightDesign):
            raise ParameterError(f"Scenario.nose_design must be a HeightDesign or None, got {type(self.nose_design).__name__}")
        require_finite("Scenario.x_start", self.x_start)
        require_in_range("Scenario.distance", self.distance, 0.01, 40.0, unit="m")
        lo, hi = self.impact_zone
        if not (require_finite("Scenario.impact_zone[0]", lo) < require_finite("Scenario.impact_zone[1]", hi)):
            raise ParameterError(f"Scenario.impact_zone must be (start, end) with start < end, got {self.impact_zone}")

    @property
    def fidelity_settings(self) -> Fidelity:
        return resolve_fidelity(self.fidelity)

    @property
    def duration(self) -> float:
        return self.distance / self.speed

    @property
    def speed_kmh(self) -> float:
        return self.speed * 3.6

    def wheel_name(self) -> str:
        return self.wheel.name if isinstance(self.wheel, WheelProfile) else str(self.wheel)

    def to_dict(self) -> dict:
        """JSON-ready description (a custom wheel profile is stored by name and samples)."""
        d = to_jsonable(self)
        if isinstance(self.wheel, WheelProfile):
            d["wheel"] = {"name": self.wheel.name, "s": self.wheel.s.tolist(), "f": self.wheel.f.tolist(),
                          "nominal_radius": self.wheel.nominal_radius}  # fmt: skip
        if isinstance(self.fidelity, Fidelity):
            d["fidelity"] = dataclasses.asdict(self.fidelity)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Scenario":
        d = dict(d)
        d.pop("__type__", None)
        w = d.get("wheel", "S1002")
        if isinstance(w, dict):
            d["wheel"] = WheelProfile(np.asarray(w["s"]), np.asarray(w["f"]), w["nominal_radius"], w["name"])
        f = d.get("fidelity", "default")
        if isinstance(f, dict):
            f = {k: v for k, v in f.items() if k != "__type__"}
            d["fidelity"] = Fidelity(**f)
        for key in ("wing_design", "nose_design"):
            if d.get(key) is not None:
                des = {k: v for k, v in d[key].items() if k != "__type__"}
                if isinstance(des.get("limits"), dict):
                    des["limits"] = ManufacturingLimits(**{k: v for k, v in des["limits"].items() if k != "__type__"})
                d[key] = HeightDesign(**{k: tuple(v) if isinstance(v, list) else v for k, v in des.items()})
        if isinstance(d.get("crossing"), dict):
            d["crossing"] = CrossingParameters(**{k: v for k, v in d["crossing"].items() if k != "__type__"})
        if isinstance(d.get("vehicle"), dict):
            d["vehicle"] = WheelParameters(**{k: v for k, v in d["vehicle"].items() if k != "__type__"})
        if "impact_zone" in d:
            d["impact_zone"] = tuple(d["impact_zone"])
        return cls(**d)


# ------------------------------------------------------------------------------------------------------------
# Reusable models
# ------------------------------------------------------------------------------------------------------------


class Simulator:
    """Holds the expensive objects of repeated passages (track models, crossing tabulations, contact
    geometries, contact tables). None of them changes a result: each is a pure function of its key, and the
    contact tables (keyed by the contact problem itself, :func:`table_key`) are shared by every passage that
    meets the same gap — designs, wheels and offsets alike.

    ``track``: a fixed :class:`~sim_core.track.ModalTrack` (e.g. imported modal data) instead of the built-in
    crossing panel; then ``Scenario.pad_stiffness`` must stay at its reference value.
    """

    def __init__(self, track: ModalTrack | None = None, cache: Any = "default"):
        self._fixed_track = track
        self._cache = cache
        self._panels: dict[tuple, ModalTrack] = {}
        self._geometries: dict[tuple, ContactGeometry] = {}
        self._surfaces: dict[tuple, Any] = {}
        # crossing parameters -> the nominal ParametricCrossing, whose design-independent tabulation every
        # design's surface reuses (a few, ~36 MB each)
        self._crossings: dict[str, ParametricCrossing] = BoundedCache(4)
        # table_key -> ContactTable of a gap met on consecutive steps (bounded: RL runs are long)
        self.contact_tables: dict[tuple, Any] = BoundedCache(512)
        self.region_gaps: dict[tuple, dict] = {}

    def track(self, scenario: Scenario) -> ModalTrack:
        fid = scenario.fidelity_settings
        if self._fixed_track is not None:
            if scenario.pad_stiffness != REFERENCE_PAD_STIFFNESS:
                raise ParameterError("Scenario.pad_stiffness cannot be changed for an imported (fixed) track model")
            return self._fixed_track
        key = self._track_key(scenario)
        if key not in self._panels:
            base_key = (fid.max_frequency, REFERENCE_PAD_STIFFNESS)
            if base_key not in self._panels:
                self._panels[base_key] = CrossingPanel(modal=ModalSettings(max_frequency=fid.max_frequency),
                                                       cache=self._cache)  # fmt: skip
            base = self._panels[base_key]
            if key != base_key:
                ratio = scenario.pad_stiffness / REFERENCE_PAD_STIFFNESS
                self._panels[key] = base.with_pad_stiffness(
                    {z: pad.stiffness * ratio for z, pad in base.pad_zones.items()})
        return self._panels[key]

    @staticmethod
    def _track_key(scenario: Scenario) -> tuple[float, float]:
        """What a crossing-panel track model depends on: the fidelity's frequency range and the pad stiffness."""
        return (scenario.fidelity_settings.max_frequency, float(scenario.pad_stiffness))

    def release_track(self, scenario: Scenario) -> None:
        """Drop the track model of ``scenario``'s pad stiffness from memory (a disk-cached model reloads on the
        next use). The reference-stiffness panel, the basis of every pad re-analysis, is kept."""
        if self._fixed_track is None and scenario.pad_stiffness != REFERENCE_PAD_STIFFNESS:
            self._panels.pop(self._track_key(scenario), None)

    def geometry(self, scenario: Scenario, max_approach: float | None = None) -> ContactGeometry:
        """The contact geometry of a scenario (``max_approach`` [m] overrides the fidelity's grid reach)."""
        fid = scenario.fidelity_settings
        reach = fid.max_approach if max_approach is None else float(max_approach)
        gkey = self.geometry_key(scenario, reach)
        if gkey not in self._geometries:
            skey = gkey[1]
            if skey not in self._surfaces:
                ckey = skey[0]
                if ckey not in self._crossings:
                    self._crossings[ckey] = ParametricCrossing(scenario.crossing)
                crossing = self._crossings[ckey].with_designs(scenario.wing_design, scenario.nose_design)
                self._surfaces[skey] = crossing.surface()
            grid = GridSpec(dx=fid.cell_length, dy=fid.cell_width, max_approach=reach)
            wheel = wheel_profile(scenario.wheel, scenario.vehicle.nominal_radius)
            self._geometries[gkey] = ContactGeometry(wheel, self._surfaces[skey], scenario.lateral_offset, grid=grid)
        return self._geometries[gkey]

    def geometry_key(self, scenario: Scenario, max_approach: float | None = None) -> tuple:
        fid = scenario.fidelity_settings
        if isinstance(scenario.wheel, WheelProfile):
            w = scenario.wheel
            wkey = ("profile", w.name, w.nominal_radius, hashlib.sha256(w.s.tobytes() + w.f.tobytes()).hexdigest())
        else:
            wkey = scenario.wheel
        skey = (to_json_key(scenario.crossing), to_json_key(scenario.wing_design), to_json_key(scenario.nose_design))
        reach = fid.max_approach if max_approach is None else float(max_approach)
        return (wkey, skey, float(scenario.lateral_offset), fid.cell_length, fid.cell_width, reach)

    def simulate(self, scenario: Scenario, *, snapshots: Sequence[float] = (), progress: bool = False) -> "SimulationResult":
        return simulate(scenario, simulator=self, snapshots=snapshots, progress=progress)


def to_json_key(obj) -> str:
    return json.dumps(to_jsonable(obj), sort_keys=True)


# ------------------------------------------------------------------------------------------------------------
# The time loop: explicit state + step
# ------------------------------------------------------------------------------------------------------------


@dataclass
class PassageSetup:
    """Everything fixed during one passage."""

    scenario: Scenario
    fidelity: Fidelity
    geometry: ContactGeometry
    track: ModalTrack
    dt: float
    n_steps: int
    x: np.ndarray
    residual: np.ndarray  # R(x_k) [m/N]
    tables: dict = field(default_factory=BoundedCache)  # contact tables for repeated gaps (shared by a Simulator)
    geometry_key: tuple = ()
    region: np.ndarray | None = None  # per step: 0 inside the tabulated crossing, -1 / +1 beyond its ends
    region_gaps: dict = field(default_factory=dict)  # region -> its (x-invariant) ContactGap
    simulator: Any = None


@dataclass
class PassageState:
    """The evolving state: step index, convolution engines, reference height, last gap seen."""

    k: int
    rail: Any
    wheel: WheelConvolution
    z_ref: float | None = None
    last_gap: tuple | None = None  # (ContactGap, its table key or None) of the previous step
    # the last direct solve's contact area in wheel-following coordinates: (x0 − x_wheel, y0, dx, dy, mask)
    last_contact: tuple | None = None


@dataclass
class StepRecord:
    x: float
    force: float
    rail_forces: dict
    wheel_displacement: float
    rail_displacement: float
    approach: float
    max_pressure: float
    n_patches: int
    contact_y: float
    rolling_radius: float
    z_rigid: float
    contact: Any = None  # the NormalContactResult and gap, only when requested (snapshots)


LABELS = {int(RailLabel.PLAIN): "plain", int(RailLabel.WING): "wing", int(RailLabel.NOSE): "nose",
          int(RailLabel.GAUGE_WING): "gauge_wing"}  # fmt: skip


def setup_passage(scenario: Scenario, simulator: Simulator | None = None) -> PassageSetup:
    sim = simulator or Simulator()
    fid = scenario.fidelity_settings
    dt = fid.time_step
    n = int(math.floor(scenario.distance / (scenario.speed * dt) + 1e-9)) + 1
    x = scenario.x_start + scenario.speed * dt * np.arange(n)
    track = sim.track(scenario)
    lo, hi = track.x_range
    need_lo = scenario.x_start - scenario.speed * fid.history_duration
    if need_lo < lo or x[-1] > hi:
        raise ParameterError(
            f"the passage {scenario.x_start:.3f}–{x[-1]:.3f} m (with its {fid.history_duration:g} s force history "
            f"from {need_lo:.3f} m) does not fit on the track model's running rail {lo:.3f}–{hi:.3f} m"
        )
    residual = track.residual_compliance(x) if track.modal_data.residual is not None else np.zeros(n)
    geometry = sim.geometry(scenario)
    # Beyond the ends of the tabulated crossing the rail surface is extrapolated as constant, so the gap does
    # not depend on x there (the wheel's contact search reaches search_half_length ahead and behind).
    rows = geometry.surface.x_rows
    reach = geometry.grid.search_half_length + 0.05
    region = np.where(x + reach < rows[0], -1, np.where(x - reach > rows[-1], 1, 0)).astype(np.int8)
    return PassageSetup(scenario, fid, geometry, track, dt, n, x, residual, sim.contact_tables,
                        sim.geometry_key(scenario), region, sim.region_gaps.setdefault(sim.geometry_key(scenario), {}),
                        sim)  # fmt: skip


def init_passage(setup: PassageSetup) -> PassageState:
    sc, fid = setup.scenario, setup.fidelity
    q0 = sc.vehicle.static_load
    if fid.rail_engine == "modal":
        rail = ModalRailConvolution(setup.track.modal_data, sc.speed, setup.dt)
        rail.init(sc.x_start, q0, fid.history_duration)
    else:
        n_hist = int(round(fid.history_duration / setup.dt))
        x_lo = sc.x_start - sc.speed * setup.dt * n_hist
        xe = np.arange(x_lo - fid.excitation_spacing, setup.x[-1] + 2 * fid.excitation_spacing, fid.excitation_spacing)
        G = setup.track.moving_green_functions(sc.speed, xe, n_hist * setup.dt, setup.dt)
        rail = GreenRailConvolution(G, xe, setup.dt, sc.x_start, sc.speed, setup.n_steps)
        rail.init(q0)
    return PassageState(k=0, rail=rail, wheel=WheelConvolution(sc.vehicle, setup.dt))


def step(setup: PassageSetup, state: PassageState, *, keep_contact: bool = False,
         timers: dict | None = None) -> StepRecord:  # fmt: skip
    """Advance one time step: known displacements → gap → approach → contact → push the force.

    ``timers``: optional dict accumulating seconds spent in "convolution", "geometry" and "contact".
    """
    sc, fid = setup.scenario, setup.fidelity
    k = state.k
    x = float(setup.x[k])
    t0 = _clock() if timers is not None else 0.0
    xi_r = state.rail.displacement(x)
    xi_w = state.wheel.displacement()
    t1 = _clock() if timers is not None else 0.0
    region = int(setup.region[k]) if setup.region is not None else 0
    entry = setup.region_gaps.get(region) if region else None
    if entry is None:
        cg = setup.geometry.gap(x)
        gkey = None  # hashed only when a table may serve the step (_contact)
        if region:
            gkey = table_key(cg, fid)
            setup.region_gaps[region] = (cg, gkey)
    else:
        cg, gkey = entry
    entry_cg = setup.region_gaps[region][0] if region else None
    t2 = _clock() if timers is not None else 0.0
    R = float(setup.residual[k])
    if state.z_ref is None:  # static equilibrium at the start: Q_0 = static wheel load
        if region and cg is entry_cg:  # the first step uses the tabulated contact: invert the same relation
            delta0 = _table(setup, cg, gkey).approach_for_force(sc.vehicle.static_load, R)
        else:
            r0 = solve_normal(cg.gap, cg.dx, cg.dy, force=sc.vehicle.static_load, series_compliance=R,
                              tol=fid.contact_tol)  # fmt: skip
            delta0 = r0.approach + r0.series_displacement
        state.z_ref = cg.z_centre + xi_w - xi_r - delta0
    delta = cg.z_centre - state.z_ref + xi_w - xi_r
    if delta > cg.max_approach:  # an unusually deep approach (a hard impact): a grid that reaches further
        reach = cg.max_approach
        while delta > reach:
            reach *= 2.0
            if reach > 5e-3:
                raise ParameterError(f"at x = {x:.4f} m the approach {delta * 1e3:.3f} mm is beyond 5 mm: the "
                                     "passage has left the range of a contact model (check the design/scenario)")
        geo = setup.simulator.geometry(sc, max_approach=reach)
        cg = geo.gap(x)
        gkey = None
    Q, rail_forces, pmax, npatch, res = _contact(setup, state, cg, gkey, delta, R, keep_contact,
                                                 invariant=region != 0 and cg is entry_cg)  # fmt: skip
    t3 = _clock() if timers is not None else 0.0
    state.rail.push(Q)
    state.wheel.push(Q)
    state.k += 1
    if timers is not None:
        t4 = _clock()
        timers["convolution"] = timers.get("convolution", 0.0) + (t1 - t0) + (t4 - t3)
        timers["geometry"] = timers.get("geometry", 0.0) + (t2 - t1)
        timers["contact"] = timers.get("contact", 0.0) + (t3 - t2)
    big = max(res.patches, key=lambda p: p.force) if (res is not None and res.patches) else None
    return StepRecord(
        x=x, force=Q, rail_forces=rail_forces, wheel_displacement=xi_w, rail_displacement=xi_r + R * Q,
        approach=delta, max_pressure=pmax, n_patches=npatch,
        contact_y=float(big.centroid[1]) if big is not None else math.nan, rolling_radius=cg.rolling_radius,
        z_rigid=cg.z_centre, contact=(res, cg) if keep_contact else None,
    )  # fmt: skip


def _carried_contact(last: tuple | None, cg: ContactGap) -> np.ndarray | None:
    """The last contact area (wheel-following coordinates) on this step's grid, nearest cell; None if none.

    Both grids are lattices of the same cells, so the map is a shift by a whole number of cells."""
    if last is None:
        return None
    x0, y0, dx, dy, mask = last
    if dx != cg.dx or dy != cg.dy:
        return None
    ox = int(np.rint((float(cg.x[0]) - cg.x_wheel - x0) / dx))  # this grid's column 0 is the last grid's ox
    oy = int(np.rint((float(cg.y[0]) - y0) / dy))
    ny, nx = cg.gap.shape
    guess = np.zeros((ny, nx), dtype=bool)
    r0, r1 = max(0, -oy), min(ny, mask.shape[0] - oy)
    c0, c1 = max(0, -ox), min(nx, mask.shape[1] - ox)
    if r1 <= r0 or c1 <= c0:
        return None
    guess[r0:r1, c0:c1] = mask[r0 + oy:r1 + oy, c0 + ox:c1 + ox]
    return guess if guess.any() else None


def _may_be_equal(a: ContactGap, b: ContactGap) -> bool:
    """False when the two gaps certainly have different :func:`table_key` (cheap test before hashing): other
    shape, cells, reach or labels, or values further apart than the key's rounding (1e-11 m) allows."""
    if a is b:
        return True
    if a.gap.shape != b.gap.shape or a.dx != b.dx or a.dy != b.dy or a.max_approach != b.max_approach:
        return False
    return bool(np.max(np.abs(a.gap - b.gap)) <= 1.5e-11) and np.array_equal(a.labels, b.labels)


def table_key(cg: ContactGap, fid: Fidelity) -> tuple:
    """Key of the contact problem of a gap: everything a :class:`ContactTable` of it depends on (the gap's
    values, cells and labels, the table's reach and tolerance) and nothing else, so that passages with other
    designs, wheels or offsets share the tables of the gaps they have in common (e.g. on plain track)."""
    return (float(cg.max_approach), float(fid.contact_tol), gap_key(cg.gap, cg.dx, cg.dy, cg.labels))


def _table(setup: PassageSetup, cg: ContactGap, key: tuple) -> ContactTable:
    """The (shared) contact table of this gap, created on first use."""
    table = setup.tables.get(key)
    if table is None:
        table = ContactTable(cg.gap, cg.dx, cg.dy, cg.max_approach, labels=cg.labels,
                             tol=min(setup.fidelity.contact_tol, 1e-8))  # fmt: skip
        setup.tables[key] = table
    return table


def _contact(setup: PassageSetup, state: PassageState, cg, key, delta: float, R: float, keep_contact: bool,
             invariant: bool = False):  # fmt: skip
    """Kalker's solution for this step: from a table when the same gap was seen before, else a direct solve.

    Returns (Q, forces per rail, p_max, number of patches, NormalContactResult or None).
    """
    fid = setup.fidelity
    # The table is used only where the gap cannot change along x: beyond the ends of the tabulated crossing
    # (``invariant``) or when this step's gap equals the previous step's. Whether a table already exists
    # (from an earlier passage on the same Simulator) never changes which steps use one, so results do not
    # depend on what was simulated before.
    last = state.last_gap
    use_table = invariant
    if not invariant and last is not None and _may_be_equal(last[0], cg):
        key = key if key is not None else table_key(cg, fid)
        use_table = key == (last[1] if last[1] is not None else table_key(last[0], fid))
    state.last_gap = (cg, key)
    table = _table(setup, cg, key) if use_table else None
    if table is not None and not keep_contact:
        out = table.solve(delta, R)
        forces = {name: out["per_label"].get(lab, 0.0) for lab, name in LABELS.items()}
        return out["force"], forces, out["max_pressure"], out["n_patches"], None
    # No warm start: the grid moves with the wheel, and the previous pressure shifted onto the new grid was
    # measured to slow the solver down (12 vs 10 iterations from the solver's Hertzian cold start).
    # The previous solve's contact area, carried with the wheel, starts the subset method's active set (fewer
    # iterations; the subset solution is exact whatever the start, and other methods ignore the guess).
    res = solve_normal(cg.gap, cg.dx, cg.dy, approach=delta, series_compliance=R, tol=fid.contact_tol,
                       origin=(float(cg.x[0]), float(cg.y[0])),
                       initial_contact=_carried_contact(state.last_contact, cg))  # fmt: skip
    Q = res.force
    state.last_contact = (float(cg.x[0]) - cg.x_wheel, float(cg.y[0]), cg.dx, cg.dy, res.contact) if Q > 0 else None
    rail_forces = {name: 0.0 for name in LABELS.values()}
    if Q > 0:
        dA = cg.dx * cg.dy
        for lab, name in LABELS.items():
            m = cg.labels == lab
            if m.any():
                rail_forces[name] = float(res.pressure[m].sum() * dA)
    return Q, rail_forces, (res.max_pressure if Q > 0 else 0.0), len(res.patches), res


# ------------------------------------------------------------------------------------------------------------
# Results
# ------------------------------------------------------------------------------------------------------------


@dataclass
class ContactSnapshot:
    """Contact at one position (paper Fig. 6): pressure [Pa] on the grid, cell centres x [m] / y [m], labels."""

    x_wheel: float
    pressure: np.ndarray
    x: np.ndarray
    y: np.ndarray
    labels: np.ndarray
    force: float
    patches: tuple


@dataclass
class SimulationResult:
    """One passage. Arrays (n_steps,): ``x`` [m from the front of the turnout], ``time`` [s],
    ``contact_force`` [N] (total, compression positive), ``force_wing`` / ``force_nose`` / ``force_plain``
    [N] per rail, ``wheel_displacement`` / ``rail_displacement`` [m, positive down; the wheel's about its static
    equilibrium, the rail's total at the contact point], ``wheel_trajectory`` [m, z up: wheel-centre height
    relative to the static start, = −wheel_displacement], ``max_pressure`` [Pa], ``n_patches``, ``contact_y`` [m, rail-local lateral
    centroid of the main patch], ``rolling_radius`` [m]. Scalars: ``impact_load`` [N] (peak force in the
    crossing zone), ``impact_position`` [m], ``transition_position`` [m] (first x where the nose carries
    half the load), ``max_contact_pressure`` [Pa], ``flight_steps`` (steps without contact).
    """

    scenario: Scenario
    x: np.ndarray
    time: np.ndarray
    contact_force: np.ndarray
    force_wing: np.ndarray
    force_nose: np.ndarray
    force_plain: np.ndarray
    wheel_displacement: np.ndarray
    rail_displacement: np.ndarray
    wheel_trajectory: np.ndarray
    approach: np.ndarray
    max_pressure: np.ndarray
    n_patches: np.ndarray
    contact_y: np.ndarray
    rolling_radius: np.ndarray
    snapshots: tuple = ()
    wall_time: float = 0.0

    # -- derived scalars --------------------------------------------------------------------------------
    def _zone(self) -> np.ndarray:
        lo, hi = self.scenario.impact_zone
        tcp = self.scenario.crossing.x_tcp
        return (self.x >= tcp + lo) & (self.x <= tcp + hi)

    @property
    def impact_load(self) -> float:
        z = self._zone()
        return float(self.contact_force[z].max()) if z.any() else math.nan

    @property
    def impact_position(self) -> float:
        z = np.flatnonzero(self._zone())
        return float(self.x[z[np.argmax(self.contact_force[z])]]) if z.size else math.nan

    @property
    def transition_position(self) -> float:
        share = np.divide(self.force_nose, self.contact_force, out=np.zeros_like(self.force_nose),
                          where=self.contact_force > 0)  # fmt: skip
        idx = np.flatnonzero(share >= 0.5)
        return float(self.x[idx[0]]) if idx.size else math.nan

    @property
    def max_contact_pressure(self) -> float:
        return float(self.max_pressure.max())

    @property
    def flight_steps(self) -> int:
        return int(np.count_nonzero(self.contact_force == 0.0))

    @property
    def static_load(self) -> float:
        return self.scenario.vehicle.static_load

    def summary(self) -> dict:
        return {"impact_load_N": self.impact_load, "impact_position_m": self.impact_position,
                "transition_position_m": self.transition_position, "max_contact_pressure_Pa": self.max_contact_pressure,
                "flight_steps": self.flight_steps, "impact_load_over_static": self.impact_load / self.static_load,
                "n_steps": int(self.x.size), "wall_time_s": self.wall_time}  # fmt: skip

    # -- persistence -----------------------------------------------------------------------------------
    _ARRAYS = ("x", "time", "contact_force", "force_wing", "force_nose", "force_plain", "wheel_displacement",
               "rail_displacement", "wheel_trajectory", "approach", "max_pressure", "n_patches", "contact_y",
               "rolling_radius")  # fmt: skip

    def save(self, path: str | Path) -> Path:
        """Write ``<path>.npz`` (arrays, snapshots) and ``<path>.json`` (scenario + summary)."""
        path = Path(path)
        base = path.with_suffix("") if path.suffix in (".npz", ".json") else path
        arrays = {name: getattr(self, name) for name in self._ARRAYS}
        for i, s in enumerate(self.snapshots):
            arrays[f"snap{i}_pressure"], arrays[f"snap{i}_x"], arrays[f"snap{i}_y"] = s.pressure, s.x, s.y
            arrays[f"snap{i}_labels"] = s.labels
            arrays[f"snap{i}_meta"] = np.array([s.x_wheel, s.force])
        np.savez(base.with_suffix(".npz"), **arrays)
        base.with_suffix(".json").write_text(json.dumps({"scenario": self.scenario.to_dict(), "summary": self.summary(),
                                                          "n_snapshots": len(self.snapshots)}, indent=2))  # fmt: skip
        return base.with_suffix(".npz")

    @classmethod
    def load(cls, path: str | Path) -> "SimulationResult":
        path = Path(path)
        base = path.with_suffix("") if path.suffix in (".npz", ".json") else path
        meta = json.loads(base.with_suffix(".json").read_text())
        scenario = Scenario.from_dict(meta["scenario"])
        with np.load(base.with_suffix(".npz")) as d:
            arrays = {name: d[name] for name in cls._ARRAYS}
            snaps = []
            for i in range(int(meta.get("n_snapshots", 0))):
                xw, force = d[f"snap{i}_meta"]
                snaps.append(ContactSnapshot(float(xw), d[f"snap{i}_pressure"], d[f"snap{i}_x"], d[f"snap{i}_y"],
                                             d[f"snap{i}_labels"], float(force), ()))  # fmt: skip
        return cls(scenario=scenario, snapshots=tuple(snaps), wall_time=meta["summary"].get("wall_time_s", 0.0), **arrays)


def simulate(scenario: Scenario = Scenario(), *, simulator: Simulator | None = None, snapshots: Sequence[float] = (),
             progress: bool = False, timers: dict | None = None) -> SimulationResult:  # fmt: skip
    """Simulate one passage; ``snapshots``: wheel positions [m] at which to keep the full contact solution;
    ``timers``: optional dict accumulating the time per stage (see :func:`step`)."""
    import time as _time

    t0 = _time.perf_counter()
    setup = setup_passage(scenario, simulator)
    with single_threaded_blas():  # small dense solves: threads only oversubscribe parallel passages
        return _run_passage(scenario, setup, t0, snapshots, progress, timers)


def _run_passage(scenario, setup, t0, snapshots, progress, timers) -> SimulationResult:
    import time as _time

    state = init_passage(setup)
    n = setup.n_steps
    rec = {name: np.empty(n) for name in ("force", "wing", "nose", "plain", "ww", "wr", "appr", "pmax", "npatch",
                                          "cy", "rr", "zr")}  # fmt: skip
    snap_steps = {int(np.argmin(np.abs(setup.x - xs))): xs for xs in snapshots}
    snaps = []
    with progress_bar(n, f"passage {scenario.speed_kmh:.0f} km/h {scenario.wheel_name()}", progress) as bar:
        for k in range(n):
            r = step(setup, state, keep_contact=k in snap_steps, timers=timers)
            rec["force"][k], rec["ww"][k], rec["wr"][k], rec["appr"][k] = r.force, r.wheel_displacement, r.rail_displacement, r.approach
            rec["wing"][k] = r.rail_forces["wing"] + r.rail_forces["gauge_wing"]
            rec["nose"][k], rec["plain"][k] = r.rail_forces["nose"], r.rail_forces["plain"]
            rec["pmax"][k], rec["npatch"][k], rec["cy"][k] = r.max_pressure, r.n_patches, r.contact_y
            rec["rr"][k], rec["zr"][k] = r.rolling_radius, r.z_rigid
            if r.contact is not None:
                res, cg = r.contact
                snaps.append(ContactSnapshot(r.x, np.array(res.pressure), np.array(cg.x), np.array(cg.y),
                                             np.array(cg.labels), res.force, res.patches))  # fmt: skip
            if k % 200 == 0:
                bar.update(min(200, n - k))
    if not np.all(np.isfinite(rec["force"])):
        raise FloatingPointError("the simulation produced non-finite contact forces")
    t = np.arange(n) * setup.dt
    trajectory = -rec["ww"]  # wheel-centre height [m, z up] relative to the static start: z_ref − ξ_W
    return SimulationResult(
        scenario=scenario, x=setup.x.copy(), time=t, contact_force=rec["force"], force_wing=rec["wing"],
        force_nose=rec["nose"], force_plain=rec["plain"], wheel_displacement=rec["ww"], rail_displacement=rec["wr"],
        wheel_trajectory=trajectory, approach=rec["appr"], max_pressure=rec["pmax"], n_patches=rec["npatch"],
        contact_y=rec["cy"], rolling_radius=rec["rr"], snapshots=tuple(snaps), wall_time=_time.perf_counter() - t0,
    )  # fmt: skip


__all__ = ["FIDELITY", "Fidelity", "PassageSetup", "PassageState", "Scenario", "SimulationResult", "Simulator",
           "init_passage", "setup_passage", "simulate", "step", "wheel_profile"]  # fmt: skip

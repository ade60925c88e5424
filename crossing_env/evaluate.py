"""Pure, picklable evaluation of a crossing design: ``evaluate(design, scenarios) -> EvaluationResult``.

This is the one scoring function of the project. The Gymnasium environments call it for every step, and
black-box optimisers (CMA-ES, optuna, DE — ``agents/``) call it directly, in parallel processes, through
:class:`DesignObjective`. Nothing here imports gymnasium.

Objects (all small frozen dataclasses with an exact JSON round-trip, ``to_json`` / ``from_json``):

* :class:`Design` — the design levers in SI units: wing-rail height offsets [m] at K control points over a
  zone [m] (a :class:`~sim_core.geometry.HeightDesign`), nose-top height offsets [m] likewise, and the rail-pad
  stiffness [N/m] of the crossing's transition zone (sleepers 71–87; the rest of the panel scaled in
  proportion, damping proportional — :class:`sim_core.Scenario`).
* :class:`OperatingPoint` — the operating conditions of one passage: speed [m/s], wheel profile name,
  lateral wheelset offset [m]. :data:`REFERENCE` is the paper's case, :data:`ROBUST_SET` the fixed
  representative set.
* :class:`PassageSettings` — how a passage is simulated: fidelity preset and simulated stretch.
* :class:`RewardWeights` — weights of the penalty terms.
* :class:`EvaluationResult` — per-passage :class:`PassageSummary` records, the aggregate over the
  scenarios, every objective term, the objective (to minimise) and ``reward = -objective``.

The objective
-------------
::

    objective = A(impact_load / static_load)                         # "impact ratio", aggregated
              + weights.manufacturability * violation                # 0 for a manufacturable design
              + weights.pressure * A(max_contact_pressure) / weights.pressure_reference
              + weights.validity * (share of passages outside the validity envelope)
    reward    = -objective

Validity. A passage whose contact leaves the vertical model's validity envelope (:mod:`sim_core.validity`:
flange contact, a one-step jump of the approach or of the contact, pressures beyond the documented bound) has
no physical impact load. It is never scored silently: its :class:`PassageSummary` has ``valid=False`` and the
reasons, the evaluation ``valid=False`` and ``feasible=False`` (feasible = manufacturable **and** valid; the
manufacturability alone is ``manufacturable``), and the objective adds ``weights.validity`` (default 10, ten
static loads of impact) times the share of invalid passages — so an invalid design scores worse than any
valid design whose impact ratio is below 10 (every design measured: 1.1–2.6), whatever its computed forces.

``impact_load`` is each passage's **nose impact** — the largest force from the onset of two-point contact to
0.5 m after the transfer to the nose (:attr:`sim_core.result.SimulationResult.impact_load`) — unless
``weights.impact = "peak"``, which scores the largest force anywhere in the impact zone (wing-rail peaks of
hollow wheels included). Every passage also reports its wing-rail peak, two-point onset, transfer, dip, least
force and any loss of contact (:class:`PassageSummary`).

``A`` is the aggregate over the scenarios: ``"mean"`` (default) or ``"worst"`` (the maximum). ``violation``
is :attr:`sim_core.geometry.Manufacturability.violation` of the height corrections: ``max(0,
max|slope|/limit - 1) + max(0, max|curvature|/limit - 1)`` with the documented limits slope 1:50 and
curvature 0.5 1/m (:mod:`sim_core.geometry.design`), summed over the wing-rail and the nose-top correction;
it is 0 for a design without corrections.
The pressure term is off by default (``weights.pressure = 0``).

The robust scenario set
-----------------------
:data:`ROBUST_SET` is a 3 × 3 Latin square over the wheel profiles (S1002, hollow-worn 2 mm, hollow-worn
4 mm — the paper's three wheels) and three (speed, lateral offset) levels: (100 km/h, 0 mm) — the paper's
reference —, (120 km/h, −2 mm: towards the track centre, deeper dip, faster) and (80 km/h, +2 mm: the
paper's "earlier, smoother transfer" case). Every wheel meets every speed level and every offset level
exactly once, so the set weighs worn wheels as crossing designers do with a representative wheel set,
in 9 passages instead of 27.

Determinism
-----------
A result depends only on its inputs: never on which process computes it or what that process evaluated
before. Each process keeps one :class:`sim_core.Simulator`, created lazily, holding only
reusable objects whose use does not change results (track models per fidelity and pad stiffness, crossing
surfaces, contact geometries, contact tables), with bounded memory. None of them changes a result:
``sim_core`` uses a contact table only where the table is exact by construction in *this* passage (an
x-invariant stretch of track, or a gap repeated on consecutive steps), never because an earlier passage
happened to build one, so a passage runs exactly as on a fresh Simulator (tested).

Hard impacts. When a rough design makes the wheel land so hard that its approach exceeds the contact
grid's reach (``max_approach``, 0.5 mm in the presets), ``sim_core`` re-grids that step with a larger
potential contact area (same physics); no retry is needed here.

Version history
---------------
* 0 (crossing_env 0.1): first version.
* crossing_env 0.2: the nose-top lever (``Design.nose_offsets``; the violation sums both corrections); scores of
  designs without it unchanged.
* unreleased (issue 18): ``evaluate(..., objective="lifecycle", mgt=...)``, the lifecycle objective
  (:mod:`crossing_env.lifecycle`); the passage objective, the default, unchanged.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

import numpy as np

from sim_core.fidelity import FIDELITY, Fidelity, resolve_fidelity
from sim_core.geometry import WHEELS, HeightDesign, Manufacturability, default_nose_zone, default_wing_zone
from sim_core.layout import LAYOUT
from sim_core.result import SimulationResult
from sim_core.scenario import REFERENCE_PAD_STIFFNESS, Scenario
from sim_core.serialize import from_data, to_data
from sim_core.simulator import CacheLimits, Simulator
from sim_core.validate import ParameterError, require_finite, require_in_range, require_nonnegative, require_positive
from sim_core.validity import ENVELOPE, check_stretch

KMH = 1.0 / 3.6  # m/s per km/h
X_TCP = LAYOUT.x_tcp  # m, the theoretical crossing point (of the crossing layout, sim_core.layout)
PAD_STIFFNESS_RANGE = (60e6, 480e6)  # N/m: the paper's parameter study, 60–480 kN/mm
LATERAL_OFFSET_RANGE = ENVELOPE.lateral_offset  # m: the model's validity envelope (sim_core.validity), −3.5…+5 mm
SPEED_RANGE = (5.0, 100.0)  # m/s accepted by OperatingPoint (18–360 km/h)
DEFAULT_MAX_OFFSET = 3e-3  # m
DEFAULT_NOSE_MAX_OFFSET = 2e-3  # m: the nose-top lever's bound (the nominal nose lies 4–10 mm below the wing rail
# where wheels meet it: ±2 mm moves the transfer without lifting the nose above the wing)
#: The earliest start of a passage [m]: the track model's running rail begins 0.3 m before sleeper 45 (26.7 m)
#: and the wheel's 0.1 s force history at up to 100 m/s reaches 10 m back (crossing layout: TCP − 10.2 m).
MIN_X_START = LAYOUT.at(-10.2)


# ------------------------------------------------------------------------------------------------------------
# JSON: sim_core's one serialisation, without type tags (every field names its class)
# ------------------------------------------------------------------------------------------------------------


class _JsonMixin:
    """``to_dict`` / ``from_dict`` / ``to_json`` / ``from_json`` by :mod:`sim_core.serialize` (untagged: the
    classes here are found from the field annotations). Strict JSON: non-finite numbers raise."""

    def to_dict(self) -> dict:
        return to_data(self, tag=False)

    def to_json(self, **kw) -> str:
        return json.dumps(self.to_dict(), allow_nan=False, **kw)

    @classmethod
    def from_json(cls, text: str):
        return cls.from_dict(json.loads(text))

    @classmethod
    def from_dict(cls, d: dict):
        if not isinstance(d, dict):
            raise ParameterError(f"{cls.__name__}.from_dict: expected a dict, got {type(d).__name__}")
        names = {f.name for f in dataclasses.fields(cls) if f.init}
        unknown = set(d) - names - {"__type__"}
        if unknown:
            raise ParameterError(f"{cls.__name__}.from_dict: unknown field(s) {sorted(unknown)}")
        return from_data(d, cls)


def _as_float_tuple(name: str, values) -> tuple[float, ...]:
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a sequence of real numbers, got {values!r}") from None
    arr = arr.reshape(1) if arr.ndim == 0 else arr
    if arr.ndim != 1:
        raise ParameterError(f"{name} must be a 1-D sequence, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} contains NaN or inf")
    return tuple(float(v) for v in arr)


# ------------------------------------------------------------------------------------------------------------
# Inputs
# ------------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class OperatingPoint(_JsonMixin):
    """Operating conditions of one passage (SI units).

    speed [m/s] (default 100 km/h; accepted 5–100 m/s); wheel: a registered wheel name
    (:data:`sim_core.geometry.WHEELS`: ``"S1002"``, ``"hollow_2mm"``, ``"hollow_4mm"``, or one registered since);
    lateral_offset [m] (Δy; negative towards the track centre; accepted −3.5…+5 mm, the
    range before flange-back / flange contact in the model).
    """

    speed: float = 100.0 * KMH
    wheel: str = "S1002"
    lateral_offset: float = 0.0

    def __post_init__(self):
        speed = require_in_range("OperatingPoint.speed", self.speed, *SPEED_RANGE, unit="m/s")
        object.__setattr__(self, "speed", speed)
        WHEELS.check("OperatingPoint.wheel", self.wheel)
        dy = require_in_range("OperatingPoint.lateral_offset", self.lateral_offset, *LATERAL_OFFSET_RANGE, unit="m")
        object.__setattr__(self, "lateral_offset", dy)

    @property
    def speed_kmh(self) -> float:
        return self.speed * 3.6

    def label(self) -> str:
        return f"{self.wheel} {self.speed_kmh:.0f} km/h, dy {self.lateral_offset * 1e3:+.1f} mm"


REFERENCE = OperatingPoint()
"""The paper's reference case: S1002, 100 km/h, Δy = 0."""

ROBUST_SET: tuple[OperatingPoint, ...] = tuple(
    OperatingPoint(speed * KMH, wheel, dy)
    for wheel, levels in (
        ("S1002", ((100.0, 0.0), (120.0, -2e-3), (80.0, 2e-3))),
        ("hollow_2mm", ((120.0, -2e-3), (80.0, 2e-3), (100.0, 0.0))),
        ("hollow_4mm", ((80.0, 2e-3), (100.0, 0.0), (120.0, -2e-3))),
    )
    for speed, dy in levels
)
"""The fixed representative set (module docstring): 3 wheels × 3 (speed, offset) levels, a Latin square."""


@dataclass(frozen=True)
class Design(_JsonMixin):
    """A crossing design in SI units.

    wing_offsets [m]: wing-rail height correction at K control points (``()`` = the nominal wing rail),
    each within ``±max_offset``; positive raises the rail. wing_zone [m]: the zone of the correction along
    the track (default 46.0–47.7 m, :func:`sim_core.geometry.default_wing_zone`). max_offset [m]: the bound
    of the offsets (default 3 mm). pad_stiffness [N/m]: rail pads of the transition zone, within
    60–480 kN/mm (default 120 kN/mm, the paper's); the rest of the panel is scaled in proportion, damping
    proportional. nose_offsets [m], nose_zone [m], nose_max_offset [m]: the nose-top correction likewise
    (default none; zone 46.85–47.65 m, :func:`sim_core.geometry.default_nose_zone`; bound 2 mm). Each
    correction is a :class:`~sim_core.geometry.HeightDesign` (:meth:`height_design`, :meth:`nose_height_design`).
    """

    wing_offsets: tuple = ()
    wing_zone: tuple = default_wing_zone()
    max_offset: float = DEFAULT_MAX_OFFSET
    pad_stiffness: float = REFERENCE_PAD_STIFFNESS
    nose_offsets: tuple = ()
    nose_zone: tuple = default_nose_zone()
    nose_max_offset: float = DEFAULT_NOSE_MAX_OFFSET

    def __post_init__(self):
        for offs, zone, bound in (("wing_offsets", "wing_zone", "max_offset"),
                                  ("nose_offsets", "nose_zone", "nose_max_offset")):  # fmt: skip
            object.__setattr__(self, offs, _as_float_tuple(f"Design.{offs}", getattr(self, offs)))
            z = _as_float_tuple(f"Design.{zone}", getattr(self, zone))
            if len(z) != 2 or not z[1] - z[0] >= 0.05:
                raise ParameterError(f"Design.{zone} must be (start, end) with end >= start + 0.05 m, "
                                     f"got {getattr(self, zone)}")  # fmt: skip
            object.__setattr__(self, zone, z)
            b = require_in_range(f"Design.{bound}", getattr(self, bound), 1e-5, 0.02, unit="m")
            object.__setattr__(self, bound, float(b))
            for i, v in enumerate(getattr(self, offs)):
                require_in_range(f"Design.{offs}[{i}]", v, -b, b, unit="m")
        object.__setattr__(self, "pad_stiffness", require_in_range("Design.pad_stiffness", self.pad_stiffness,
                                                                   *PAD_STIFFNESS_RANGE, unit="N/m"))  # fmt: skip

    @property
    def n_control(self) -> int:
        return len(self.wing_offsets)

    def height_design(self) -> HeightDesign | None:
        """The wing-rail correction as a :class:`~sim_core.geometry.HeightDesign` (None = nominal)."""
        if not self.wing_offsets:
            return None
        return HeightDesign(self.wing_offsets, self.wing_zone[0], self.wing_zone[1], max_offset=self.max_offset,
                            name="wing")  # fmt: skip

    def nose_height_design(self) -> HeightDesign | None:
        """The nose-top correction as a :class:`~sim_core.geometry.HeightDesign` (None = nominal)."""
        if not self.nose_offsets:
            return None
        return HeightDesign(self.nose_offsets, self.nose_zone[0], self.nose_zone[1], max_offset=self.nose_max_offset,
                            name="nose")  # fmt: skip

    def manufacturability(self) -> Manufacturability | None:
        """Of the height corrections together (None without any): feasible when each is; the largest slope
        and curvature of either; excesses and violations summed."""
        ms = [hd.manufacturability() for hd in (self.height_design(), self.nose_height_design()) if hd is not None]
        if not ms:
            return None
        if len(ms) == 1:
            return ms[0]
        return Manufacturability(all(m.feasible for m in ms), max(m.max_slope for m in ms),
                                 max(m.max_curvature for m in ms), sum(m.slope_excess for m in ms),
                                 sum(m.curvature_excess for m in ms), sum(m.violation for m in ms),
                                 sum(m.mean_sq_excess for m in ms))  # fmt: skip


@dataclass(frozen=True)
class PassageSettings(_JsonMixin):
    """How one passage is simulated.

    fidelity: a :data:`sim_core.fidelity.FIDELITY` preset name (``"fast"``, ``"default"``, ``"paper"``) or a
    :class:`sim_core.fidelity.Fidelity`; x_start [m], distance [m]: the simulated stretch, by default the
    paper's (:data:`PAPER_STRETCH`, the crossing layout's 37.2–57.2 m: from 10 m before the TCP, 0.72 s at
    100 km/h).

    Shorter stretches save little at the presets: a passage's cost lies in the tabulated crossing
    (≈ 45.2–49.2 m), where the gap changes every step; on plain track before and after it sim_core reuses
    tabulated contact, so the paper's 37.2–57.2 m costs about what 45.4–48.4 m does (measured at the
    presets). :data:`SHORT_STRETCH` (45.0–50.0 m) is offered for coarse custom fidelities; the wheel then
    starts from static equilibrium 2.2 m before the TCP, 0.7 m before the wing rail rises, and misses the
    oscillation it carries from the panel's stiffening (from 41.5 m), which puts the nose impact 1–2 % below
    the paper stretch's (1.1 % for the reference case, 1.9 % for hollow 4 mm at 120 km/h, "fast"). A passage's
    forces are read over the part of sim_core's impact zone (TCP −1.6 m … +2.5 m) that lies inside the
    stretch; a stretch should start before the wing rail rises (45.69 m).
    """

    fidelity: Any = "default"
    x_start: float = LAYOUT.x_stretch[0]
    distance: float = LAYOUT.x_stretch[1]

    def __post_init__(self):
        if isinstance(self.fidelity, dict):
            object.__setattr__(self, "fidelity", Fidelity(**self.fidelity))
        if not isinstance(self.fidelity, Fidelity) and self.fidelity not in FIDELITY:
            raise ParameterError(f"PassageSettings.fidelity must be one of {sorted(FIDELITY)} or a sim_core Fidelity, "
                                 f"got {self.fidelity!r}")  # fmt: skip
        object.__setattr__(self, "x_start", require_finite("PassageSettings.x_start", self.x_start))
        distance = require_in_range("PassageSettings.distance", self.distance, 0.1, 40.0, unit="m")
        object.__setattr__(self, "distance", distance)
        check_stretch(self.x_start, self.distance, LAYOUT.x_impact_zone, x_cover=LAYOUT.x_nose_zone,
                      names=("PassageSettings.x_start", "PassageSettings.distance"))  # fmt: skip
        if self.x_start < MIN_X_START:
            raise ParameterError(f"PassageSettings.x_start must be >= {MIN_X_START:g} m (the track model and the force "
                                 f"history before the start must fit), got {self.x_start:g}")  # fmt: skip

    @property
    def x_end(self) -> float:
        return self.x_start + self.distance

    @property
    def fidelity_settings(self) -> Fidelity:
        return resolve_fidelity(self.fidelity)

    @property
    def fidelity_name(self) -> str:
        return self.fidelity_settings.name



PAPER_STRETCH = LAYOUT.x_stretch  # (37.2, 20.0): the paper's
SHORT_STRETCH = (LAYOUT.at(-2.2), 5.0)  # 45.0–50.0 m
STRETCHES = {"paper": PAPER_STRETCH, "short": SHORT_STRETCH}


@dataclass(frozen=True)
class RewardWeights(_JsonMixin):
    """Weights of the objective's penalty terms (module docstring).

    manufacturability [-]: multiplies the manufacturability violation (default 1: a design twice as steep
    as the slope limit costs as much as a static load of impact); pressure [-]: multiplies
    ``max_contact_pressure / pressure_reference`` (default 0: off); pressure_reference [Pa] (default 1 GPa);
    impact: which load is scored — ``"nose"`` (default: the nose impact, what the crossing's nose is designed
    for) or ``"peak"`` (the largest force in the impact zone, wing-rail peaks of hollow wheels included);
    validity [-]: added times the share of passages outside the model's validity envelope (default 10: an
    invalid passage costs ten static loads of impact, so it never scores as good; module docstring).
    """

    manufacturability: float = 1.0
    pressure: float = 0.0
    pressure_reference: float = 1e9
    impact: str = "nose"
    validity: float = 10.0

    def __post_init__(self):
        object.__setattr__(self, "manufacturability", require_nonnegative("RewardWeights.manufacturability",
                                                                          self.manufacturability))  # fmt: skip
        object.__setattr__(self, "pressure", require_nonnegative("RewardWeights.pressure", self.pressure))
        object.__setattr__(self, "pressure_reference", require_positive("RewardWeights.pressure_reference",
                                                                        self.pressure_reference))  # fmt: skip
        if self.impact not in IMPACT_LOADS:
            raise ParameterError(f"RewardWeights.impact must be one of {list(IMPACT_LOADS)}, got {self.impact!r}")
        object.__setattr__(self, "validity", require_nonnegative("RewardWeights.validity", self.validity))


AGGREGATES = ("mean", "worst")
IMPACT_LOADS = ("nose", "peak")


# ------------------------------------------------------------------------------------------------------------
# Results
# ------------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PassageTrace:
    """Arrays of one passage for plotting (not part of the JSON form): x [m], contact_force, force_wing,
    force_nose [N], wheel_trajectory [m, up]."""

    x: np.ndarray
    contact_force: np.ndarray
    force_wing: np.ndarray
    force_nose: np.ndarray
    wheel_trajectory: np.ndarray

    @classmethod
    def from_result(cls, r: SimulationResult) -> "PassageTrace":
        arrays = {}
        for name in ("x", "contact_force", "force_wing", "force_nose", "wheel_trajectory"):
            a = np.array(getattr(r, name), dtype=float)
            a.setflags(write=False)
            arrays[name] = a
        return cls(**arrays)


@dataclass(frozen=True)
class PassageSummary(_JsonMixin):
    """One simulated passage.

    impact_load [N]: the nose impact (the largest force from the onset of two-point contact to 0.5 m after the
    transfer; the zone's peak when the wheel does not reach the nose — ``impact_on_nose`` False), static_load
    [N], impact_ratio [-] = impact_load / static_load, impact_position [m], transition_position [m] (first x
    where the nose carries half the load; None when that does not happen within the stretch),
    max_contact_pressure [Pa], flight_steps (time steps without contact), n_steps, max_approach [m] (the deepest
    rigid approach of the wheel in the passage; beyond the preset's contact-grid reach sim_core re-grids by
    itself), wall_time [s] (informative; excluded from equality); what else happened where
    (:class:`sim_core.result.SimulationResult`): wing_peak_load [N] / wing_peak_position [m] (before two-point
    contact), peak_load [N] (the zone's largest force, wing-rail peaks included), two_point_position [m], dip
    [m] (the wheel's largest fall before the nose impact), min_contact_force [N], first_flight_position [m]
    (None without loss of contact); valid: whether the passage stayed inside the model's validity envelope
    (:attr:`sim_core.SimulationResult.validity`; None: not checked, written before crossing_env 0.4) and
    validity_reasons (what left it, where).
    """

    operating_point: OperatingPoint
    impact_load: float
    static_load: float
    impact_ratio: float
    impact_position: float
    transition_position: float | None
    max_contact_pressure: float
    flight_steps: int
    n_steps: int
    max_approach: float
    wall_time: float = field(default=0.0, compare=False)
    impact_on_nose: bool = True
    wing_peak_load: float | None = None
    wing_peak_position: float | None = None
    peak_load: float | None = None
    two_point_position: float | None = None
    dip: float | None = None
    min_contact_force: float | None = None
    first_flight_position: float | None = None
    valid: bool | None = None
    validity_reasons: tuple = ()

    @property
    def peak_ratio(self) -> float:
        """The zone's peak force / static load (wing-rail peaks included)."""
        return (self.peak_load if self.peak_load is not None else self.impact_load) / self.static_load


@dataclass(frozen=True)
class EvaluationResult(_JsonMixin):
    """The score of one design over one or more operating points (module docstring for the objective).

    passages: one :class:`PassageSummary` per operating point, in order; impact_ratio, impact_load [N],
    max_contact_pressure [Pa]: aggregated over the passages (``aggregate``); impact_ratio_mean /
    impact_ratio_worst: both aggregates, always; violation: manufacturability violation of the height
    corrections (wing rail + nose top; 0 without any); feasible: manufacturable **and** valid (the design can be
    trusted and built); manufacturability_penalty, pressure_penalty, validity_penalty: the weighted terms;
    objective (minimise); valid: every passage inside the model's validity envelope (None: not checked, written
    before crossing_env 0.4); manufacturable: within both manufacturing limits (None: written before 0.4, see
    ``feasible``); validity_reasons: "passage i: reason" for each invalid passage; traces: arrays per passage
    when requested (``evaluate(..., traces=True)``), excluded from equality and JSON.
    """

    design: Design
    settings: PassageSettings
    weights: RewardWeights
    aggregate: str
    passages: tuple[PassageSummary, ...]
    impact_ratio: float
    impact_load: float
    max_contact_pressure: float
    impact_ratio_mean: float
    impact_ratio_worst: float
    violation: float
    feasible: bool
    max_slope: float
    max_curvature: float
    manufacturability_penalty: float
    pressure_penalty: float
    objective: float
    valid: bool | None = None
    manufacturable: bool | None = None
    validity_penalty: float = 0.0
    validity_reasons: tuple = ()
    wall_time: float = field(default=0.0, compare=False)
    traces: tuple = field(default=(), compare=False, repr=False, metadata={"json": False})

    @classmethod
    def from_dict(cls, d: dict):
        """An evaluation written by :meth:`to_dict`; one written by crossing_env <= 0.2 (its weights have no
        ``impact``: it scored the zone's peak on the crossing geometry sim_core 0.3 replaced) is refused with the
        reason."""
        w = d.get("weights") if isinstance(d, dict) else None
        if isinstance(w, dict) and "impact" not in w:
            from sim_core.geometry.crossing import GEOMETRY_0_2

            raise ParameterError(f"EvaluationResult.from_dict: written by crossing_env <= 0.2, it scored the impact "
                                 f"zone's peak force; {GEOMETRY_0_2}")  # fmt: skip
        return super().from_dict(d)

    @property
    def reward(self) -> float:
        """``-objective`` (a Python float)."""
        return -self.objective

    def reward_terms(self) -> dict:
        """Every term of the reward: ``reward = -(impact_ratio + manufacturability_penalty + pressure_penalty +
        validity_penalty)``."""
        return {"impact_ratio": self.impact_ratio, "manufacturability_penalty": self.manufacturability_penalty,
                "pressure_penalty": self.pressure_penalty, "validity_penalty": self.validity_penalty,
                "reward": self.reward}  # fmt: skip

    @property
    def scored_loads(self) -> tuple[float, ...]:
        """Each passage's load as the objective scores it (``weights.impact``): its nose impact, or with
        ``"peak"`` the impact zone's largest force [N]."""
        nose = self.weights.impact == "nose"
        return tuple(p.impact_load if nose or p.peak_load is None else p.peak_load for p in self.passages)

    @property
    def scored_ratios(self) -> tuple[float, ...]:
        """:attr:`scored_loads` / static load (what ``impact_ratio`` aggregates)."""
        return tuple(v / p.static_load for v, p in zip(self.scored_loads, self.passages))

    @property
    def worst_passage(self) -> int:
        """Index of the passage with the largest scored impact ratio."""
        return int(np.argmax(self.scored_ratios))



# ------------------------------------------------------------------------------------------------------------
# The per-process simulator
# ------------------------------------------------------------------------------------------------------------

_PROCESS_SIMULATOR: tuple[int, Simulator] | None = None


def process_simulator() -> Simulator:
    """This process's :class:`sim_core.Simulator` (created lazily; a forked child makes its own). Its caches are
    bounded (:class:`sim_core.simulator.CacheLimits`), so long optimisation and RL runs stay within memory."""
    global _PROCESS_SIMULATOR
    pid = os.getpid()
    if _PROCESS_SIMULATOR is None or _PROCESS_SIMULATOR[0] != pid:
        _PROCESS_SIMULATOR = (pid, Simulator())
    return _PROCESS_SIMULATOR[1]


def EnvSimulator(*args, max_surfaces: int = 6, max_geometries: int = 24, max_tracks: int = 40, **kw) -> Simulator:
    """Deprecated (crossing_env 0.1): a :class:`sim_core.Simulator` with those bounds — its caches are bounded
    now (:class:`sim_core.simulator.CacheLimits`); use it directly."""
    import warnings

    warnings.warn("crossing_env.EnvSimulator is deprecated: sim_core.Simulator's caches are bounded now; use "
                  "sim_core.Simulator(limits=sim_core.CacheLimits(...))", FutureWarning, stacklevel=2)
    lim = CacheLimits(tracks=max_tracks, surfaces=max_surfaces, geometries=max_geometries)
    return Simulator(*args, limits=lim, **kw)


# ------------------------------------------------------------------------------------------------------------
# evaluate
# ------------------------------------------------------------------------------------------------------------


def resolve_scenarios(scenarios) -> tuple[OperatingPoint, ...]:
    """``"reference"``, ``"robust"``, an :class:`OperatingPoint`, its dict, or a sequence of them → tuple."""
    if isinstance(scenarios, str):
        if scenarios == "reference":
            return (REFERENCE,)
        if scenarios == "robust":
            return ROBUST_SET
        raise ParameterError(f"scenarios must be 'reference', 'robust', an OperatingPoint or a sequence of them, "
                             f"got {scenarios!r}")  # fmt: skip
    if isinstance(scenarios, OperatingPoint):
        return (scenarios,)
    if isinstance(scenarios, dict):
        return (OperatingPoint.from_dict(scenarios),)
    try:
        items = list(scenarios)
    except TypeError:
        raise ParameterError(f"scenarios must be 'reference', 'robust', an OperatingPoint or a sequence of them, "
                             f"got {type(scenarios).__name__}") from None  # fmt: skip
    out = []
    for i, s in enumerate(items):
        if isinstance(s, dict):
            s = OperatingPoint.from_dict(s)
        if not isinstance(s, OperatingPoint):
            raise ParameterError(f"scenarios[{i}] must be an OperatingPoint, got {type(s).__name__}")
        out.append(s)
    if not out:
        raise ParameterError("scenarios must not be empty")
    return tuple(out)


def make_scenario(design: Design, point: OperatingPoint, settings: PassageSettings, fidelity=None) -> Scenario:
    """The :class:`sim_core.Scenario` of one passage."""
    return Scenario(speed=point.speed, pad_stiffness=design.pad_stiffness, wheel=point.wheel,
                    lateral_offset=point.lateral_offset, fidelity=fidelity or settings.fidelity,
                    wing_design=design.height_design(), nose_design=design.nose_height_design(),
                    x_start=settings.x_start, distance=settings.distance)  # fmt: skip


def _simulate(sim: Simulator, design: Design, point: OperatingPoint, settings: PassageSettings):
    """One passage. The simulator's caches (track models, geometries, contact tables of x-invariant regions)
    never change a result — sim_core uses a table only where it is exact by construction — and a hard impact
    that reaches beyond the contact grid is re-gridded inside sim_core, so one call suffices."""
    return sim.simulate(make_scenario(design, point, settings))


def _finite(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise FloatingPointError(f"evaluate: {name} is not finite ({v!r})")
    return v


def _opt(name: str, v: float) -> float | None:
    """A quantity that may not have occurred (NaN) as None; a finite value checked."""
    return None if math.isnan(v) else _finite(name, v)


def _summarise(r: SimulationResult, point: OperatingPoint) -> PassageSummary:
    tp = r.transition_position
    return PassageSummary(
        operating_point=point, impact_load=_finite("impact_load", r.impact_load),
        static_load=_finite("static_load", r.static_load),
        impact_ratio=_finite("impact_ratio", r.impact_load / r.static_load),
        impact_position=_finite("impact_position", r.impact_position),
        transition_position=None if math.isnan(tp) else _finite("transition_position", tp),
        max_contact_pressure=_finite("max_contact_pressure", r.max_contact_pressure),
        flight_steps=int(r.flight_steps), n_steps=int(r.x.size),
        max_approach=_finite("max_approach", np.max(r.approach)),
        wall_time=float(r.wall_time), impact_on_nose=r.impact_on_nose,
        wing_peak_load=_opt("wing_peak_load", r.wing_peak_load), wing_peak_position=_opt("wing_peak_position",
                                                                                          r.wing_peak_position),
        peak_load=_finite("peak_load", r.peak_load), two_point_position=_opt("two_point_position", r.two_point_position),
        dip=_opt("dip", r.dip), min_contact_force=_finite("min_contact_force", r.min_contact_force),
        first_flight_position=_opt("first_flight_position", r.first_flight_position),
        valid=r.validity.ok, validity_reasons=r.validity.reasons,
    )  # fmt: skip


def _aggregate(values: Sequence[float], how: str) -> float:
    return float(max(values)) if how == "worst" else float(math.fsum(values) / len(values))


#: The objectives :func:`evaluate` scores: the first passage (the module docstring's) or a design's life of N MGT
#: without maintenance (:mod:`crossing_env.lifecycle`).
OBJECTIVES = ("passage", "lifecycle")


def evaluate(design: Design, scenarios: Any = None, *, settings: PassageSettings | None = None,
             weights: RewardWeights | None = None, aggregate: str = "mean", simulator: Simulator | None = None,
             traces: bool = False, objective: str = "passage", lifecycle=None,
             mgt: float | None = None):  # fmt: skip
    """Simulate ``design`` for every operating point in ``scenarios`` and score it (module docstring).

    design: a :class:`Design`; scenarios: ``"reference"`` (default, also for None), ``"robust"``
    (:data:`ROBUST_SET`), an :class:`OperatingPoint` or a sequence of them; settings: :class:`PassageSettings`
    (default fidelity ``"default"`` on the paper's 20 m stretch); weights: :class:`RewardWeights`; aggregate:
    ``"mean"`` or ``"worst"`` over the scenarios; simulator: the :class:`~sim_core.Simulator` to use
    (default: this process's, :func:`process_simulator`; any Simulator gives the same result); traces: keep
    the per-passage arrays for plotting. Pure: the result depends on the arguments only. Raises
    ``ParameterError`` (a ValueError) for invalid arguments and ``FloatingPointError`` if the simulation
    produced non-finite values.

    objective: ``"passage"`` (default: the above, an :class:`EvaluationResult`) or ``"lifecycle"`` — the design
    judged by ``mgt`` MGT of damage without maintenance and priced by :class:`crossing_env.costs.CostModel`
    (:mod:`crossing_env.lifecycle`, a :class:`~crossing_env.lifecycle.LifecycleResult`), configured by
    ``lifecycle`` (a :class:`~crossing_env.lifecycle.LifecycleSettings`; default its defaults) with ``mgt``
    [MGT] replacing its horizon. The lifecycle's passages come from the damage loop's traffic and stretch, so
    ``scenarios``, ``settings``, ``weights``, ``aggregate`` and ``traces`` are refused with it (its fidelity is
    ``LifecycleSettings.fidelity``), as are ``lifecycle`` and ``mgt`` with the passage objective.
    """
    if objective not in OBJECTIVES:
        raise ParameterError(f"evaluate: objective must be one of {list(OBJECTIVES)}, got {objective!r}")
    if objective == "lifecycle":
        return _evaluate_lifecycle(design, scenarios, settings, weights, aggregate, simulator, traces, lifecycle,
                                   mgt)  # fmt: skip
    for name, value in (("lifecycle", lifecycle), ("mgt", mgt)):
        if value is not None:
            raise ParameterError(f"evaluate: {name} is for objective='lifecycle'; the passage objective scores the "
                                 f"first passage (got {name}={value!r})")  # fmt: skip
    scenarios = "reference" if scenarios is None else scenarios
    t0 = time.perf_counter()
    if not isinstance(design, Design):
        raise ParameterError(f"evaluate: design must be a crossing_env.Design, got {type(design).__name__}")
    settings = PassageSettings() if settings is None else settings
    weights = RewardWeights() if weights is None else weights
    if not isinstance(settings, PassageSettings):
        raise ParameterError(f"evaluate: settings must be a PassageSettings, got {type(settings).__name__}")
    if not isinstance(weights, RewardWeights):
        raise ParameterError(f"evaluate: weights must be a RewardWeights, got {type(weights).__name__}")
    if aggregate not in AGGREGATES:
        raise ParameterError(f"evaluate: aggregate must be one of {list(AGGREGATES)}, got {aggregate!r}")
    points = resolve_scenarios(scenarios)
    for offsets, (z0, z1), what in ((design.wing_offsets, design.wing_zone, "wing"),
                                    (design.nose_offsets, design.nose_zone, "nose")):  # fmt: skip
        if offsets and not (settings.x_start <= z0 and z1 <= settings.x_end):
            raise ParameterError(f"evaluate: the {what} zone {z0:g}–{z1:g} m must lie inside the simulated stretch "
                                 f"{settings.x_start:g}–{settings.x_end:g} m")  # fmt: skip
    if simulator is None:
        sim = process_simulator()
    elif isinstance(simulator, Simulator):
        sim = simulator
    else:
        raise ParameterError(f"evaluate: simulator must be a sim_core Simulator, got {type(simulator).__name__}")

    summaries, kept = [], []
    for point in points:
        r = _simulate(sim, design, point, settings)
        summaries.append(_summarise(r, point))
        if traces:
            kept.append(PassageTrace.from_result(r))
    nose = weights.impact == "nose"
    ratios = [s.impact_ratio if nose else s.peak_ratio for s in summaries]  # as EvaluationResult.scored_ratios
    loads = [s.impact_load if nose else s.peak_load for s in summaries]
    m = design.manufacturability()
    violation = float(m.violation) if m is not None else 0.0
    impact_ratio = _aggregate(ratios, aggregate)
    pmax = _aggregate([s.max_contact_pressure for s in summaries], aggregate)
    manuf_pen = weights.manufacturability * violation
    press_pen = weights.pressure * pmax / weights.pressure_reference
    invalid = [i for i, s in enumerate(summaries) if not s.valid]
    valid_pen = weights.validity * len(invalid) / len(summaries)
    objective = _finite("objective", impact_ratio + manuf_pen + press_pen + valid_pen)
    manufacturable = bool(m.feasible) if m is not None else True
    return EvaluationResult(
        design=design, settings=settings, weights=weights, aggregate=aggregate, passages=tuple(summaries),
        impact_ratio=impact_ratio, impact_load=_aggregate(loads, aggregate),
        max_contact_pressure=pmax, impact_ratio_mean=_aggregate(ratios, "mean"),
        impact_ratio_worst=_aggregate(ratios, "worst"), violation=violation,
        feasible=manufacturable and not invalid, max_slope=float(m.max_slope) if m is not None else 0.0,
        max_curvature=float(m.max_curvature) if m is not None else 0.0, manufacturability_penalty=float(manuf_pen),
        pressure_penalty=float(press_pen), objective=objective, valid=not invalid, manufacturable=manufacturable,
        validity_penalty=float(valid_pen),
        validity_reasons=tuple(f"passage {i} ({summaries[i].operating_point.label()}): {why}" for i in invalid
                               for why in summaries[i].validity_reasons),
        wall_time=time.perf_counter() - t0,
        traces=tuple(kept),
    )  # fmt: skip


def _evaluate_lifecycle(design, scenarios, settings, weights, aggregate, simulator, traces, lifecycle, mgt):
    """``evaluate(..., objective="lifecycle")``: the arguments of the passage objective refused by name."""
    import dataclasses as dc

    from .lifecycle import LifecycleSettings, evaluate_lifecycle

    why = "the lifecycle objective's passages come from the damage loop's traffic and stretch"
    for name, value, default in (("scenarios", scenarios, None), ("settings", settings, None),
                                 ("weights", weights, None), ("aggregate", aggregate, "mean"),
                                 ("traces", traces, False)):  # fmt: skip
        if value != default:
            raise ParameterError(f"evaluate: {name} is for objective='passage' ({why}; its fidelity, samples and "
                                 f"costs are LifecycleSettings fields), got {name}={value!r}")  # fmt: skip
    lifecycle = LifecycleSettings() if lifecycle is None else lifecycle
    if not isinstance(lifecycle, LifecycleSettings):
        raise ParameterError(f"evaluate: lifecycle must be a crossing_env.LifecycleSettings, got "
                             f"{type(lifecycle).__name__}")  # fmt: skip
    if mgt is not None:
        if isinstance(mgt, bool) or not isinstance(mgt, (int, float, np.integer, np.floating)):
            raise ParameterError(f"evaluate: mgt must be a number of MGT in (0, 2000], got {mgt!r}")
        lifecycle = dc.replace(lifecycle, mgt=float(mgt))
    return evaluate_lifecycle(design, lifecycle, simulator=simulator)


def evaluate_many(designs: Iterable[Design], scenarios: Any = None, *, executor=None,
                  **kw) -> list[EvaluationResult]:  # fmt: skip
    """``evaluate`` for several designs, through ``executor.map`` when given (results in input order)."""
    import functools

    if kw.get("objective", "passage") == "passage":
        scenarios = resolve_scenarios("reference" if scenarios is None else scenarios)
    fn = functools.partial(evaluate, scenarios=scenarios, **kw)
    designs = list(designs)
    return list(executor.map(fn, designs)) if executor is not None else [fn(d) for d in designs]

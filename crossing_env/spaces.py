"""Design space (actions ↔ physical designs), scenario distribution and observation layout.

Nothing here imports gymnasium at module level (``DesignSpace.action_space`` and
``ObservationLayout.space`` import it when called), so optimisers can use :class:`DesignSpace` alone.

Action → design (``DesignSpace.to_design``), every component in [-1, 1]:

* wing-rail control point k: offset ``c_k = a_k · max_offset`` [m] (default ±3 mm), K = ``n_control``
  points (default 6) over ``wing_zone`` (default 46.4–47.8 m), the uniform cubic B-spline of
  :class:`sim_core.geometry.HeightDesign` (smooth, zero outside the zone);
* pad stiffness (last component): log scale, ``k = k_min · (k_max/k_min)^((a + 1)/2)`` over ``pad_range``
  (default 60–480 kN/mm: a = −1 → 60, −1/3 → 120, +1/3 → 240, +1 → 480 kN/mm). With ``pad_levels = L``
  (default 25) the unit value is first snapped to the nearest of L equally spaced levels (a ratio of
  2^(1/8) ≈ 9 % between levels with the defaults, the paper's 60/120/240/480 among them), so that track
  models are re-used (a new stiffness costs a modal re-analysis, a seen one is cached); ``None`` keeps it
  continuous. Stiffnesses are rounded to 1 kN/m so that equal designs give identical cache keys.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim_core._validate import ParameterError, require_finite, require_in_range, require_int
from sim_core.geometry import default_wing_zone
from sim_core.interaction import REFERENCE_PAD_STIFFNESS, WHEEL_NAMES

from .evaluate import (
    DEFAULT_MAX_OFFSET,
    KMH,
    LATERAL_OFFSET_RANGE,
    PAD_STIFFNESS_RANGE,
    SPEED_RANGE,
    X_TCP,
    Design,
    EvaluationResult,
    OperatingPoint,
    _JsonMixin,
)

MODES = ("wing_rail", "pad_stiffness", "both")
PAD_ROUNDING = 1e3  # N/m


def _unit_array(name: str, values, dim: int) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if a.shape != (dim,):
        raise ParameterError(f"{name} must have shape ({dim},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} contains NaN or inf: {a.tolist()}")
    return a


@dataclass(frozen=True)
class DesignSpace(_JsonMixin):
    """The design levers of a mode and their scaling from the unit box [-1, 1]^dim (module docstring).

    mode: ``"wing_rail"`` (K wing-rail control points), ``"pad_stiffness"`` (1 value) or ``"both"`` (K + 1,
    pad last); n_control: K (1–24); max_offset [m]: bound of the offsets (≤ 20 mm); wing_zone [m];
    pad_range [N/m] within 60–480 kN/mm; pad_levels: number of pad stiffness levels (≥ 2) or None.
    """

    mode: str = "wing_rail"
    n_control: int = 6
    max_offset: float = DEFAULT_MAX_OFFSET
    wing_zone: tuple = default_wing_zone(X_TCP)
    pad_range: tuple = PAD_STIFFNESS_RANGE
    pad_levels: int | None = 25

    def __post_init__(self):
        if self.mode not in MODES:
            raise ParameterError(f"design must be one of {list(MODES)}, got {self.mode!r}")
        n = require_int("n_control", self.n_control, minimum=1)
        if n > 24:
            raise ParameterError(f"n_control must be <= 24, got {n}")
        object.__setattr__(self, "n_control", n)
        object.__setattr__(self, "max_offset", require_in_range("max_offset", self.max_offset, 1e-4, 0.02, unit="m"))
        try:
            zone = tuple(float(require_finite("wing_zone", v)) for v in self.wing_zone)
        except TypeError:
            raise ParameterError(f"wing_zone must be (start, end) in m, got {self.wing_zone!r}") from None
        if len(zone) != 2 or not zone[1] - zone[0] >= 0.05:
            raise ParameterError(f"wing_zone must be (start, end) with end >= start + 0.05 m, got {self.wing_zone!r}")
        if not (X_TCP - 2.0 <= zone[0] and zone[1] <= X_TCP + 2.0):
            raise ParameterError(f"wing_zone must lie on the tabulated crossing {X_TCP - 2:g}–{X_TCP + 2:g} m, "
                                 f"got {zone}")  # fmt: skip
        object.__setattr__(self, "wing_zone", zone)
        try:
            lo, hi = (float(v) for v in self.pad_range)
        except (TypeError, ValueError):
            raise ParameterError(f"pad_range must be (min, max) in N/m, got {self.pad_range!r}") from None
        require_in_range("pad_range[0]", lo, *PAD_STIFFNESS_RANGE, unit="N/m")
        require_in_range("pad_range[1]", hi, *PAD_STIFFNESS_RANGE, unit="N/m")
        if not hi > lo:
            raise ParameterError(f"pad_range must have max > min, got {self.pad_range!r}")
        object.__setattr__(self, "pad_range", (lo, hi))
        if self.pad_levels is not None:
            object.__setattr__(self, "pad_levels", require_int("pad_levels", self.pad_levels, minimum=2))

    # -- layout --
    @property
    def has_wing(self) -> bool:
        return self.mode in ("wing_rail", "both")

    @property
    def has_pad(self) -> bool:
        return self.mode in ("pad_stiffness", "both")

    @property
    def dim(self) -> int:
        return (self.n_control if self.has_wing else 0) + (1 if self.has_pad else 0)

    @property
    def control_x(self) -> np.ndarray:
        """Track positions [m] where the control points act."""
        h = (self.wing_zone[1] - self.wing_zone[0]) / (self.n_control + 3)
        return self.wing_zone[0] + (np.arange(self.n_control) + 2) * h

    def names(self) -> tuple[str, ...]:
        out = [f"wing_offset[{k}] at {x:.3f} m" for k, x in enumerate(self.control_x)] if self.has_wing else []
        return tuple(out + (["pad_stiffness (log)"] if self.has_pad else []))

    def action_space(self):
        import gymnasium as gym

        return gym.spaces.Box(-1.0, 1.0, shape=(self.dim,), dtype=np.float32)

    # -- pad scale --
    def pad_unit(self, stiffness: float) -> float:
        lo, hi = self.pad_range
        return float(2.0 * math.log(stiffness / lo) / math.log(hi / lo) - 1.0)

    def pad_stiffness(self, unit: float) -> float:
        """Stiffness [N/m] of a unit value (snapped to a level when ``pad_levels`` is set; rounded to 1 kN/m)."""
        u = float(np.clip(unit, -1.0, 1.0))
        if self.pad_levels is not None:
            u = -1.0 + 2.0 * round((u + 1.0) / 2.0 * (self.pad_levels - 1)) / (self.pad_levels - 1)
        lo, hi = self.pad_range
        k = lo * (hi / lo) ** ((u + 1.0) / 2.0)
        return float(min(max(round(k / PAD_ROUNDING) * PAD_ROUNDING, lo), hi))

    def pad_level_stiffnesses(self) -> tuple[float, ...]:
        """The stiffness [N/m] of every pad level, ascending — exactly the values :meth:`pad_stiffness` returns
        (what :func:`crossing_env.precompute.precompute_pad_levels` analyses ahead of a run)."""
        if self.pad_levels is None:
            raise ParameterError("pad_levels is None (a continuous pad scale): there is no finite set of levels")
        units = -1.0 + 2.0 * np.arange(self.pad_levels) / (self.pad_levels - 1)
        return tuple(sorted({self.pad_stiffness(float(u)) for u in units}))

    # -- unit ↔ design --
    def to_design(self, unit) -> Design:
        """The physical design of a unit vector (components clipped to [-1, 1]; NaN/inf raise)."""
        u = np.clip(_unit_array("unit design", unit, self.dim), -1.0, 1.0)
        offsets = tuple(float(v) * self.max_offset for v in u[: self.n_control]) if self.has_wing else ()
        pad = self.pad_stiffness(u[-1]) if self.has_pad else REFERENCE_PAD_STIFFNESS
        return Design(wing_offsets=offsets, wing_zone=self.wing_zone, max_offset=self.max_offset, pad_stiffness=pad)

    def to_unit(self, design: Design) -> np.ndarray:
        """The unit vector of a design of this space (float64, in [-1, 1]); a design the space cannot
        represent (other zone or number of control points, offsets beyond ``max_offset``, a lever the mode
        does not have, a stiffness outside ``pad_range``) raises ParameterError."""
        parts = []
        offs = design.wing_offsets
        if self.has_wing:
            offs = offs or (0.0,) * self.n_control
            if len(offs) != self.n_control:
                raise ParameterError(f"design has {len(offs)} wing control points, this space {self.n_control}")
            if design.wing_offsets and not np.allclose(design.wing_zone, self.wing_zone, rtol=0, atol=1e-9):
                raise ParameterError(f"design wing_zone {design.wing_zone} differs from this space's {self.wing_zone}")
            if max(abs(v) for v in offs) > self.max_offset * (1 + 1e-12):
                raise ParameterError(f"design wing offsets exceed this space's max_offset {self.max_offset:g} m")
            parts.extend(v / self.max_offset for v in offs)
        elif any(offs):
            raise ParameterError(f"design mode {self.mode!r} has no wing-rail lever, but the design has wing offsets")
        lo, hi = self.pad_range
        if self.has_pad:
            if not lo * (1 - 1e-12) <= design.pad_stiffness <= hi * (1 + 1e-12):
                raise ParameterError(f"design pad_stiffness {design.pad_stiffness:g} N/m lies outside pad_range "
                                     f"{self.pad_range}")  # fmt: skip
            parts.append(self.pad_unit(design.pad_stiffness))
        elif design.pad_stiffness != REFERENCE_PAD_STIFFNESS:
            raise ParameterError(f"design mode {self.mode!r} has no pad lever, but the design's pad_stiffness is not "
                                 f"the nominal {REFERENCE_PAD_STIFFNESS:g} N/m")  # fmt: skip
        return np.clip(np.asarray(parts, dtype=float), -1.0, 1.0)

    def nominal_design(self) -> Design:
        """No wing-rail correction, the paper's 120 kN/mm pads (snapped to this space's levels)."""
        u = np.zeros(self.dim)
        if self.has_pad:
            u[-1] = self.pad_unit(min(max(REFERENCE_PAD_STIFFNESS, self.pad_range[0]), self.pad_range[1]))
        return self.to_design(u)

    @classmethod
    def from_dict(cls, d: dict) -> "DesignSpace":
        d = dict(d)
        for key in ("wing_zone", "pad_range"):
            if key in d:
                d[key] = tuple(d[key])
        return super().from_dict(d)


@dataclass(frozen=True)
class ScenarioDistribution(_JsonMixin):
    """Random operating conditions, drawn at reset from the env's ``np_random`` in this order:

    speed [m/s] uniform over ``speed_range`` (default 80–120 km/h); wheel drawn from ``wheels`` with
    ``wheel_weights`` (default S1002 0.5, hollow-worn 2 mm 0.3, hollow-worn 4 mm 0.2; normalised);
    lateral offset [m] normal(``lateral_offset_mean``, ``lateral_offset_std``) (default 0, 1.5 mm) clipped to
    ``lateral_offset_range`` (default −3.5…+5 mm, the model's valid range).
    """

    speed_range: tuple = (80.0 * KMH, 120.0 * KMH)
    wheels: tuple = WHEEL_NAMES
    wheel_weights: tuple = (0.5, 0.3, 0.2)
    lateral_offset_mean: float = 0.0
    lateral_offset_std: float = 1.5e-3
    lateral_offset_range: tuple = LATERAL_OFFSET_RANGE

    def __post_init__(self):
        lo, hi = (require_in_range(f"ScenarioDistribution.speed_range[{i}]", v, *SPEED_RANGE, unit="m/s")
                  for i, v in enumerate(self.speed_range))  # fmt: skip
        if hi < lo:
            raise ParameterError(f"ScenarioDistribution.speed_range must be (min, max), got {self.speed_range}")
        object.__setattr__(self, "speed_range", (lo, hi))
        wheels = tuple(self.wheels)
        for w in wheels:
            if w not in WHEEL_NAMES:
                raise ParameterError(f"ScenarioDistribution.wheels: {w!r} is not one of {list(WHEEL_NAMES)}")
        if not wheels or len(set(wheels)) != len(wheels):
            raise ParameterError(f"ScenarioDistribution.wheels must be distinct and non-empty, got {wheels}")
        weights = tuple(float(require_finite("ScenarioDistribution.wheel_weights", v)) for v in self.wheel_weights)
        if len(weights) != len(wheels) or min(weights) < 0 or sum(weights) <= 0:
            raise ParameterError(f"ScenarioDistribution.wheel_weights must be {len(wheels)} non-negative weights "
                                 f"with a positive sum, got {self.wheel_weights}")  # fmt: skip
        object.__setattr__(self, "wheels", wheels)
        object.__setattr__(self, "wheel_weights", weights)
        dlo, dhi = (require_in_range(f"ScenarioDistribution.lateral_offset_range[{i}]", v, *LATERAL_OFFSET_RANGE,
                                     unit="m") for i, v in enumerate(self.lateral_offset_range))  # fmt: skip
        if dhi < dlo:
            raise ParameterError(f"ScenarioDistribution.lateral_offset_range must be (min, max), "
                                 f"got {self.lateral_offset_range}")  # fmt: skip
        object.__setattr__(self, "lateral_offset_range", (dlo, dhi))
        require_finite("ScenarioDistribution.lateral_offset_mean", self.lateral_offset_mean)
        require_in_range("ScenarioDistribution.lateral_offset_std", self.lateral_offset_std, 0.0, 0.01, unit="m")

    def sample(self, rng: np.random.Generator) -> OperatingPoint:
        lo, hi = self.speed_range
        speed = float(rng.uniform(lo, hi))
        p = np.asarray(self.wheel_weights) / sum(self.wheel_weights)
        wheel = self.wheels[int(rng.choice(len(self.wheels), p=p))]
        dy = self.lateral_offset_mean + self.lateral_offset_std * float(rng.standard_normal())
        dy = float(min(max(dy, self.lateral_offset_range[0]), self.lateral_offset_range[1]))
        return OperatingPoint(speed=speed, wheel=wheel, lateral_offset=dy)

    @classmethod
    def from_dict(cls, d: dict) -> "ScenarioDistribution":
        d = dict(d)
        for key in ("speed_range", "wheels", "wheel_weights", "lateral_offset_range"):
            if key in d:
                d[key] = tuple(d[key])
        return super().from_dict(d)


# ------------------------------------------------------------------------------------------------------------
# Observation
# ------------------------------------------------------------------------------------------------------------

V_REF = 100.0 * KMH  # speed normalisation
DY_REF = 5e-3  # lateral offset normalisation [m]
P_REF = 10e9  # pressure normalisation [Pa]


@dataclass(frozen=True)
class ObservationLayout:
    """The float32 observation vector, block by block (bounds in brackets; values are clipped to them):

    1. design (``dim``): the current design in unit coordinates [-1, 1];
    2. scenario (6): mean speed / 100 km/h [0, 3.6]; share of S1002, hollow 2 mm, hollow 4 mm wheels [0, 1];
       mean lateral offset / 5 mm [-1, 1]; scenario-set flag (1 when scored over several points) [0, 1];
    3. last passage (8): has-passage flag [0, 1]; impact load / static load, aggregated as the reward
       [0, 10]; impact position − TCP [m, −12, 12] (mean); share of passages with a wing→nose transition
       [0, 1]; transition position − TCP [m, −12, 12] (mean over those; 0 if none); max contact pressure /
       10 GPa, aggregated [0, 5]; share of flight steps [0, 1]; manufacturability violation [0, 10];
    4. progress (1): steps taken / horizon [0, 1].

    Before the first passage of an episode block 3 is all zeros (has-passage = 0).
    """

    design_dim: int

    BLOCKS = (("speed/100kmh", 0.0, 3.6), ("wheel=S1002", 0.0, 1.0), ("wheel=hollow_2mm", 0.0, 1.0),
              ("wheel=hollow_4mm", 0.0, 1.0), ("lateral_offset/5mm", -1.0, 1.0), ("scenario_set", 0.0, 1.0),
              ("has_passage", 0.0, 1.0), ("impact_ratio", 0.0, 10.0), ("impact_position-TCP_m", -12.0, 12.0),
              ("transition_share", 0.0, 1.0), ("transition_position-TCP_m", -12.0, 12.0),
              ("max_pressure/10GPa", 0.0, 5.0), ("flight_share", 0.0, 1.0), ("violation", 0.0, 10.0),
              ("progress", 0.0, 1.0))  # fmt: skip

    @property
    def dim(self) -> int:
        return self.design_dim + len(self.BLOCKS)

    def names(self) -> tuple[str, ...]:
        return tuple(f"design[{i}]" for i in range(self.design_dim)) + tuple(b[0] for b in self.BLOCKS)

    @property
    def low(self) -> np.ndarray:
        return np.array([-1.0] * self.design_dim + [b[1] for b in self.BLOCKS], dtype=np.float32)

    @property
    def high(self) -> np.ndarray:
        return np.array([1.0] * self.design_dim + [b[2] for b in self.BLOCKS], dtype=np.float32)

    def space(self):
        import gymnasium as gym

        return gym.spaces.Box(self.low, self.high, dtype=np.float32)

    @staticmethod
    def scenario_features(points: tuple[OperatingPoint, ...]) -> list[float]:
        n = len(points)
        return [math.fsum(p.speed for p in points) / n / V_REF] + [
            sum(p.wheel == w for p in points) / n for w in WHEEL_NAMES
        ] + [math.fsum(p.lateral_offset for p in points) / n / DY_REF, 1.0 if n > 1 else 0.0]

    @staticmethod
    def passage_features(result: EvaluationResult | None) -> list[float]:
        if result is None:
            return [0.0] * 8
        ps = result.passages
        n = len(ps)
        trans = [p.transition_position - X_TCP for p in ps if p.transition_position is not None]
        return [1.0, result.impact_ratio, math.fsum(p.impact_position - X_TCP for p in ps) / n, len(trans) / n,
                math.fsum(trans) / len(trans) if trans else 0.0, result.max_contact_pressure / P_REF,
                math.fsum(p.flight_steps / p.n_steps for p in ps) / n, result.violation]  # fmt: skip

    def encode(self, design_unit: np.ndarray, points: tuple[OperatingPoint, ...], result: EvaluationResult | None,
               progress: float) -> np.ndarray:  # fmt: skip
        raw = np.concatenate([np.asarray(design_unit, dtype=float), self.scenario_features(points),
                              self.passage_features(result), [progress]])  # fmt: skip
        if not np.all(np.isfinite(raw)):
            raise FloatingPointError(f"observation contains non-finite values: {raw.tolist()}")
        return np.clip(raw, self.low.astype(float), self.high.astype(float)).astype(np.float32)

"""The lifecycle design objective: a crossing design judged by what ``mgt`` MGT of traffic do to it and cost.

``evaluate(design, objective="lifecycle", mgt=30)`` (:func:`crossing_env.evaluate`) — or
:func:`evaluate_lifecycle` — runs the damage loop of :mod:`sim_core.damage` (wear, plastic deformation and
settlement under the loop's mixed traffic, :func:`sim_core.damage.traffic.default_traffic`) on the crossing as
built with the design's wing rail, nose top and pads, **without maintenance**, for :attr:`LifecycleSettings.mgt`
MGT, and prices the result with :class:`crossing_env.costs.CostModel` (its figures are documented assumptions,
not a calibration). The objective, to minimise, is a cost rate in k€ per MGT::

    objective = traffic_cost + restoration_cost + manufacturability_penalty + validity_penalty     [k€/MGT]

    traffic_cost     = Σ_updates CostModel.traffic_cost(step_mgt, impact ratio, nose loss, wing loss,
                                                        differential settlement) / mgt
    restoration_cost = (weld × max(nose loss, wing loss) / height_loss_limit
                        + tamp × differential settlement / settlement_limit) / mgt     (at the end)
                       — or CostModel.failure_cost() / mgt if the end state meets a failure criterion

* **traffic cost**: every update of the loop is charged at the condition it starts from (its row of
  ``evolution.csv``: the impact ratio of its valid sampled passages — each one's nose impact over its own
  class's static wheel load, traffic-weighted, :meth:`sim_core.damage.loop.UpdateEvaluation.impact_ratio`, the
  definition the maintenance env scores too — the largest height losses of nose and wing rail, the
  differential settlement of the crossing panel) for the ΔMGT it spans — the loop's own explicit Euler step, whose rates are those of its start too;
* **restoration cost**: what the damage at the end calls for, pro rata — a weld restoration
  (``CostModel.action_cost("weld")``, possession included) in proportion to the worst height loss over its
  limit, and a tamping in proportion to the differential settlement over its limit: a design that uses up a
  fraction f of the height-loss allowance in ``mgt`` MGT uses up f of a restoration cycle. A crossing past a
  failure limit at the end (``CostModel.failed``) cannot be restored: it is charged the unplanned renewal
  (``CostModel.failure_cost()``) instead, the reasons in ``LifecycleResult.failures``;
* **manufacturability penalty**: ``LifecycleSettings.manufacturability`` [k€/MGT] × the design's
  manufacturability violation (as the passage objective's, :mod:`crossing_env.evaluate`);
* **validity penalty**: a sampled passage that leaves the vertical model's validity envelope stands for nothing
  in the loop (its class's valid samples carry its axles); the objective adds ``LifecycleSettings.validity``
  [k€/MGT] × the share of such passages over all updates, ``valid`` is False and every one is named in
  ``validity_reasons``. An update without any valid passage has no impact load: its traffic is charged at the
  cost model's failure limit ``impact_ratio_limit``.

Both rates are per MGT of the horizon, so objectives at different ``mgt`` are comparable in units — but not in
value: the condition term grows with the damage (quadratically) and the restoration with the loss, so a longer
horizon weighs damage rates more.

What it costs (``fast``, the defaults: 30 MGT, 4 sampled passages per update, 0.5 mm of change per update, no
reference passage): 12–14 updates of 4 passages with the damage recorder, ≈ 30 s on one core (1–2 min on a
shared 2-core machine); the passage objective at ``fast`` over the 9 robust scenarios takes ≈ 3 s. Pure and deterministic: the samples are drawn
per ``seed`` and update (:func:`sim_core.damage.traffic.sample_passages`), the same for every design (common
random numbers), and the result depends on the arguments only (tested).

Version history
---------------
* unreleased (issue 18): first version.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from sim_core.damage.loop import DAMAGE_STRETCH, DamageConfig
from sim_core.damage.traffic import default_traffic
from sim_core.layout import LAYOUT
from sim_core.validate import ParameterError, require_finite, require_in_range, require_int, require_nonnegative

from .costs import CostModel
from .evaluate import Design, _JsonMixin

__all__ = ["LIFECYCLE_FIDELITIES", "LifecycleResult", "LifecycleRow", "LifecycleSettings", "MGT_RANGE",
           "evaluate_lifecycle"]  # fmt: skip

#: The horizon accepted [MGT]: above 0, at most the damage loop's 2000 MGT.
MGT_RANGE = (0.0, 2000.0)
#: The fidelity presets the damage loop runs (:class:`sim_core.damage.DamageConfig`).
LIFECYCLE_FIDELITIES = ("fast", "default", "paper")


@dataclass(frozen=True)
class LifecycleSettings(_JsonMixin):
    """How a design's life is simulated and priced (module docstring).

    mgt [MGT]: the horizon, in (0, 2000] (default 30); samples: sampled passages per update of the damage loop
    (≥ the traffic's 2 classes; default 4); max_change_m [m]: the largest height change per update (the loop's
    step control; default 0.5 mm — the 65-MGT reference run uses 0.1 mm); seed: of the sampled passages;
    fidelity: ``"fast"`` (default), ``"default"`` or ``"paper"``; reference_passage: also simulate the loop's
    reference passage every update (default False: it changes no damage, only adds a column); costs: the
    :class:`~crossing_env.costs.CostModel`; manufacturability [k€/MGT]: times the manufacturability violation
    (default 0.5, about the nominal design's lifecycle cost at the defaults: a design twice as steep as the
    slope limit costs that much again); validity [k€/MGT]: times the share of sampled passages outside the
    validity envelope (default 10, twenty times the nominal cost: an invalid design never scores as good).
    The traffic is the damage loop's default mix (:func:`sim_core.damage.traffic.default_traffic`).
    """

    mgt: float = 30.0
    samples: int = 4
    max_change_m: float = 0.5e-3
    seed: int = 0
    fidelity: str = "fast"
    reference_passage: bool = False
    costs: CostModel = field(default_factory=CostModel)
    manufacturability: float = 0.5
    validity: float = 10.0

    def __post_init__(self):
        mgt = require_finite("LifecycleSettings.mgt", self.mgt)
        if not MGT_RANGE[0] < mgt <= MGT_RANGE[1]:
            raise ParameterError(f"LifecycleSettings.mgt must lie in (0, 2000] MGT, got {mgt:g} MGT")
        object.__setattr__(self, "mgt", float(mgt))
        object.__setattr__(self, "samples", require_int("LifecycleSettings.samples", self.samples, minimum=1))
        n_classes = len(default_traffic().classes)
        if self.samples < n_classes:
            raise ParameterError(f"LifecycleSettings.samples must be >= {n_classes} (one per traffic class), got "
                                 f"{self.samples}")  # fmt: skip
        if self.samples > 10_000:
            raise ParameterError(f"LifecycleSettings.samples must be at most 10000, got {self.samples}")
        object.__setattr__(self, "max_change_m", require_in_range("LifecycleSettings.max_change_m", self.max_change_m,
                                                                  1e-7, 5e-3, unit="m"))  # fmt: skip
        object.__setattr__(self, "seed", require_int("LifecycleSettings.seed", self.seed, minimum=0))
        if self.fidelity not in LIFECYCLE_FIDELITIES:
            raise ParameterError(f"LifecycleSettings.fidelity must be one of {list(LIFECYCLE_FIDELITIES)}, got "
                                 f"{self.fidelity!r}")  # fmt: skip
        if not isinstance(self.reference_passage, bool):
            raise ParameterError(f"LifecycleSettings.reference_passage must be True or False, got "
                                 f"{self.reference_passage!r}")  # fmt: skip
        if not isinstance(self.costs, CostModel):
            raise ParameterError(f"LifecycleSettings.costs must be a crossing_env.costs.CostModel, got "
                                 f"{type(self.costs).__name__}")  # fmt: skip
        for name in ("manufacturability", "validity"):
            object.__setattr__(self, name, require_nonnegative(f"LifecycleSettings.{name}", getattr(self, name)))

    def damage_config(self, design: Design) -> DamageConfig:
        """The :class:`~sim_core.damage.DamageConfig` of ``design``'s life (its wing rail, nose top and pads)."""
        return DamageConfig(mgt=self.mgt, fidelity=self.fidelity, samples=self.samples, seed=self.seed,
                            max_change_m=self.max_change_m, pad_stiffness=design.pad_stiffness,
                            wing_design=design.height_design(), nose_design=design.nose_height_design(),
                            reference_passage=self.reference_passage)  # fmt: skip


@dataclass(frozen=True)
class LifecycleRow(_JsonMixin):
    """One update of the design's life: at ``mgt`` [MGT] for ``step_mgt`` [MGT]; impact_ratio: the traffic-mean
    nose impact over static wheel load of its valid passages (``evolution.csv``'s ``impact_ratio``; None: no
    valid passage); height losses and
    differential settlement [m] at its start; passages, invalid_passages; traffic_cost [EUR] of its step."""

    mgt: float
    step_mgt: float
    impact_ratio: float | None
    nose_height_loss_m: float
    wing_height_loss_m: float
    settlement_differential_m: float
    passages: int
    invalid_passages: int
    traffic_cost: float


@dataclass(frozen=True)
class LifecycleResult(_JsonMixin):
    """The lifecycle score of one design (module docstring for the objective).

    design, lifecycle (:class:`LifecycleSettings`); objective [k€/MGT] (minimise) = traffic_cost +
    restoration_cost + manufacturability_penalty + validity_penalty (each [k€/MGT]); violation, manufacturable,
    valid (every sampled passage inside the validity envelope), feasible (manufacturable and valid);
    impact_ratio_first (the crossing as built),
    impact_ratio_mean (ΔMGT-weighted over the updates), impact_ratio_final (the state at ``mgt``),
    impact_ratio_max (the largest update's) — None where no valid passage measured it; nose_height_loss_m,
    wing_height_loss_m, settlement_differential_m [m]: at the end; failures: the failure criteria the end state
    meets (``CostModel.failed``); updates, passages, invalid_passages; validity_reasons; rows
    (:class:`LifecycleRow`); wall_time [s] (excluded from equality).
    """

    design: Design
    lifecycle: LifecycleSettings
    objective: float
    traffic_cost: float
    restoration_cost: float
    manufacturability_penalty: float
    validity_penalty: float
    violation: float
    manufacturable: bool
    valid: bool
    feasible: bool
    impact_ratio_first: float | None
    impact_ratio_mean: float | None
    impact_ratio_final: float | None
    impact_ratio_max: float | None
    nose_height_loss_m: float
    wing_height_loss_m: float
    settlement_differential_m: float
    failures: tuple = ()
    updates: int = 0
    passages: int = 0
    invalid_passages: int = 0
    validity_reasons: tuple = ()
    rows: tuple[LifecycleRow, ...] = ()
    wall_time: float = field(default=0.0, compare=False)

    @property
    def reward(self) -> float:
        """``-objective`` (a Python float)."""
        return -self.objective

    @property
    def mgt(self) -> float:
        return self.lifecycle.mgt

    def reward_terms(self) -> dict:
        """Every term: ``reward = -(traffic_cost + restoration_cost + manufacturability_penalty +
        validity_penalty)`` [k€/MGT]."""
        return {"traffic_cost": self.traffic_cost, "restoration_cost": self.restoration_cost,
                "manufacturability_penalty": self.manufacturability_penalty,
                "validity_penalty": self.validity_penalty, "reward": self.reward}  # fmt: skip


def _check_zone(design: Design) -> None:
    x0 = LAYOUT.at(DAMAGE_STRETCH[0])
    x1 = x0 + DAMAGE_STRETCH[1]
    for offsets, (z0, z1), what in ((design.wing_offsets, design.wing_zone, "wing"),
                                    (design.nose_offsets, design.nose_zone, "nose")):  # fmt: skip
        if offsets and not (x0 <= z0 and z1 <= x1):
            raise ParameterError(f"evaluate_lifecycle: the {what} zone {z0:g}–{z1:g} m must lie inside the damage "
                                 f"loop's stretch {x0:g}–{x1:g} m")  # fmt: skip


def _finite(name: str, v: float) -> float:
    v = float(v)
    if not math.isfinite(v):
        raise FloatingPointError(f"evaluate_lifecycle: {name} is not finite ({v!r})")
    return v


def evaluate_lifecycle(design: Design, lifecycle: LifecycleSettings | None = None, *,
                       simulator=None) -> LifecycleResult:  # fmt: skip
    """Score ``design`` by its life of ``lifecycle.mgt`` MGT without maintenance (module docstring).

    design: a :class:`~crossing_env.Design`; lifecycle: :class:`LifecycleSettings` (default: its defaults);
    simulator: a :class:`sim_core.Simulator` to share models with (default: this process's; any gives the same
    result). Raises ``ParameterError`` for invalid arguments, ``FloatingPointError`` for a non-finite result."""
    from sim_core.damage.run import run_damage
    from sim_core.simulator import Simulator

    from .evaluate import process_simulator

    t0 = time.perf_counter()
    if not isinstance(design, Design):
        raise ParameterError(f"evaluate_lifecycle: design must be a crossing_env.Design, got {type(design).__name__}")
    lifecycle = LifecycleSettings() if lifecycle is None else lifecycle
    if not isinstance(lifecycle, LifecycleSettings):
        raise ParameterError(f"evaluate_lifecycle: lifecycle must be a LifecycleSettings, got "
                             f"{type(lifecycle).__name__}")  # fmt: skip
    if simulator is None:
        simulator = process_simulator()
    elif not isinstance(simulator, Simulator):
        raise ParameterError(f"evaluate_lifecycle: simulator must be a sim_core Simulator, got "
                             f"{type(simulator).__name__}")  # fmt: skip
    _check_zone(design)
    result = run_damage(lifecycle.damage_config(design), out=None, figures=False, simulator=simulator)
    return score_rows(design, lifecycle, result.rows, wall_time=time.perf_counter() - t0)


def score_rows(design: Design, lifecycle: LifecycleSettings, rows, *, wall_time: float = 0.0) -> LifecycleResult:
    """The :class:`LifecycleResult` of the damage loop's ``rows`` (dicts of
    :data:`sim_core.damage.loop.EVOLUTION_COLUMNS`, the last one the state at ``lifecycle.mgt``) for ``design``
    (module docstring) — a pure function of its arguments."""
    costs = lifecycle.costs
    if not rows:
        raise ParameterError("score_rows: the damage loop returned no rows")
    out_rows, traffic, ratios, steps = [], 0.0, [], []
    invalid_total = passages_total = 0
    reasons = []
    for r in rows:
        ratio = float(r["impact_ratio"])
        ratio = None if math.isnan(ratio) else _finite("impact ratio", ratio)
        nose, wing = float(r["nose_height_loss_m"]), float(r["wing_height_loss_m"])
        settle = float(r["settlement_differential_m"])
        dmgt = float(r["step_mgt"])
        cost = costs.traffic_cost(dmgt, costs.impact_ratio_limit if ratio is None else ratio, nose, wing, settle)
        traffic += cost
        n, bad = int(r["passages"]), int(r["invalid_passages"])
        passages_total += n
        invalid_total += bad
        if bad:
            reasons.append(f"update {int(r['update'])} at {float(r['mgt']):.4g} MGT: {bad} of {n} sampled passages "
                           f"outside the validity envelope" + ("" if ratio is not None else " (no valid one: its "
                                                               "traffic charged at the impact-ratio limit)"))
        if ratio is not None:
            ratios.append(ratio)
            steps.append(dmgt)
        out_rows.append(LifecycleRow(float(r["mgt"]), dmgt, ratio, nose, wing, settle, n, bad, _finite("cost", cost)))
    last = out_rows[-1]
    mgt = lifecycle.mgt
    failures = costs.failed(last.impact_ratio if last.impact_ratio is not None else 0.0, last.nose_height_loss_m,
                            last.wing_height_loss_m, last.settlement_differential_m)  # fmt: skip
    if failures:
        restoration = costs.failure_cost()
    else:
        restoration = (costs.action_cost("weld") * max(last.nose_height_loss_m, last.wing_height_loss_m)
                       / costs.height_loss_limit_m
                       + costs.action_cost("tamp") * last.settlement_differential_m / costs.settlement_limit_m)
    m = design.manufacturability()
    violation = float(m.violation) if m is not None else 0.0
    manufacturable = bool(m.feasible) if m is not None else True
    manuf_pen = lifecycle.manufacturability * violation
    valid_pen = lifecycle.validity * invalid_total / passages_total if passages_total else 0.0
    traffic_k, restoration_k = traffic / mgt / 1e3, restoration / mgt / 1e3
    objective = _finite("objective", traffic_k + restoration_k + manuf_pen + valid_pen)
    span = math.fsum(steps)
    mean = (math.fsum(s * v for s, v in zip(steps, ratios)) / span if span > 0 else
            (math.fsum(ratios) / len(ratios) if ratios else None))  # fmt: skip
    return LifecycleResult(
        design=design, lifecycle=lifecycle, objective=objective, traffic_cost=_finite("traffic_cost", traffic_k),
        restoration_cost=_finite("restoration_cost", restoration_k), manufacturability_penalty=float(manuf_pen),
        validity_penalty=float(valid_pen), violation=violation, manufacturable=manufacturable,
        valid=invalid_total == 0, feasible=manufacturable and invalid_total == 0,
        impact_ratio_first=out_rows[0].impact_ratio, impact_ratio_mean=mean, impact_ratio_final=last.impact_ratio,
        impact_ratio_max=max(ratios) if ratios else None, nose_height_loss_m=last.nose_height_loss_m,
        wing_height_loss_m=last.wing_height_loss_m, settlement_differential_m=last.settlement_differential_m,
        failures=tuple(failures), updates=len(out_rows) - 1, passages=passages_total, invalid_passages=invalid_total,
        validity_reasons=tuple(reasons), rows=tuple(out_rows), wall_time=wall_time,
    )  # fmt: skip

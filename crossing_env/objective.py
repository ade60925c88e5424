"""``DesignObjective``: :func:`crossing_env.evaluate` as a picklable black-box objective ``x -> (value, info)``.

For the optimisers of ``agents.optimizers`` (they minimise ``objective(x)`` over a box, in parallel
processes): ``x`` lies in the unit box [-1, 1]^dim of a :class:`~crossing_env.spaces.DesignSpace`, exactly
the env's action; the value is the env's objective (= −reward) for the same scenarios, settings and
weights::

    from agents.optimizers import Bounds, make_optimizer
    obj = DesignObjective(DesignSpace("wing_rail"), scenarios="robust")
    history = make_optimizer("cma").run(obj, Bounds.symmetric(obj.dim), budget=200, executor=pool)

With ``objective="lifecycle"`` the value is the lifecycle objective instead (:mod:`crossing_env.lifecycle`: the
design judged by ``lifecycle.mgt`` MGT of damage without maintenance, in k€/MGT)::

    obj = DesignObjective(DesignSpace("wing_rail"), objective="lifecycle", lifecycle=LifecycleSettings(mgt=30))
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sim_core.validate import ParameterError

from .evaluate import AGGREGATES, OBJECTIVES, PassageSettings, RewardWeights, evaluate, resolve_scenarios
from .lifecycle import LifecycleSettings
from .spaces import DesignSpace


@dataclass(frozen=True)
class DesignObjective:
    """Picklable ``x -> (objective, info)``; ``info`` holds the reward terms, the design (SI), the
    per-passage impact ratios (JSON-ready) and the flags an optimiser's history must keep: ``feasible``
    (manufacturable **and** valid), ``valid`` (every passage inside the model's validity envelope,
    :mod:`sim_core.validity`), ``manufacturable``, ``validity_reasons`` (what left the envelope, where).
    An invalid passage also costs ``weights.validity`` in the objective (:mod:`crossing_env.evaluate`), so a
    minimiser never keeps it as its best unless every design it saw was invalid; ``evaluate_unit`` returns the
    full :class:`~crossing_env.EvaluationResult`.

    ``objective``: ``"passage"`` (default; scenarios None = ``"reference"``) or ``"lifecycle"``
    (:mod:`crossing_env.lifecycle`, configured by ``lifecycle``, default :class:`LifecycleSettings`): the value
    is then the lifecycle cost [k€/MGT] and ``info`` its terms, final height losses, settlement, impact ratios
    and the same flags (``valid``: no sampled passage of the damage loop left the validity envelope). With it,
    ``scenarios`` must be None (stored as ``()``) and ``settings``, ``weights``, ``aggregate`` their defaults —
    the damage loop's traffic and stretch are scored, not those."""

    space: DesignSpace = field(default_factory=DesignSpace)
    scenarios: Any = None
    settings: PassageSettings = field(default_factory=PassageSettings)
    weights: RewardWeights = field(default_factory=RewardWeights)
    aggregate: str = "mean"
    objective: str = "passage"
    lifecycle: LifecycleSettings | None = None

    def __post_init__(self):
        if self.objective not in OBJECTIVES:
            raise ParameterError(f"DesignObjective.objective must be one of {list(OBJECTIVES)}, got {self.objective!r}")
        if self.objective == "lifecycle":
            if self.scenarios not in (None, ()):
                raise ParameterError(f"DesignObjective.scenarios must be None with objective='lifecycle' (its passages "
                                     f"come from the damage loop's traffic), got {self.scenarios!r}")  # fmt: skip
            for name, default in (("settings", PassageSettings()), ("weights", RewardWeights()),
                                  ("aggregate", "mean")):  # fmt: skip
                if getattr(self, name) != default:
                    raise ParameterError(f"DesignObjective.{name} is for objective='passage'; the lifecycle objective "
                                         f"is configured by DesignObjective.lifecycle (LifecycleSettings), got "
                                         f"{name}={getattr(self, name)!r}")  # fmt: skip
            lc = LifecycleSettings() if self.lifecycle is None else self.lifecycle
            if not isinstance(lc, LifecycleSettings):
                raise ParameterError(f"DesignObjective.lifecycle must be a LifecycleSettings, got {type(lc).__name__}")
            object.__setattr__(self, "lifecycle", lc)
            object.__setattr__(self, "scenarios", ())
            return
        if self.lifecycle is not None:
            raise ParameterError("DesignObjective.lifecycle is for objective='lifecycle' (the passage objective scores "
                                 "the first passage)")  # fmt: skip
        object.__setattr__(self, "scenarios", resolve_scenarios("reference" if self.scenarios is None else
                                                                self.scenarios))  # fmt: skip
        if self.aggregate not in AGGREGATES:
            raise ParameterError(f"DesignObjective.aggregate must be one of {list(AGGREGATES)}, got {self.aggregate!r}")

    @property
    def dim(self) -> int:
        return self.space.dim

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return -np.ones(self.dim), np.ones(self.dim)

    def evaluate_unit(self, x):
        if self.objective == "lifecycle":
            return evaluate(self.space.to_design(x), objective="lifecycle", lifecycle=self.lifecycle)
        return evaluate(self.space.to_design(x), self.scenarios, settings=self.settings, weights=self.weights,
                        aggregate=self.aggregate)  # fmt: skip

    def __call__(self, x) -> tuple[float, dict]:
        r = self.evaluate_unit(x)
        if self.objective == "lifecycle":
            return r.objective, lifecycle_info(r)
        info = dict(r.reward_terms())
        info.update({"feasible": r.feasible, "valid": r.valid, "manufacturable": r.manufacturable,
                     "validity_reasons": list(r.validity_reasons),
                     "violation": r.violation, "impact_ratio_worst": r.impact_ratio_worst,
                     "impact_ratio_mean": r.impact_ratio_mean,
                     "impact_ratios": list(r.scored_ratios),  # as scored (nose impact unless impact="peak")
                     "wing_peak_ratios": [None if p.wing_peak_load is None else p.wing_peak_load / p.static_load
                                          for p in r.passages],
                     "peak_ratios": [p.peak_ratio for p in r.passages],
                     "impacts_on_nose": [p.impact_on_nose for p in r.passages],
                     "transition_positions_m": [p.transition_position for p in r.passages],
                     "dips_m": [p.dip for p in r.passages],
                     "min_contact_forces_N": [p.min_contact_force for p in r.passages],
                     "flight_steps": [p.flight_steps for p in r.passages], "design": r.design.to_dict()})  # fmt: skip
        return r.objective, info


def lifecycle_info(r) -> dict:
    """The optimiser history's ``info`` of a :class:`~crossing_env.lifecycle.LifecycleResult`: its terms [k€/MGT],
    the flags, what was computed (MGT, updates, passages) and what it found (final height losses and settlement
    [mm], impact ratios), JSON-ready (None where nothing was measured)."""
    info = dict(r.reward_terms())
    info.update({"feasible": r.feasible, "valid": r.valid, "manufacturable": r.manufacturable,
                 "validity_reasons": list(r.validity_reasons), "invalid_passages": r.invalid_passages,
                 "violation": r.violation, "mgt": r.mgt, "updates": r.updates, "passages": r.passages,
                 "impact_ratio_first": r.impact_ratio_first, "impact_ratio_mean": r.impact_ratio_mean,
                 "impact_ratio_final": r.impact_ratio_final,
                 "nose_height_loss_mm": 1e3 * r.nose_height_loss_m, "wing_height_loss_mm": 1e3 * r.wing_height_loss_m,
                 "settlement_differential_mm": 1e3 * r.settlement_differential_m,
                 "failures": list(r.failures), "design": r.design.to_dict()})  # fmt: skip
    return info

"""The cost model of a crossing's life: maintenance actions, traffic on a degraded crossing, failure.

One documented, configurable place (:class:`CostModel`) for every money figure of the maintenance environment
(:mod:`crossing_env.maintenance`) and the lifecycle design objective (``evaluate(..., objective="lifecycle")``).
Costs are in euros (EUR), possession times in hours; the environment's reward is minus the cost in k€.

**The figures are assumptions of the right order of magnitude, not a calibration** — no public source gives
crossing maintenance costs for one railway in one currency and year. Orders of magnitude, where sources exist:

* the unit costs of switch and crossing work — a night possession with a small gang and a grinding trolley
  (≈ 1–2 k€ of labour and machine per crossing), crossing repair welding a shift of a welding gang (≈ 5–8 k€),
  tamping the crossing panel with an S&C tamper (≈ 2–5 k€), renewing a cast manganese crossing (≈ 60–120 k€
  installed) — follow the ranges of the European S&C lifecycle studies (Zwanenburg, *Modelling degradation
  processes of switches & crossings for maintenance & renewal planning on the Swiss railway network*, EPFL
  thesis 4568, 2009; In2Rail D2.1 and Capacity4Rail D1.4.1, 2015–2016: cost breakdowns of S&C maintenance);
* the possession cost (track access and train delay, ``possession_cost_per_h``) varies by orders of magnitude
  between a rural night possession and a daytime main line; 2 k€/h is a mid value;
* the traffic-induced cost: a degraded crossing costs money while trains run over it — the dynamic load
  damages what this model does not (sleepers, fastenings, the ballast outside the crossing panel, the
  vehicles), commonly taken as growing with a power of the wheel load (``impact_exponent``, default 3: between
  the quadratic of ride-force models and the "fourth-power law" of pavement damage), and the crossing's
  condition itself costs (inspection, speed-restriction risk, noise) as it approaches its limits
  (``condition_cost_per_mgt`` × (height loss / limit)² and the same for the differential settlement).

Failure (the environment's termination): a height loss of the nose or the wing rail or a differential
settlement beyond its limit; it costs an unplanned renewal (``renewal_cost`` + ``renewal_possession_h``) plus
``failure_penalty`` (emergency speed restriction and delays) plus the service the failure cuts short:
``lost_service_cost_per_mgt`` × the MGT left to the horizon (default 1 k€/MGT — of the order of what running a
maintained crossing costs per MGT in this model, ≈ 0.75 k€/MGT for a tuned threshold policy, and of the renewal
spread over a service life of ≈ 100 MGT). Without it an episode that ends early in a failure would be charged
less traffic and maintenance than one that runs to the horizon, and failing early would pay. Default limits: 6 mm of height loss — the
reconditioning limit of cast crossings in Indian Railways' practice (``docs/design/damage-literature.md``;
UK practice restores well before) —, 10 mm of differential settlement along the crossing panel (of the order of
the immediate-action limits of longitudinal level at 80–120 km/h in EN 13848-5).
"""

from __future__ import annotations

from dataclasses import dataclass

from sim_core.serialize import serializable
from sim_core.validate import ParameterError, require_in_range, require_nonnegative, require_positive

__all__ = ["ACTIONS", "CostModel"]

#: The maintenance actions the cost model prices, in the order the environment lists them.
ACTIONS = ("grind", "weld", "tamp", "pads")


@serializable
@dataclass(frozen=True)
class CostModel:
    """Costs [EUR], possession times [h] and limits of a crossing's life (module docstring for the sources).

    ``<action>_cost`` [EUR] and ``<action>_possession_h`` [h] per intervention for grind, weld (weld
    restoration), tamp and pads (pad replacement of the crossing panel); ``possession_cost_per_h`` [EUR/h];
    ``renewal_cost`` [EUR], ``renewal_possession_h`` [h], ``failure_penalty`` [EUR] of a failure and
    ``lost_service_cost_per_mgt`` [EUR/MGT] for the MGT it leaves to the horizon;
    traffic: ``impact_cost_per_mgt`` [EUR/MGT] × (impact load / static wheel load) ** ``impact_exponent``,
    ``condition_cost_per_mgt`` [EUR/MGT] × ((height loss / ``height_loss_limit_m``)² summed over nose and wing
    rail + (differential settlement / ``settlement_limit_m``)²); failure limits ``height_loss_limit_m``,
    ``settlement_limit_m`` [m] and ``impact_ratio_limit`` (impact / static load; default 4, far above what the
    model reaches: the impact does not grow with damage here, README).
    """

    grind_cost: float = 1_500.0
    grind_possession_h: float = 2.0
    weld_cost: float = 6_000.0
    weld_possession_h: float = 6.0
    tamp_cost: float = 3_000.0
    tamp_possession_h: float = 3.0
    pads_cost: float = 8_000.0
    pads_possession_h: float = 6.0
    possession_cost_per_h: float = 2_000.0
    renewal_cost: float = 90_000.0
    renewal_possession_h: float = 10.0
    failure_penalty: float = 50_000.0
    lost_service_cost_per_mgt: float = 1_000.0
    impact_cost_per_mgt: float = 60.0
    impact_exponent: float = 3.0
    condition_cost_per_mgt: float = 400.0
    height_loss_limit_m: float = 6e-3
    settlement_limit_m: float = 10e-3
    impact_ratio_limit: float = 4.0

    def __post_init__(self):
        for name in ("grind_cost", "weld_cost", "tamp_cost", "pads_cost", "possession_cost_per_h", "renewal_cost",
                     "failure_penalty", "impact_cost_per_mgt", "condition_cost_per_mgt",
                     "lost_service_cost_per_mgt"):  # fmt: skip
            require_in_range(f"CostModel.{name}", getattr(self, name), 0.0, 1e8, unit="EUR")
        for name in ("grind_possession_h", "weld_possession_h", "tamp_possession_h", "pads_possession_h",
                     "renewal_possession_h"):  # fmt: skip
            require_in_range(f"CostModel.{name}", getattr(self, name), 0.0, 1000.0, unit="h")
        require_in_range("CostModel.impact_exponent", self.impact_exponent, 0.0, 10.0)
        require_in_range("CostModel.height_loss_limit_m", self.height_loss_limit_m, 1e-4, 0.05, unit="m")
        require_in_range("CostModel.settlement_limit_m", self.settlement_limit_m, 1e-4, 0.1, unit="m")
        require_in_range("CostModel.impact_ratio_limit", self.impact_ratio_limit, 1.0, 20.0)

    # -- prices ------------------------------------------------------------------------------------------
    def action_cost(self, action: str) -> float:
        """Cost [EUR] of one intervention ``action`` (:data:`ACTIONS`) including its possession."""
        if action not in ACTIONS:
            raise ParameterError(f"action must be one of {list(ACTIONS)}, got {action!r}")
        return getattr(self, f"{action}_cost") + self.possession_cost_per_h * self.possession_h(action)

    def possession_h(self, action: str) -> float:
        if action not in ACTIONS:
            raise ParameterError(f"action must be one of {list(ACTIONS)}, got {action!r}")
        return float(getattr(self, f"{action}_possession_h"))

    def failure_cost(self, remaining_mgt: float = 0.0) -> float:
        """Cost [EUR] of a failure with ``remaining_mgt`` MGT left to the horizon: the unplanned renewal, its
        possession, the penalty and the lost service (module docstring)."""
        left = require_nonnegative("remaining_mgt", remaining_mgt)
        return (self.renewal_cost + self.possession_cost_per_h * self.renewal_possession_h + self.failure_penalty
                + self.lost_service_cost_per_mgt * left)  # fmt: skip

    def traffic_cost(self, dmgt: float, impact_ratio: float, nose_loss_m: float, wing_loss_m: float,
                     settlement_differential_m: float) -> float:  # fmt: skip
        """Traffic-induced cost [EUR] of ``dmgt`` MGT over a crossing in this condition (module docstring): the
        impact term at ``impact_ratio`` (impact load / static wheel load) and the condition term."""
        dmgt = require_nonnegative("dmgt", dmgt)
        ratio = require_positive("impact_ratio", impact_ratio)
        cond = ((require_nonnegative("nose_loss_m", nose_loss_m) / self.height_loss_limit_m) ** 2
                + (require_nonnegative("wing_loss_m", wing_loss_m) / self.height_loss_limit_m) ** 2
                + (require_nonnegative("settlement_differential_m", settlement_differential_m)
                   / self.settlement_limit_m) ** 2)  # fmt: skip
        return dmgt * (self.impact_cost_per_mgt * ratio**self.impact_exponent + self.condition_cost_per_mgt * cond)

    def failed(self, impact_ratio: float, nose_loss_m: float, wing_loss_m: float,
               settlement_differential_m: float) -> tuple[str, ...]:  # fmt: skip
        """The failure criteria this condition meets (empty: none), each named with its value and limit."""
        out = []
        for what, v in (("nose height loss", nose_loss_m), ("wing-rail height loss", wing_loss_m)):
            if v >= self.height_loss_limit_m:
                out.append(f"{what} {v * 1e3:.2f} mm >= {self.height_loss_limit_m * 1e3:.2f} mm")
        if settlement_differential_m >= self.settlement_limit_m:
            out.append(f"differential settlement {settlement_differential_m * 1e3:.2f} mm >= "
                       f"{self.settlement_limit_m * 1e3:.2f} mm")  # fmt: skip
        if impact_ratio >= self.impact_ratio_limit:
            out.append(f"impact ratio {impact_ratio:.3f} >= {self.impact_ratio_limit:.3f}")
        return tuple(out)

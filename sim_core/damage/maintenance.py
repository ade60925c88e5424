"""Maintenance of a damaged crossing as pure functions on the damage loop's :class:`~sim_core.damage.loop.DamageState`.

What each intervention does to the crossing's condition (the loop's state: height loss per rail — wear and
plastic deformation relative to the running rails —, the material's hardening, settlement and load cycles per
sleeper), as practice describes it; the numbers are documented assumptions (the README's "Maintenance environment"),
each a field of :class:`MaintenanceEffects`:

* **grinding** (profile-correction grinding of nose and wing rail): the crossing's height loss is relative to
  its running rails; grinding the nose, the wing rail and the adjoining running surfaces blends the worn dip
  back into a running line, so the *relative* height loss shrinks to ``grind_residual`` of what it was
  (default 0.5: grinding removes metal, it cannot add any, so half the dip remains — an assumption). The
  hardened layer is mostly kept (``grind_hardening_kept``, default 0.7: 0.2–0.5 mm ground off a work-hardened
  layer several mm deep in explosion-hardened manganese steel);
* **weld restoration** (build-up welding and grinding back to the design profile): height loss and hardening
  are reset to zero (fresh weld metal, not yet work-hardened) on both rails; a new wing-rail height design can
  be welded in at the same time (the caller changes the loop's :class:`~sim_core.damage.loop.DamageConfig`:
  :func:`with_design`);
* **tamping** of the crossing zone: the sleepers' settlement returns to ``tamp_residual`` of what it was
  (default 0.3: ballast "memory", the differential settlement partly returns — Selig & Waters, *Track
  geotechnology* (1994) §14, report 20–50 % of the pre-tamping irregularity reappearing) and the load cycles
  restart from zero, so the loosened ballast consolidates again (the initial term γ0 of the settlement law,
  :class:`~sim_core.damage.laws.SettlementLaw`, acts anew: tamping itself makes the track settle faster at
  first, as measured);
* **pad replacement**: a new rail-pad stiffness — a new track model, a new ballast influence; the state is kept
  (:func:`with_pads`).

Nothing here knows about costs or decisions: those are the environment's (:mod:`crossing_env.maintenance`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..serialize import serializable
from ..validate import require_in_range
from .loop import DamageConfig, DamageState

__all__ = ["MaintenanceEffects", "grind", "tamp", "weld_restore", "with_design", "with_pads"]


@serializable
@dataclass(frozen=True)
class MaintenanceEffects:
    """What maintenance does to the condition (module docstring; dimensionless fractions in [0, 1]).

    grind_residual: the share of the relative height loss (wear + plastic) left after grinding;
    grind_hardening_kept: the share of the work-hardening left after grinding;
    tamp_residual: the share of the sleepers' settlement left after tamping (the load cycles restart).
    """

    grind_residual: float = 0.5
    grind_hardening_kept: float = 0.7
    tamp_residual: float = 0.3

    def __post_init__(self):
        for name in ("grind_residual", "grind_hardening_kept", "tamp_residual"):
            require_in_range(f"MaintenanceEffects.{name}", getattr(self, name), 0.0, 1.0)


def _scaled(maps: dict, factor: float) -> dict:
    return {k: np.asarray(v, float) * factor for k, v in maps.items()}


def grind(state: DamageState, effects: MaintenanceEffects = MaintenanceEffects()) -> DamageState:
    """The state after profile-correction grinding of nose and wing rail (module docstring)."""
    r = effects.grind_residual
    return dataclasses.replace(state, wear=_scaled(state.wear, r), plastic=_scaled(state.plastic, r),
                               hardening=_scaled(state.hardening, effects.grind_hardening_kept))  # fmt: skip


def weld_restore(state: DamageState) -> DamageState:
    """The state after weld restoration of nose and wing rail to the design profile: no height loss, no
    hardening (module docstring)."""
    return dataclasses.replace(state, wear=_scaled(state.wear, 0.0), plastic=_scaled(state.plastic, 0.0),
                               hardening=_scaled(state.hardening, 0.0))  # fmt: skip


def tamp(state: DamageState, effects: MaintenanceEffects = MaintenanceEffects()) -> DamageState:
    """The state after tamping the crossing zone: settlement × ``tamp_residual``, load cycles from zero."""
    return dataclasses.replace(state, settlement=np.asarray(state.settlement, float) * effects.tamp_residual,
                               cycles=np.zeros_like(np.asarray(state.cycles, float)))  # fmt: skip


def with_design(config: DamageConfig, wing_design=None, nose_design=None) -> DamageConfig:
    """The loop's configuration once a new wing-rail (and/or nose-top) height design is welded in (None: no
    correction, the crossing as the layout draws it). Use with :func:`weld_restore`: a new profile is a new
    surface, the old height-loss maps do not belong to it."""
    return dataclasses.replace(config, wing_design=wing_design, nose_design=nose_design)


def with_pads(config: DamageConfig, pad_stiffness: float) -> DamageConfig:
    """The loop's configuration with new rail pads of ``pad_stiffness`` [N/m] (10 kN/mm – 5000 kN/mm, the
    :class:`~sim_core.Scenario`'s range): a new track model and ballast influence for the next update."""
    k = require_in_range("pad_stiffness", pad_stiffness, 10e6, 5e9, unit="N/m")  # the Scenario's range
    return dataclasses.replace(config, pad_stiffness=k)

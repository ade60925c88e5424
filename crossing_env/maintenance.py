"""``CrossingMaintenanceEnv``: maintain a crossing that wears, deforms and settles under traffic.

Specification (``crossing_env:CrossingMaintenance-v0``)
=======================================================

Every keyword below can be given to ``gymnasium.make("crossing_env:CrossingMaintenance-v0", ...)``; invalid
values raise ``sim_core.validate.ParameterError`` (a ``ValueError``) at construction, naming the argument and
its range.

Dynamics. The crossing is the damage loop of :mod:`sim_core.damage` (issue 17): every step first applies the
maintenance the action asks for (:mod:`sim_core.damage.maintenance`: grinding, weld restoration to a target
profile, tamping, new pads), then runs ``step_mgt`` MGT (default 5) of traffic over it — updates of the loop
(:func:`sim_core.damage.loop.step`: ``samples`` sampled passages of the traffic mix simulated on the current
crossing with their wear, plastic deformation and sleeper forces; an adaptive sub-step limited by
``max_change_m``, at least ``step_mgt / max_updates``). The episode starts from the crossing as built (the
``design``, default the nominal crossing, on pads of ``pad_levels[initial_pad]``) and truncates at
``horizon_mgt`` (default 300 MGT: ``spec.max_episode_steps`` = horizon / step); it terminates on a failure.

Action: ``MultiDiscrete([3 + len(designs), 2, 1 + len(pad_levels)])``:

* ``action[0]`` rail work on nose and wing rail: 0 nothing, 1 grind (profile-correction grinding: the relative
  height loss × ``effects.grind_residual``), 2 + k weld-restore to ``targets[k]`` — target 0 is the crossing as
  built (``design``), target k ≥ 1 the ``designs[k - 1]`` (a :class:`~crossing_env.Design` of wing-rail/nose
  offsets from the design levers, welded in: the crossing's profile changes, its height loss and hardening
  restart from zero);
* ``action[1]`` 1: tamp the crossing zone (settlement × ``effects.tamp_residual``, the ballast consolidates
  anew);
* ``action[2]`` j ≥ 1: replace the pads by ``pad_levels[j - 1]`` [N/m] (a new track model; pads do not age in
  the model, so new pads of the same stiffness only cost).

Cost and reward (:class:`crossing_env.costs.CostModel`, ``costs=``; every figure documented there, with its
sources, as assumptions of the right order): each action's cost and possession; the traffic-induced cost of
the step's MGT as a function of the impact load and the condition (``CostModel.traffic_cost``, evaluated per
update on the crossing it starts from); a failure's cost. **Reward = −(maintenance + traffic + failure cost)
of the step in k€** (a Python float).

Termination: after the traffic, when the condition meets a failure criterion (``CostModel.failed``: nose or
wing-rail height loss ≥ ``height_loss_limit_m`` (6 mm), differential settlement ≥ ``settlement_limit_m``
(10 mm) or impact ratio ≥ ``impact_ratio_limit``); the failure costs ``CostModel.failure_cost(remaining)`` (an
unplanned renewal, a penalty and the service lost for the MGT left to the horizon: failing early never pays)
and ends the episode (``terminated=True``, ``info["failure"]`` names the criteria).
Truncation at ``horizon_mgt``.

Observation: ``Box(low, high, (n,), float32)`` with finite bounds (values clipped to them;
:meth:`CrossingMaintenanceEnv.observation_names` lists every element with its bounds and unit):

* the nose's height loss [mm] at ``nose_stations`` (default the TCP −0.1, 0, +0.1, +0.3 m: 47.10–47.50 m; the
  largest across the nose at the station) and the largest on the nose; the same for the wing rail at
  ``wing_stations`` (default the TCP −0.9, −0.6, −0.2 m: 46.30–47.00 m) — 0–50 mm;
* the settlement [mm] of every sleeper in the layout's impact zone (45.6–49.7 m) and the differential
  settlement [mm] over the settlement window — 0–100 mm;
* the last impact ratio (the traffic-weighted mean of the last update's nose impact loads over their static
  wheel loads, 0–10) and its trend (the change of the measured ratio since the previous inspection, −5…5);
* MGT since the last grinding, weld restoration, tamping, pad replacement [100 MGT] (0–20), the pad level and
  the installed target in unit coordinates (0–1), the steps since the last inspection (0–1000) and the
  progress (MGT / horizon, 0–1).

Inspections (``inspection=``, a :class:`Inspection` or a dict of its fields; default: exact every step): the
condition elements (height losses, settlement, impact and its trend) are only measured every ``interval``
steps (at reset, when ``t % interval == 0``, after a step with maintenance — the work is measured when it is
done — and at the episode's last step; in between the last measurement is held and the "steps since
inspection" element counts) and with Gaussian noise (``height_sd_m``, ``settlement_sd_m``, ``impact_sd``
relative), drawn from ``self.np_random`` and clipped at zero. The reward and the failure use the true state.

Traffic (``traffic=``): "default" (:func:`sim_core.damage.traffic.default_traffic`), a
:class:`~sim_core.damage.traffic.TrafficMix`, a traffic file (:func:`~sim_core.damage.traffic.load_traffic`),
or a sequence of them — one drawn per episode from ``self.np_random``. The passages' samples are drawn per
(episode seed, update) with the episode's seed drawn from ``self.np_random`` at reset: same seed, same
episode.

Simulation: ``fidelity`` ("fast" default, "default", "paper"), ``samples`` per update (4), ``max_change_m``
(0.5 mm per update; the loop's reference runs use 0.1 mm and 8 samples — how far the env's coarser settings are
from the reference is in the README), ``max_updates`` per step (2: at most two updates, each at least
``step_mgt / 2``), ``cache`` (track models on disk).
The damage parameters are UNVERIFIED placeholders (README, "Long-term damage"): lifecycle costs computed on
them are only as good as their calibration.

``info`` (reset and step): ``mgt``, ``condition`` (the true one: ``nose_loss_m``, ``wing_loss_m``,
``settlement_differential_m``, ``settlement_max_m``, ``impact_ratio``, ``impact_load_N``), ``pad_stiffness``
[N/m], ``target`` (installed), ``inspected``, ``traffic`` (the episode's traffic mix's name), ``episode_seed``
(the damage samples' seed drawn at reset); on step also ``costs`` (EUR: ``maintenance``, ``traffic``,
``failure``, ``total``), ``actions`` (names of what was done), ``possession_h``, ``updates``, ``failure``
(criteria met, empty if none), ``valid`` (every sampled passage inside the model's validity envelope,
:mod:`sim_core.validity`) and ``invalid_passages``, ``max_change_m`` (largest height change of an update).

Rendering: ``render_mode="rgb_array"`` → (540, 720, 3) uint8: the condition (height losses, differential
settlement with their limits), the impact ratio and the cumulative cost over MGT with the maintenance marked.

Pickling: the env pickles with its state (generator, damage state, history) without its simulator and track
models (rebuilt lazily from the disk cache); an unpickled env continues identically.

Version history
---------------
* v0 (crossing_env 0.5.0): first version.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from sim_core.damage import loop
from sim_core.damage.maintenance import MaintenanceEffects, grind, tamp, weld_restore, with_design, with_pads
from sim_core.damage.traffic import TrafficMix, default_traffic, load_traffic
from sim_core.layout import LAYOUT
from sim_core.scenario import REFERENCE_PAD_STIFFNESS
from sim_core.serialize import from_data
from sim_core.validate import ParameterError, require_in_range, require_int

from .costs import CostModel
from ._args import cache_arg, render_mode_arg
from .evaluate import Design

__all__ = ["CrossingMaintenanceEnv", "Inspection", "MAINTENANCE_ENV_VERSION"]

MAINTENANCE_ENV_VERSION = 0
"""The maintenance environment's interface version, the ``-v0`` of its id (its own history, module docstring)."""

#: Stations where the observation reads the nose's and the wing rail's height loss (defaults), in m from the
#: TCP of the layout (:data:`sim_core.layout.LAYOUT`; 47.10, 47.20, 47.30, 47.50 m and 46.30, 46.60, 47.00 m for
#: the 60E1-760-1:15 crossing): where the damage loop's reference run puts the largest losses (nose 47.19 m, wing
#: rail 46.29 m) and either side of them.
NOSE_STATIONS = tuple(round(LAYOUT.x_tcp + d, 6) for d in (-0.10, 0.0, 0.10, 0.30))
WING_STATIONS = tuple(round(LAYOUT.x_tcp + d, 6) for d in (-0.90, -0.60, -0.20))
#: Default pad levels [N/m] a pad replacement can choose (the reference pads are the middle one).
PAD_LEVELS = (60e6, REFERENCE_PAD_STIFFNESS, 240e6)


@dataclass(frozen=True)
class Inspection:
    """How the condition is observed: every ``interval`` steps, with Gaussian noise of ``height_sd_m`` [m] on the
    height losses, ``settlement_sd_m`` [m] on the settlement and ``impact_sd`` (relative) on the impact ratio."""

    interval: int = 1
    height_sd_m: float = 0.0
    settlement_sd_m: float = 0.0
    impact_sd: float = 0.0

    def __post_init__(self):
        require_int("inspection.interval", self.interval, minimum=1)
        require_in_range("inspection.height_sd_m", self.height_sd_m, 0.0, 0.01, unit="m")
        require_in_range("inspection.settlement_sd_m", self.settlement_sd_m, 0.0, 0.01, unit="m")
        require_in_range("inspection.impact_sd", self.impact_sd, 0.0, 1.0)

    @property
    def noisy(self) -> bool:
        return self.height_sd_m > 0 or self.settlement_sd_m > 0 or self.impact_sd > 0


def _value(name: str, cls, value):
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if isinstance(value, dict):
        try:
            return cls(**value)
        except TypeError as exc:
            raise ParameterError(f"{name}: {exc} (fields: {[f.name for f in dataclasses.fields(cls)]})") from None
    raise ParameterError(f"{name} must be a {cls.__name__} or a dict of its fields, got {value!r}")


def _traffic(value) -> tuple[TrafficMix, ...]:
    items = value if isinstance(value, (list, tuple)) else [value]
    if not items:
        raise ParameterError("traffic: an empty sequence (give 'default', a TrafficMix, a file or a sequence of them)")
    out = []
    for v in items:
        if isinstance(v, str) and v == "default":
            out.append(default_traffic())
        elif isinstance(v, TrafficMix):
            out.append(v)
        elif isinstance(v, (str, os.PathLike)):
            out.append(load_traffic(v))
        elif isinstance(v, dict):
            out.append(from_data(v, TrafficMix))
        else:
            raise ParameterError(f"traffic must be 'default', a TrafficMix, a traffic file or a sequence of them, "
                                 f"got {v!r}")  # fmt: skip
    return tuple(out)


class CrossingMaintenanceEnv(gym.Env):
    """Maintenance of a degrading crossing as a Gymnasium environment. Full specification: the module docstring
    (``help(crossing_env.maintenance)``)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, *, step_mgt: float = 5.0, horizon_mgt: float = 300.0, traffic: Any = "default",
                 fidelity: str = "fast", samples: int = 4, max_change_m: float = 0.5e-3, max_updates: int = 2,
                 design: Design | None = None, designs: tuple = (), pad_levels: tuple = PAD_LEVELS,
                 initial_pad: int = 1, costs: Any = None, effects: Any = None, inspection: Any = None,
                 nose_stations: tuple = NOSE_STATIONS, wing_stations: tuple = WING_STATIONS,
                 cache: Any = "default", render_mode: str | None = None):  # fmt: skip
        for name, v in (("step_mgt", step_mgt), ("horizon_mgt", horizon_mgt), ("max_change_m", max_change_m)):
            if isinstance(v, bool):
                raise ParameterError(f"{name} must be a number, got {v!r}")
        self.step_mgt = require_in_range("step_mgt", step_mgt, 0.01, 100.0, unit="MGT")
        self.horizon_mgt = require_in_range("horizon_mgt", horizon_mgt, self.step_mgt, 2000.0, unit="MGT")
        self.n_steps = int(math.ceil(self.horizon_mgt / self.step_mgt - 1e-9))
        self.traffics = _traffic(traffic)
        if fidelity not in ("fast", "default", "paper"):
            raise ParameterError(f"fidelity must be 'fast', 'default' or 'paper', got {fidelity!r}")
        self.fidelity = fidelity
        self.samples = require_int("samples", samples, minimum=1)
        if self.samples > 256:
            raise ParameterError(f"samples must be at most 256 per update, got {samples}")
        for mix in self.traffics:
            n = sum(1 for c in mix.classes if c.share > 0)
            if self.samples < n:
                raise ParameterError(f"samples must be at least the number of traffic classes with a share ({n} in "
                                     f"{mix.name!r}), got {samples}")  # fmt: skip
        self.max_change_m = require_in_range("max_change_m", max_change_m, 1e-5, 5e-3, unit="m")
        self.max_updates = require_int("max_updates", max_updates, minimum=1)
        if self.max_updates > 100:
            raise ParameterError(f"max_updates must be at most 100 updates a step, got {max_updates}")
        design = Design() if design is None else design
        if not isinstance(design, Design) or not isinstance(designs, (list, tuple)) or \
                not all(isinstance(d, Design) for d in designs):  # fmt: skip
            raise ParameterError("design must be a crossing_env.Design and designs a sequence of them")
        self.targets = (design, *designs)
        try:
            levels = tuple(require_in_range(f"pad_levels[{k}]", v, 10e6, 5e9, unit="N/m")
                           for k, v in enumerate(pad_levels))  # fmt: skip
        except TypeError:
            raise ParameterError(f"pad_levels must be a sequence of pad stiffnesses in N/m, got {pad_levels!r}") from None
        if not levels:
            raise ParameterError("pad_levels must hold at least one pad stiffness [N/m]")
        self.pad_levels = levels
        self.initial_pad = require_int("initial_pad", initial_pad, minimum=0)
        if self.initial_pad >= len(levels):
            raise ParameterError(f"initial_pad must index pad_levels (0–{len(levels) - 1}), got {initial_pad}")
        self.costs = _value("costs", CostModel, costs)
        self.effects = _value("effects", MaintenanceEffects, effects)
        self.inspection = _value("inspection", Inspection, inspection)
        lo, hi = LAYOUT.x_impact_zone
        grids = loop.DamageConfig(traffic=self.traffics[0]).grids()
        self.stations = {}
        for rail, stations in (("nose", nose_stations), ("wing", wing_stations)):
            g = grids[rail]
            try:
                xs = tuple(require_in_range(f"{rail}_stations[{k}]", v, float(g.x[0]), float(g.x[-1]), unit="m")
                           for k, v in enumerate(stations))  # fmt: skip
            except TypeError:
                raise ParameterError(f"{rail}_stations must be a sequence of positions in m, got {stations!r}") from None
            self.stations[rail] = xs
        self.render_mode = render_mode_arg(self.metadata["render_modes"], render_mode)
        self.cache = cache_arg(cache)
        # every configuration the env can reach is checked now (targets x pads), not in the middle of an episode
        for t in range(len(self.targets)):
            for p in range(len(self.pad_levels)):
                self._damage_config(self.traffics[0], 0, t, p)
        self.action_space = gym.spaces.MultiDiscrete([3 + len(designs), 2, 1 + len(levels)])
        self._sleepers: np.ndarray | None = None  # positions of the observed sleepers (the track model's)
        self._sim = None
        self._influences: dict = {}
        self._names = self._observation_names()
        low = np.array([n[1] for n in self._names], np.float32)
        high = np.array([n[2] for n in self._names], np.float32)
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        self._state = None
        self._history: list[dict] = []
        self._pending = None  # an evaluation of the current state that the next update can use
        self._impact_valid = True  # the last impact came from at least one valid passage
        self._done = True

    # -- configuration ------------------------------------------------------------------------------------
    def _damage_config(self, traffic: TrafficMix, seed: int, target: int, pad: int) -> loop.DamageConfig:
        d = self.targets[target]
        try:
            return loop.DamageConfig(mgt=self.horizon_mgt, traffic=traffic, fidelity=self.fidelity,
                                     samples=self.samples, seed=seed, max_change_m=self.max_change_m,
                                     min_step_mgt=self.step_mgt / self.max_updates, max_step_mgt=self.step_mgt,
                                     wing_design=d.height_design(), nose_design=d.nose_height_design(),
                                     pad_stiffness=self.pad_levels[pad], reference_passage=False)  # fmt: skip
        except ParameterError as exc:
            raise ParameterError(f"CrossingMaintenance: target {target}, pads {self.pad_levels[pad] / 1e6:g} kN/mm: "
                                 f"{exc}") from None  # fmt: skip

    def _sleeper_positions(self) -> np.ndarray:
        if self._sleepers is None:
            infl = self._influence(self._damage_config(self.traffics[0], 0, 0, self.initial_pad))
            lo, hi = LAYOUT.x_impact_zone
            self._sleepers = infl.sleeper_x[(infl.sleeper_x >= lo) & (infl.sleeper_x <= hi)].copy()
        return self._sleepers

    def _observation_names(self) -> list[tuple[str, float, float]]:
        names = [(f"nose_loss_mm@{x:.2f}", 0.0, 50.0) for x in self.stations["nose"]] + [("nose_loss_max_mm", 0.0, 50.0)]
        names += [(f"wing_loss_mm@{x:.2f}", 0.0, 50.0) for x in self.stations["wing"]] + [("wing_loss_max_mm", 0.0, 50.0)]
        names += [(f"settlement_mm@{x:.2f}", 0.0, 100.0) for x in self._sleeper_positions()]
        names += [("settlement_differential_mm", 0.0, 100.0), ("impact_ratio", 0.0, 10.0), ("impact_trend", -5.0, 5.0)]
        names += [(f"mgt_since_{a}_100", 0.0, 20.0) for a in ("grind", "weld", "tamp", "pads")]
        names += [("pad_level", 0.0, 1.0), ("target", 0.0, 1.0), ("steps_since_inspection", 0.0, 1000.0),
                  ("progress", 0.0, 1.0)]  # fmt: skip
        return names

    def observation_names(self) -> list[tuple[str, float, float]]:
        """(name, low, high) of every observation element, in order (module docstring)."""
        return list(self._names)

    def simulator(self):
        if self._sim is None:
            from sim_core.simulator import Simulator

            self._sim = Simulator(cache=self.cache, notices=False)
        return self._sim

    def _influence(self, config: loop.DamageConfig):
        key = config.pad_stiffness
        if key not in self._influences:
            from sim_core.damage.run import influence_of

            self._influences[key] = influence_of(config, self.simulator())
        return self._influences[key]

    # -- Gymnasium API ------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options:
            raise ParameterError(f"reset: CrossingMaintenance takes no options, got {sorted(options)}")
        k = int(self.np_random.integers(len(self.traffics))) if len(self.traffics) > 1 else 0
        self._traffic_index = k
        self._seed = int(self.np_random.integers(0, 2**31 - 1))
        self._target, self._pad = 0, self.initial_pad
        self._config = self._damage_config(self.traffics[k], self._seed, 0, self._pad)
        self._state = loop.init_damage(self._config, self._influence(self._config).sleeper_x)
        self._t = 0
        self._since = {a: 0.0 for a in ("grind", "weld", "tamp", "pads")}
        self._measure_impact()
        self._history = [self._history_row(0.0, (), False)]
        self._done = False
        self._last_inspection = 0
        self._observed = None
        self._observed = self._inspect()
        return self._obs(), self._info(inspected=True)

    def step(self, action):
        if self._state is None or self._done:
            raise RuntimeError("CrossingMaintenanceEnv.step: call reset() first (the episode has not started or is over)")
        try:
            a = np.asarray(action)
            ok = a.dtype.kind in "iuf" and a.shape == self.action_space.shape and \
                np.all(np.isfinite(a.astype(float))) and np.all(a.astype(float) == np.round(a.astype(float)))  # fmt: skip
        except (TypeError, ValueError):
            ok = False
        if not ok or not self.action_space.contains(a.astype(np.int64)):
            raise ParameterError(f"action must be {self.action_space.shape[0]} integers within "
                                 f"{self.action_space.nvec.tolist()} (exclusive), got {action!r}")  # fmt: skip
        rail, do_tamp, pads = (int(v) for v in a.astype(np.int64))
        from sim_core.threads import single_threaded_blas

        with single_threaded_blas():
            done_actions, maintenance = self._maintain(rail, do_tamp, pads)
            traffic_cost, updates, invalid, change = self._traffic()
        self._t += 1
        cond = self._condition()
        failure = self.costs.failed(cond["impact_ratio"] if self._impact_valid else 0.0, cond["nose_loss_m"],
                                    cond["wing_loss_m"], cond["settlement_differential_m"])  # fmt: skip
        failure_cost = self.costs.failure_cost(max(0.0, self.horizon_mgt - self._state.mgt)) if failure else 0.0
        total = maintenance + traffic_cost + failure_cost
        terminated = bool(failure)
        truncated = (not terminated) and self._state.mgt >= self.horizon_mgt - 1e-9
        self._done = terminated or truncated
        self._history.append(self._history_row(total, done_actions, bool(failure)))
        # the last step and a step with maintenance end with an inspection (the work is measured when it is done:
        # a held measurement of the crossing before the work would ask for the same work again)
        inspected = self._t % self.inspection.interval == 0 or self._done or bool(done_actions)
        if inspected:
            self._last_inspection = self._t
            self._observed = self._inspect()
        info = self._info(inspected=inspected)
        info.update({"costs": {"maintenance": maintenance, "traffic": traffic_cost, "failure": failure_cost,
                               "total": total},
                     "actions": done_actions, "possession_h": sum(self.costs.possession_h(x) for x in done_actions),
                     "updates": updates, "failure": failure, "valid": invalid == 0, "invalid_passages": invalid,
                     "max_change_m": change})  # fmt: skip
        return self._obs(), -total / 1e3, terminated, truncated, info

    # -- dynamics -----------------------------------------------------------------------------------------
    def _maintain(self, rail: int, do_tamp: int, pads: int) -> tuple[tuple[str, ...], float]:
        done: list[str] = []
        state, cfg = self._state, self._config
        if rail == 1:
            state = grind(state, self.effects)
            done.append("grind")
        elif rail >= 2:
            self._target = rail - 2
            d = self.targets[self._target]
            cfg = with_design(cfg, d.height_design(), d.nose_height_design())
            state = weld_restore(state)
            done.append("weld")
        if do_tamp:
            state = tamp(state, self.effects)
            done.append("tamp")
        if pads:
            self._pad = pads - 1
            cfg = with_pads(cfg, self.pad_levels[self._pad])
            done.append("pads")
        for a in done:
            self._since[a] = 0.0
        if done:  # the crossing changed: an evaluation of the old one no longer serves
            self._pending = None
        self._state, self._config = state, cfg
        return tuple(done), float(sum(self.costs.action_cost(a) for a in done))

    def _traffic(self) -> tuple[float, int, int, float]:
        """Run the step's MGT of traffic: loop updates until the step's tonnage (module docstring); returns (the
        traffic-induced cost [EUR], the updates, the invalid passages, the largest height change [m])."""
        import time

        target = min(self.horizon_mgt, (self._t + 1) * self.step_mgt)
        cfg = dataclasses.replace(self._config, mgt=target)
        cost, updates, invalid, change = 0.0, 0, 0, 0.0
        influence = self._influence(cfg)
        start = self._state.mgt
        while self._state.mgt < target - 1e-9:
            t0 = time.perf_counter()
            # the reset's evaluation of the crossing as built serves the first update (same state, samples)
            ev = self._pending if self._pending is not None else loop.evaluate(cfg, self._state, self.simulator(),
                                                                               influence)  # fmt: skip
            self._pending = None
            new, dmgt, ch = loop.advance(cfg, self._state, ev)
            row = loop.record(cfg, self._state, ev, dmgt, time.perf_counter() - t0, ch)
            self._impact_ratio, self._impact, self._impact_valid = self._impact_of(ev)
            cond = self._condition()
            # an update without any valid passage has no physical impact: charged at the limit (as the
            # lifecycle objective, crossing_env.lifecycle), and it cannot fail the crossing on the impact ratio
            priced = self._impact_ratio if self._impact_valid else self.costs.impact_ratio_limit
            cost += self.costs.traffic_cost(dmgt, priced, cond["nose_loss_m"], cond["wing_loss_m"],
                                            cond["settlement_differential_m"])  # fmt: skip
            updates += 1
            invalid += int(row["invalid_passages"])
            change = max(change, ch)
            self._state = new
        for a in self._since:
            self._since[a] += self._state.mgt - start
        return cost, updates, invalid, change

    def _impact_of(self, ev) -> tuple[float, float, bool]:
        """(impact ratio, impact load [N], whether a valid passage measured them) of an update: :meth:`~sim_core.damage.loop.UpdateEvaluation.impact_ratio`
        and ``impact_load``, the traffic-weighted means over the valid samples (over all samples when none is
        valid — the step is then flagged invalid, its traffic priced at ``CostModel.impact_ratio_limit`` and the
        impact ratio no failure criterion: the observation shows the number, the cost and the failure do not use
        it)."""
        every = float(np.asarray(ev.weights).sum()) <= 0.0
        ratio, load = ev.impact_ratio(all_samples=every), ev.impact_load(all_samples=every)
        if not (math.isfinite(ratio) and math.isfinite(load)):
            raise FloatingPointError("CrossingMaintenance: a non-finite impact load left the damage loop")
        return ratio, load, not every

    def _measure_impact(self) -> None:
        """The impact of the crossing as built; its evaluation serves the first update too."""
        self._pending = loop.evaluate(self._config, self._state, self.simulator(), self._influence(self._config))
        self._impact_ratio, self._impact, self._impact_valid = self._impact_of(self._pending)

    def _condition(self) -> dict:
        s = self._state
        lo, hi = self._config.settlement_window_m
        inside = (s.sleeper_x >= lo) & (s.sleeper_x <= hi)
        st = s.settlement[inside]
        return {"nose_loss_m": float(s.height_loss("nose").max()), "wing_loss_m": float(s.height_loss("wing").max()),
                "settlement_differential_m": float(st.max() - st.min()) if st.size else 0.0,
                "settlement_max_m": float(st.max()) if st.size else 0.0,
                "impact_ratio": self._impact_ratio, "impact_load_N": self._impact}  # fmt: skip

    # -- observation -------------------------------------------------------------------------------------
    def _inspect(self) -> dict:
        """The measured condition (noise from ``self.np_random`` when the inspection is noisy)."""
        s, grids, ins = self._state, self._config.grids(), self.inspection
        rng = self.np_random

        def noisy(v, sd):
            v = np.asarray(v, float)
            return np.maximum(v + rng.normal(0.0, sd, v.shape), 0.0) if sd > 0 else v

        out = {}
        for rail in ("nose", "wing"):
            h, x = s.height_loss(rail), grids[rail].x
            at = np.array([h[int(np.argmin(np.abs(x - xs)))].max() for xs in self.stations[rail]] + [h.max()])
            out[rail] = noisy(at, ins.height_sd_m)
        idx = [int(np.argmin(np.abs(s.sleeper_x - xs))) for xs in self._sleeper_positions()]
        out["settlement"] = noisy(s.settlement[idx], ins.settlement_sd_m)
        out["differential"] = float(noisy(self._condition()["settlement_differential_m"], ins.settlement_sd_m))
        out["impact"] = float(noisy(self._impact_ratio * (1.0 + (rng.normal(0.0, ins.impact_sd) if ins.impact_sd
                                                                 else 0.0)), 0.0))  # fmt: skip
        previous = self._observed
        out["trend"] = 0.0 if previous is None or self._t == 0 else out["impact"] - previous["impact"]
        return out

    def _obs(self) -> np.ndarray:
        o = self._observed
        vals = [*(o["nose"] * 1e3), *(o["wing"] * 1e3), *(o["settlement"] * 1e3), o["differential"] * 1e3,
                o["impact"], o["trend"]]  # fmt: skip
        vals += [self._since[a] / 100.0 for a in ("grind", "weld", "tamp", "pads")]
        vals += [self._pad / max(1, len(self.pad_levels) - 1), self._target / max(1, len(self.targets) - 1),
                 float(self._t - self._last_inspection), self._state.mgt / self.horizon_mgt]  # fmt: skip
        obs = np.asarray(vals, np.float64)
        if not np.all(np.isfinite(obs)):
            raise FloatingPointError(f"CrossingMaintenance: a non-finite observation {obs.tolist()}")
        return np.clip(obs, self.observation_space.low, self.observation_space.high).astype(np.float32)

    def _info(self, *, inspected: bool) -> dict:
        return {"mgt": float(self._state.mgt), "condition": self._condition(),
                "pad_stiffness": float(self.pad_levels[self._pad]), "target": self._target, "inspected": inspected,
                "traffic": self.traffics[self._traffic_index].name, "episode_seed": self._seed}  # fmt: skip

    def _history_row(self, cost: float, actions: tuple, failed: bool) -> dict:
        c = self._condition()
        total = (self._history[-1]["cumulative_cost"] if self._t else 0.0) + cost
        return {"mgt": float(self._state.mgt), **c, "cost": cost, "cumulative_cost": total, "actions": actions,
                "failure": failed}  # fmt: skip

    @property
    def history(self) -> list[dict]:
        """One row per step (and the reset's): MGT, the true condition, the step's cost [EUR], the cumulative cost,
        the actions, whether it failed."""
        return [dict(r) for r in self._history]

    # -- rendering, closing, pickling ------------------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("CrossingMaintenanceEnv.render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        from .render import render_maintenance

        title = self.traffics[self._traffic_index].name if self._state is not None else "no episode yet"
        return render_maintenance(self._history, self.costs, self.horizon_mgt, title=title)

    def close(self):
        self._sim = None
        self._influences = {}

    @property
    def spec(self):
        """Gymnasium's EnvSpec (set by ``gymnasium.make``) with ``max_episode_steps`` = the steps to the horizon."""
        return self.__dict__.get("_spec")

    @spec.setter
    def spec(self, spec) -> None:
        n = self.__dict__.get("n_steps")
        if spec is not None and n is not None and spec.max_episode_steps != n:
            spec = dataclasses.replace(spec, max_episode_steps=n)
        self.__dict__["_spec"] = spec

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_sim"] = None
        state["_influences"] = {}
        return state

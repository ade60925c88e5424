"""``CrossingDesignEnv``: redesign a railway crossing to cut the wheel–rail impact load.

Specification (crossing_env v1)
===============================

Ids (registered on ``import crossing_env``; ``gymnasium.make("crossing_env:<id>", **kwargs)`` works in any
process, including spawn/forkserver children):

=============================  ===============================================================
``CrossingDesign-v1``          the general id; ``design=`` "wing_rail" (default), "pad_stiffness", "both",
                               "nose", "wing_rail+nose", "all" (:data:`crossing_env.levers.DESIGN_MODES`)
``CrossingWingRail-v1``        ``design="wing_rail"``
``CrossingPadStiffness-v1``    ``design="pad_stiffness"``
``CrossingWingRailPad-v1``     ``design="both"`` (wing rail + pads)
``CrossingDesignRobust-v1``    ``scenarios="robust"`` (any ``design=``)
``CrossingNose-v1``            ``design="nose"``
``CrossingWingRailNose-v1``    ``design="wing_rail+nose"``
``CrossingAllLevers-v1``       ``design="all"``: wing rail, nose, pads
=============================  ===============================================================

Every keyword below can be given to ``gymnasium.make``; invalid values raise
``sim_core.validate.ParameterError`` (a ``ValueError``) at construction, naming the argument.

Episode. ``horizon=1`` (default) is one-shot design: the action *is* the design, one evaluation is
simulated and the episode terminates (``terminated=True``). ``horizon=H>1`` is iterative redesign: the
episode starts from the nominal design (or ``reset(options={"design": ...})``), each action changes the
current design by ``redesign_step · action`` in unit coordinates (clipped to [-1, 1]), each step is scored,
and the episode truncates after H steps (``truncated=True``, never ``terminated``). With ``horizon > 1``
the initial design is also simulated at reset (``reset_passage=None`` → auto; set True/False to force), so
the first observation holds its passage summary. The env's ``spec.max_episode_steps`` (``gymnasium.make``) is
``horizon`` when ``horizon > 1`` (None for one-shot design, which terminates by itself).

Action: ``Box(-1, 1, (dim,), float32)`` — the design's levers one after the other (:mod:`crossing_env.levers`;
:mod:`crossing_env.spaces` for the scaling):

* ``wing_rail``: ``n_control`` (default 6) wing-rail height offsets, ``a · max_offset`` (default ±3 mm) at
  control points over ``wing_zone`` (default 46.0–47.7 m, TCP at 47.2 m), a smooth cubic B-spline correction
  (:class:`sim_core.geometry.HeightDesign`);
* ``nose``: ``nose_control`` (default 4) nose-top height offsets, ``a · nose_max_offset`` (default ±2 mm) over
  ``nose_zone`` (default 46.85–47.65 m, from 0.1 m before the nose tip at 46.95 m), the same spline on the
  nose top;
* ``pad_stiffness``: 1 value, the rail-pad stiffness of the transition zone on a log scale over ``pad_range``
  (default 60–480 kN/mm; the rest of the panel in proportion, damping proportional), snapped to
  ``pad_levels`` (default 25) levels;
* dims: ``"wing_rail"`` K, ``"pad_stiffness"`` 1, ``"both"`` K + 1 (pad last), ``"nose"`` ``nose_control``,
  ``"wing_rail+nose"`` K + ``nose_control``, ``"all"`` K + ``nose_control`` + 1.

Out-of-range actions are clipped to [-1, 1] and flagged (``info["action_clipped"]``); NaN/inf or a wrong
shape raise ``ParameterError``. Stepping before ``reset`` or after the episode ended raises RuntimeError.

Scenario (operating conditions: speed, wheel profile, lateral offset), ``scenarios=``:

* ``"random"`` (default): drawn at every reset from ``self.np_random`` by a
  :class:`~crossing_env.spaces.ScenarioDistribution` (default speed uniform 80–120 km/h; wheels: the wheel
  registry's traffic mix, S1002 / hollow 2 mm / hollow 4 mm with weights 0.5/0.3/0.2; Δy normal(0, 1.5 mm)
  clipped to −3.5…+5 mm); pass a ``ScenarioDistribution`` (or a dict of its fields) to change it;
* ``"reference"``: the paper's case (S1002, 100 km/h, Δy = 0); an :class:`~crossing_env.OperatingPoint`:
  that point;
* ``"robust"``: the fixed representative set :data:`crossing_env.ROBUST_SET` (9 passages: the three wheels
  in a Latin square with (100 km/h, 0), (120 km/h, −2 mm), (80 km/h, +2 mm)); a sequence of
  OperatingPoints: that set. A set is scored together, ``aggregate="mean"`` (default) or ``"worst"``.
* ``reset(options={"scenario": ...})`` fixes the scenario (any of the forms above except "random") for
  that episode.

Observation: ``Box(low, high, (dim + 15,), float32)``, finite bounds, values clipped to them — the current
design in unit coordinates, the scenario encoding (6: speed, the share of each of the paper's three wheels,
offset, set flag; one more share per other registered wheel the env's scenarios contain) and a summary of the
last passage (8) and the progress (1); :class:`crossing_env.spaces.ObservationLayout` lists every element with
its bounds. A ``reset(options={"scenario": ...})`` wheel the layout does not observe raises.

Reward (a Python float): ``-(impact_ratio + manufacturability_weight · violation + pressure_weight ·
max_contact_pressure / 1 GPa)`` with impact_ratio = impact load / static wheel load (98.1 kN), aggregated
over a scenario set; the impact load is the **nose impact** (the largest force from the onset of two-point
contact to 0.5 m after the transfer to the nose), or with ``impact="peak"`` the largest force anywhere in the
impact zone (the wing-rail peaks of hollow wheels included); violation = the manufacturability violation of the wing-rail correction (0 when
within slope 1:50 and curvature 0.5 1/m, summed over the wing-rail and nose-top corrections;
:mod:`crossing_env.evaluate`). Defaults:
``manufacturability_weight=1``, ``pressure_weight=0``. With ``horizon > 1`` every step is rewarded with
the score of the current design.

``info`` (reset and step): ``scenario`` (dict, or list of dicts for a set), ``design`` (physical units,
SI: offsets [m], zone [m], pad stiffness [N/m]), ``design_unit``; after a passage also
``impact_load_N`` (aggregated like the reward), ``impact_loads_N`` (per passage, as scored: the nose impact, or
the zone's peak with ``impact="peak"``), ``wing_peak_loads_N`` (per
passage: the largest force before two-point contact, on the wing rail), ``peak_loads_N`` (per passage: the
impact zone's largest force), ``impacts_on_nose`` (per passage: whether the wheel reached the nose),
``impact_ratio``, ``valid`` / ``validity_reasons`` (every passage inside the model's validity envelope,
:mod:`sim_core.validity`; an invalid one is penalised in the reward and makes ``feasible`` False),
``reward_terms`` (every term and the reward), ``diagnostics`` (per passage: every field of
:class:`~crossing_env.PassageSummary` — impact and wing-peak positions, two-point onset, transition position,
dip, least contact force, first loss of contact, max contact pressure, flight steps, steps, deepest wheel
approach (max_approach); manufacturability: feasible, max slope, max curvature, violation), ``evaluation`` (the :class:`~crossing_env.EvaluationResult`), and on
step ``action_clipped``, ``design_clipped``.

Simulation (``fidelity=``, ``stretch=``): ``fidelity`` is a sim_core preset, "default" (default), "fast" or
"paper", or a :class:`sim_core.fidelity.Fidelity`; ``stretch`` is "paper" (default: 37.2–57.2 m, the paper's
20 m), "short" (45.0–50.0 m) or ``(x_start, distance)`` in m. A shorter stretch saves little at the presets
(the cost lies in the crossing itself) and starts the wheel from rest closer to the crossing (impact load
1–2 % lower): see :class:`crossing_env.PassageSettings`. The wing and nose zones must lie inside the stretch.
Each env instance holds one :class:`sim_core.Simulator` (bounded caches): track models per pad stiffness
are cached in memory and on disk (``cache="default"``: ``$CROSSING_SIM_CACHE`` or ``~/.cache/crossing-sim``;
or a directory; None disables it). The score of a design does not depend on what the env simulated before.
A pad stiffness no process has analysed yet costs a full pad re-analysis of the track (≈ 8 s at ``default``
on one core, against ≈ 1 s from the disk cache; BENCHMARKS.md); ``python -m crossing_env.precompute``
analyses every pad level of a design space into the cache ahead of a run (:mod:`crossing_env.precompute`).

Rendering: ``render_mode="rgb_array"`` returns an (540, 720, 3) uint8 image of the force trace (total,
wing, nose), wheel trajectory and wing-rail profile of the last passage, framed on the crossing's impact
zone (``env.unwrapped.render_window = "full"``: the whole stretch; :mod:`crossing_env.render`);
``gymnasium.make(..., render_mode="human")`` applies Gymnasium's own ``HumanRendering`` wrapper (needs
pygame).

Pickling: an env pickles with its full state (seeded generator, scenario, design, last result) but
without its simulator, which is rebuilt lazily; an unpickled env continues identically.

Version history
---------------
* v0: first version (crossing_env 0.1.0).
* crossing_env 0.2.0: the nose-top lever (``design="nose"``, ``"wing_rail+nose"``, ``"all"``; ids
  ``CrossingNose-v0``, ``CrossingWingRailNose-v0``, ``CrossingAllLevers-v0``); levers as composable objects
  (:mod:`crossing_env.levers`); the observation's wheel shares derive from the wheel registry (one more per
  registered wheel an env's scenarios contain). The v0 ids behave as in 0.1.0: same spaces, observations,
  rewards and seeded scenarios.
* v1 (crossing_env 0.3.0): the crossing as a designer draws it (sim_core 0.3: the nose top lowered by a table
  against nose width, a raised wing rail, the nose tip 16 mm wide where the paper's transfer happens; hollow
  wheels by false-flange height) — the same action scores differently, hence the new version; the nose zone's
  default moves with the nose tip (46.85–47.65 m); the reward's impact is the nose impact (the v0 ids scored
  the impact zone's peak, wing-rail peaks included: ``impact="peak"``); ``info`` adds the wing-rail and zone
  peaks and whether each passage reached the nose, the diagnostics every new passage field. Spaces and
  observation layout are unchanged. The v0 ids are no longer registered (``gymnasium.make`` of a v0 id names
  its v1 successor).
* crossing_env 0.4.0 (v1 kept): passages outside the model's validity envelope (:mod:`sim_core.validity`) are
  flagged in ``info`` (``valid``, ``validity_reasons``) and penalised (``RewardWeights.validity`` × the share
  of invalid passages; ``feasible`` = manufacturable and valid); scenarios are drawn inside the envelope (the
  lateral-offset range was already within it). Rewards of passages inside the envelope are unchanged, so the
  id stays v1. ``spec.max_episode_steps`` = ``horizon`` when ``horizon > 1``; ``render()`` framed on the
  impact zone.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from sim_core.validate import ParameterError, require_in_range, require_int, require_nonnegative

from sim_core.simulator import Simulator

from ._args import cache_arg, render_mode_arg
from .evaluate import (
    AGGREGATES,
    STRETCHES,
    Design,
    EvaluationResult,
    OperatingPoint,
    PassageSettings,
    RewardWeights,
    evaluate,
    resolve_scenarios,
)
from .spaces import DesignSpace, ObservationLayout, ScenarioDistribution, observation_wheels

__all__ = ["CrossingDesignEnv"]


def _settings(fidelity: Any, stretch: Any) -> PassageSettings:
    if isinstance(stretch, str):
        if stretch not in STRETCHES:
            raise ParameterError(f"stretch must be one of {sorted(STRETCHES)} or (x_start, distance) in m, "
                                 f"got {stretch!r}")  # fmt: skip
        x_start, distance = STRETCHES[stretch]
    else:
        try:
            x_start, distance = (float(v) for v in stretch)
        except (TypeError, ValueError):
            raise ParameterError(f"stretch must be one of {sorted(STRETCHES)} or (x_start, distance) in m, "
                                 f"got {stretch!r}") from None  # fmt: skip
    try:
        return PassageSettings(fidelity=fidelity, x_start=x_start, distance=distance)
    except ParameterError as exc:
        raise ParameterError(f"fidelity/stretch: {exc}") from None


class CrossingDesignEnv(gym.Env):
    """Crossing design as a Gymnasium environment. Full specification: the module docstring
    (``help(crossing_env.env)``)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}
    render_window = "zone"  # what render() frames: "zone" (the crossing's impact zone) or "full" (the stretch)

    def __init__(self, design: str = "wing_rail", *, n_control: int = 6, max_offset: float = 3e-3,
                 wing_zone: tuple | None = None, nose_control: int = 4, nose_max_offset: float = 2e-3,
                 nose_zone: tuple | None = None, pad_range: tuple = (60e6, 480e6), pad_levels: int | None = 25,
                 horizon: int = 1, redesign_step: float = 0.25, scenarios: Any = "random", aggregate: str = "mean",
                 fidelity: Any = "default", stretch: Any = "paper", manufacturability_weight: float = 1.0,
                 pressure_weight: float = 0.0, impact: str = "nose", reset_passage: bool | None = None,
                 cache: Any = "default", render_mode: str | None = None):  # fmt: skip
        kw = {"mode": design, "n_control": n_control, "max_offset": max_offset, "pad_range": pad_range,
              "pad_levels": pad_levels, "nose_control": nose_control, "nose_max_offset": nose_max_offset}  # fmt: skip
        if wing_zone is not None:
            kw["wing_zone"] = wing_zone
        if nose_zone is not None:
            kw["nose_zone"] = nose_zone
        self.design_space = DesignSpace(**kw)
        self.horizon = require_int("horizon", horizon, minimum=1)
        self.redesign_step = require_in_range("redesign_step", redesign_step, 1e-3, 2.0)
        if aggregate not in AGGREGATES:
            raise ParameterError(f"aggregate must be one of {list(AGGREGATES)}, got {aggregate!r}")
        self.aggregate = aggregate
        self.settings = _settings(fidelity, stretch)
        for name, has in (("wing_zone", self.design_space.has_wing), ("nose_zone", self.design_space.has_nose)):
            z0, z1 = getattr(self.design_space, name)
            if has and not (self.settings.x_start <= z0 and z1 <= self.settings.x_end):
                raise ParameterError(f"{name} {z0:g}–{z1:g} m must lie inside the stretch "
                                     f"{self.settings.x_start:g}–{self.settings.x_end:g} m")  # fmt: skip
        try:
            self.weights = RewardWeights(manufacturability=require_nonnegative("manufacturability_weight",
                                                                               manufacturability_weight),
                                         pressure=require_nonnegative("pressure_weight", pressure_weight),
                                         impact=impact)  # fmt: skip
        except ParameterError as exc:
            raise ParameterError(str(exc)) from None
        self.distribution, self.fixed_scenarios = self._parse_scenarios(scenarios)
        if reset_passage is not None and not isinstance(reset_passage, bool):
            raise ParameterError(f"reset_passage must be None, True or False, got {reset_passage!r}")
        self.reset_passage = (self.horizon > 1) if reset_passage is None else reset_passage
        self.render_mode = render_mode_arg(self.metadata["render_modes"], render_mode)
        self.cache = cache_arg(cache)

        wheels = self.distribution.wheels if self.distribution is not None else [p.wheel for p in self.fixed_scenarios]
        self.observation_layout = ObservationLayout(self.design_space.dim, observation_wheels(wheels))
        self.action_space = self.design_space.action_space()
        self.observation_space = self.observation_layout.space()

        self._sim: Simulator | None = None
        self._points: tuple[OperatingPoint, ...] | None = None
        self._design: Design = self.design_space.nominal_design()
        self._unit = self.design_space.to_unit(self._design)
        self._result: EvaluationResult | None = None
        self._t = 0
        self._done = True

    # -- configuration ---------------------------------------------------------------------------------
    @staticmethod
    def _parse_scenarios(scenarios):
        if isinstance(scenarios, str) and scenarios == "random":
            return ScenarioDistribution(), None
        if isinstance(scenarios, ScenarioDistribution):
            return scenarios, None
        if isinstance(scenarios, dict) and not set(scenarios) <= {"speed", "wheel", "lateral_offset"}:
            try:
                return ScenarioDistribution.from_dict(scenarios), None
            except ParameterError as exc:
                raise ParameterError(f"scenarios: {exc}") from None
        try:
            return None, resolve_scenarios(scenarios)
        except ParameterError as exc:
            raise ParameterError(f"scenarios: {exc} (or 'random' / a ScenarioDistribution)") from None

    @property
    def current_design(self) -> Design:
        return self._design

    @property
    def scenario(self) -> tuple[OperatingPoint, ...] | None:
        """The operating point(s) of the current episode."""
        return self._points

    @property
    def last_result(self) -> EvaluationResult | None:
        return self._result

    def simulator(self) -> Simulator:
        if self._sim is None:
            self._sim = Simulator(cache=self.cache)
        return self._sim

    # -- Gymnasium API -----------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"scenario", "design"}
        if unknown:
            raise ParameterError(f"reset: unknown option(s) {sorted(unknown)}; allowed: 'scenario', 'design'")
        if options.get("scenario") is not None:
            try:
                points = resolve_scenarios(options["scenario"])
                self.observation_layout.check_points(points)
            except ParameterError as exc:
                raise ParameterError(f"reset option 'scenario': {exc}") from None
            self._points = points
        elif self.distribution is not None:
            self._points = (self.distribution.sample(self.np_random),)
        else:
            self._points = self.fixed_scenarios
        design = options.get("design")
        if design is None:
            self._design = self.design_space.nominal_design()
        else:
            try:
                unit = self.design_space.to_unit(design) if isinstance(design, Design) else design
                self._design = self.design_space.to_design(unit)
            except ParameterError as exc:
                raise ParameterError(f"reset option 'design': {exc}") from None
        self._unit = self.design_space.to_unit(self._design)
        self._t = 0
        self._done = False
        self._result = self._evaluate(self._design) if self.reset_passage else None
        info = self._info(self._result)
        return self._obs(), info

    def step(self, action):
        if self._points is None or self._done:
            raise RuntimeError("CrossingDesignEnv.step: call reset() first (the episode has not started or is over)")
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ParameterError(f"action must be an array of {self.design_space.dim} numbers, "
                                 f"got {action!r}") from None  # fmt: skip
        if a.shape != self.action_space.shape:
            raise ParameterError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ParameterError(f"action contains NaN or inf: {a.tolist()}")
        clipped = np.clip(a, -1.0, 1.0)
        action_clipped = bool(np.any(clipped != a))
        if self.horizon == 1:
            unit, design_clipped = clipped, False
        else:
            target = self._unit + self.redesign_step * clipped
            unit = np.clip(target, -1.0, 1.0)
            design_clipped = bool(np.any(unit != target))
        self._design = self.design_space.to_design(unit)
        self._unit = self.design_space.to_unit(self._design)
        self._result = self._evaluate(self._design)
        self._t += 1
        terminated = self.horizon == 1
        truncated = (not terminated) and self._t >= self.horizon
        self._done = terminated or truncated
        info = self._info(self._result)
        info["action_clipped"] = action_clipped
        info["design_clipped"] = design_clipped
        return self._obs(), float(self._result.reward), terminated, truncated, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("CrossingDesignEnv.render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        from .render import render_frame

        return render_frame(self._design, self.settings, self._result, title=self.design_space.mode,
                            window=self.render_window)  # fmt: skip

    def close(self):
        self._sim = None

    # -- helpers -----------------------------------------------------------------------------------------
    def _evaluate(self, design: Design) -> EvaluationResult:
        return evaluate(design, self._points, settings=self.settings, weights=self.weights, aggregate=self.aggregate,
                        simulator=self.simulator(), traces=self.render_mode is not None)  # fmt: skip

    def _obs(self) -> np.ndarray:
        progress = self._t / self.horizon
        return self.observation_layout.encode(self._unit, self._points, self._result, progress)

    def _info(self, result: EvaluationResult | None) -> dict:
        pts = self._points
        info: dict[str, Any] = {
            "scenario": pts[0].to_dict() if len(pts) == 1 else [p.to_dict() for p in pts],
            "design": self._design.to_dict(),
            "design_unit": tuple(float(v) for v in self._unit),
        }
        if result is not None:
            info.update({
                "impact_load_N": result.impact_load,
                "impact_loads_N": result.scored_loads,
                "wing_peak_loads_N": tuple(p.wing_peak_load for p in result.passages),
                "peak_loads_N": tuple(p.peak_load for p in result.passages),
                "impacts_on_nose": tuple(p.impact_on_nose for p in result.passages),
                "impact_ratio": result.impact_ratio,
                "valid": result.valid, "validity_reasons": result.validity_reasons,
                "reward_terms": result.reward_terms(),
                "diagnostics": {
                    "passages": [{k: v for k, v in p.to_dict().items() if k not in ("wall_time", "operating_point")}
                                 for p in result.passages],
                    "feasible": result.feasible, "valid": result.valid, "validity_reasons": result.validity_reasons,
                    "violation": result.violation, "max_slope": result.max_slope,
                    "max_curvature": result.max_curvature, "aggregate": result.aggregate,
                    "fidelity": self.settings.fidelity_name,
                },
                "evaluation": result,
            })  # fmt: skip
        return info

    # -- pickling ----------------------------------------------------------------------------------------
    @property
    def spec(self):
        """Gymnasium's :class:`~gymnasium.envs.registration.EnvSpec` of this env (set by ``gymnasium.make``), with
        ``max_episode_steps = horizon`` when ``horizon > 1``: the episode truncates there by itself."""
        return self.__dict__.get("_spec")

    @spec.setter
    def spec(self, spec) -> None:
        horizon = self.__dict__.get("horizon", 1)
        if spec is not None and horizon > 1 and spec.max_episode_steps is None:
            import dataclasses

            spec = dataclasses.replace(spec, max_episode_steps=horizon)
        self.__dict__["_spec"] = spec

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_sim"] = None  # rebuilt lazily: track models reload from the disk cache
        return state

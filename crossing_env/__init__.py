"""Gymnasium environments and a pure evaluation function for crossing design (wing-rail height profile,
nose-top height profile, rail-pad stiffness), built on :mod:`sim_core`.

::

    import gymnasium as gym
    env = gym.make("crossing_env:CrossingDesign-v1", design="wing_rail")        # or "pad_stiffness", "both"
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

    from crossing_env import Design, evaluate, ROBUST_SET, PassageSettings
    r = evaluate(Design(wing_offsets=(0, 0, 0, 0, 0, 2e-3)), "robust", settings=PassageSettings("fast"))
    r.objective, r.reward_terms(), r.to_json()

* :mod:`crossing_env.env` — ``CrossingDesignEnv`` and the full environment specification (ids, spaces,
  reward, scenarios, options, version history);
* :mod:`crossing_env.evaluate` — ``evaluate(design, scenarios) -> EvaluationResult``, the one scoring function
  used by the env and by black-box optimisers (:class:`DesignObjective`), with the robust scenario set;
* :mod:`crossing_env.maintenance` — ``CrossingMaintenanceEnv`` (``crossing_env:CrossingMaintenance-v0``):
  sequential maintenance of a crossing that degrades under traffic (the damage loop of :mod:`sim_core.damage`),
  with the cost model of :mod:`crossing_env.costs`;
* :mod:`crossing_env.lifecycle` — the lifecycle design objective (``evaluate(design, objective="lifecycle",
  mgt=30)``): a design judged by N MGT of damage without maintenance, priced by :mod:`crossing_env.costs`;
* :mod:`crossing_env.levers` — the design levers (wing rail, nose, pads) and their common combinations;
* :mod:`crossing_env.spaces` — action ↔ design scaling, scenario distribution, observation layout;
* :mod:`crossing_env.render` — the ``rgb_array`` frame;
* :mod:`crossing_env.precompute` — analyse the track at every pad level ahead of a run
  (``python -m crossing_env.precompute``), so that no pad step has to.

Importing this package registers the environment ids with Gymnasium (idempotently; nothing happens when
gymnasium is not installed — ``evaluate`` needs only sim_core). Gymnasium 1.x loads no entry-point plugins,
so ``gymnasium.make("crossing_env:CrossingDesign-v1")`` imports this package first, in any process.

Versions: ``crossing_env.__version__`` is the package's (``sim_core.__version__``, ``crossing-sim --version``);
the environments' interface has its own, :data:`ENV_API_VERSION`, the ``-v1`` of the ids.
"""

from __future__ import annotations

from .evaluate import (
    PAPER_STRETCH,
    REFERENCE,
    ROBUST_SET,
    SHORT_STRETCH,
    Design,
    EvaluationResult,
    OperatingPoint,
    PassageSettings,
    PassageSummary,
    RewardWeights,
    evaluate,
    evaluate_many,
    OBJECTIVES,
    process_simulator,
)
from .costs import CostModel
from .levers import DESIGN_MODES, LEVERS
from .lifecycle import LifecycleResult, LifecycleSettings, evaluate_lifecycle
from .objective import DesignObjective
from .spaces import DesignSpace, ObservationLayout, ScenarioDistribution

from sim_core import __version__  # noqa: E402  one distribution, one version (CHANGELOG.md)

ENV_API_VERSION = 1
"""The environments' interface version, the ``-v1`` of every id: it moves when the same action would score
differently or the spaces change (``crossing_env.env``'s version history), not with every package release."""

ENV_IDS: dict[str, dict] = {
    f"{name}-v{ENV_API_VERSION}": kwargs
    for name, kwargs in (
        ("CrossingDesign", {}),
        ("CrossingWingRail", {"design": "wing_rail"}),
        ("CrossingPadStiffness", {"design": "pad_stiffness"}),
        ("CrossingWingRailPad", {"design": "both"}),
        ("CrossingDesignRobust", {"scenarios": "robust"}),
        ("CrossingNose", {"design": "nose"}),
        ("CrossingWingRailNose", {"design": "wing_rail+nose"}),
        ("CrossingAllLevers", {"design": "all"}),
    )
}
"""Registered ids and their default keyword arguments (``crossing_env.env`` has the specification and the
version history; the v0 ids of crossing_env 0.1–0.2 are gone: ``gymnasium.make`` names their v1 successor)."""

DEFAULT_ENV_ID = f"crossing_env:CrossingDesign-v{ENV_API_VERSION}"
"""The general id, as ``gymnasium.make`` takes it from any process (the agents' default)."""

ENTRY_POINT = "crossing_env.env:CrossingDesignEnv"

MAINTENANCE_ENV_ID = "CrossingMaintenance-v0"
"""The maintenance environment's id (:mod:`crossing_env.maintenance`: its specification and its own version
history, independent of the design envs' ``-v1``)."""

MAINTENANCE_ENTRY_POINT = "crossing_env.maintenance:CrossingMaintenanceEnv"


def register_envs() -> bool:
    """Register :data:`ENV_IDS` with Gymnasium unless already registered; False when gymnasium is missing."""
    try:
        import gymnasium
    except ImportError:
        return False
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=ENTRY_POINT, kwargs=dict(kwargs))
    if MAINTENANCE_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=MAINTENANCE_ENV_ID, entry_point=MAINTENANCE_ENTRY_POINT)
    return True


def __getattr__(name: str):
    if name == "CrossingDesignEnv":
        from .env import CrossingDesignEnv

        return CrossingDesignEnv
    if name == "CrossingMaintenanceEnv":
        from .maintenance import CrossingMaintenanceEnv

        return CrossingMaintenanceEnv
    if name == "EnvSimulator":  # deprecated in 0.2 (sim_core.Simulator's caches are bounded); warns when called
        import importlib

        return importlib.import_module(f"{__name__}.evaluate").EnvSimulator
    raise AttributeError(f"module 'crossing_env' has no attribute {name!r}")


register_envs()

__all__ = [
    "CostModel", "CrossingDesignEnv", "CrossingMaintenanceEnv", "DEFAULT_ENV_ID", "MAINTENANCE_ENV_ID", "DESIGN_MODES", "ENV_API_VERSION",
    "Design", "DesignObjective", "DesignSpace", "ENV_IDS", "EvaluationResult", "LEVERS",
    "LifecycleResult", "LifecycleSettings", "OBJECTIVES",
    "ObservationLayout", "OperatingPoint", "PAPER_STRETCH", "PassageSettings", "PassageSummary", "REFERENCE",
    "ROBUST_SET", "RewardWeights", "SHORT_STRETCH", "ScenarioDistribution", "evaluate", "evaluate_lifecycle",
    "evaluate_many", "process_simulator", "register_envs",
]  # fmt: skip

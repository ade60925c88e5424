"""Maintenance policies for ``crossing_env:CrossingMaintenance-v0``: never, fixed intervals, condition-based
thresholds, a trained stable-baselines3 model.

Every policy is a small frozen, picklable dataclass with a pure ``act(obs, info) -> action``: ``obs`` is the
env's observation as a mapping ``name -> value`` in the env's order (:func:`observation_dict`, names from
``env.unwrapped.observation_names()``: the *observed* condition, noisy and held between inspections when the
env's inspection says so), ``info`` the env's last info; the action is the env's ``MultiDiscrete`` triple
``(rail work, tamp, pads)`` — rail work 0 nothing, 1 grind, 2 weld-restore to the crossing as built (target 0);
tamp 0/1; pads 0 (these policies keep the pads).

* :class:`Never` — do nothing, ever;
* :class:`Interval` — grind every ``grind_every_mgt`` MGT of traffic since the last rail work (grinding or weld
  restoration), weld-restore every ``weld_every_mgt`` since the last weld, tamp every ``tamp_every_mgt`` since
  the last tamping (each optional; a weld due replaces a grinding due);
* :class:`Threshold` — weld-restore when the worst observed height loss (nose or wing rail) ≥ ``weld_at_mm``,
  else grind when it is ≥ ``grind_at_mm``; tamp when the observed differential settlement ≥ ``tamp_at_mm``
  (each optional);
* :class:`ModelPolicy` — a model folder of ``agents.train --env maintenance`` (``model.zip`` and the observation
  normalisation ``vecnormalize.pkl``), acting deterministically.

:func:`policy_from_file` reads a JSON file naming one of the first three with its parameters
(``{"policy": "threshold", "weld_at_mm": 4.0, "grind_at_mm": 2.0, "tamp_at_mm": 6.0}``; :meth:`to_dict` writes it)
or a model folder / ``model.zip``; :func:`policy_sha256` is the content digest that identifies such a file (a run
records it, so that a policy file edited or a model re-trained since is not taken for the same policy).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from sim_core.validate import ParameterError, require_in_range

from .rl.policy import normalisation_file

__all__ = ["Interval", "ModelPolicy", "Never", "POLICIES", "Threshold", "observation_dict", "policy_from_file",
           "policy_sha256"]

#: Tolerance [MGT] of an interval: the observation holds MGT/100 in float32 (≈ 2e-4 MGT resolution at 2000 MGT).
MGT_TOLERANCE = 1e-3
NOTHING = (0, 0, 0)


def observation_dict(names: Sequence, obs) -> dict[str, float]:
    """The observation ``obs`` as ``{name: value}`` in the env's order; ``names``: the env's
    ``observation_names()`` (tuples of name, low, high) or plain names."""
    keys = [n[0] if isinstance(n, (tuple, list)) else n for n in names]
    values = np.asarray(obs, float).ravel()
    if len(keys) != values.size:
        raise ParameterError(f"observation: {values.size} values for {len(keys)} names")
    return dict(zip(keys, (float(v) for v in values)))


def _value(obs: Mapping[str, float], name: str) -> float:
    try:
        return float(obs[name])
    except KeyError:
        raise ParameterError(f"observation has no {name!r} (a CrossingMaintenance-v0 observation as a name -> value "
                             f"mapping, observation_dict)") from None  # fmt: skip


def _optional(name: str, value, low: float, high: float, unit: str):
    return None if value is None else require_in_range(name, value, low, high, unit=unit)


@dataclass(frozen=True)
class Never:
    """Do nothing, ever (the corrective baseline: the crossing runs to failure or to the horizon)."""

    name = "never"

    def act(self, obs: Mapping[str, float], info: dict) -> tuple[int, int, int]:
        return NOTHING

    def to_dict(self) -> dict:
        return {"policy": self.name}


@dataclass(frozen=True)
class Interval:
    """Time-based maintenance: grind every ``grind_every_mgt`` MGT since the last rail work, weld-restore every
    ``weld_every_mgt`` MGT since the last weld, tamp every ``tamp_every_mgt`` MGT since the last tamping (each
    optional, at least one given; 1–2000 MGT). Reads the observation's ``mgt_since_*_100``."""

    grind_every_mgt: float | None = None
    weld_every_mgt: float | None = None
    tamp_every_mgt: float | None = None
    name = "interval"

    def __post_init__(self):
        for f in ("grind_every_mgt", "weld_every_mgt", "tamp_every_mgt"):
            _optional(f, getattr(self, f), 1.0, 2000.0, "MGT")
        if self.grind_every_mgt is None and self.weld_every_mgt is None and self.tamp_every_mgt is None:
            raise ParameterError("interval policy: give at least one of grind_every_mgt, weld_every_mgt, "
                                 "tamp_every_mgt")  # fmt: skip

    def act(self, obs: Mapping[str, float], info: dict) -> tuple[int, int, int]:
        def due(every, *elements) -> bool:
            return every is not None and min(100.0 * _value(obs, e) for e in elements) >= every - MGT_TOLERANCE

        rail = 0
        if due(self.weld_every_mgt, "mgt_since_weld_100"):
            rail = 2
        elif due(self.grind_every_mgt, "mgt_since_grind_100", "mgt_since_weld_100"):
            rail = 1
        return rail, int(due(self.tamp_every_mgt, "mgt_since_tamp_100")), 0

    def to_dict(self) -> dict:
        return {"policy": self.name, **dataclasses.asdict(self)}


@dataclass(frozen=True)
class Threshold:
    """Condition-based maintenance on the observed condition: weld-restore when the worst height loss of nose and
    wing rail ≥ ``weld_at_mm``, else grind when it is ≥ ``grind_at_mm`` (0.01–50 mm); tamp when the differential
    settlement ≥ ``tamp_at_mm`` (0.01–100 mm). Each optional, at least one given."""

    weld_at_mm: float | None = None
    grind_at_mm: float | None = None
    tamp_at_mm: float | None = None
    name = "threshold"

    def __post_init__(self):
        _optional("weld_at_mm", self.weld_at_mm, 0.01, 50.0, "mm")
        _optional("grind_at_mm", self.grind_at_mm, 0.01, 50.0, "mm")
        _optional("tamp_at_mm", self.tamp_at_mm, 0.01, 100.0, "mm")
        if self.weld_at_mm is None and self.grind_at_mm is None and self.tamp_at_mm is None:
            raise ParameterError("threshold policy: give at least one of weld_at_mm, grind_at_mm, tamp_at_mm")
        if self.weld_at_mm is not None and self.grind_at_mm is not None and self.grind_at_mm >= self.weld_at_mm:
            raise ParameterError(f"threshold policy: grind_at_mm (--grind-at-mm, {self.grind_at_mm:g} mm) must be "
                                 f"below weld_at_mm (--weld-at-mm, {self.weld_at_mm:g} mm): it would never grind")

    def act(self, obs: Mapping[str, float], info: dict) -> tuple[int, int, int]:
        worst = max(_value(obs, "nose_loss_max_mm"), _value(obs, "wing_loss_max_mm"))
        rail = 0
        if self.weld_at_mm is not None and worst >= self.weld_at_mm:
            rail = 2
        elif self.grind_at_mm is not None and worst >= self.grind_at_mm:
            rail = 1
        tamp = self.tamp_at_mm is not None and _value(obs, "settlement_differential_mm") >= self.tamp_at_mm
        return rail, int(tamp), 0

    def to_dict(self) -> dict:
        return {"policy": self.name, **dataclasses.asdict(self)}


POLICIES = {"never": Never, "interval": Interval, "threshold": Threshold}


@dataclass(frozen=True)
class ModelPolicy:
    """A trained model of ``agents.train --env maintenance``: ``path`` is its folder (``model.zip`` and
    ``vecnormalize.pkl``) or the ``model.zip``; PPO or A2C, acting deterministically on the normalised
    observation. Loaded on first use (not pickled: an unpickled copy loads it again)."""

    path: str
    name = "model"

    def __post_init__(self):
        p = Path(self.path)
        zip_ = p / "model.zip" if p.is_dir() else p
        if not zip_.is_file() or zip_.suffix != ".zip":
            raise ParameterError(f"policy {self.path}: no model.zip there (a folder of agents.train --env maintenance "
                                 f"or its model.zip)")  # fmt: skip

    @property
    def model_file(self) -> Path:
        p = Path(self.path)
        return p / "model.zip" if p.is_dir() else p

    @property
    def stats_file(self) -> Path:
        """The observation normalisation loaded with the model (:func:`agents.rl.policy.normalisation_file`)."""
        return normalisation_file(self.model_file)

    def _loaded(self):
        cache = self.__dict__.get("_cache")
        if cache is None:
            from stable_baselines3 import A2C, PPO

            classes = {"ppo": PPO, "a2c": A2C}
            try:  # the algorithm agents.train recorded beside the model, else each in turn
                algo = json.loads(self.model_file.with_name("config.json").read_text()).get("algo")
            except (OSError, ValueError, AttributeError):
                algo = None
            model = None
            for cls in ([classes[algo]] if algo in classes else []) + [PPO, A2C]:
                try:
                    model = cls.load(self.model_file, device="cpu")
                    break
                except Exception:  # noqa: BLE001 - not this algorithm's file; try the next
                    continue
            if model is None:
                raise ParameterError(f"policy {self.path}: not a stable-baselines3 PPO or A2C model")
            stats = self.stats_file
            norm = None
            if stats.exists():
                with stats.open("rb") as fh:
                    norm = pickle.load(fh)
                norm.training = False
            cache = (model, norm)
            object.__setattr__(self, "_cache", cache)
        return cache

    def check(self, observation_space, action_space) -> None:
        """Refuse a model trained on other spaces than the env's (naming both)."""
        model, _ = self._loaded()
        if model.observation_space.shape != observation_space.shape or \
                not np.array_equal(getattr(model.action_space, "nvec", None), getattr(action_space, "nvec", None)):  # fmt: skip
            raise ParameterError(f"policy {self.path}: the model was trained on observations {model.observation_space.shape} "
                                 f"and actions {getattr(model.action_space, 'nvec', model.action_space)}, the env has "
                                 f"{observation_space.shape} and {getattr(action_space, 'nvec', action_space)}")  # fmt: skip

    def act(self, obs: Mapping[str, float], info: dict) -> tuple[int, ...]:
        model, norm = self._loaded()
        o = np.fromiter(obs.values(), dtype=np.float32)
        if norm is not None:
            o = norm.normalize_obs(o).astype(np.float32)
        a, _ = model.predict(o, deterministic=True)
        return tuple(int(v) for v in np.asarray(a).ravel())

    def to_dict(self) -> dict:
        return {"policy": str(self.path)}

    def __getstate__(self):
        return {"path": self.path}

    def __setstate__(self, state):
        object.__setattr__(self, "path", state["path"])


def policy_from_dict(data: Any, where: str = "policy") -> Never | Interval | Threshold:
    """A policy from ``{"policy": name, **parameters}`` (:meth:`to_dict`); errors name ``where``."""
    if not isinstance(data, dict) or data.get("policy") not in POLICIES:
        raise ParameterError(f"{where}: a JSON object with \"policy\" one of {list(POLICIES)} and its parameters, "
                             f"got {data!r}")  # fmt: skip
    cls = POLICIES[data["policy"]]
    params = {k: v for k, v in data.items() if k != "policy"}
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(params) - set(names))
    if unknown:
        raise ParameterError(f"{where}: unknown parameter(s) {unknown} of the {data['policy']} policy (parameters: {names})")
    try:
        return cls(**params)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None


def policy_from_file(path: str | Path):
    """A policy from a JSON file (:func:`policy_from_dict`) or a trained model (a folder with ``model.zip``, or
    the ``model.zip``)."""
    p = Path(path)
    if p.is_dir() or p.suffix == ".zip":
        return ModelPolicy(str(p))
    if not p.is_file():
        raise ParameterError(f"policy {path}: no such file (never, interval, threshold, a policy JSON file or a "
                             f"model folder)")  # fmt: skip
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ParameterError(f"policy {path}: cannot read a policy JSON file ({exc})") from None
    return policy_from_dict(data, f"policy {path}")


def policy_sha256(path: str | Path) -> str:
    """The content digest (sha256, hex) of a policy file: of a JSON policy file's bytes; of a trained model (a
    folder, its ``model.zip`` or a checkpoint): of the model file and, when present, its normalisation
    (:func:`agents.rl.policy.normalisation_file`: what :class:`ModelPolicy` loads). Another digest: another
    policy (the file was edited, the model re-trained)."""
    p = Path(path)
    if p.is_dir() or p.suffix == ".zip":
        model = p / "model.zip" if p.is_dir() else p
        files = [model] + [f for f in (normalisation_file(model),) if f.is_file()]
    else:
        files = [p]
    h = hashlib.sha256()
    try:
        if len(files) == 1 and files[0] is p:
            h.update(p.read_bytes())
        else:
            for f in files:  # each file's name and length first: the model alone and model + stats differ
                data = f.read_bytes()
                h.update(f"{f.name}\0{len(data)}\0".encode())
                h.update(data)
    except OSError as exc:
        raise ParameterError(f"policy {path}: cannot read the policy file ({exc})") from None
    return h.hexdigest()

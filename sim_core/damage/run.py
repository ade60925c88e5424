""":func:`run_damage` — the damage loop to a tonnage, written as it goes, resumable — and its :class:`DamageResult`.

Files in ``out`` (:data:`DAMAGE_FILES`):

* ``config.json`` — the :class:`~sim_core.damage.loop.DamageConfig` (type-tagged: ``crossing-sim damage --config``
  and :func:`load_config` re-run it) with the package version and ``wheel_files``, the sha256 of every wheel
  profile file the traffic runs on (:func:`wheel_file_digests`);
* ``evolution.csv`` — one row per update (:data:`~sim_core.damage.loop.EVOLUTION_COLUMNS`; NaN as an empty
  field), rewritten atomically after every update;
* ``checkpoint.npz`` — the latest state (per rail ``<rail>_wear``, ``<rail>_plastic``, ``<rail>_hardening`` [m],
  float64; ``sleeper_x``, ``settlement`` [m], ``cycles``) and the rows so far as JSON, written atomically after
  every update (a few MB, whatever the number of updates), so an interrupted run loses at most the update it
  was in;
* ``history/row_NNNNN.npz`` — each row's surface once, as it is recorded: the height loss per rail (float32)
  and the settlement;
* ``surfaces.npz`` — at the end, the surfaces: per rail (``wing``, ``nose``) its grid ``<rail>_x``, ``<rail>_y``
  [m], the final ``<rail>_wear``, ``<rail>_plastic`` [m] (float64) and ``<rail>_loss_history`` (n_rows, n_x,
  n_y) [m] the height loss at every row (float32), ``sleeper_x`` [m], ``settlement`` [m],
  ``settlement_history`` (n_rows, n_s) [m], ``mgt_history``, and the tabulated surface as built and after the run
  over the grids' stretch (``surface_x``, ``surface_y``, ``surface_z_initial``, ``surface_z_final`` [m],
  ``surface_labels``);
* figures (:func:`sim_core.plotting.damage.damage_figures`) at the end.

``resume=True`` continues from ``checkpoint.npz`` after checking that the configuration is the one saved (a
field that differs is refused by name, and so is a wheel profile file whose content changed); the result equals
an uninterrupted run's (the samples are drawn per seed and update, the state is saved exactly). A folder that holds files but no damage run is refused, resumed or not.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from .. import __version__
from ..outputs import output_folder, write_atomic
from ..progress import progress_bar
from ..serialize import canonical, from_data, to_data
from ..validate import ParameterError, require_finite, require_int
from .loop import EVOLUTION_COLUMNS, RAILS, DamageConfig, DamageState, init_damage, step

__all__ = ["DAMAGE_FILES", "DamageResult", "influence_of", "load_config", "load_result", "run_damage"]

#: The files :func:`run_damage` writes (``--overwrite`` removes exactly these).
DAMAGE_FILES = ("config.json", "evolution.csv", "checkpoint.npz", "surfaces.npz", "history", "damage_*.png")


@dataclass(frozen=True, eq=False)
class DamageResult:
    """A finished (or resumed-to-the-end) damage run: its ``config``, the evolution ``rows`` (dicts of
    :data:`EVOLUTION_COLUMNS`), the final ``state``, the grids per rail, the height-loss history per rail
    ``loss_history[rail]`` (n_rows, n_x, n_y) [m], ``settlement_history`` (n_rows, n_s) [m] and ``files``
    written (empty without ``out``)."""

    config: DamageConfig
    rows: tuple
    state: DamageState
    grids: dict
    loss_history: dict
    settlement_history: np.ndarray
    files: tuple = ()

    def evolution(self) -> dict[str, np.ndarray]:
        """The rows as columns (float arrays)."""
        return {c: np.array([float(r[c]) for r in self.rows]) for c in EVOLUTION_COLUMNS}


def _fmt(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(int(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    v = float(v)
    return "" if math.isnan(v) else repr(v)


def write_evolution(path: Path, rows) -> None:
    """``evolution.csv``: a header of :data:`EVOLUTION_COLUMNS`, one line per row (NaN as an empty field)."""
    text = ",".join(EVOLUTION_COLUMNS) + "\n" + "".join(",".join(_fmt(r[c]) for c in EVOLUTION_COLUMNS) + "\n"
                                                       for r in rows)  # fmt: skip
    write_atomic(path, text)


def _json_rows(rows) -> str:
    return json.dumps([{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
                       for r in rows], allow_nan=False)  # fmt: skip


def _rows_from_json(text: str) -> list[dict]:
    return [{k: (math.nan if v is None else v) for k, v in r.items()} for r in json.loads(text)]


def _final_surfaces(config: DamageConfig, state: DamageState) -> dict:
    """The tabulated rail surface as built and after ``state`` over the damage grids' stretch: ``surface_x``
    (rows), ``surface_y`` [m], ``surface_z_initial``, ``surface_z_final`` [m] (n_rows, n_y), ``surface_labels``."""
    from ..geometry.surfaces import build_surface
    from .loop import surface_of

    before = build_surface(config.rail_surface, config.layout, config.wing_design, config.nose_design)
    after = build_surface(surface_of(config, state), config.layout, config.wing_design, config.nose_design)
    grids = config.grids().values()
    lo, hi = min(g.x_extent[0] for g in grids), max(g.x_extent[1] for g in grids)
    rows = after.x_rows[(after.x_rows >= lo) & (after.x_rows <= hi)]
    z0 = np.array([before.profile(x)[1] for x in rows])
    _, z1, labels = (np.array(a) for a in zip(*(after.profile(x) for x in rows)))
    return {"surface_x": rows, "surface_y": after.y, "surface_z_initial": z0, "surface_z_final": z1,
            "surface_labels": labels}  # fmt: skip


def _write_state(folder: Path, state: DamageState, rows, done: bool) -> None:
    """``checkpoint.npz``: the state and the rows (module docstring)."""
    arrays = {"sleeper_x": state.sleeper_x, "settlement": state.settlement, "cycles": state.cycles,
              "state_mgt": np.array(state.mgt), "state_update": np.array(state.update), "done": np.array(done),
              "rows_json": np.array(_json_rows(rows)), "crossing_sim_version": np.array(__version__)}  # fmt: skip
    for name in RAILS:
        arrays[f"{name}_wear"], arrays[f"{name}_plastic"] = state.wear[name], state.plastic[name]
        arrays[f"{name}_hardening"] = state.hardening[name]
    write_atomic(folder / "checkpoint.npz", lambda fh: np.savez(fh, **arrays))


def _write_history_row(folder: Path, index: int, state: DamageState) -> None:
    """``history/row_NNNNN.npz``: the surface of row ``index`` (module docstring)."""
    (folder / "history").mkdir(exist_ok=True)
    arrays = {f"{n}_loss": state.height_loss(n).astype(np.float32) for n in RAILS}
    arrays.update(settlement=state.settlement, mgt=np.array(state.mgt))
    write_atomic(folder / "history" / f"row_{index:05d}.npz", lambda fh: np.savez(fh, **arrays))


def _read_history(folder: Path, n_rows: int) -> tuple[dict, list]:
    history, settle = {n: [] for n in RAILS}, []
    for k in range(n_rows):
        f = folder / "history" / f"row_{k:05d}.npz"
        try:
            with np.load(f, allow_pickle=False) as z:
                for n in RAILS:
                    history[n].append(np.array(z[f"{n}_loss"]))
                settle.append(np.array(z["settlement"]))
        except (OSError, KeyError, ValueError) as exc:
            raise ParameterError(f"{folder}: the history of row {k} is missing or damaged ({f.name}: {exc})") from None
    return history, settle


def _write_surfaces(folder: Path, config: DamageConfig, state: DamageState, rows, history, settle) -> None:
    """``surfaces.npz`` at the end of the run (module docstring)."""
    arrays = {"sleeper_x": state.sleeper_x, "settlement": state.settlement,
              "settlement_history": np.array(settle, dtype=float).reshape(len(settle), state.sleeper_x.size),
              "mgt_history": np.array([r["mgt"] for r in rows], float),
              "crossing_sim_version": np.array(__version__)}  # fmt: skip
    for name, g in config.grids().items():
        arrays[f"{name}_x"], arrays[f"{name}_y"] = g.x, g.y
        arrays[f"{name}_wear"], arrays[f"{name}_plastic"] = state.wear[name], state.plastic[name]
        arrays[f"{name}_loss_history"] = (np.array(history[name], dtype=np.float32) if history[name] else
                                          np.zeros((0, g.x.size, g.y.size), np.float32))  # fmt: skip
    arrays.update(_final_surfaces(config, state))
    write_atomic(folder / "surfaces.npz", lambda fh: np.savez(fh, **arrays))


def wheel_file_digests(config: DamageConfig) -> dict:
    """sha256 (hex) of every wheel profile file the traffic runs on, by its path (registered wheels have none):
    a run's ``config.json`` records them, and ``--resume`` refuses a file whose content has changed since (the
    configuration names the file, not what is in it)."""
    import hashlib

    out = {}
    for c in config.traffic.classes:
        for w, _ in c.wheels:
            if w not in out and Path(w).is_file():
                try:
                    out[w] = hashlib.sha256(Path(w).read_bytes()).hexdigest()
                except OSError as exc:
                    raise ParameterError(f"traffic wheel {w}: cannot read the profile file ({exc})") from None
    return out


def _config_payload(config: DamageConfig) -> dict:
    return {"config": to_data(config), "wheel_files": wheel_file_digests(config), "crossing_sim_version": __version__}


def load_config(path: str | os.PathLike) -> DamageConfig:
    """The :class:`DamageConfig` saved in a run's ``config.json`` (or a file of the same form)."""
    p = Path(path)
    try:
        data = json.loads(p.read_text())
        cfg = data["config"]
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise ParameterError(f"--config {p}: not the config.json of a crossing-sim damage run ({exc})") from None
    return from_data(cfg, DamageConfig)


def _differences(a, b, path: str = "config") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _differences(a.get(k), b.get(k), f"{path}.{k}")
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in _differences(x, y, f"{path}[{i}]")]
    return [] if a == b else [path]


def _simulator():
    from ..simulator import Simulator

    return Simulator()


def influence_of(config: DamageConfig, simulator):
    """The sleepers' ballast influence (:func:`~sim_core.damage.ballast.ballast_influence`) of the track model of
    ``config`` (its pads), or None when the configuration has no settlement law."""
    if config.settlement is None:
        return None
    from .ballast import ballast_influence

    c0 = config.traffic.classes[0]
    track = simulator.track(config.scenario(c0, c0.wheels[0][0], 0.0, config.rail_surface))
    return ballast_influence(track)


_WORKER_SIM = None  # the Simulator of a worker process (its caches serve every passage the worker runs)


def _init_worker() -> None:
    global _WORKER_SIM
    from ..simulator import Simulator

    _WORKER_SIM = Simulator(notices=False)


def _pool_passage(task):
    from .loop import simulate_passage

    return simulate_passage(task[0], _WORKER_SIM, *task[1:])


def run_damage(config: DamageConfig | None = None, *, out: str | os.PathLike | None = None, resume: bool = False,
               overwrite: bool = False, simulator=None, progress: bool = False, figures: bool = True,
               workers: int = 1, sections=None, on_update: Callable[[dict], None] | None = None) -> DamageResult:  # fmt: skip
    """Run the damage loop of ``config`` (default :class:`DamageConfig`) to its tonnage.

    ``out``: the results folder (module docstring; a folder holding results is refused unless ``overwrite``,
    which removes this command's files first, or ``resume``, which continues the run saved there — a folder with
    files but no run in it is refused either way); ``simulator``: a :class:`~sim_core.Simulator` to share models
    with; ``progress``: a bar over the tonnage on stderr; ``figures``: write the figures at the end, with the
    cross-sections at ``sections`` (track positions [m]; None: chosen where the rails lost most);
    ``workers``: processes that simulate an update's passages side by side (the result is the same for any
    number, tested); ``on_update``: called with each row as it is recorded (after its checkpoint)."""
    config = DamageConfig() if config is None else config
    require_int("workers", workers, minimum=1)
    if not isinstance(config, DamageConfig):
        raise ParameterError(f"run_damage: config must be a DamageConfig, got {type(config).__name__}")
    if overwrite and resume:
        raise ParameterError("overwrite and resume exclude each other (--overwrite replaces a run, --resume continues it)")
    if sections is not None:
        sections = tuple(require_finite(f"sections[{k}]", v) for k, v in enumerate(sections))
    if out is None:
        if resume:
            raise ParameterError("run_damage: resume needs out (the folder of the run to continue)")
        return _loop(config, None, simulator or _simulator(), progress, figures, on_update, workers, sections,
                     resume=False)  # fmt: skip
    if resume:
        _check_resumable(Path(out).expanduser())
    with output_folder(out, overwrite=overwrite, resume=resume, files=DAMAGE_FILES) as folder:
        return _loop(config, folder, simulator or _simulator(), progress, figures, on_update, workers, sections,
                     resume=resume)  # fmt: skip


def _check_resumable(folder: Path) -> None:
    """A folder to resume: it must exist (:func:`output_folder` says so) and, if it holds anything, a damage run."""
    if folder.is_dir() and any(folder.iterdir()) and not (folder / "config.json").is_file():
        names = ", ".join(sorted(p.name for p in folder.iterdir())[:4])
        raise ParameterError(f"--resume: {folder} holds files ({names}) but no crossing-sim damage run (no "
                             "config.json); choose the run's folder or another --out")  # fmt: skip


def _resume(config: DamageConfig, folder: Path):
    try:
        saved = json.loads((folder / "config.json").read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ParameterError(f"--resume: cannot read {folder / 'config.json'} ({exc})") from None
    diff = _differences(canonical(to_data(config)), canonical(saved.get("config") if isinstance(saved, dict) else None))
    if diff:
        raise ParameterError(f"--resume: the configuration differs from the one saved in {folder / 'config.json'} "
                             f"in {', '.join(diff[:6])}{' ...' if len(diff) > 6 else ''} (run it with the saved "
                             "configuration, --config, or start a new run)")  # fmt: skip
    recorded = saved.get("wheel_files") if isinstance(saved, dict) else None
    if isinstance(recorded, dict):  # (a run saved before the digests were recorded has none to compare)
        now = wheel_file_digests(config)
        changed = [f"{w} (sha256 {d[:12]}… saved, {now.get(w, 'no file')[:12]}… now)" for w, d in recorded.items()
                   if now.get(w) != d]  # fmt: skip
        if changed:
            raise ParameterError(f"--resume: the wheel profile file(s) {'; '.join(changed)} changed since the run in "
                                 f"{folder} started; restore them or start a new run")  # fmt: skip
    ck = folder / "checkpoint.npz"
    if not ck.is_file():
        return None
    try:
        with np.load(ck, allow_pickle=False) as z:
            rows = _rows_from_json(str(z["rows_json"]))
            wear = {n: np.array(z[f"{n}_wear"]) for n in RAILS}
            plastic = {n: np.array(z[f"{n}_plastic"]) for n in RAILS}
            hardening = {n: np.array(z[f"{n}_hardening"]) for n in RAILS}
            state = DamageState(int(z["state_update"]), float(z["state_mgt"]), wear, plastic,
                                np.array(z["sleeper_x"]), np.array(z["settlement"]), np.array(z["cycles"]),
                                hardening)  # fmt: skip
            done = bool(z["done"])
    except (OSError, KeyError, ValueError) as exc:
        raise ParameterError(f"--resume: {ck} is damaged ({exc})") from None
    missing = [c for c in EVOLUTION_COLUMNS if rows and c not in rows[0]]
    if missing:
        raise ParameterError(f"{ck} was written by an older crossing-sim whose rows lack {missing}: it cannot be "
                             f"continued or read; run it again into another folder (or remove {folder})")  # fmt: skip
    history, settle = _read_history(folder, len(rows))
    return state, rows, history, settle, done


def _check_window(config: DamageConfig, sleeper_x: np.ndarray) -> None:
    """The settlement window must fit the track model's sleepers (refused before the first update, naming it)."""
    from .ballast import settlement_irregularity

    if config.settlement is None or not sleeper_x.size:
        return
    lo, hi = config.settlement_window_m
    inside = np.flatnonzero((sleeper_x >= lo) & (sleeper_x <= hi))
    probe = np.zeros(sleeper_x.size)
    if inside.size:
        probe[inside[inside.size // 2]] = 1e-3
    try:
        settlement_irregularity(sleeper_x, probe, x_range=config.settlement_window_m)
    except ParameterError as exc:
        raise ParameterError(f"DamageConfig.settlement_window_m = {config.settlement_window_m} does not fit the "
                             f"track model's sleepers ({sleeper_x[0]:.2f}–{sleeper_x[-1]:.2f} m): {exc}") from None


def _loop(config, folder, simulator, progress, figures, on_update, workers, sections, *, resume) -> DamageResult:
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(max_workers=workers, initializer=_init_worker) if workers > 1 else None
    try:
        return _run_loop(config, folder, simulator, progress, figures, on_update, pool, sections, resume=resume)
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)


def _run_loop(config, folder, simulator, progress, figures, on_update, pool, sections, *, resume) -> DamageResult:
    from ..threads import single_threaded_blas

    map_passages = (lambda tasks: pool.map(_pool_passage, tasks)) if pool is not None else None
    influence = influence_of(config, simulator)
    sleeper_x = influence.sleeper_x if influence is not None else np.zeros(0)
    _check_window(config, sleeper_x)
    state, rows, history, settle, done = init_damage(config, sleeper_x), [], {n: [] for n in RAILS}, [], False
    if folder is not None:
        loaded = _resume(config, folder) if resume and (folder / "config.json").is_file() else None
        if loaded is not None:
            state, rows, history, settle, done = loaded
            write_evolution(folder / "evolution.csv", rows)  # the checkpoint's rows: a torn last write is mended
        else:
            write_atomic(folder / "config.json", json.dumps(_config_payload(config), indent=2, allow_nan=False))
    total = max(int(math.ceil(config.mgt * 100)), 1)  # the bar counts 0.01 MGT
    with progress_bar(total, f"damage {config.mgt:g} MGT", progress) as bar, single_threaded_blas():
        bar.update(int(round(state.mgt * 100)))
        while not done:
            new, row, _ = step(config, state, simulator, influence, map_passages=map_passages)
            if folder is not None:
                _write_history_row(folder, len(rows), state)
            rows.append(row)
            for n in RAILS:
                history[n].append(state.height_loss(n).astype(np.float32))
            settle.append(state.settlement.copy())
            done = row["step_mgt"] == 0.0
            if folder is not None:
                _write_state(folder, new, rows, done)
                write_evolution(folder / "evolution.csv", rows)
            bar.update(int(round(new.mgt * 100)) - int(round(state.mgt * 100)))
            bar.set_postfix_str(f"{new.mgt:.2f} MGT, nose -{row['nose_height_loss_m'] * 1e3:.2f} mm, "
                                f"impact {row['impact_load_N'] / 1e3:.0f} kN")  # fmt: skip
            state = new
            if on_update is not None:
                on_update(row)
    files: list[Path] = []
    if folder is not None:
        _write_surfaces(folder, config, state, rows, history, settle)
        files = [folder / "config.json", folder / "evolution.csv", folder / "checkpoint.npz", folder / "surfaces.npz"]
        if figures:
            from ..plotting.damage import damage_figures

            files += damage_figures(load_result(folder), folder, sections=sections)
    return DamageResult(config, tuple(rows), state, config.grids(),
                        {n: np.array(history[n]) for n in RAILS}, np.array(settle), tuple(files))  # fmt: skip


def load_result(folder: str | os.PathLike) -> DamageResult:
    """The :class:`DamageResult` of a run's folder (its config.json, checkpoint.npz and history; an unfinished
    run gives the rows so far)."""
    folder = Path(folder)
    config = load_config(folder / "config.json")
    loaded = _resume(config, folder)
    if loaded is None:
        raise ParameterError(f"{folder}: no checkpoint.npz (the run has not finished an update)")
    state, rows, history, settle, _ = loaded
    return DamageResult(config, tuple(rows), state, config.grids(), {n: np.array(history[n]) for n in RAILS},
                        np.array(settle), ())  # fmt: skip

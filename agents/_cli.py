"""What the agents' command lines share: the simulation arguments, config-from-arguments, error handling."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from crossing_env.levers import DESIGN_MODES, resolve_mode
from sim_core.cli import HelpFormatter, describe, name_flags, option_names
from sim_core.fidelity import FIDELITY
from sim_core.validate import ParameterError, require_choice, require_int

DESIGNS = tuple(DESIGN_MODES)  # the named lever combinations (crossing_env.levers)
STRETCH_NAMES = ("paper", "short")
SCENARIO_HELP = {"random": "one drawn per episode from the traffic mix", "reference": "the paper's reference case",
                 "robust": "the 9 passages of crossing_env.ROBUST_SET"}  # fmt: skip


def add_simulation_arguments(ap: argparse.ArgumentParser, *, scenarios: Sequence[str], default_scenarios: str,
                             design: bool = True) -> None:  # fmt: skip
    """--design, --seed, --scenarios, --fidelity, --stretch, --n-control (defaults: the env's)."""
    if design:
        ap.add_argument("--design", default="wing_rail", choices=DESIGNS,
                        help="the design levers: wing-rail heights, nose-top heights, rail-pad stiffness "
                             "or a combination (crossing_env.levers)")  # fmt: skip
    ap.add_argument("--seed", type=int, default=0, help="random seed (same seed, same run)")
    ap.add_argument("--scenarios", default=default_scenarios, choices=tuple(scenarios),
                    help="operating points scored: " + "; ".join(f"{s} = {SCENARIO_HELP[s]}" for s in scenarios))
    ap.add_argument("--fidelity", default="default", choices=sorted(FIDELITY),
                    help="numerical preset of every passage (sim_core.FIDELITY)")
    ap.add_argument("--stretch", default="paper", choices=STRETCH_NAMES,
                    help="simulated stretch: paper = 37.2-57.2 m, short = 45-50 m")
    ap.add_argument("--n-control", type=int, default=6,
                    help="control points of each height profile (wing rail, nose top)")
    if design:
        ap.add_argument("--precompute-pads", action="store_true",
                        help="first analyse the track at every pad level into the disk cache (pad designs only; "
                             "python -m crossing_env.precompute)")  # fmt: skip


def validate_simulation_fields(cfg, scenarios: Sequence[str], design: bool = True) -> None:
    """Validate the fields :func:`add_simulation_arguments` fills (``design``, ``seed``, ``scenarios``,
    ``fidelity``, ``stretch``, ``n_control``) on a config dataclass; errors name the field."""
    if design:
        require_choice("design", cfg.design, DESIGNS)
    require_int("seed", cfg.seed, minimum=0)
    require_choice("scenarios", cfg.scenarios, tuple(scenarios))
    require_choice("fidelity", cfg.fidelity, tuple(sorted(FIDELITY)))
    require_choice("stretch", cfg.stretch, STRETCH_NAMES)
    require_int("n_control", cfg.n_control, minimum=1)


def precompute_pads_if_asked(cfg, workers: int):
    """With ``cfg.precompute_pads`` and a design that has the pad lever, analyse the track at every pad level of
    the env's default design space at ``cfg.fidelity`` with ``workers`` processes before the run
    (:mod:`crossing_env.precompute`); returns its per-level results, or None when nothing was asked or needed."""
    if not getattr(cfg, "precompute_pads", False) or "pad_stiffness" not in resolve_mode(cfg.design):
        return None
    from crossing_env import precompute

    return precompute.precompute_pad_levels(precompute.PadPrecomputeConfig(fidelity=cfg.fidelity, workers=workers))


def config_from_args(cls, args: argparse.Namespace, **values: Any):
    """The config dataclass ``cls`` from the parsed arguments of the same names (plus ``values``)."""
    names = {f.name for f in dataclasses.fields(cls)}
    return cls(**{**{k: v for k, v in vars(args).items() if k in names}, **values})


def comma_list(choices: Sequence[str] | None = None, item: Callable = str) -> Callable[[str], str]:
    """An argparse ``type=`` for a comma-separated list: every item converts with ``item`` and, with ``choices``,
    is one of them; the string is returned as given (empty = none). A bad item is refused naming the flag."""

    def check(text: str) -> str:
        for v in (v.strip() for v in text.split(",") if v.strip()):
            try:
                item(v)
            except ValueError:
                raise argparse.ArgumentTypeError(f"{v!r} is not a valid {item.__name__}") from None
            if choices is not None and v not in choices:
                raise argparse.ArgumentTypeError(f"invalid choice {v!r} (choose from {', '.join(choices)})")
        return text

    check.__name__ = "comma-separated list"
    return check


def new_parser(prog: str, doc: str | None) -> argparse.ArgumentParser:
    """A command line's parser: ``doc`` (its module docstring) as the description, every default in the help."""
    return argparse.ArgumentParser(prog=prog, description=describe(doc), formatter_class=HelpFormatter)



# ---- results folder, re-runs, interruption (issue 16) -------------------------------------------------------


class RunFailed(RuntimeError):
    """A run stopped by a failure after it had started; the message says what was kept (exit status 1)."""


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by SIGINT (Ctrl-C); the message says what was kept (exit status 130)."""


def add_output_arguments(ap: argparse.ArgumentParser, *, resume: bool = False, quiet: bool = False) -> None:
    """The results-folder flags: --overwrite, --config FILE, and with ``resume`` --resume DIR, with ``quiet``
    --quiet (one group, so that the other flags' help stays apart)."""
    g = ap.add_argument_group("results folder and re-runs")
    g.add_argument("--overwrite", action="store_true",
                   help="replace the results in an existing non-empty --out folder (default: refuse)")  # fmt: skip
    g.add_argument("--config", default=None, metavar="FILE",
                   help="re-run the configuration saved in FILE (a run's config.json); flags given beside it override "
                        "its values (default: none, the flags alone)")  # fmt: skip
    if resume:
        g.add_argument("--resume", default=None, metavar="DIR",
                       help="continue the interrupted run in DIR (its config.json and history.csv) to the same "
                            "history as an uninterrupted run; flags given beside it must agree with DIR/config.json (default: a "
                            "new run)")  # fmt: skip
    if quiet:
        g.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def read_saved_config(path: str | Path, cls, flag: str = "--config") -> dict:
    """The fields of a saved ``config.json`` of the dataclass ``cls``; unknown fields are refused by name."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ParameterError(f"{flag} {path}: cannot read a saved configuration ({exc})") from None
    if not isinstance(data, dict):
        raise ParameterError(f"{flag} {path}: a saved configuration is a JSON object, got {type(data).__name__}")
    data.pop("__type__", None)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise ParameterError(f"{flag} {path}: unknown field(s) {unknown} for {cls.__name__} (fields: {names})")
    return data


def parse_arguments(parser: argparse.ArgumentParser, argv, cls=None, inverse: Mapping[str, str] | None = None,
                    convert: Mapping[str, Callable] | None = None) -> argparse.Namespace:  # fmt: skip
    """Parse ``argv``; with ``--config FILE`` (or ``--resume DIR``: ``DIR/config.json``) the saved fields of
    ``cls`` are the defaults — required flags become optional — and the flags given override them. ``inverse``
    maps a config field to the ``store_true`` flag that negates it (``{"plots": "no_plots"}``), ``convert`` a
    field to the function turning its saved value into the flag's (``{"seeds": ",".join}``). Saved fields with
    no flag are set on the namespace as they are; ``args.saved_fields`` holds every saved field as it was read
    (a config that derives a field from another can tell a flag's override). Errors raise :class:`ParameterError`."""
    dests = {a.dest for a in parser._actions}
    pre = argparse.ArgumentParser(add_help=False)
    for flag in ("config", "resume"):
        if flag in dests:
            pre.add_argument(f"--{flag}", default=None)
    known, _ = pre.parse_known_args(argv)
    known.config, known.resume = getattr(known, "config", None), getattr(known, "resume", None)
    if cls is None or (known.config is None and known.resume is None):
        return parser.parse_args(argv)
    saved = {}
    if known.resume is not None:
        cfg_file = Path(known.resume) / "config.json"
        if not cfg_file.is_file():
            raise ParameterError(f"--resume {known.resume}: no config.json there (not a results folder)")
        saved.update(read_saved_config(cfg_file, cls, "--resume"))
        saved["out"] = str(known.resume)
    if known.config is not None:
        saved.update(read_saved_config(known.config, cls))
    inverse, convert = dict(inverse or {}), dict(convert or {})
    by_dest = {a.dest: a for a in parser._actions}
    extra = {}
    for name, value in saved.items():
        if name in convert:
            value = convert[name](value)
        if name in inverse and inverse[name] in by_dest:
            by_dest[inverse[name]].default = not value
        elif name in by_dest:
            by_dest[name].default = value
            by_dest[name].required = False
        else:
            extra[name] = value
    args = parser.parse_args(argv)
    for name, value in extra.items():
        setattr(args, name, value)
    args.saved_fields = dict(saved)
    if known.resume is not None and getattr(args, "out", known.resume) != str(known.resume):
        raise ParameterError(f"--resume {known.resume} continues the run in that folder; --out {args.out} differs")
    return args


def run_main(prog: str, parser: argparse.ArgumentParser, argv, make_config: Callable, run: Callable,
             report: Callable[[Any, Any], str], errors: tuple = (ParameterError,), *, config_cls=None,
             inverse: Mapping[str, str] | None = None, convert: Mapping[str, Callable] | None = None,
             options: Callable[[argparse.Namespace], dict] | None = None) -> int:  # fmt: skip
    """Parse (:func:`parse_arguments`: ``--config`` / ``--resume`` when ``config_cls`` is given), build the
    config, run it with ``options(args)`` as keywords (default: ``overwrite``); invalid input or an unusable
    results folder → a message naming the flag or field on stderr and exit status 2; :class:`RunFailed` →
    its message, 1; SIGINT → its message, 130."""
    try:
        args = parse_arguments(parser, argv, config_cls, inverse, convert)
        cfg = make_config(args)
        kwargs = options(args) if options is not None else {"overwrite": bool(getattr(args, "overwrite", False))}
        result = run(cfg, **kwargs)
    except errors as exc:
        print(f"{parser.prog}: error: {name_flags(str(exc), option_names(parser))}", file=sys.stderr)
        return 2
    except RunFailed as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        print(f"{parser.prog}: interrupted{': ' + str(exc) if str(exc) else ''}", file=sys.stderr)
        return 130
    print(report(cfg, result))
    return 0


# ---- the maintenance env's settings (issue 18: agents.maintain, agents.train --env maintenance) ---------------

@dataclasses.dataclass(frozen=True)
class MaintenanceEnvFields:
    """The maintenance env's settings as config fields — the base of every config that makes the env
    (``agents.maintain``, ``agents.train --env maintenance``, the baseline study): :func:`add_maintenance_arguments`
    fills them, :func:`validate_maintenance_fields` checks them, :func:`maintenance_env_kwargs` turns them into the
    env's arguments. Defaults: the env's (fidelity, not here, is each config's own)."""

    step_mgt: float = 5.0
    horizon_mgt: float = 300.0
    samples: int = 4
    max_updates: int = 2
    max_change_mm: float = 0.5
    inspection_interval: int = 1
    height_noise_mm: float = 0.0
    settlement_noise_mm: float = 0.0
    impact_noise: float = 0.0
    pad_levels_kn_mm: tuple = (60.0, 120.0, 240.0)


#: The config fields :func:`add_maintenance_arguments` fills, with their defaults (:class:`MaintenanceEnvFields`).
MAINTENANCE_FIELDS = {f.name: f.default for f in dataclasses.fields(MaintenanceEnvFields)}


def add_maintenance_arguments(ap: argparse.ArgumentParser, *, fidelity: bool = True) -> None:
    """The maintenance env's flags (``crossing_env:CrossingMaintenance-v0``; defaults: the env's), in one group:
    --step-mgt, --horizon-mgt, --samples, --max-updates, --max-change-mm, --inspection-interval, --height-noise,
    --settlement-noise, --impact-noise and, with ``fidelity``, --fidelity (default fast)."""
    g = ap.add_argument_group("maintenance env (crossing_env:CrossingMaintenance-v0)")
    d = MAINTENANCE_FIELDS
    g.add_argument("--step-mgt", type=float, default=d["step_mgt"], help="traffic per env step [MGT]")
    g.add_argument("--horizon-mgt", type=float, default=d["horizon_mgt"], help="episode horizon [MGT]")
    g.add_argument("--samples", type=int, default=d["samples"],
                   help="sampled passages per damage update (at least one per traffic class)")
    g.add_argument("--max-updates", type=int, default=d["max_updates"], help="damage-loop updates per env step at most")
    g.add_argument("--max-change-mm", type=float, default=d["max_change_mm"],
                   help="largest height change of one damage update [mm]")
    g.add_argument("--inspection-interval", type=int, default=d["inspection_interval"],
                   help="the condition is measured every N env steps (held in between)")
    g.add_argument("--height-noise", dest="height_noise_mm", type=float, default=d["height_noise_mm"],
                   help="standard deviation of the measured height losses [mm]")
    g.add_argument("--settlement-noise", dest="settlement_noise_mm", type=float, default=d["settlement_noise_mm"],
                   help="standard deviation of the measured settlement [mm]")
    g.add_argument("--impact-noise", type=float, default=d["impact_noise"],
                   help="relative standard deviation of the measured impact ratio")
    g.add_argument("--pad-levels", dest="pad_levels_kn_mm", default=",".join(f"{v:g}" for v in d["pad_levels_kn_mm"]),
                   help="rail-pad stiffnesses a pad replacement can choose [kN/mm], comma-separated; the one "
                        "nearest the reference 120 kN/mm is installed at the start")  # fmt: skip
    if fidelity:
        g.add_argument("--fidelity", default="fast", choices=sorted(FIDELITY),
                       help="numerical preset of every passage (sim_core.FIDELITY)")


def validate_maintenance_fields(cfg) -> None:
    """Validate the fields :func:`add_maintenance_arguments` fills on a config dataclass (errors name the field,
    its range and unit; the env checks the rest of its arguments when it is made)."""
    from sim_core.validate import require_in_range

    require_in_range("step_mgt", cfg.step_mgt, 0.01, 100.0, unit="MGT")
    require_in_range("horizon_mgt", cfg.horizon_mgt, cfg.step_mgt, 2000.0, unit="MGT")
    if not 2 <= require_int("samples", cfg.samples) <= 256:
        raise ParameterError(f"samples must lie in [2, 256] passages per update (at least one per traffic class), "
                             f"got {cfg.samples}")  # fmt: skip
    require_int("max_updates", cfg.max_updates, minimum=1)
    require_in_range("max_change_mm", cfg.max_change_mm, 0.01, 5.0, unit="mm")
    require_int("inspection_interval", cfg.inspection_interval, minimum=1)
    require_in_range("height_noise_mm", cfg.height_noise_mm, 0.0, 10.0, unit="mm")
    require_in_range("settlement_noise_mm", cfg.settlement_noise_mm, 0.0, 10.0, unit="mm")
    require_in_range("impact_noise", cfg.impact_noise, 0.0, 1.0)
    require_choice("fidelity", cfg.fidelity, tuple(sorted(FIDELITY)))
    levels = cfg.pad_levels_kn_mm
    if isinstance(levels, str):
        try:
            levels = [float(v) for v in levels.split(",") if v.strip()]
        except ValueError:
            raise ParameterError(f"pad_levels_kn_mm must be comma-separated stiffnesses in kN/mm, got {levels!r}") from None
    if not isinstance(levels, (list, tuple)) or not levels:
        raise ParameterError(f"pad_levels_kn_mm must hold at least one pad stiffness in kN/mm, got {levels!r}")
    levels = tuple(require_in_range(f"pad_levels_kn_mm[{k}]", v, 10.0, 5000.0, unit="kN/mm") for k, v in enumerate(levels))
    object.__setattr__(cfg, "pad_levels_kn_mm", levels)  # the config's canonical form: a tuple of floats


def maintenance_env_kwargs(cfg) -> dict:
    """The keyword arguments of ``gymnasium.make("crossing_env:CrossingMaintenance-v0", ...)`` for a config with
    the fields of :func:`add_maintenance_arguments` (SI units: mm → m)."""
    levels = tuple(v * 1e6 for v in cfg.pad_levels_kn_mm)
    from sim_core.scenario import REFERENCE_PAD_STIFFNESS

    initial = min(range(len(levels)), key=lambda k: abs(levels[k] - REFERENCE_PAD_STIFFNESS))
    return {"pad_levels": levels, "initial_pad": initial, "step_mgt": float(cfg.step_mgt), "horizon_mgt": float(cfg.horizon_mgt), "samples": int(cfg.samples),
            "max_updates": int(cfg.max_updates), "max_change_m": cfg.max_change_mm * 1e-3, "fidelity": cfg.fidelity,
            "inspection": {"interval": int(cfg.inspection_interval), "height_sd_m": cfg.height_noise_mm * 1e-3,
                           "settlement_sd_m": cfg.settlement_noise_mm * 1e-3, "impact_sd": float(cfg.impact_noise)}}  # fmt: skip

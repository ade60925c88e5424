"""The package's conventions: one version everywhere, licence and citation files, one command family, complete
help with every default, enforced choices, errors that name the flag, the env spec's episode limit."""

from __future__ import annotations

import argparse
import io
import os
import re
import subprocess
import sys
import tomllib
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest

import sim_core
from sim_core import cli

ROOT = Path(__file__).resolve().parents[1]
PLUGINS = ("optimize", "train", "rollout", "headline")


# --------------------------------------------------------------------------------------------------- versions
def _changelog_releases() -> list[tuple[str, str]]:
    text = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    return re.findall(r"^## \[(\d+\.\d+\.\d+)\] - (\d{4}-\d{2}-\d{2})$", text, flags=re.M)


def _citation() -> dict:
    yaml = pytest.importorskip("yaml")
    return yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))


def test_one_version_in_pyproject_citation_changelog_and_both_packages():
    import crossing_env

    v = sim_core.__version__
    assert re.fullmatch(r"\d+\.\d+\.\d+", v)
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "version" in project["project"]["dynamic"] and "version" not in project["project"]
    assert project["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "sim_core.__version__"}
    cff = _citation()
    releases = _changelog_releases()
    assert releases and releases[0][0] == v, f"CHANGELOG's newest release {releases[:1]} is not {v}"
    assert str(cff["version"]) == v
    assert str(cff["date-released"]) == releases[0][1]  # released the day the changelog says
    assert [r[0] for r in releases] == sorted((r[0] for r in releases), key=lambda s: tuple(map(int, s.split("."))),
                                              reverse=True)  # fmt: skip
    assert "## [Unreleased]" in (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert crossing_env.__version__ == v
    assert all(i.endswith(f"-v{crossing_env.ENV_API_VERSION}") for i in crossing_env.ENV_IDS)


def test_installed_metadata_has_the_same_version():
    from importlib.metadata import version

    assert version("crossing-sim") == sim_core.__version__  # reinstall (pip install -e .) after a version bump


def test_version_flag_prints_the_package_version(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"crossing-sim {sim_core.__version__}"


def test_version_of_the_installed_command():
    p = subprocess.run(["crossing-sim", "--version"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.strip() == f"crossing-sim {sim_core.__version__}"


def test_licence_and_citation():
    lic = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert lic.startswith("MIT License") and "crossing-sim contributors" in lic
    assert "THE SOFTWARE IS PROVIDED \"AS IS\"" in lic
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert project["license"] == {"text": "MIT"}
    cff = _citation()
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software" and cff["license"] == "MIT"
    assert cff["authors"] == [{"name": "crossing-sim contributors"}] and cff["message"] and cff["title"]
    (paper,) = cff["references"]
    assert paper["type"] == "article" and paper["journal"] == "Journal of Sound and Vibration"
    assert [a["family-names"] for a in paper["authors"]] == ["Li", "Torstensson", "Nielsen"]
    assert (paper["year"], paper["volume"], paper["start"], paper["end"]) == (2017, 410, 318, 329)
    assert paper["title"].startswith("Simulation of vertical dynamic vehicle–track interaction in a railway crossing")
    # the package cites the same paper
    assert "J. Sound Vib. 410 (2017) 318–329" in sim_core.__doc__
    seed = ROOT.parent / "shared" / "seed" / "li_torstensson_nielsen_2017_crossing_greens_functions.txt"
    if seed.exists():  # the DOI as the paper prints it
        assert f"dx.doi.org/{paper['doi']}" in seed.read_text(encoding="utf-8")


def test_citation_is_valid_cff_1_2_0_when_a_validator_is_installed():
    pytest.importorskip("cffconvert")
    p = subprocess.run(["cffconvert", "--validate", "-i", str(ROOT / "CITATION.cff")], capture_output=True, text=True)
    assert p.returncode == 0 and "valid" in p.stdout, p.stdout + p.stderr


# ------------------------------------------------------------------------------------------ command family
def test_sim_core_cli_imports_no_agents_env_or_rl():
    code = ("import sys, sim_core.cli as c; c.build_parser(); c.plugin_commands(); "
            "bad = [m for m in ('agents', 'crossing_env', 'gymnasium', 'torch', 'stable_baselines3') "
            "if m in sys.modules]; "
            "print(bad)")  # fmt: skip
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[]"
    src = (ROOT / "sim_core" / "cli.py").read_text(encoding="utf-8")
    assert not re.search(r"^\s*(from|import) (agents|crossing_env|gymnasium|torch)", src, flags=re.M)


def test_plugin_commands_are_the_agents_mains():
    eps = cli.plugin_commands()
    assert {n: eps[n].value for n in PLUGINS} == {n: f"agents.{n}:main" for n in PLUGINS}
    help_text = cli.build_parser().format_help()
    for name, title in (("optimize", "Black-box optimisation of the crossing design"),
                        ("headline", "The project's headline study"),
                        ("train", "Reinforcement learning of crossing designs")):  # fmt: skip
        assert re.search(rf"{name}\s+{title}", help_text), help_text
        assert f"agents.{name})" in " ".join(help_text.split())


def _capture(fn, *args) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        try:
            code = fn(*args)
        except SystemExit as e:
            code = e.code
    return code, out.getvalue(), err.getvalue()


def _norm(text: str, name: str) -> str:
    """Help text without its program name (either form) and line wrapping (the usage wraps by its length)."""
    return " ".join(text.replace(f"crossing-sim {name}", "PROG").replace(f"python -m agents.{name}", "PROG").split())


@pytest.mark.parametrize("name", PLUGINS)
def test_both_forms_give_the_same_help(name):
    import importlib

    mod = importlib.import_module(f"agents.{name}")
    code_a, help_a, _ = _capture(cli.main, [name, "--help"])
    code_b, help_b, _ = _capture(mod.main, ["--help"])
    assert code_a == code_b == 0
    assert help_a.startswith(f"usage: crossing-sim {name} ") and help_b.startswith(f"usage: python -m agents.{name} ")
    assert _norm(help_a, name) == _norm(help_b, name)


@pytest.mark.parametrize("argv, flag", [
    (["optimize", "--method", "cma", "--budget", "0"], "--budget must be >= 1"),
    (["optimize", "--method", "cma", "--budget", "5", "--n-control", "0"], "--n-control must be >= 1"),
    (["rollout", "--policy", "nominal", "--episodes", "0"], "--episodes must be >= 1"),
    (["train", "--algo", "ppo", "--total-timesteps", "0"], "--total-timesteps must be >= 1"),
    (["headline", "--seeds", "1,1"], "--seeds must not repeat a seed"),
])  # fmt: skip
def test_both_forms_refuse_bad_input_alike_naming_the_flag(argv, flag, tmp_path):
    import importlib

    out = tmp_path / "run"
    argv = [*argv, "--out", str(out)]
    code_a, _, err_a = _capture(cli.main, argv)
    code_b, _, err_b = _capture(importlib.import_module(f"agents.{argv[0]}").main, argv[1:])
    assert code_a == code_b == 2
    assert err_a.startswith(f"crossing-sim {argv[0]}: error: {flag}") and flag in err_b, (err_a, err_b)
    assert err_a.replace(f"crossing-sim {argv[0]}", "P") == err_b.replace(f"python -m agents.{argv[0]}", "P")


def test_the_installed_command_runs_a_plugin(tmp_path):
    argv = ["crossing-sim", "optimize", "--method", "nelder", "--budget", "1", "--out", str(tmp_path / "o")]
    p = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "crossing-sim optimize: error: argument --method: invalid choice: 'nelder'" in p.stderr


# ------------------------------------------------------------------------------------------- help and choices
def _parsers() -> dict[str, argparse.ArgumentParser]:
    from agents import headline, maintain, optimize, rollout, train
    from crossing_env import precompute

    top = cli.build_parser()
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    out = {"crossing-sim": top}
    out.update({f"crossing-sim {n}": sub.choices[n] for n in ("simulate", "paper", "track", "geometry", "damage")})
    out.update({m.__name__: m.build_parser() for m in (optimize, train, rollout, headline, maintain)})
    out["crossing_env.precompute"] = precompute.build_parser()
    return out


PARSERS = ["crossing-sim", *(f"crossing-sim {n}" for n in ("simulate", "paper", "track", "geometry", "damage")),
           *(f"agents.{n}" for n in PLUGINS), "agents.maintain", "crossing_env.precompute"]  # every command line


def test_every_command_line_is_checked():
    assert sorted(_parsers()) == sorted(PARSERS)
    main_modules = {str(p.relative_to(ROOT).with_suffix("")).replace("/", ".")
                    for d in ("sim_core", "crossing_env", "agents") for p in (ROOT / d).rglob("*.py")
                    if "ArgumentParser(" in p.read_text(encoding="utf-8") or "new_parser(" in p.read_text(encoding="utf-8")}
    # sim_core.studies.geometry_figures is the old script form of `crossing-sim geometry`; agents._cli builds them
    assert main_modules - {"sim_core.cli", "agents._cli", "sim_core.studies.geometry_figures"} == {
        "agents.optimize", "agents.train", "agents.rollout", "agents.headline", "agents.maintain",
        "crossing_env.precompute"}
_DANGLING = re.compile(r"(,|;|\b(and|or|the|a|an|of|to|for|with|by|in|from))$")


@pytest.mark.parametrize("name", PARSERS)
def test_help_is_complete_with_defaults_and_no_markup(name):
    parser = _parsers()[name]
    text = parser.format_help()
    assert "``" not in text and not re.search(r":(class|func|meth|mod|data|attr):`", text), text
    desc = parser.description.strip()
    assert desc and desc[-1] in ".)", f"{name}: the description is cut mid-sentence: ...{desc[-60:]!r}"
    fmt = parser._get_formatter()
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._VersionAction, argparse._SubParsersAction)):
            continue
        opt = max(action.option_strings, key=len)
        assert action.help and action.help.strip(), f"{name} {opt}: no help"
        h = " ".join(action.help.split())
        assert h.count("(") == h.count(")") and h.count("[") == h.count("]"), f"{name} {opt}: {h!r}"
        assert not _DANGLING.search(h), f"{name} {opt}: help cut mid-sentence: {h!r}"
        shown = fmt._expand_help(action)
        assert opt in text and re.sub(r"\s", "", shown) in re.sub(r"\s", "", text)  # wrapping may break at a hyphen
        if action.required or action.nargs == 0:
            continue  # a required option has no default; a switch is off unless given
        assert "default" in shown, f"{name} {opt}: the default is not shown: {shown!r}"
        if action.default is not None:
            d = action.default
            d = " ".join(map(str, d)) if isinstance(d, (tuple, list)) else str(d)
            assert f"(default: {d})" in shown or "default" in action.help, f"{name} {opt}: {shown!r}"


def test_help_output_of_every_command_parses(capsys):
    """The --help text itself: every option line carries help, every optional value its default."""
    for argv in (["simulate", "--help"], ["track", "--help"], ["optimize", "--help"], ["headline", "--help"]):
        with pytest.raises(SystemExit):
            cli.main(argv)
        text = capsys.readouterr().out
        options = text.split("\noptions:\n", 1)[1]
        entries = re.split(r"\n  (?=-)", "\n" + options)[1:]
        assert len(entries) >= 5, argv
        for entry in entries:
            head, _, rest = entry.partition("  ")
            body = " ".join((rest + " " + entry.split("\n", 1)[-1] if "\n" in entry else rest).split())
            assert body, f"{argv}: {head!r} has no help"
            takes_value = bool(re.match(r"--[\w-]+ [A-Z{\[]", head))
            if takes_value and "required" not in body and not head.startswith(("--method", "--budget", "--out ",
                                                                               "--algo", "--policy", "--episodes")):
                assert "default" in body, f"{argv}: {head!r} shows no default: {body!r}"


@pytest.mark.parametrize("argv, message", [
    (["simulate", "--wheel", "S1003"], "argument --wheel: invalid choice: 'S1003'"),
    (["simulate", "--fidelity", "ultra"], "argument --fidelity: invalid choice: 'ultra'"),
    (["paper", "--fidelity", "ultra"], "argument --fidelity: invalid choice: 'ultra'"),
    (["optimize", "--method", "cma", "--budget", "2", "--out", "x", "--design", "rail"],
     "argument --design: invalid choice"),
    (["headline", "--methods", "cma,nelder"],
     "argument --methods: invalid choice 'nelder' (choose from cma, de, optuna, random)"),
    (["headline", "--algos", "ppo,dqn"], "argument --algos: invalid choice 'dqn'"),
    (["headline", "--seeds", "0,x"], "argument --seeds: 'x' is not a valid int"),
    (["headline", "--verify-fidelity", "ultra"], "argument --verify-fidelity: invalid choice: 'ultra'"),
])  # fmt: skip
def test_choices_are_enforced_from_the_registries(argv, message, capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(argv)
    assert e.value.code == 2
    assert message in capsys.readouterr().err


def test_choices_come_from_the_registries():
    from agents.optimizers import OPTIMIZERS
    from crossing_env.levers import DESIGN_MODES
    from sim_core.fidelity import FIDELITY
    from sim_core.geometry.wheels import wheel_names

    ps = _parsers()
    by = lambda p, opt: next(a for a in ps[p]._actions if opt in a.option_strings)  # noqa: E731
    assert list(by("crossing-sim simulate", "--wheel").choices) == list(wheel_names())
    for p in ("crossing-sim simulate", "crossing-sim paper", "agents.optimize", "agents.train", "agents.rollout",
              "agents.headline", "crossing_env.precompute"):  # fmt: skip
        assert sorted(by(p, "--fidelity").choices) == sorted(FIDELITY), p
    assert sorted(by("agents.optimize", "--method").choices) == sorted(OPTIMIZERS)
    assert tuple(by("agents.optimize", "--design").choices) == tuple(DESIGN_MODES)


def test_precompute_refuses_an_unknown_fidelity(capsys):
    from crossing_env import precompute

    with pytest.raises(SystemExit) as e:
        precompute.main(["--fidelity", "ultra"])
    assert e.value.code == 2 and "argument --fidelity: invalid choice: 'ultra'" in capsys.readouterr().err


# ------------------------------------------------------------------------------------- flags in error messages
@pytest.mark.parametrize("argv, message", [
    (["--speed", "500"], "--speed must lie in [1.8, 360] km/h, got 500 km/h"),
    (["--speed", "nan"], "--speed must be finite, got nan"),
    (["--pad-stiffness", "1"], "--pad-stiffness must lie in [10, 5000] kN/mm, got 1 kN/mm"),
    (["--lateral-offset", "-20"], "--lateral-offset"),
    (["--distance", "50"], "--distance must lie in [0.01, 40] m, got 50 m"),
    (["--surface-x0", "47"], "--surface-x0 and --rail-centre-y place an imported --rail-surface: give --rail-surface"),
])  # fmt: skip
def test_simulate_errors_name_the_flag_not_the_field(argv, message, tmp_path):
    out = tmp_path / "sim"
    code, _, err = _capture(cli.main, ["simulate", "--fidelity", "fast", "--out", str(out), "--no-progress", *argv])
    assert code == 2
    assert err.startswith("crossing-sim simulate: error: ") and message in err, err
    for field in ("speed_kmh", "pad_stiffness_kn_per_mm", "lateral_offset_mm", "distance_m", "Scenario.",
                  "surface_x0_m", "rail_centre_y_mm", "rail_surface "):  # fmt: skip
        assert field not in err, err


def test_track_errors_name_the_flag(tmp_path):
    code, _, err = _capture(cli.main, ["track", "--speed", "-5", "--out", str(tmp_path / "t")])
    assert code == 2 and "--speed must lie in [0, 400] km/h" in err and "speed_kmh" not in err


def test_name_flags():
    fields = {"speed_kmh": "--speed", "Scenario.distance": "--distance", "seeds": "--seeds"}
    assert cli.name_flags("speed_kmh must lie in [1.8, 360] km/h, got 500 km/h", fields) == \
        "--speed must lie in [1.8, 360] km/h, got 500 km/h"  # fmt: skip
    assert cli.name_flags("Scenario.distance must lie in [0.01, 40] m", fields) == "--distance must lie in [0.01, 40] m"
    assert cli.name_flags("seeds[1] must be >= 0, got -1", fields) == "--seeds[1] must be >= 0, got -1"
    # elsewhere in the message: the unmistakable names only; plain words and unknown fields stay as they are
    assert cli.name_flags("x and speed_kmh: give Scenario.distance", fields) == "x and --speed: give --distance"
    assert cli.name_flags("give two seeds", fields) == "give two seeds"
    assert cli.name_flags("speed must be > 0", fields) == "speed must be > 0"
    assert cli.name_flags("speed_kmhs must be > 0", fields) == "speed_kmhs must be > 0"
    ap = argparse.ArgumentParser()
    ap.add_argument("-n", "--n-control", type=int)
    assert cli.option_names(ap) == {"help": "--help", "n_control": "--n-control"}


def test_describe_removes_restructuredtext():
    doc = """Title with ``code`` and :class:`~sim_core.result.SimulationResult`.

    Reload with :meth:`~sim_core.result.SimulationResult.load`, see :mod:`crossing_env.levers` and
    :func:`crossing_env.evaluate`::

        python -m x
    """
    text = cli.describe(doc)
    assert text.startswith("Title with code and SimulationResult.")
    assert "Reload with SimulationResult.load(), see crossing_env.levers and" in text
    assert "crossing_env.evaluate():\n\n    python -m x" in text
    assert cli.summary(doc) == "Title with code and SimulationResult"
    assert cli.summary("Rates: 5 % per step. More.") == "Rates"
    assert cli.summary("A 5 % rise. More.") == "A 5 %% rise"  # escaped for argparse's help formatting


# ------------------------------------------------------------------------------------------------ env spec
def test_env_spec_states_max_episode_steps_when_horizon_above_one():
    gym = pytest.importorskip("gymnasium")
    import crossing_env

    env = gym.make(crossing_env.DEFAULT_ENV_ID, horizon=3, fidelity="fast")
    assert env.spec.max_episode_steps == 3 and env.unwrapped.spec.max_episode_steps == 3
    assert env.spec.kwargs["horizon"] == 3
    again = gym.make(env.spec)  # re-made from its spec: the same limit, as Gymnasium's TimeLimit
    assert again.spec.max_episode_steps == 3 and again.unwrapped.horizon == 3
    assert "TimeLimit" in str(again)
    one_shot = gym.make("CrossingWingRail-v1", fidelity="fast")
    assert one_shot.spec.max_episode_steps is None  # one design, terminates by itself
    for e in (env, again, one_shot):
        e.close()


@pytest.mark.parametrize("argv, flag", [(["track", "--sleepers", "50:40"], "--sleepers must be >= 52"),
                                        (["simulate", "--rail-surface", "/nonexistent.slcs"],
                                         "--rail-surface: no slices file")])  # fmt: skip
def test_errors_from_nested_fields_name_the_flag(argv, flag, tmp_path, capsys):
    assert cli.main([*argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert flag in err and "TurnoutGeometry" not in err and "SlicesSurface" not in err

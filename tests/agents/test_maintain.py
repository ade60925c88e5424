"""Maintenance baselines (issue 18, item 4): the policies' decisions, agents.maintain on a tiny env (2 steps of
10 MGT, 2 passages per update, one pad level so that no other track model is built), agents.train --env
maintenance with a few timesteps."""

from __future__ import annotations

import csv
import gc
import json
import pickle
import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from agents import maintain  # noqa: E402
from agents.maintenance_policies import (  # noqa: E402
    Interval,
    ModelPolicy,
    Never,
    Threshold,
    observation_dict,
    policy_from_file,
)
from sim_core.validate import ParameterError  # noqa: E402

TINY = ["--step-mgt", "10", "--horizon-mgt", "20", "--samples", "2", "--max-updates", "1", "--pad-levels", "120"]
#: A threshold policy that acts within the tiny episode (the wing rail loses ≈ 1.7 mm in the first 10 MGT).
ACTING = ["--policy", "threshold", "--weld-at-mm", "1.5", "--grind-at-mm", "0.5", "--tamp-at-mm", "1.0"]


def _obs(**values) -> dict:
    base = {"nose_loss_max_mm": 0.0, "wing_loss_max_mm": 0.0, "settlement_differential_mm": 0.0,
            "mgt_since_grind_100": 0.0, "mgt_since_weld_100": 0.0, "mgt_since_tamp_100": 0.0}  # fmt: skip
    return {**base, **values}


# ------------------------------------------------------------------------------------------------ policies
def test_threshold_triggers_exactly_at_its_thresholds():
    p = Threshold(weld_at_mm=4.0, grind_at_mm=2.0, tamp_at_mm=6.0)
    assert p.act(_obs(), {}) == (0, 0, 0)
    assert p.act(_obs(nose_loss_max_mm=np.nextafter(2.0, 0)), {}) == (0, 0, 0)
    assert p.act(_obs(nose_loss_max_mm=2.0), {}) == (1, 0, 0)  # grind at exactly b
    assert p.act(_obs(wing_loss_max_mm=np.nextafter(4.0, 0)), {}) == (1, 0, 0)
    assert p.act(_obs(wing_loss_max_mm=4.0, nose_loss_max_mm=1.0), {}) == (2, 0, 0)  # weld at exactly a (worst rail)
    assert p.act(_obs(settlement_differential_mm=np.nextafter(6.0, 0)), {}) == (0, 0, 0)
    assert p.act(_obs(settlement_differential_mm=6.0, nose_loss_max_mm=5.0), {}) == (2, 1, 0)
    assert Threshold(tamp_at_mm=1.0).act(_obs(nose_loss_max_mm=40.0, settlement_differential_mm=1.0), {}) == (0, 1, 0)


def test_interval_acts_at_its_mgt_read_from_the_float32_observation():
    p = Interval(grind_every_mgt=30.0, weld_every_mgt=70.0, tamp_every_mgt=50.0)
    f32 = lambda mgt: float(np.float32(mgt / 100.0))  # noqa: E731  (0.7 -> 0.69999999 in float32)
    assert p.act(_obs(mgt_since_grind_100=f32(20), mgt_since_weld_100=f32(20), mgt_since_tamp_100=f32(20)), {}) == (0, 0, 0)
    assert p.act(_obs(mgt_since_grind_100=f32(30), mgt_since_weld_100=f32(30), mgt_since_tamp_100=f32(30)), {}) == (1, 0, 0)
    # grinding counts from the last rail work: a weld 10 MGT ago postpones it
    assert p.act(_obs(mgt_since_grind_100=f32(60), mgt_since_weld_100=f32(10), mgt_since_tamp_100=f32(10)), {}) == (0, 0, 0)
    assert p.act(_obs(mgt_since_grind_100=f32(70), mgt_since_weld_100=f32(70), mgt_since_tamp_100=f32(50)), {}) == (2, 1, 0)
    assert p.act(_obs(mgt_since_grind_100=f32(69), mgt_since_weld_100=f32(69), mgt_since_tamp_100=f32(49)), {}) == (1, 0, 0)
    assert Never().act(_obs(nose_loss_max_mm=49.0, mgt_since_weld_100=20.0), {}) == (0, 0, 0)


def test_policies_refuse_bad_parameters_naming_field_and_range():
    with pytest.raises(ParameterError, match=r"weld_at_mm must lie in \[0.01, 50\] mm, got 0 mm"):
        Threshold(weld_at_mm=0.0)
    with pytest.raises(ParameterError, match="at least one of weld_at_mm"):
        Threshold()
    with pytest.raises(ParameterError, match=r"tamp_every_mgt must lie in \[1, 2000\] MGT"):
        Interval(tamp_every_mgt=0.5)
    with pytest.raises(ParameterError, match="has no 'wing_loss_max_mm'"):
        Threshold(weld_at_mm=3.0).act({"nose_loss_max_mm": 1.0}, {})
    with pytest.raises(ParameterError, match=r"grind_at_mm \(--grind-at-mm, 3 mm\) must be below weld_at_mm"):
        Threshold(weld_at_mm=2.0, grind_at_mm=3.0)


def test_study_refuses_training_on_the_evaluation_episodes():
    from agents.maintenance_study import BaselinesConfig

    with pytest.raises(ParameterError, match=r"train_seeds \[0, 1001\] overlap the evaluation seeds 1000–1002"):
        BaselinesConfig(train_seeds=(0, 1001))


def test_policy_files_and_pickling(tmp_path):
    p = Threshold(weld_at_mm=4.0, tamp_at_mm=6.0)
    f = tmp_path / "p.json"
    f.write_text(json.dumps(p.to_dict()))
    assert policy_from_file(f) == p and pickle.loads(pickle.dumps(p)) == p
    f.write_text(json.dumps({"policy": "interval", "grind_every_mgt": 20, "weld_every": 3}))
    with pytest.raises(ParameterError, match=r"unknown parameter\(s\) \['weld_every'\] of the interval policy"):
        policy_from_file(f)
    with pytest.raises(ParameterError, match="no model.zip there"):
        policy_from_file(tmp_path)
    assert observation_dict([("a", 0, 1), ("b", 0, 1)], np.float32([1, 2])) == {"a": 1.0, "b": 2.0}


# ------------------------------------------------------------------------------------------- agents.maintain
def _maintain(tmp_path: Path, name: str, *args: str) -> tuple[int, str, Path]:
    import io
    from contextlib import redirect_stderr, redirect_stdout

    out = tmp_path / name
    err = io.StringIO()
    with redirect_stderr(err), redirect_stdout(io.StringIO()):
        code = maintain.main([*args, "--out", str(out), "--quiet"])
    return code, err.getvalue(), out


def _rows(path: Path) -> list[dict]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def _strip_time(rows):
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]


@pytest.fixture(scope="module")
def two_episodes(tmp_path_factory) -> Path:
    code, err, out = _maintain(tmp_path_factory.mktemp("maintain"), "run", *ACTING, "--episodes", "2", "--seed", "7",
                               *TINY)  # fmt: skip
    assert code == 0, err
    return out


def test_maintain_writes_episodes_consistent_with_the_env(two_episodes):
    import gymnasium as gym

    rows = _rows(two_episodes / "episodes.csv")
    assert tuple(rows[0]) == maintain.COLUMNS and [int(r["seed"]) for r in rows] == [7, 8]
    cfg = json.loads((two_episodes / "config.json").read_text())
    assert cfg["policy"] == "threshold" and cfg["weld_at_mm"] == 1.5 and cfg["pad_levels_kn_mm"] == [120.0]
    env = gym.make("crossing_env:CrossingMaintenance-v0", **maintain.maintenance_env_kwargs(maintain.MaintainConfig(**cfg)))
    policy = Threshold(weld_at_mm=1.5, grind_at_mm=0.5, tamp_at_mm=1.0)
    for r in rows:
        parts = sum(float(r[k]) for k in ("maintenance_keur", "traffic_keur", "failure_keur"))
        assert float(r["lifecycle_cost_keur"]) == pytest.approx(parts, rel=1e-12)
        obs, info = env.reset(seed=int(r["seed"]))
        names, total, counts, done = env.unwrapped.observation_names(), 0.0, {}, False
        while not done:
            obs, reward, term, trunc, info = env.step(policy.act(observation_dict(names, obs), info))
            total -= reward
            for a in info["actions"]:
                counts[a] = counts.get(a, 0) + 1
            done = term or trunc
        assert float(r["lifecycle_cost_keur"]) == pytest.approx(total, rel=1e-12)  # the same episode, replayed
        assert {a: int(r[a]) for a in ("grind", "weld", "tamp", "pads")} == {a: counts.get(a, 0) for a in
                                                                            ("grind", "weld", "tamp", "pads")}  # fmt: skip
        assert int(r["steps"]) == 2 and float(r["mgt_reached"]) == 20.0 and r["failed"] == "0"
        assert int(r["weld"]) + int(r["grind"]) >= 1 and int(r["tamp"]) >= 1  # the thresholds were reached
    env.close()


def test_maintain_same_seed_same_episodes_and_resume(two_episodes, tmp_path):
    code, err, again = _maintain(tmp_path, "again", *ACTING, "--episodes", "1", "--seed", "7", *TINY)
    assert code == 0, err
    first = _rows(again / "episodes.csv")
    assert _strip_time(first) == _strip_time(_rows(two_episodes / "episodes.csv"))[:1]  # same seed, same numbers
    # an interrupted run (one episode kept) resumed to two: the uninterrupted run's episodes.csv
    code, err, _ = _maintain(tmp_path, "again", "--resume", str(again), "--episodes", "2")
    assert code == 0, err
    assert _strip_time(_rows(again / "episodes.csv")) == _strip_time(_rows(two_episodes / "episodes.csv"))
    code, err, _ = _maintain(tmp_path, "again", "--resume", str(again), "--seed", "8")
    assert code == 2 and "the configuration differs from the saved one in seed (7 saved, 8 now)" in err
    code, err, _ = _maintain(tmp_path, "again", "--policy", "never", "--episodes", "1", *TINY)
    assert code == 2 and "already holds results" in err and "--overwrite" in err


# ------------------------------------------------------------- a FILE policy is identified by its content too
def test_resume_and_config_refuse_a_policy_file_changed_since(tmp_path):
    import hashlib

    from agents._cli import parse_arguments

    f = tmp_path / "policy.json"
    f.write_text(json.dumps({"policy": "threshold", "weld_at_mm": 1.5, "grind_at_mm": 0.5, "tamp_at_mm": 1.0}))
    code, err, out = _maintain(tmp_path, "run", "--policy", str(f), "--episodes", "1", "--seed", "7", *TINY)
    assert code == 0, err
    digest = hashlib.sha256(f.read_bytes()).hexdigest()
    assert json.loads((out / "config.json").read_text())["policy_sha256"] == digest
    code, err, _ = _maintain(tmp_path, "run", "--resume", str(out), "--episodes", "2")  # unchanged: continues
    assert code == 0, err
    assert [r["seed"] for r in _rows(out / "episodes.csv")] == ["7", "8"]
    f.write_text(json.dumps({"policy": "threshold", "weld_at_mm": 3.0}))  # edited: another policy
    now = hashlib.sha256(f.read_bytes()).hexdigest()
    code, err, _ = _maintain(tmp_path, "run", "--resume", str(out), "--episodes", "3")
    assert code == 2
    assert (f"--resume {out}: the policy file {f} changed since the run started (policy_sha256 {digest[:12]}… saved, "
            f"{now[:12]}… now)") in err and "restore the file to continue" in err  # fmt: skip
    assert len(_rows(out / "episodes.csv")) == 2  # nothing of the other policy mixed in
    code, err, again = _maintain(tmp_path, "again", "--config", str(out / "config.json"))
    assert code == 2 and not again.exists()
    assert f"--config {out / 'config.json'}: the policy file {f} changed since that configuration was saved" in err
    assert f"remove policy_sha256 from {out / 'config.json'}" in err
    # the way on it names: a saved config.json without the digest (or from before digests) runs the file as it is now
    old = tmp_path / "old.json"
    old.write_text(json.dumps({k: v for k, v in json.loads((out / "config.json").read_text()).items()
                               if k != "policy_sha256"}))  # fmt: skip
    args = parse_arguments(maintain.build_parser(), ["--config", str(old), "--out", str(tmp_path / "x")],
                           maintain.MaintainConfig)  # fmt: skip
    assert maintain._config(args).policy_sha256 == now
    # another --policy beside --config: that policy's digest, not the saved one's
    args = parse_arguments(maintain.build_parser(), ["--config", str(out / "config.json"), "--policy", "never",
                                                     "--out", str(tmp_path / "x")], maintain.MaintainConfig)  # fmt: skip
    assert maintain._config(args).policy_sha256 is None
    # through the API: a fresh config of the edited file names the changed field in the resume check
    cfg = maintain.MaintainConfig(**{**json.loads((out / "config.json").read_text()), "policy_sha256": None})
    with pytest.raises(ParameterError, match=rf"policy_sha256 \({digest[:12]}… saved, {now[:12]}… now\) — the "
                                             r"policy file changed since the run started"):  # fmt: skip
        maintain.run(cfg, resume=True, quiet=True)
    with pytest.raises(maintain.PolicyChanged, match=rf"policy_sha256 \({digest[:12]}… saved"):
        maintain.MaintainConfig(policy=str(f), policy_sha256=digest)


def test_policy_digest_follows_the_policy_not_the_base_config(tmp_path):
    from agents.maintenance_policies import policy_sha256

    f = tmp_path / "p.json"
    f.write_text(json.dumps({"policy": "never"}))
    base = maintain.MaintainConfig(policy=str(f), **{"step_mgt": 10.0, "horizon_mgt": 20.0})
    assert base.policy_sha256 == policy_sha256(f) and len(base.policy_sha256) == 64
    assert maintain.config_for(Threshold(weld_at_mm=2.0), base, "o").policy_sha256 is None  # not base's digest
    assert maintain.MaintainConfig().policy_sha256 is None
    with pytest.raises(ParameterError, match="policy_sha256 is the digest of a policy file, not of policy 'never'"):
        maintain.MaintainConfig(policy_sha256=base.policy_sha256)


def _fake_model(folder: Path, model: bytes, stats: bytes | None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "model.zip").write_bytes(model)
    if stats is not None:
        (folder / "vecnormalize.pkl").write_bytes(stats)
    return folder


def test_study_redoes_the_evaluation_of_a_model_trained_again(tmp_path):
    """The study's state check only hashes the model's files: fake model folders suffice."""
    from agents.maintenance_study import _maintain_state
    from sim_core.serialize import dumps

    base = maintain.MaintainConfig(episodes=1, seed=1000, out="")
    model = _fake_model(tmp_path / "train" / "a2c-seed0", b"model one", b"stats one")
    ev = tmp_path / "eval" / "a2c-seed0"

    def evaluated():  # an evaluation of the model as it is now, complete
        cfg = maintain.config_for(model, base, ev)
        ev.mkdir(parents=True, exist_ok=True)
        (ev / "config.json").write_text(dumps(cfg, tag=False, indent=2))
        (ev / "episodes.csv").write_text("episode,seed\n0,1000\n")
        return cfg

    assert _maintain_state(maintain.config_for(model, base, ev)) == ("new", "")  # nothing there yet
    evaluated()
    assert _maintain_state(maintain.config_for(model, base, ev)) == ("done", "")  # the same model: reused
    (model / "model.zip").write_bytes(b"model two")  # trained again
    state, why = _maintain_state(maintain.config_for(model, base, ev))
    assert state == "new" and why.startswith("its configuration differs in policy_sha256 (") and "saved" in why
    evaluated()
    (model / "vecnormalize.pkl").write_bytes(b"stats two")  # the normalisation statistics count too
    assert _maintain_state(maintain.config_for(model, base, ev))[0] == "new"
    saved = json.loads(dumps(evaluated(), tag=False))
    del saved["policy_sha256"]  # an evaluation from before digests were recorded: not known to be this model's
    (ev / "config.json").write_text(json.dumps(saved))
    assert _maintain_state(maintain.config_for(model, base, ev))[0] == "new"
    evaluated()
    (ev / "episodes.csv").write_text("episode,seed\n")  # interrupted before its first episode
    assert _maintain_state(maintain.config_for(model, base, ev)) == ("resume", "0 of 1 episodes there")
    (ev / "config.json").write_text("{")
    state, why = _maintain_state(maintain.config_for(model, base, ev))
    assert state == "new" and why.startswith("its config.json cannot be used (")


@pytest.mark.parametrize("args, message", [
    (["--policy", "never", "--episodes", "0"], "--episodes must be >= 1"),
    (["--policy", "threshold", "--weld-at-mm", "60", "--episodes", "1"], "--weld-at-mm must lie in [0.01, 50] mm, got 60 mm"),
    (["--policy", "never", "--tamp-at-mm", "3", "--episodes", "1"], "--tamp-at-mm is a parameter of the threshold policy"),
    (["--policy", "interval", "--episodes", "1"], "give at least one of --interval-grind-mgt"),
    (["--policy", "never", "--episodes", "1", "--samples", "1"], "--samples must lie in [2, 256]"),
    (["--policy", "never", "--episodes", "1", "--horizon-mgt", "1", "--step-mgt", "5"],
     "--horizon-mgt must lie in [5, 2000] MGT, got 1 MGT"),
    (["--policy", "never", "--episodes", "1", "--height-noise", "20"], "--height-noise must lie in [0, 10] mm"),
    (["--policy", "never", "--episodes", "1", "--pad-levels", "120,1"], "--pad-levels[1] must lie in [10, 5000] kN/mm"),
    (["--policy", "missing.json", "--episodes", "1"], "--policy missing.json: no such file"),
])  # fmt: skip
def test_maintain_refuses_bad_flags_naming_flag_and_range(tmp_path, args, message):
    code, err, out = _maintain(tmp_path, "bad", *args)
    assert code == 2 and message in err, err
    assert not out.exists()


# ---------------------------------------------------------------------------------- agents.train --env maintenance
@pytest.mark.parametrize("algo", ["ppo", "a2c"])
def test_train_maintenance_env(tmp_path, algo):
    from agents import train

    out = tmp_path / algo
    with warnings.catch_warnings(record=True) as rec:  # the run closes its logger's files and its envs
        warnings.simplefilter("always")
        code = train.main(["--env", "maintenance", "--algo", algo, "--total-timesteps", "4", "--seed", "3", "--out",
                           str(out), "--n-envs", "1", "--vec", "dummy", "--no-progress", *TINY])  # fmt: skip
        gc.collect()
    assert code == 0
    assert [str(w.message) for w in rec if issubclass(w.category, ResourceWarning)] == []
    summary = json.loads((out / "summary.json").read_text())
    assert summary["env"] == "maintenance" and summary["total_timesteps"] == 4
    assert summary["hyperparameters"]["gamma"] == 0.99
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["fidelity"] == "fast" and cfg["step_mgt"] == 10.0  # the maintenance env's default fidelity
    monitor = (out / "logs" / "monitor_0.monitor.csv").read_text().splitlines()
    assert len(monitor) == 2 + 2  # two episodes of two steps, with their MGT
    assert monitor[1].split(",")[-1] == "mgt" and float(monitor[2].split(",")[-1]) == 20.0
    policy = ModelPolicy(str(out))
    import gymnasium as gym

    env = gym.make("crossing_env:CrossingMaintenance-v0", step_mgt=10, horizon_mgt=20, samples=2, max_updates=1,
                   pad_levels=(120e6,), initial_pad=0)  # fmt: skip
    policy.check(env.observation_space, env.action_space)
    assert type(policy._loaded()[0]).__name__.lower() == algo
    obs = {n[0]: 0.5 for n in env.unwrapped.observation_names()}
    a = policy.act(obs, {})
    assert len(a) == 3 and env.action_space.contains(np.array(a)) and pickle.loads(pickle.dumps(policy)).act(obs, {}) == a
    if algo == "a2c":  # same seed, same training (the policy's parameters to the bit)
        again = tmp_path / "again"
        assert train.main(["--config", str(out / "config.json"), "--out", str(again)]) == 0
        import torch
        from stable_baselines3 import A2C

        pa, pb = (A2C.load(p / "model.zip", device="cpu").policy.state_dict() for p in (out, again))
        assert all(torch.equal(pa[k], pb[k]) for k in pa)
    env.close()


def _ctrl_c_at(monkeypatch, timestep: int) -> None:
    """Make ``agents.train`` raise KeyboardInterrupt during ``timestep`` (after that step's checkpoint), as Ctrl-C."""
    from stable_baselines3.common.callbacks import BaseCallback

    from agents import train

    class CtrlCAt(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps >= timestep:
                raise KeyboardInterrupt
            return True

    learn = train._learn_and_save
    monkeypatch.setattr(train, "_learn_and_save", lambda model, venv, callbacks, cfg, out:
                        learn(model, venv, [*callbacks, CtrlCAt()], cfg, out))  # fmt: skip


def test_train_interrupted_says_what_was_kept_and_saves_the_partial_model(tmp_path, monkeypatch):
    import io
    from contextlib import redirect_stderr

    from stable_baselines3.common.vec_env import VecNormalize

    from agents import train

    close = VecNormalize.close

    def gone(self):  # as subprocess envs after a real Ctrl-C (it reaches them too): closed, then EOFError
        close(self)
        raise EOFError

    monkeypatch.setattr(VecNormalize, "close", gone)
    _ctrl_c_at(monkeypatch, 3)  # Ctrl-C during timestep 3 of 4
    out, err = tmp_path / "run", io.StringIO()
    with warnings.catch_warnings(record=True) as rec, redirect_stderr(err):
        warnings.simplefilter("always")
        code = train.main(["--env", "maintenance", "--algo", "a2c", "--total-timesteps", "4", "--seed", "3", "--out",
                           str(out), "--n-envs", "1", "--vec", "dummy", "--no-progress", "--checkpoint-freq", "1",
                           *TINY])  # fmt: skip
        gc.collect()
    assert code == 130
    assert [str(w.message) for w in rec if issubclass(w.category, ResourceWarning)] == []  # logger and envs closed
    msg = err.getvalue()
    assert msg.startswith("python -m agents.train: interrupted: training stopped at timestep 3 of 4, no model.zip nor summary.json")
    assert f"the model as it was in {out / 'interrupted'} (model.zip, vecnormalize.pkl)" in msg
    assert f"the latest checkpoint {out / 'checkpoints' / 'a2c_3_steps.zip'}" in msg
    assert f"the logs in {out / 'logs'}" in msg and f"--config {out / 'config.json'} --out NEW (or --overwrite" in msg
    assert json.loads((out / "interrupted" / "config.json").read_text())["algo"] == "a2c"  # loaded as A2C, not PPO
    for f in ("interrupted/model.zip", "interrupted/vecnormalize.pkl", "checkpoints/a2c_3_steps.zip", "logs/progress.csv",
              "config.json"):  # fmt: skip
        assert (out / f).is_file(), f
    assert not (out / "model.zip").exists() and not (out / "summary.json").exists()  # not taken for a complete run
    policy = ModelPolicy(str(out / "interrupted"))  # the partial model runs as a policy
    a = policy.act({f"o{k}": 0.5 for k in range(policy._loaded()[0].observation_space.shape[0])}, {})
    assert len(a) == 3 and type(policy._loaded()[0]).__name__ == "A2C"
    # a checkpoint runs with its own normalisation (saved beside it under sb3's name), not another's
    from agents.maintenance_policies import policy_sha256
    from agents.rl.policy import normalisation_file

    ck = out / "checkpoints" / "a2c_2_steps.zip"
    assert normalisation_file(ck) == out / "checkpoints" / "a2c_vecnormalize_2_steps.pkl"
    assert normalisation_file(out / "model.zip") == out / "vecnormalize.pkl"
    with (out / "checkpoints" / "a2c_vecnormalize_2_steps.pkl").open("rb") as fh:
        saved = pickle.load(fh)
    norm = ModelPolicy(str(ck))._loaded()[1]
    assert norm is not None and np.array_equal(norm.obs_rms.mean, saved.obs_rms.mean)
    assert not np.array_equal(norm.obs_rms.mean, ModelPolicy(str(out / "checkpoints" / "a2c_3_steps.zip"))
                              ._loaded()[1].obs_rms.mean)  # the statistics move with training  # fmt: skip
    before = policy_sha256(ck)
    (out / "checkpoints" / "a2c_vecnormalize_2_steps.pkl").write_bytes(b"other statistics")
    assert policy_sha256(ck) != before  # the digest covers the checkpoint's own statistics


def test_train_maintenance_refuses_sac_naming_the_choices(tmp_path):
    from agents import train

    import io
    from contextlib import redirect_stderr

    err = io.StringIO()
    with redirect_stderr(err):
        code = train.main(["--env", "maintenance", "--algo", "sac", "--total-timesteps", "4", "--out", str(tmp_path / "x")])
    assert code == 2 and "--algo must be one of ['ppo', 'a2c'] for --env maintenance" in err.getvalue()


def test_readme_maintenance_commands_parse():
    """The README's maintenance-baselines commands use flags the commands have (parsed, not run)."""
    import re
    import shlex

    from agents import train

    text = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    section = text[text.index("### Maintenance baselines"):text.index("<!-- maintenance-results -->")]
    lines = re.findall(r"^    (python -m agents\.(maintain|train) .*)$", section, flags=re.M)
    assert {m for _, m in lines} == {"maintain", "train"}
    for line, module in lines:
        argv = shlex.split(line)[3:]
        parser = (maintain if module == "maintain" else train).build_parser()
        args = parser.parse_args(argv)
        if getattr(args, "policy", "threshold") not in ("never", "interval", "threshold"):
            continue  # a model folder the command before it writes
        cfg = maintain.config_from_args(maintain.MaintainConfig if module == "maintain" else train.TrainConfig, args)
        assert cfg.step_mgt == 10.0 and cfg.samples == 2
    assert "python scripts/maintenance_baselines.py --out docs/figures/maintenance" in section


def test_maintenance_flags_default_to_the_envs_defaults():
    import inspect

    from agents._cli import MAINTENANCE_FIELDS, maintenance_env_kwargs
    from crossing_env.maintenance import CrossingMaintenanceEnv, Inspection

    env_defaults = {k: p.default for k, p in inspect.signature(CrossingMaintenanceEnv.__init__).parameters.items()}
    kw = maintenance_env_kwargs(maintain.MaintainConfig())
    for name in ("step_mgt", "horizon_mgt", "samples", "max_updates", "max_change_m", "fidelity", "pad_levels",
                 "initial_pad"):  # fmt: skip
        assert kw[name] == pytest.approx(env_defaults[name]), name
    assert Inspection(**kw["inspection"]) == Inspection()
    assert MAINTENANCE_FIELDS["max_change_mm"] * 1e-3 == pytest.approx(env_defaults["max_change_m"])


def test_policy_changed_survives_pickling():
    """A worker process (ProcessPoolExecutor: the study, --workers) sends its exception back pickled: an exception
    whose __init__ takes other arguments than its message cannot be unpickled (TypeError instead of the message)."""
    e = maintain.PolicyChanged("p.json", "a" * 64, "b" * 64)
    back = pickle.loads(pickle.dumps(e))
    assert type(back) is maintain.PolicyChanged and str(back) == str(e)
    assert (back.policy, back.saved, back.now) == ("p.json", "a" * 64, "b" * 64)


def test_train_interrupted_again_while_saving_the_partial_model(tmp_path, monkeypatch):
    """A second Ctrl-C while the partly trained model is being saved: still exit 130 with the message of what was
    kept (not a bare "interrupted"), and no torn interrupted/model.zip that would pass for a runnable model."""
    import io
    from contextlib import redirect_stderr

    from stable_baselines3 import A2C

    from agents import train

    def torn_save(self, path, *a, **k):  # half the file written, then the second Ctrl-C
        Path(path).write_bytes(b"PK\x03\x04 torn")
        raise KeyboardInterrupt

    monkeypatch.setattr(A2C, "save", torn_save)
    _ctrl_c_at(monkeypatch, 2)
    out, err = tmp_path / "run", io.StringIO()
    with redirect_stderr(err):
        code = train.main(["--env", "maintenance", "--algo", "a2c", "--total-timesteps", "4", "--seed", "3", "--out",
                           str(out), "--n-envs", "1", "--vec", "dummy", "--no-progress", *TINY])  # fmt: skip
    assert code == 130
    msg = err.getvalue()
    assert "training stopped at timestep 2 of 4" in msg and "no partial model (interrupted again" in msg, msg
    assert f"the logs in {out / 'logs'}" in msg
    assert not (out / "interrupted" / "model.zip").exists()


def test_a_checkpoint_runs_with_its_own_normalisation_statistics(tmp_path):
    """agents.train's checkpoints (what an interrupted run says it kept) are ``<algo>_<n>_steps.zip`` beside
    ``<algo>_vecnormalize_<n>_steps.pkl``; run as a policy, the model must see observations normalised as in
    training (no ``vecnormalize.pkl`` there: it would act on raw observations), and its digest must cover them."""
    from agents.maintenance_policies import policy_sha256

    ck = _fake_model(tmp_path / "checkpoints", b"unused", None)
    (ck / "model.zip").unlink()
    (ck / "a2c_3_steps.zip").write_bytes(b"model")
    (ck / "a2c_vecnormalize_3_steps.pkl").write_bytes(b"stats one")
    p = ModelPolicy(str(ck / "a2c_3_steps.zip"))
    assert p.stats_file == ck / "a2c_vecnormalize_3_steps.pkl"
    assert ModelPolicy(str(_fake_model(tmp_path / "m", b"m", b"s"))).stats_file == tmp_path / "m" / "vecnormalize.pkl"
    before = policy_sha256(ck / "a2c_3_steps.zip")
    (ck / "a2c_vecnormalize_3_steps.pkl").write_bytes(b"stats two")
    assert policy_sha256(ck / "a2c_3_steps.zip") != before


def test_train_interrupted_while_saving_the_trained_model(tmp_path, monkeypatch):
    """Ctrl-C while the finished model is saved: no torn DIR/model.zip (it would pass for a runnable model; only
    summary.json tells a complete run), and the message of what was kept, as for an interruption while training."""
    import io
    from contextlib import redirect_stderr

    from stable_baselines3 import A2C

    from agents import train

    save, calls = A2C.save, []

    def torn_once(self, path, *a, **k):  # the first save (the trained model) cut short; the next one works
        calls.append(Path(path))
        if len(calls) == 1:
            Path(path).write_bytes(b"PK\x03\x04 torn")
            raise KeyboardInterrupt
        return save(self, path, *a, **k)

    monkeypatch.setattr(A2C, "save", torn_once)
    out, err = tmp_path / "run", io.StringIO()
    with redirect_stderr(err):
        code = train.main(["--env", "maintenance", "--algo", "a2c", "--total-timesteps", "2", "--seed", "3", "--out",
                           str(out), "--n-envs", "1", "--vec", "dummy", "--no-progress", *TINY])  # fmt: skip
    assert code == 130
    assert "training stopped at timestep 2 of 2" in err.getvalue()
    assert not (out / "model.zip").exists() and not (out / "summary.json").exists()
    assert sorted(p.name for p in out.iterdir()) == ["config.json", "interrupted", "logs"]  # no temporary left
    assert (out / "interrupted" / "model.zip").is_file() and (out / "interrupted" / "vecnormalize.pkl").is_file()


def test_study_says_why_a_training_is_run_again(tmp_path):
    from agents.maintenance_study import _train_state
    from agents.train import TrainConfig
    from sim_core.serialize import dumps

    folder = tmp_path / "train" / "a2c-seed0"
    cfg = TrainConfig(env="maintenance", algo="a2c", total_timesteps=2, out=str(folder))
    assert _train_state(cfg) == ("new", "")
    folder.mkdir(parents=True)
    (folder / "logs").mkdir()
    assert _train_state(cfg) == ("new", f"{folder} holds no config.json")
    (folder / "config.json").write_text(dumps(cfg, tag=False, indent=2))
    assert _train_state(cfg) == ("new", "incomplete (no summary.json, model.zip)")
    (folder / "summary.json").write_text("{}")
    (folder / "model.zip").write_bytes(b"model")
    assert _train_state(cfg) == ("done", "")
    import dataclasses

    state, why = _train_state(dataclasses.replace(cfg, total_timesteps=3))
    assert state == "new" and why == "its configuration differs in total_timesteps (2 saved, 3 now)"

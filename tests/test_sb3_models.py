"""SB3 models trained elsewhere (learners/sb3_models.py): a PPO and a DQN trained for a few hundred
steps on the registered env, read from their zips without unpickling, acting as SB3 itself acts,
and evaluated by `qann evaluate --sb3` beside the built-in methods; broken zips are one line."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from qann_pipeline.cli import compose_params
from qann_pipeline.cli import main as qann
from qann_pipeline.evaluation import methods
from qann_pipeline.learners.sb3_models import SB3ModelError, load_sb3_policy, sb3_scores

ROOT = Path(__file__).resolve().parents[1]
OFFICE_WORLD = ROOT / "examples" / "worlds" / "office.json"

pytestmark = pytest.mark.slow  # each trains SB3 models on the env (a few seconds)


@pytest.fixture(scope="module")
def zips(tmp_path_factory):
    """A ten-line user's script: PPO and DQN on qann/PioneerNav-v0, saved with SB3's save()."""
    import gymnasium as gym
    from stable_baselines3 import DQN, PPO

    import qann_pipeline.envs  # noqa: F401  (registers qann/PioneerNav-v0)

    d = tmp_path_factory.mktemp("sb3")
    out = {}
    from sb3_contrib import QRDQN

    for name, algo, kw in (("ppo", PPO, {"n_steps": 128, "batch_size": 32}), ("dqn", DQN, {"learning_starts": 50}),
                           ("qrdqn", QRDQN, {"learning_starts": 50, "policy_kwargs": {"n_quantiles": 9}})):
        model = algo("MlpPolicy", gym.make("qann/PioneerNav-v0"), seed=0, device="cpu", verbose=0, **kw)
        model.learn(total_timesteps=256)
        model.save(d / f"{name}_nav.zip")
        out[name] = (d / f"{name}_nav.zip", model)
    return out


@pytest.mark.parametrize("algo", ["ppo", "dqn", "qrdqn"])
def test_the_policy_read_without_unpickling_acts_as_sb3_does(zips, algo):
    path, model = zips[algo]
    layers, act, n_actions = load_sb3_policy(path, algo)
    assert n_actions == 5 and act == ("tanh" if algo == "ppo" else "relu")
    space = model.observation_space
    obs = np.random.default_rng(0).uniform(space.low, space.high, (500, 10)).astype(np.float32)
    theirs, _ = model.predict(obs, deterministic=True)
    ours = sb3_scores(layers, act, n_actions, obs, layers[-1][0].shape[0] // n_actions).argmax(axis=1)
    assert np.array_equal(ours, theirs)


def test_qann_evaluate_scores_an_sb3_zip_beside_the_built_ins(zips, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(methods, "_REGISTERED", {})
    params = tmp_path / "params.yaml"
    params.write_text(compose_params(ROOT / "conf", ["experiment=debug"]), encoding="utf-8")
    rc = qann(["evaluate", "--worlds", str(OFFICE_WORLD), "--methods", "straight_to_goal,bug2", "--sb3",
               str(zips["ppo"][0]), "--algo", "ppo", "--out", str(tmp_path / "ev"), "--params", str(params), "-q"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    summary = json.loads((tmp_path / "ev" / "evaluate.json").read_text())
    assert list(summary["methods"]) == ["straight_to_goal", "bug2", "ppo_ppo_nav"]
    assert summary["methods"]["ppo_ppo_nav"]["n_episodes"] == 2
    assert summary["methods"]["ppo_ppo_nav"]["success_rate"]["ci95"] is not None
    assert "ppo_ppo_nav " in out


def _rewrite(src: Path, dst: Path, member: str, data: bytes | None) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            if info.filename != member:
                zout.writestr(info, zin.read(info))
        if data is not None:
            zout.writestr(member, data)
    return dst


def test_broken_or_hostile_zips_are_one_line(zips, tmp_path):
    import pickle

    path = zips["ppo"][0]
    truncated = tmp_path / "truncated.zip"
    truncated.write_bytes(path.read_bytes()[:4000])
    no_policy = _rewrite(path, tmp_path / "no_policy.zip", "policy.pth", None)
    pickled = _rewrite(path, tmp_path / "pickled.zip", "policy.pth", pickle.dumps({"x": 1}))
    import io

    import torch

    blob = io.BytesIO()
    torch.save({"x": zipfile.ZipInfo("a")}, blob)  # torch's zip format around a pickled non-tensor object
    objects = _rewrite(path, tmp_path / "objects.zip", "policy.pth", blob.getvalue())
    cases = [(truncated, "ppo", "truncated or altered"), (no_policy, "ppo", "no policy.pth"),
             (pickled, "ppo", "never unpickled"), (objects, "ppo", "pickled objects other than weights"),
             (path, "dqn", "is --algo dqn the model's algorithm"),
             (tmp_path / "absent.zip", "ppo", "no such SB3 model file")]
    for p, algo, message in cases:
        with pytest.raises(Exception, match=message) as info:
            load_sb3_policy(p, algo)
        assert isinstance(info.value, SB3ModelError) or "no such" in message
        assert str(p) in str(info.value)


def test_trust_pickle_runs_what_the_weights_reader_cannot(zips, tmp_path, monkeypatch, capsys):
    """A PPO with another activation (ELU: not in the weights, so the weights-only reader would
    run it as tanh) acts as SB3 does only through SB3's own load, behind --trust-pickle, which
    says in one line what it allows; the flag is refused without --sb3 or with --activation."""
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO

    from qann_pipeline.learners.sb3_models import TrustedSB3Controller, load_trusted

    model = PPO("MlpPolicy", gym.make("qann/PioneerNav-v0"), seed=1, device="cpu", verbose=0, n_steps=128,
                batch_size=32, policy_kwargs={"activation_fn": torch.nn.ELU})
    model.learn(total_timesteps=128)
    path = tmp_path / "elu.zip"
    model.save(path)
    obs = np.random.default_rng(1).uniform(model.observation_space.low, model.observation_space.high,
                                           (500, 10)).astype(np.float32)
    theirs, _ = model.predict(obs, deterministic=True)
    ctl = TrustedSB3Controller(0.3, load_trusted(path, "ppo"))
    motion = theirs < 4  # a stop outside the goal is the host's rule to replace
    assert motion.any() and np.array_equal(ctl.motion_actions(obs)[motion], theirs[motion])

    monkeypatch.setattr(methods, "_REGISTERED", {})
    params = tmp_path / "params.yaml"
    params.write_text(compose_params(ROOT / "conf", ["experiment=debug"]), encoding="utf-8")
    base = ["evaluate", "--worlds", str(OFFICE_WORLD), "--methods", "bug2", "--out", str(tmp_path / "ev"),
            "--params", str(params), "-q"]
    rc = qann([*base, "--sb3", str(path), "--algo", "ppo", "--trust-pickle"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert err.count("--trust-pickle:") == 1 and "unpickles" in err
    assert "ppo_elu" in json.loads((tmp_path / "ev" / "evaluate.json").read_text())["methods"]
    for extra in (["--trust-pickle"], ["--sb3", str(path), "--trust-pickle", "--activation", "relu"]):
        monkeypatch.setattr(methods, "_REGISTERED", {})
        rc = qann([*base, *extra])
        out, err = capsys.readouterr()
        assert rc == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err

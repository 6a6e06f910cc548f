"""The further SB3 baselines (conf/baseline/, learners/baselines.py, stages/train_baseline.py): any
of DQN, PPO and A2C by config, trained on the DQN's training env, kept by the engine's validation
evaluations, saved as SB3's zip read back without unpickling, evaluated as methods of their names."""

import io
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from qann_pipeline.cli import compose_params
from qann_pipeline.core.config import ConfigError
from qann_pipeline.core.paths import Paths
from qann_pipeline.envs.config import N_MOTION_ACTIONS, EnvConfig
from qann_pipeline.envs.observation import obs_bounds
from qann_pipeline.envs.reward import RewardConfig
from qann_pipeline.learners.baselines import BaselineConfig, load_baseline, save_baseline, train_baseline
from qann_pipeline.learners.sb3_models import SB3ModelError
from qann_pipeline.pipeline.settings import load_config
from qann_pipeline.worlds import GeneratorConfig, generate_world

ROOT = Path(__file__).resolve().parents[1]
TINY = {
    "ppo": {"n_steps": 64, "batch_size": 32, "n_epochs": 2, "policy_kwargs": {"net_arch": [16, 16]}},
    "a2c": {"n_steps": 8, "policy_kwargs": {"net_arch": [16, 16]}},
    "dqn": {"learning_starts": 50, "buffer_size": 500, "batch_size": 16, "policy_kwargs": {"net_arch": [16, 16]}},
    "qrdqn": {"learning_starts": 50, "buffer_size": 500, "batch_size": 16,
              "policy_kwargs": {"net_arch": [16, 16], "n_quantiles": 7}},
}


def _worlds():
    rng = np.random.default_rng(3)
    return [generate_world(rng, GeneratorConfig(), 0.25, 2, 1) for _ in range(2)]


def _tiny(algo: str) -> BaselineConfig:
    return BaselineConfig(algo=algo, total_timesteps=256, max_steps=60, eval_freq=128, eval_tasks=3, n_envs=2,
                          hyperparams=TINY[algo])


@pytest.fixture(scope="module")
def debug_cfg() -> dict:
    return yaml.safe_load(compose_params(ROOT / "conf", ["experiment=debug"]))


def _config(debug: dict, baselines: dict) -> dict:
    import copy

    cfg = copy.deepcopy(debug)
    cfg["baselines"] = baselines
    return cfg


def test_conf_entries_are_valid_baselines():
    """Every file of conf/baseline/ composes into a valid baseline (experiment=baselines: PPO, A2C)."""
    cfg = yaml.safe_load(compose_params(ROOT / "conf", ["experiment=baselines", "+baseline@baselines.dqn2=dqn",
                                                         "+baseline@baselines.qrdqn=qrdqn"]))
    checked = load_config(cfg)
    assert {n: b["algo"] for n, b in checked.baselines.items()} == {"ppo": "ppo", "a2c": "a2c", "dqn2": "dqn",
                                                                   "qrdqn": "qrdqn"}
    # the dqn entry is the pipeline's own DQN config
    assert {k: v for k, v in cfg["baselines"]["dqn2"].items() if k != "algo"} == cfg["dqn"]
    assert yaml.safe_load(compose_params(ROOT / "conf", []))["baselines"] == {}


@pytest.mark.parametrize("baselines, key", [
    ({"ppo": {"algo": "sac"}}, "baselines.ppo.algo"),
    ({"ppo": {"algo": "ppo", "hyperparams": {"buffer_size": 10}}}, "baselines.ppo.hyperparams.buffer_size"),
    ({"ppo": {"algo": "ppo", "n_envs": 0}}, "baselines.ppo.n_envs"),
    ({"ppo": {"algo": "ppo", "hyperparams": {"policy_kwargs": {"net_arch": [0]}}}},
     "baselines.ppo.hyperparams.policy_kwargs.net_arch"),
    ({"ppo": {"algo": "ppo", "hyperparams": {"n_steps": 8, "batch_size": 64}}}, "baselines.ppo.hyperparams.batch_size"),
    ({"ppo": {"algo": "ppo", "hyperparams": {"policy_kwargs": {"n_quantiles": 5}}}},
     "baselines.ppo.hyperparams.policy_kwargs"),
    ({"q": {"algo": "qrdqn", "hyperparams": {"policy_kwargs": {"n_quantiles": 0}}}},
     "baselines.q.hyperparams.policy_kwargs.n_quantiles"),
    ({"q_only": {"algo": "ppo"}}, "baselines.q_only"),
    ({"dqn": {"algo": "dqn"}}, "baselines.dqn"),
    ({"Bad-Name": {"algo": "ppo"}}, "baselines.Bad-Name"),
])
def test_bad_baselines_name_their_key(debug_cfg, baselines, key):
    with pytest.raises(ConfigError) as e:
        load_config(_config(debug_cfg, baselines))
    assert str(e.value).startswith(key), str(e.value)


@pytest.mark.parametrize("algo", ["ppo", "a2c", "dqn", "qrdqn"])
def test_trained_baseline_reads_back_and_acts_as_sb3(tmp_path, algo):
    """Trained on the shared env, saved, read back from qann_meta.json and policy.pth alone: our
    numpy forward pass picks exactly SB3's deterministic actions on the scaled observations; the
    curve has one row per evaluation and the kept step is one of them."""
    worlds, env, reward = _worlds(), EnvConfig(), RewardConfig()
    cfg = _tiny(algo)
    model, curve, kept, wall = train_baseline(worlds, env, reward, cfg, validation=worlds, seed=0)
    assert [c["timestep"] for c in curve] == [128, 256]
    assert kept in (128, 256) and wall > 0
    low, high = obs_bounds(env.sonar, worlds)
    path = tmp_path / f"{algo}.zip"
    save_baseline(model, path, algo, low, high, 7 if algo == "qrdqn" else 1)
    ctl = load_baseline(path, env.goal_radius)
    rng = np.random.default_rng(0)
    lo, hi = np.array(low), np.array(high)
    obs = lo + (hi - lo) * rng.uniform(-0.1, 1.1, (400, 10))
    # what the training env's ScaledObservation hands the policy
    scaled = ((obs.astype(np.float32) - lo.astype(np.float32)) / (hi.astype(np.float32) - lo.astype(np.float32))
              ).clip(0, 1).astype(np.float32)
    expected, _ = model.predict(scaled, deterministic=True)
    assert np.array_equal(ctl.motion_actions(obs), np.asarray(expected))
    assert set(np.unique(ctl.motion_actions(obs))) <= set(range(N_MOTION_ACTIONS))


def test_baseline_file_is_reproducible_and_an_sb3_zip(tmp_path):
    """Two trainings of one config and seed save the same bytes; the file is SB3's own zip (it opens
    with PPO.load for whoever trusts it) with our qann_meta.json beside it."""
    from stable_baselines3 import PPO

    worlds, env, reward = _worlds(), EnvConfig(), RewardConfig()
    low, high = obs_bounds(env.sonar, worlds)
    blobs = []
    for k in range(2):
        model, *_ = train_baseline(worlds, env, reward, _tiny("ppo"), validation=worlds, seed=4)
        save_baseline(model, tmp_path / f"m{k}.zip", "ppo", low, high)
        blobs.append((tmp_path / f"m{k}.zip").read_bytes())
    assert blobs[0] == blobs[1]
    with zipfile.ZipFile(tmp_path / "m0.zip") as z:
        assert {"data", "policy.pth", "qann_meta.json"} <= set(z.namelist())
    assert PPO.load(tmp_path / "m0.zip", device="cpu").policy is not None


def _rewrite(src: Path, dst: Path, drop=(), replace_member=None):
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(dst, "w") as out:
        for i in z.infolist():
            if i.filename in drop:
                continue
            data = z.read(i)
            if replace_member and i.filename == replace_member[0]:
                data = replace_member[1]
            out.writestr(i.filename, data)


def test_broken_baseline_files_are_one_line(tmp_path):
    worlds, env, reward = _worlds(), EnvConfig(), RewardConfig()
    model, *_ = train_baseline(worlds, env, reward, _tiny("a2c"), validation=worlds, seed=0)
    low, high = obs_bounds(env.sonar, worlds)
    good = tmp_path / "good.zip"
    save_baseline(model, good, "a2c", low, high)
    cases = {}
    cases["truncated"] = tmp_path / "t.zip"
    cases["truncated"].write_bytes(good.read_bytes()[:2000])
    cases["no meta"] = tmp_path / "m.zip"
    _rewrite(good, cases["no meta"], drop=("qann_meta.json",))
    cases["bad meta"] = tmp_path / "b.zip"
    _rewrite(good, cases["bad meta"], replace_member=("qann_meta.json", b'{"format": "qann-sb3-baseline/1", '
                                                      b'"algo": "a2c", "activation": "tanh", "input_low": [0], '
                                                      b'"input_high": [1]}'))
    cases["pickle"] = tmp_path / "p.zip"
    buf = io.BytesIO()
    pickle.dump({"x": 1}, buf)
    _rewrite(good, cases["pickle"], replace_member=("policy.pth", buf.getvalue()))
    for what, path in cases.items():
        with pytest.raises(SB3ModelError) as e:
            load_baseline(path, env.goal_radius)
        msg = str(e.value)
        assert msg.startswith(str(path)) and "\n" not in msg, (what, msg)


def test_stage_trains_each_baseline_and_evaluate_scores_it(tmp_path, debug_cfg):
    """train_baseline writes each seed's model and its metrics; evaluate then runs the baseline as
    the method of its name, paired with Q-learning like every learned method."""
    import importlib

    cfg = _config(debug_cfg, {"ppo": {**_tiny("ppo").__dict__, "total_timesteps": 128, "eval_freq": 64}})
    cfg["arms"] = {}
    cfg["seeds"] = [0]
    cfg["evaluate"]["methods"] = ["q_only", "bug2"]
    cfg["evaluate"]["perturbations"] = []
    cfg["evaluate"]["families"] = []
    paths = Paths(cfg, tmp_path)
    for name in ("generate_worlds", "qlearn", "train_baseline", "evaluate"):
        m = importlib.import_module(f"qann_pipeline.stages.{name}").run(cfg, paths, progress=False)
    assert (tmp_path / "data/models/ppo/seed_0/ppo.zip").is_file()
    metrics = yaml.safe_load((tmp_path / "reports/baselines/ppo/metrics/train_baseline.json").read_text())
    assert metrics["seeds"]["0"]["algo"] == "ppo" and metrics["seeds"]["0"]["evaluations"] == 2
    assert (tmp_path / "reports/baselines/ppo/plots/train_baseline_curve.csv").is_file()
    assert set(m["methods"]) == {"q_only", "bug2", "ppo"}
    assert "ppo_vs_q_only" in m["paired"]
    assert m["methods"]["ppo"]["success_rate"]["value"] is not None


def test_algo_dqn_is_the_pipelines_dqn_trainer():
    """``algo: dqn`` trains through learners.dqn.train_dqn: the same weights as the DQN stage's
    trainer given the same values."""
    import torch

    from qann_pipeline.learners.dqn import DQNConfig, train_dqn

    worlds, env, reward = _worlds(), EnvConfig(), RewardConfig()
    b = _tiny("dqn")
    a, *_ = train_baseline(worlds, env, reward, b, validation=worlds, seed=1)
    d = DQNConfig(total_timesteps=b.total_timesteps, max_steps=b.max_steps, eval_freq=b.eval_freq,
                  eval_tasks=b.eval_tasks, n_envs=b.n_envs, hyperparams=b.hyperparams)
    c, *_ = train_dqn(worlds, env, reward, d, validation=worlds, seed=1)
    sa, sc = a.policy.state_dict(), c.policy.state_dict()
    assert sa.keys() == sc.keys() and all(torch.equal(sa[k], sc[k]) for k in sa)


def test_dvc_yaml_baseline_outs_are_where_the_stage_writes():
    """train_baseline@<name>'s outs and plots are the paths the stage writes (dvc.yaml cannot drift)."""
    cfg = yaml.safe_load((ROOT / "params.yaml").read_text())
    body = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]["train_baseline"]["do"]
    p = Paths(cfg).baseline("ppo")
    wanted = {str(Paths(cfg).models / "ppo"), str(p.metrics_file("train_baseline")), str(p.summary_file("train_baseline")),
              str(p.train_baseline_curve)}
    got = set()
    for item in body["outs"] + body["plots"] + body["metrics"]:
        raw = (next(iter(item)) if isinstance(item, dict) else item).replace("${key}", "ppo")
        for k, v in cfg["paths"].items():
            raw = raw.replace("${paths.%s}" % k, v)
        got.add(raw)
    assert got == wanted
    assert Paths(cfg).seed(3).baseline_file("ppo") == Path("data/models/ppo/seed_3/ppo.zip")
    # the wall times are local logs, not outputs (an identical rerun leaves dvc.lock unchanged)
    assert p.timings_file("train_baseline") == Path("logs/timings/baselines/ppo/train_baseline.json")

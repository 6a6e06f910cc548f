"""conf/ is the one source of truth: params.yaml, the code's defaults and dvc.yaml agree with it."""

from pathlib import Path

import pytest
import yaml

from qann_pipeline.cli import compose_params
from qann_pipeline.cli import main as qann
from qann_pipeline.core.config import ConfigError, load_params, parse
from qann_pipeline.core.paths import Paths
from qann_pipeline.envs.config import EnvConfig
from qann_pipeline.envs.reward import RewardConfig
from qann_pipeline.learners.qlearning import QLearningConfig
from qann_pipeline.learners.quantize import QuantizationConfig
from qann_pipeline.stages import generate_worlds
from qann_pipeline.worlds import WorldsConfig, load_world

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def params():
    return yaml.safe_load(compose_params(ROOT / "conf"))


def test_params_yaml_is_composed_from_conf(params):
    assert load_params(ROOT / "params.yaml") == params


def test_params_check_command(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    stale = tmp_path / "params.yaml"
    stale.write_text("env: {}\n")
    assert qann(["params", "--check", "--out", str(stale)]) == 1
    assert qann(["params", "--out", str(stale)]) == 0
    assert qann(["params", "--check", "--out", str(stale)]) == 0


def test_code_defaults_equal_conf_defaults(params):
    # gymnasium.make() without arguments must behave like the pipeline's default config.
    assert parse(EnvConfig, params["env"], "env") == EnvConfig()
    assert parse(RewardConfig, params["reward"], "reward") == RewardConfig()
    assert parse(WorldsConfig, params["worlds"], "worlds") == WorldsConfig()
    assert parse(QuantizationConfig, params["quantization"], "quantization") == QuantizationConfig()
    assert parse(QLearningConfig, params["qlearning"], "qlearning") == QLearningConfig()


def test_paper_reward_preset_has_no_terminal_terms():
    p = yaml.safe_load(compose_params(ROOT / "conf", ["reward=paper"]))
    assert p["reward"]["collision"] == 0 and p["reward"]["goal"] == 0


def test_dvc_stage_params_exist(params):
    stages = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    for name, st in stages.items():
        stage = st.get("do", st)
        assert f"src/qann_pipeline/stages/{name}.py" in stage["deps"], name
        keys = [k.replace("${key}", arm) for k in stage.get("params", []) for arm in
                (params["arms"] if "${key}" in k else [""])]
        if "foreach" in st:
            assert st["foreach"] == "${arms}" and "arms.${key}" in stage["params"], name  # each arm's overlay
        for key in keys:
            node = params
            for part in key.split("."):
                assert part in node, f"{name}: params key {key} not in params.yaml"
                node = node[part]


def tiny(params, n_train=2, n_test=3):
    cfg = yaml.safe_load(yaml.safe_dump(params))
    cfg["worlds"]["train"]["n_worlds"] = n_train
    cfg["worlds"]["train"]["starts_per_goal"] = 3
    cfg["worlds"]["test"]["n_worlds"] = n_test
    cfg["worlds"]["test"]["goals_per_world"] = 2
    return cfg


@pytest.mark.slow
def test_generate_worlds_stage(tmp_path, params):
    cfg = tiny(params)
    m = generate_worlds.run(cfg, Paths(cfg, tmp_path), progress=False)
    train = sorted((tmp_path / "data/worlds/train").glob("*.json"))
    test = sorted((tmp_path / "data/worlds/test").glob("*.json"))
    assert [p.name for p in train] == ["world_000.json", "world_001.json"]
    assert len(test) == 3
    assert m["train"]["tasks"] == 6 and m["test"]["tasks"] == 6
    worlds = [load_world(p) for p in train + test]
    assert all(len({t.goal for t in w.tasks}) == 1 for w in worlds[:2])  # one goal, many starts
    assert len({w.obstacles for w in worlds}) == len(worlds)  # disjoint seed streams
    assert (tmp_path / "reports/metrics/generate_worlds.json").is_file()
    # Same config and seed, same bytes.
    again = tmp_path / "again"
    generate_worlds.run(cfg, Paths(cfg, again), progress=False)
    for p in train + test:
        assert p.read_bytes() == (again / p.relative_to(tmp_path)).read_bytes()


def test_generate_worlds_writes_nothing_when_a_split_fails(tmp_path, params, monkeypatch):
    from qann_pipeline.worlds import GenerationError

    real = generate_worlds.generate_split

    def failing(cfg, split, radius, progress=False):
        if split == "test":
            raise GenerationError("no valid world (test)")
        return real(cfg, split, radius, progress)

    monkeypatch.setattr(generate_worlds, "generate_split", failing)
    cfg = tiny(params)
    with pytest.raises(GenerationError):
        generate_worlds.run(cfg, Paths(cfg, tmp_path), progress=False)
    assert not (tmp_path / "data").exists()


def test_pipeline_worlds_need_tasks(tmp_path):
    from qann_pipeline.worlds import World, WorldError, load_split, save_world

    save_world(World((10.0, 10.0)), tmp_path / "empty.json")
    with pytest.raises(WorldError, match=r"empty\.json: tasks: a pipeline world needs at least one task"):
        load_split(tmp_path, 0.25)


def test_stage_rejects_bad_config(tmp_path, params):
    cfg = tiny(params)
    cfg["worlds"]["generator"]["n_obstacles"] = [3, 1]
    with pytest.raises(ConfigError, match=r"worlds\.generator\.n_obstacles"):
        generate_worlds.run(cfg, Paths(cfg, tmp_path), progress=False)
    assert not (tmp_path / "data").exists()  # nothing half-written

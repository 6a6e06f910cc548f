"""conf/ is the one source of truth: params.yaml and dvc.yaml agree with it (the code's defaults:
tests/test_integrity.py)."""

from pathlib import Path

import pytest
import yaml

from qann_pipeline.cli import compose_params
from qann_pipeline.cli import main as qann
from qann_pipeline.core.config import ConfigError, load_params, parse
from qann_pipeline.core.paths import Paths
from qann_pipeline.envs.reward import RewardConfig, step_reward
from qann_pipeline.stages import generate_worlds
from qann_pipeline.worlds import load_world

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


# The code's defaults against conf/, section by section (env, reward, worlds, quantization, qlearning
# and the rest, each class's own default and PipelineConfig's): tests/test_integrity.py,
# test_every_section_default_equals_conf.


def test_paper_reward_preset_is_eq5_alone():
    """``reward=paper`` as the pipeline composes it: no terminal terms and no time cost, so a step's
    reward is the potential difference of eq. (5) alone, a collision's included."""
    paper = parse(RewardConfig, yaml.safe_load(compose_params(ROOT / "conf", ["reward=paper"]))["reward"], "reward")
    assert (paper.collision, paper.goal, paper.time_cost) == (0.0, 0.0, 0.0)
    r, _ = step_reward(paper, (0.0, -5.0, 0.0), (0.0, -4.75, 0.0), collision=True, success=False, duration=0.5)
    assert r == pytest.approx(0.25)


def test_dvc_stage_params_exist(params):
    stages = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    for name, st in stages.items():
        stage = st.get("do", st)
        assert f"src/qann_pipeline/stages/{name}.py" in stage["deps"], name
        over = "baselines" if st.get("foreach") == "${baselines}" else "arms"
        keys = [k.replace("${key}", arm) for k in stage.get("params", []) for arm in
                (params[over] if "${key}" in k else [""])]
        if "foreach" in st:  # each arm's overlay; each further baseline's own entry
            assert st["foreach"] == f"${{{over}}}" and f"{over}.${{key}}" in stage["params"], name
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

"""The paper's arms (qann_pipeline.core.arms): each arm's overlay, its own folders, its own chain, and
the evaluation and report that judge each arm apart."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

import pandas as pd
import pytest
import yaml

from qann_pipeline.cli import compose_params
from qann_pipeline.core.arms import SHARED, apply_arm, departures
from qann_pipeline.core.config import ConfigError
from qann_pipeline.core.paths import ARM_STAGES, STAGES, Paths
from qann_pipeline.pipeline.settings import load_config

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def params():
    return yaml.safe_load(compose_params(ROOT / "conf"))


def test_the_three_arms_compose_and_the_primary_is_faithful(params):
    cfg = load_config(params)
    assert list(cfg.arms) == ["paper_literal", "faithful", "beyond"] and cfg.primary_arm == "faithful"
    assert cfg.arms["beyond"] == {}  # the base config is the beyond arm
    lit = load_config(apply_arm(params, "paper_literal"))
    assert (lit.ann.output_rule, lit.ann.steps, lit.ann.lr_hidden, lit.ann.lr_kohonen) == ("winner", "sample", 0.01, 0.01)
    assert (lit.retrain.signal, lit.retrain.epsilon) == ("R", 0.0)
    assert (lit.reward.collision, lit.reward.goal, lit.reward.time_cost) == (0.0, 0.0, 0.0)
    faithful = load_config(apply_arm(params, "faithful"))
    assert faithful.ann.output_rule == "winner" and faithful.retrain.epsilon == 0.0
    assert faithful.reward.collision == faithful.reward.goal == faithful.reward.time_cost == 0.0
    # an arm changes nothing but its sections: budgets and the rest stay the base's
    assert faithful.qlearning.episodes == cfg.qlearning.episodes and faithful.dqn == cfg.dqn


def test_departures_are_computed_from_what_runs(params):
    lit = departures(load_config(apply_arm(params, "paper_literal")))
    assert lit == {"beyond": [], "readings": []}  # every choice as printed
    faithful = departures(load_config(apply_arm(params, "faithful")))
    assert faithful["beyond"] == []  # the faithful arm adds no rule the paper does not have
    beyond = departures(load_config(apply_arm(params, "beyond")))
    text = " ".join(beyond["beyond"])
    assert "LVQ1" in text and "exploration while retraining" in text and "terminal reward terms" in text
    # a change shows up: exploration in the faithful arm is a departure
    changed = {**params, "arms": {**params["arms"], "faithful": {**params["arms"]["faithful"],
                                                                  "retrain": {"epsilon": 0.2}}}}
    assert any("exploration" in d for d in departures(load_config(apply_arm(changed, "faithful")))["beyond"])


@pytest.mark.parametrize("arms, key", [
    ({"faithful": {"dqn": {"total_timesteps": 10}}}, "arms.faithful.dqn"),  # budgets are shared
    ({"faithful": {"ann": {"a": 20}}}, "arms.faithful.ann.a"),  # a value out of range names the arm's key
    ({"Bad-Name": {}, "faithful": {}}, "arms.Bad-Name"),
    ({"all": {}, "faithful": {}}, "arms.all"),  # the shared methods' arm column
    ({"beyond": {}}, "primary_arm"),  # the primary arm must be one
])
def test_bad_arms_are_config_errors_naming_the_key(params, arms, key):
    with pytest.raises(ConfigError, match=f"^{key}"):
        load_config({**params, "arms": arms})


def test_arm_paths_keep_each_chain_apart(params):
    p = Paths(params).arm("faithful")
    assert p.seed(3).qtable == Path("data/arms/faithful/qtable/seed_3/qtable.npz")
    assert p.seed(0).qann_retrained == Path("data/arms/faithful/models/qann_retrained/seed_0/qann_retrained.pt")
    assert p.metrics_file("qlearn") == Path("reports/arms/faithful/metrics/qlearn.json")
    assert p.timings_file("qlearn") == Path("logs/timings/arms/faithful/qlearn.json")
    assert p.summary_file("qlearn") == Path("reports/arms/faithful/summaries/qlearn.json")
    assert p.ann_only_evals == Path("reports/arms/faithful/plots/ann_only_evals.csv")
    # shared: the worlds, DQN, the evaluation
    assert p.train_worlds == Path("data/worlds/train") and p.seed(0).dqn == Path("data/models/dqn/seed_0/dqn.zip")
    assert p.episodes == Path("reports/eval/episodes.csv") and p.train_dqn_curve == Path("reports/plots/train_dqn_curve.csv")
    with pytest.raises(ValueError):
        p.arm("beyond")


def test_dvc_yaml_arm_outs_are_where_the_stages_write(params):
    """Every foreach stage's outs, for each arm, are paths of Paths.arm (dvc.yaml cannot drift)."""
    from dataclasses import fields

    from qann_pipeline.core.paths import PathsConfig

    stages = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    # (train_baseline's foreach is over the further baselines: tests/test_baselines.py)
    assert {n for n, s in stages.items() if "foreach" in s} == {*ARM_STAGES, "train_baseline"}
    pc = params["paths"]
    for arm in params["arms"]:
        p = Paths(params).arm(arm)
        known = {str(getattr(p, f.name)) for f in fields(PathsConfig)}
        known |= {str(p.metrics_file(s)) for s in ARM_STAGES} | {str(p.summary_file(s)) for s in ARM_STAGES}
        for name in ARM_STAGES:
            body = stages[name]["do"]
            for item in body.get("outs", []) + body.get("plots", []) + body.get("metrics", []):
                raw = next(iter(item)) if isinstance(item, dict) else item
                path = raw.replace("${key}", arm)
                for k, v in pc.items():
                    path = path.replace("${paths.%s}" % k, str(v))
                assert path in known, f"{name}@{arm}: {raw} -> {path} is not a path of Paths.arm"


@pytest.mark.slow
def test_arms_end_to_end_each_chain_and_the_report(tmp_path):
    """Two arms on the debug budgets, as dvc repro runs them: each arm's chain in its folders,
    evaluate once (the shared methods once, each arm's per arm), the report per arm."""
    cfg = yaml.safe_load(compose_params(ROOT / "conf", ["experiment=debug", "seeds=[0]"]))
    cfg["arms"] = {"faithful": cfg["arms"]["faithful"], "beyond": {}}
    cfg["evaluate"]["perturbations"] = []
    load_config(cfg)
    paths = Paths(cfg, tmp_path)
    run = lambda name, c, p: importlib.import_module(f"qann_pipeline.stages.{name}").run(c, p, progress=False)  # noqa: E731
    for name in STAGES:
        if name == "check_config":
            continue
        if name in ARM_STAGES:
            for arm in cfg["arms"]:
                run(name, apply_arm(cfg, arm), paths.arm(arm))
        else:
            run(name, cfg, paths)
    for arm in cfg["arms"]:
        assert (tmp_path / f"data/arms/{arm}/qtable/seed_0/qtable.npz").is_file()
        assert (tmp_path / f"reports/arms/{arm}/metrics/retrain_ann.json").is_file()
    # each arm trained under its own overlay: faithful's eq. (7) is the winner rule, beyond's LVQ1
    from qann_pipeline.learners.ann import load_model

    rules = {arm: load_model(tmp_path / f"data/arms/{arm}/models/qann/seed_0/qann.pt")[1]["ann"]["output_rule"]
             for arm in cfg["arms"]}
    assert rules == {"faithful": "winner", "beyond": "lvq1"}
    assert not (tmp_path / "data/qtable").exists()
    ep = pd.read_csv(tmp_path / "reports/eval/episodes.csv")
    assert set(ep.loc[ep["method"] == "q_ann", "arm"]) == {"faithful", "beyond"}
    assert set(ep.loc[ep["method"] == "dqn", "arm"]) == {SHARED}
    # the shared methods ran once: as many DQN rows as tasks, each arm's Q-only as many
    n_tasks = len(ep[(ep["method"] == "dqn")])
    assert (ep["method"] == "q_only").sum() == 2 * n_tasks
    ev = json.loads((tmp_path / "reports/metrics/evaluate.json").read_text())
    assert ev["primary_arm"] == "faithful" and set(ev["arms"]) == {"faithful", "beyond"}
    for arm in ("faithful", "beyond"):
        assert {"q_only", "q_ann", "q_ann_retrained", "dqn", "bug2"} <= set(ev["arms"][arm]["methods"])
    out = run("report", cfg, paths)
    assert out["primary_arm"] == "faithful" and set(out["arms"]) == {"faithful", "beyond"}
    report = (tmp_path / "reports/report.md").read_text()
    assert report.index("## Arm `faithful` (primary)") < report.index("## Arm `beyond`")
    assert "Beyond the paper's rules:" in report.split("## Arm `beyond`")[1]  # beyond lists its departures
    assert (tmp_path / "reports/headline/faithful/q_ann_retrained.json").is_file()
    assert set(pd.read_csv(tmp_path / "reports/plots/learning_speed.csv")["arm"]) == {"faithful", "beyond"}

"""The robustness table: every method again under sensor perturbations (noise, lost echoes)."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from qann_pipeline.core.config import ConfigError, parse
from qann_pipeline.envs import PioneerNavEnv
from qann_pipeline.evaluation.evaluation import EvaluateConfig, PerturbationConfig
from qann_pipeline.worlds import Rect, Task, World


def boxed_world():
    return World((6.0, 6.0), (Rect((3.0, 4.5), (4.0, 0.4)),), (Task((3.0, 1.5), math.pi / 2, (5.0, 1.5)),))


def test_dropout_reads_max_range_and_the_reward_stays_noise_free():
    env = PioneerNavEnv(world=boxed_world(), config={"sonar": {"dropout": 0.5}})
    clean = PioneerNavEnv(world=boxed_world())
    lost = total = 0
    obs, _ = env.reset(seed=3, options={"task": 0})
    clean.reset(seed=3, options={"task": 0})
    for a in (0, 1, 0, 2, 0):
        obs, r, *_ = env.step(a)
        _, r_clean, *_ = clean.step(a)
        assert r == pytest.approx(r_clean, abs=1e-12)  # eq. (4) on the noise-free ranges
        assert env.sonar_ranges == clean.sonar_ranges
        true = np.asarray(env.sonar_ranges, dtype=np.float32)
        dropped = obs[:8] != true
        assert np.all(obs[:8][dropped] == 5.0)  # a lost echo reads max range, nothing else changes
        lost += int(dropped.sum())
        total += 8
    assert 0.2 < lost / total < 0.8


def test_perturbation_specs_parse_and_name():
    p = PerturbationConfig.from_text("noise=0.05,dropout=0.1")
    assert (p.noise_std, p.dropout, p.name) == (0.05, 0.1, "noise=0.05,dropout=0.1")
    assert PerturbationConfig.from_text("dropout=0.2").name == "dropout=0.2"
    for bad, pattern in (("noise", "not noise="), ("speed=1", "not noise="), ("noise=abc", "not a number"),
                         ("dropout=1.5", r"dropout: must be in \[0, 1\)")):
        with pytest.raises(ConfigError, match=pattern):
            PerturbationConfig.from_text(bad)


def test_perturbations_config_is_checked():
    with pytest.raises(ConfigError, match=r"evaluate\.perturbations: repeats"):
        parse(EvaluateConfig, {"perturbations": [{"noise_std": 0.1}, {"noise_std": 0.1}]}, "evaluate")
    with pytest.raises(ConfigError, match=r"evaluate\.perturbations: a perturbation needs"):
        parse(EvaluateConfig, {"perturbations": [{}]}, "evaluate")
    with pytest.raises(ConfigError, match=r"evaluate\.perturbations\[0\]\.noise_std: must be >= 0"):
        parse(EvaluateConfig, {"perturbations": [{"noise_std": -1}]}, "evaluate")


def test_the_evaluation_runs_every_method_under_every_perturbation(debug_pipeline):
    cfg, paths, metrics = debug_pipeline
    rob = metrics["evaluate"]["robustness"]
    names = ["none"] + [PerturbationConfig(**p).name for p in cfg["evaluate"]["perturbations"]]
    assert list(rob) == names
    nominal = metrics["evaluate"]["methods"]
    for m, v in rob["none"].items():  # the nominal column is the main table's
        assert v["success_rate"] == nominal[m]["success_rate"]
    perturbed = pd.read_csv(paths.robustness)
    assert set(perturbed["perturbation"]) == set(names[1:])
    ep = pd.read_csv(paths.episodes)
    per = perturbed.groupby("perturbation").size()
    assert (per == len(ep)).all()  # the same tasks and methods under each perturbation


def test_qann_evaluate_perturb_on_user_maps(tmp_path, capsys):
    from qann_pipeline.cli import main
    from qann_pipeline.worlds import save_world

    save_world(boxed_world(), tmp_path / "box.json")
    out = tmp_path / "out"
    rc = main(["evaluate", "--worlds", str(tmp_path / "box.json"), "--methods", "straight_to_goal,random",
               "--perturb", "noise=0.05", "--perturb", "dropout=0.2", "--out", str(out), "-q"])
    assert rc == 0
    summary = json.loads((out / "evaluate.json").read_text())
    assert list(summary["robustness"]) == ["none", "noise=0.05", "dropout=0.2"]
    assert set(pd.read_csv(out / "robustness.csv")["perturbation"]) == {"noise=0.05", "dropout=0.2"}
    assert "under noise=0.05" in capsys.readouterr().out
    rc = main(["evaluate", "--worlds", str(tmp_path / "box.json"), "--methods", "random", "--perturb", "noise=x",
               "--out", str(out), "-q"])
    assert rc == 2 and "--perturb: 'noise=x'" in capsys.readouterr().err

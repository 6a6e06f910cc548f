"""The readings of issue 11: the teacher's stopping test, the ANN's training sets and input maps,
the retraining signals and DAgger."""

import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
import torch

from oracles import batch_lvq_step
from qann_pipeline.core.config import ConfigError, parse
from qann_pipeline.envs.config import STOP, EnvConfig
from qann_pipeline.envs.reward import RewardConfig, potential
from qann_pipeline.learners.ann import (
    QANN,
    ANNConfig,
    input_map,
    load_model,
    save_model,
    soft_targets,
)
from qann_pipeline.learners.ann_data import MEAN_COLUMNS, training_set
from qann_pipeline.learners.controllers import ANNController
from qann_pipeline.learners.qlearning import (
    ConvergenceConfig,
    ConvergenceMonitor,
    QLearningConfig,
    train,
)
from qann_pipeline.learners.quantize import QuantizationConfig, Quantizer
from qann_pipeline.learners.retrain import (
    RetrainConfig,
    RetrainingController,
    TableCritic,
    signal_function,
)
from qann_pipeline.worlds import Task, World

LOW = [0.1] * 8 + [0.0, -math.pi]
HIGH = [5.0] * 8 + [14.2, math.pi]


def open_world():
    tasks = tuple(Task((1.0 + 1.5 * i, 1.0), 0.5 * i, (8.5 - i, 8.5)) for i in range(5))
    return World((10.0, 10.0), (), tasks)


# -- the teacher's stopping test -----------------------------------------------------------------


def test_policy_rule_needs_a_stable_greedy_policy_and_stable_evaluations():
    m = ConvergenceMonitor(ConvergenceConfig(rule="policy", min_visits=2, policy_tol=0.3, stable_evals=2,
                                             stable_tol=0.05))
    q = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])
    visits = np.array([[5, 0, 0, 0]] * 3 + [[1, 0, 0, 0]])  # the last state is not watched
    assert not m.add_eval(0.5, q, visits) and m.changed == [None]
    assert not m.add_eval(0.5, q, visits)  # the first evaluation has nothing to compare with
    assert m.add_eval(0.52, q, visits) and m.changed[-1] == 0.0
    q2 = q.copy()
    q2[3] = [5.0, 0, 0, 0]  # an unwatched state changes: still converged
    assert m.add_eval(0.52, q2, visits)
    q3 = q2.copy()
    q3[0] = [0, 5.0, 0, 0]  # one of three watched states changes: 0.33 > 0.3
    assert not m.add_eval(0.52, q3, visits) and abs(m.changed[-1] - 1 / 3) < 1e-9
    assert not m.add_eval(0.52, q3, visits)  # the change is still in the last two evaluations
    assert m.add_eval(0.50, q3, visits)
    assert not m.add_eval(0.60, q3, visits)  # success moved by 0.1
    assert not m.add(0.0)  # the max_dq rule is not this one
    dq = ConvergenceMonitor(ConvergenceConfig(rule="max_dq", window=2, tol=0.1))
    assert not dq.add(0.05) and dq.add(0.05) and not dq.add(0.2)
    assert not dq.add_eval(0.5, q, visits) and not dq.add_eval(0.5, q, visits)


def test_policy_convergence_is_recorded_and_stops_only_when_asked():
    conv = ConvergenceConfig(rule="policy", min_visits=5, policy_tol=0.05, stable_evals=2, stable_tol=1.0, stop=False)
    cfg = QLearningConfig(episodes=200, max_steps=150, eval_every=10, eval_max_steps=50, record_last=3, convergence=conv)
    res = train([open_world()], EnvConfig(), RewardConfig(), cfg, QuantizationConfig(), seed=1)
    assert res.episodes_run == 200 and res.converged_at is not None
    k = res.converged_at
    changed = {g["episode"]: g["greedy_changed_share"] for g in res.greedy_curve}
    assert changed[10] is None and changed[k] <= 0.05 and changed[k - 10] <= 0.05
    assert max(changed[e] for e in range(20, k - 10, 10)) > 0.05  # not met from the start
    assert sum(c["greedy_flips"] for c in res.curve) > 0  # single flips go on
    stopped = train([open_world()], EnvConfig(), RewardConfig(), replace(cfg, convergence=replace(conv, stop=True)),
                    QuantizationConfig(), seed=1)
    assert stopped.episodes_run == stopped.converged_at == k


def test_state_means_and_recorded_labels():
    cfg = QLearningConfig(episodes=30, max_steps=100, eval_every=10, eval_max_steps=30, record_last=30)
    res = train([open_world()], EnvConfig(), RewardConfig(), cfg, QuantizationConfig(), seed=0)
    t = res.table
    assert t.obs_count.sum() == res.steps  # every observation acted on, once
    seen = t.obs_count > 0
    assert np.array_equal(seen, t.obs_count > 0) and seen.sum() >= np.count_nonzero(t.visits.sum(axis=1))
    quantizer = Quantizer(QuantizationConfig(), (0.1, 5.0), math.hypot(10, 10))
    levels = quantizer.all_levels()
    mean_levels = np.array([quantizer.levels(o) for o in t.mean_observations()[seen].tolist()])
    # a state is a box in sonar and distance (the mean of points in a box lies in it); the paper's
    # bearing level is of |theta|, which is not convex, so it is left out
    assert np.array_equal(mean_levels[:, :9], levels[seen][:, :9])
    assert len(t.recent_labels) == len(t.recent_obs) > 0
    finals = t.recent_meta[:, 2] == 1
    assert (t.recent_labels[finals] == STOP).all() and set(t.recent_labels[~finals]) <= {0, 1, 2, 3}


# -- the ANN's training set and inputs -----------------------------------------------------------


def export_frames():
    """A tiny tables/samples pair as export_qtable writes them."""
    from qann_pipeline.envs.config import ACTION_NAMES
    from qann_pipeline.learners.export import OBS_COLUMNS

    rng = np.random.default_rng(0)
    q = rng.normal(size=(4, 4))
    tables = pd.DataFrame({"state_id": np.arange(4), "visits": [0, 3, 9, 0], "obs_count": [0, 3, 9, 2]})
    for k, name in enumerate(("forward", "left", "right", "rotate")):
        tables[f"q_{name}"] = q[:, k]
    for k, c in enumerate(MEAN_COLUMNS):
        tables[c] = np.float32(k + 0.5)
    tables["greedy_action"] = pd.Categorical.from_codes(np.argmax(q, axis=1), categories=list(ACTION_NAMES))
    obs = rng.uniform(0.2, 4.0, size=(5, 10)).astype(np.float32)
    obs[4, 8] = 0.1  # where the stop rule holds
    samples = pd.DataFrame(obs, columns=OBS_COLUMNS)
    samples["state_id"] = [1, 2, 2, 3, 1]
    samples["visits"] = tables["visits"].to_numpy()[samples["state_id"]]
    samples["label"] = np.int8(np.argmax(q, axis=1)[samples["state_id"]])
    samples.loc[4, "label"] = STOP
    samples["label_recorded"] = np.int8([3, 3, 3, 3, STOP])
    return tables, samples, q


def test_training_set_readings():
    tables, samples, q = export_frames()
    obs = training_set(samples, tables, ANNConfig())
    assert len(obs) == 4 and obs.weights is None and obs.targets is None  # state 3 was never updated
    assert list(training_set(samples, tables, ANNConfig(labels="recorded")).y) == [3, 3, 3, STOP]
    st = training_set(samples, tables, ANNConfig(samples="states", targets="q_values"))
    # states 1 and 2 (visited), then the one stop row
    assert list(st.state_ids) == [1, 2, 1] and list(st.y) == [*np.argmax(q[[1, 2]], axis=1), STOP]
    assert np.allclose(st.x[:2], np.arange(10) + 0.5)
    assert np.allclose(st.weights, [3 / 6, 9 / 6, 1.0])  # visits over their mean; the stop row 1
    assert np.allclose(st.targets[:2], soft_targets(q[[1, 2]])) and list(st.targets[2]) == [0, 0, 0, 0, 1]
    with pytest.raises(ConfigError, match="ann.min_visits"):
        training_set(samples, tables, ANNConfig(samples="states", min_visits=100))


def test_soft_targets_scale_q_values():
    t = soft_targets(np.array([[1.0, 3.0, 2.0, -1.0], [0.5, 0.5, 0.5, 0.5]]))
    assert np.allclose(t, [[0.5, 1.0, 0.75, 0.0, 0.0], [1, 1, 1, 1, 0]])


@pytest.mark.parametrize("scaling", ["minmax", "log_sonar", "standard"])
def test_input_maps_agree_between_torch_and_the_controller(scaling, tmp_path):
    x = np.random.default_rng(1).uniform(LOW, HIGH, size=(200, 10)).astype(np.float32)
    low, high, mask, clip = input_map(scaling, LOW, HIGH, x)
    model = QANN(8, low, high, input_log=mask, input_clip=clip)
    save_model(model, tmp_path / "m.pt")
    model, _ = load_model(tmp_path / "m.pt")  # the map travels with the file
    with torch.no_grad():
        z = model.scale(torch.as_tensor(x)).numpy()
    ctl = ANNController(model, 0.3)
    assert np.allclose(np.array([ctl.inputs(o) for o in x]), z, atol=1e-5)
    if scaling == "log_sonar":
        edge = model.scale(torch.tensor([[0.75] * 8 + [1.0, 0.0]]))[0, 0].item()
        assert abs(edge - math.log(0.75 / 0.1) / math.log(5.0 / 0.1)) < 1e-5  # 0.52, not 0.13
    if scaling == "standard":
        assert np.allclose(z.mean(axis=0), 0, atol=1e-4) and np.allclose(z.std(axis=0), 1, atol=1e-3)
    else:
        assert z.min() >= 0 and z.max() <= 1


def test_weighted_kohonen_step_is_the_weighted_mean():
    rows = torch.zeros(2, 3)
    h = torch.tensor([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]])
    w = torch.tensor([1.0, 3.0, 2.0])
    batch_lvq_step(rows, h, torch.tensor([0, 0, 1]), torch.tensor([1.0, 1.0, -1.0]) * w, 0.5, weights=w)
    assert torch.allclose(rows[0], 0.5 * torch.tensor([0.25, 0.75, 0.0]))
    assert torch.allclose(rows[1], torch.tensor([0.0, 0.0, -0.5]))


@pytest.mark.parametrize("balanced", [False, True])
def test_kohonen_output_rule_moves_each_target_row_to_its_class_mean(balanced):
    from qann_pipeline.learners.ann import _init_model, train_ann

    rng = np.random.default_rng(2)
    x = rng.uniform(LOW, HIGH, size=(60, 10)).astype(np.float32)
    y = np.array([0] * 40 + [1] * 15 + [2] * 5)
    cfg = ANNConfig(output_rule="target_row", lr_kohonen=1.0, epochs=1, batch_size=60,
                    class_weights="balanced" if balanced else "none")
    start = _init_model(cfg, x, y, LOW, HIGH, 0)
    with torch.no_grad():
        h = start.hidden_activations(torch.as_tensor(x))
    model = train_ann(x, y, np.arange(60), cfg, LOW, HIGH, validation=(x, y), seed=0).model
    for c in range(3):  # one batch, rate 1: the row lands on its class's mean h (before the eq. 6 step)
        assert torch.allclose(model.prototypes[c], h[torch.as_tensor(y == c)].mean(dim=0), atol=1e-5)
    assert torch.allclose(model.prototypes[3:], start.prototypes[3:])  # rows of absent actions stay


def test_bad_variant_values_name_their_key():
    for data, key in (({"samples": "rows"}, "ann.samples"), ({"labels": "live"}, "ann.labels"),
                      ({"targets": "soft"}, "ann.targets"), ({"input_scaling": "zscore"}, "ann.input_scaling"),
                      ({"dagger": {"rounds": -1}}, "ann.dagger.rounds"), ({"output_rule": "som"}, "ann.output_rule"),
                      ({"class_weights": "inverse"}, "ann.class_weights")):
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            parse(ANNConfig, data, "ann")
    for data, key in (({"signal": "reward"}, "retrain.signal"), ({"epsilon": 1.5}, "retrain.epsilon")):
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            parse(RetrainConfig, data, "retrain")
    with pytest.raises(ConfigError, match=r"qlearning\.convergence\.rule"):
        parse(QLearningConfig, {"convergence": {"rule": "quiet"}}, "qlearning")


# -- retraining signals --------------------------------------------------------------------------


def test_retraining_signals():
    obs = [1.0] * 8 + [4.0, 0.5]
    nxt = [9.0] + [2.0] * 7 + [3.0, -0.2]  # sonar 0 beyond the range: clipped in R
    rw = RewardConfig()
    r_fn = signal_function(RetrainConfig(signal="r"), rw, (0.1, 5.0))
    assert r_fn(obs, 0, 0.25, nxt, False) == 0.25
    big_r = signal_function(RetrainConfig(signal="R"), rw, (0.1, 5.0))
    assert big_r(obs, 0, 0.25, nxt, False) == pytest.approx(potential(rw.w, [5.0] + [2.0] * 7, 3.0, -0.2))
    quantizer = Quantizer(QuantizationConfig(), (0.1, 5.0), 14.2)
    q = np.zeros((quantizer.n_states, 4))
    s, s2 = quantizer.state_id(obs), quantizer.state_id(nxt)
    q[s, 1], q[s2] = 0.4, [0.1, 0.7, 0.2, 0.0]
    critic = TableCritic(q, quantizer, 0.9)
    assert critic(obs, 1, 0.25, nxt, False) == pytest.approx(0.25 + 0.9 * 0.7 - 0.4)
    assert critic(obs, 1, 0.25, nxt, True) == pytest.approx(0.25 - 0.4)  # no bootstrap at the end
    with pytest.raises(ValueError, match="critic"):
        signal_function(RetrainConfig(signal="td"), rw, (0.1, 5.0))


def test_the_signal_signs_the_update_and_exploration_is_seeded():
    torch.manual_seed(0)
    model = QANN(8, LOW, HIGH)
    obs = [1.0] * 8 + [4.0, 0.5]
    for z, closer in ((1.0, True), (-1.0, False)):
        ctl = RetrainingController(model, 0.3, RetrainConfig(lr=0.1), signal=lambda *a, z=z: z)
        a = ctl.act(obs)
        before = np.linalg.norm(ctl.rows[a] - ctl.last_h)
        ctl.observe(obs, a, -5.0, obs, False)  # the reward's own sign is not used: the signal's is
        assert (np.linalg.norm(ctl.rows[a] - ctl.last_h) < before) == closer
    explore = [RetrainingController(model, 0.3, RetrainConfig(epsilon=1.0), seed=3) for _ in range(2)]
    picks = [[c.act(obs) for _ in range(30)] for c in explore]
    assert picks[0] == picks[1] and len(set(picks[0])) == 4


# -- the stages with the variants (debug budgets) ------------------------------------------------


def test_states_dagger_and_td_through_the_stages(debug_pipeline, tmp_path):
    import shutil

    from qann_pipeline.core.paths import Paths
    from qann_pipeline.stages import retrain_ann, train_ann

    cfg, paths, _ = debug_pipeline
    seed = cfg["seeds"][0]
    cfg = {**cfg, "seeds": [seed], "ann": {**cfg["ann"], "samples": "states", "dagger": {"rounds": 1, "epochs": 2,
                                                                                          "max_steps": 50}},
           "retrain": {**cfg["retrain"], "signal": "td"}}
    p = Paths(cfg, tmp_path)
    for folder in ("train_worlds", "validation_worlds", "qtable_dir", "export_dir"):
        shutil.copytree(getattr(paths, folder), getattr(p, folder))
    m = train_ann.run(cfg, p, progress=False)["seeds"][str(seed)]
    assert "visited states" in m["training_set"]
    rounds = m["dagger_rounds"]
    assert len(rounds) == 2 and rounds[1]["rows_added"] > 0 and rounds[1]["rows"] == rounds[0]["rows"] + rounds[1]["rows_added"]
    curve = pd.read_csv(p.train_ann_curve)
    assert set(curve["round"]) == {0, 1}
    r = retrain_ann.run(cfg, p, progress=False)["seeds"][str(seed)]
    assert r["updates"] > 0 and p.seed(seed).qann_retrained.is_file()


# -- the named readings compose ------------------------------------------------------------------


@pytest.mark.slow
def test_every_variant_and_paper_literal_compose_into_a_valid_config():
    from pathlib import Path

    import yaml

    from qann_pipeline.cli import compose_params
    from qann_pipeline.pipeline.settings import load_config

    conf = Path(__file__).resolve().parents[1] / "conf"
    base = yaml.safe_load(compose_params(conf))
    variants = sorted(p.stem for p in (conf / "variant").glob("*.yaml"))
    assert {"base", "paper_literal", "modern", "td", "dagger"} <= set(variants)
    for v in variants:
        cfg = yaml.safe_load(compose_params(conf, [f"variant={v}", "study=qann"]))
        load_config(cfg)  # raises on any bad value
        assert cfg["evaluate"]["split"] == "validation" and cfg["seeds"] == [0, 1, 2]
        if v == "base":
            assert {k: cfg[k] for k in ("ann", "retrain", "qlearning", "reward")} == \
                {k: base[k] for k in ("ann", "retrain", "qlearning", "reward")}
    literal = yaml.safe_load(compose_params(conf, ["experiment=paper_literal"]))
    assert literal["ann"]["samples"] == "states" and literal["ann"]["lr_hidden"] == 0.01
    assert literal["retrain"]["signal"] == "R" and literal["reward"]["time_cost"] == 0.0
    assert yaml.safe_load(compose_params(conf, ["variant=paper_literal"]))["ann"] == literal["ann"]

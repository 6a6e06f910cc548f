from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from qann_pipeline.cli import compose_params
from qann_pipeline.core.config import ConfigError, parse
from qann_pipeline.core.errors import MissingInputError
from qann_pipeline.core.paths import Paths
from qann_pipeline.envs.config import EnvConfig
from qann_pipeline.envs.reward import RewardConfig
from qann_pipeline.learners.controllers import greedy_action
from qann_pipeline.learners.qlearning import (
    ConvergenceConfig,
    QLearningConfig,
    bellman_update,
    schedule,
    summary,
    train,
)
from qann_pipeline.learners.qtable import QTableError, load_qtable
from qann_pipeline.learners.quantize import QuantizationConfig
from qann_pipeline.stages import export_qtable, generate_worlds, qlearn
from qann_pipeline.worlds import Task, World

ROOT = Path(__file__).resolve().parents[1]


def test_bellman_update_on_a_three_state_chain():
    # A -> B (r = 1) -> C terminal (r = 2); gamma 0.9, alpha 0.5, Q starts at 0.
    # Sweep 1: Q_A = 0.5 (1 + 0.9 * 0) = 0.5;            Q_B = 0.5 * 2 = 1.0
    # Sweep 2: Q_A = 0.5 + 0.5 (1 + 0.9 * 1.0 - 0.5) = 1.2; Q_B = 1.0 + 0.5 (2 - 1.0) = 1.5
    # Sweep 3: Q_A = 1.2 + 0.5 (1 + 0.9 * 1.5 - 1.2) = 1.775; Q_B = 1.75
    qa, qb = [0.0] * 4, [0.0] * 4
    expected = [(0.5, 1.0), (1.2, 1.5), (1.775, 1.75)]
    for ea, eb in expected:
        bellman_update(qa, qb, 0, 1.0, 0.9, 0.5)
        dq = bellman_update(qb, None, 0, 2.0, 0.9, 0.5)  # terminal: no bootstrap
        assert qa[0] == pytest.approx(ea) and qb[0] == pytest.approx(eb)
    assert dq == pytest.approx(0.25)
    for _ in range(200):
        bellman_update(qa, qb, 0, 1.0, 0.9, 0.5)
        bellman_update(qb, None, 0, 2.0, 0.9, 0.5)
    assert qb[0] == pytest.approx(2.0) and qa[0] == pytest.approx(1.0 + 0.9 * 2.0)
    assert qa[1:] == [0.0] * 3  # other actions untouched


def test_greedy_action_eq3_ties_go_first():
    assert greedy_action([0.0, 0.0, 0.0, 0.0]) == 0
    assert greedy_action([0.1, 0.3, 0.3, -1.0]) == 1


def test_schedule_orders():
    inter = schedule(QLearningConfig(episodes=4), [2, 3])
    assert inter == [(0, 0), (1, 0), (0, 1), (1, 1), (0, 0), (1, 2), (0, 1), (1, 0)]
    seq = schedule(QLearningConfig(episodes=2, order="sequential"), [2, 3])
    assert seq == [(0, 0), (0, 1), (1, 0), (1, 1)]
    per_start = schedule(QLearningConfig(episodes=2, episodes_per="start"), [2, 3])
    assert len(per_start) == 2 * 2 + 2 * 3


def open_world():
    tasks = tuple(Task((1.0 + 1.5 * i, 1.0), 0.5 * i, (8.5 - i, 8.5)) for i in range(5))
    return World((10.0, 10.0), (), tasks)


def test_learning_in_an_open_world_reaches_90_percent():
    res = train([open_world()], EnvConfig(), RewardConfig(), QLearningConfig(episodes=300, eval_every=50, max_steps=300),
                QuantizationConfig())
    m = summary(res)
    assert m["greedy_success_rate"] >= 0.9
    # it learned: the untrained table (all Q equal, the greedy action forward everywhere) does not solve it
    from qann_pipeline.envs.observation import max_goal_distance
    from qann_pipeline.learners.qlearning import GreedyEvaluator
    from qann_pipeline.learners.quantize import Quantizer

    env = EnvConfig()
    quantizer = Quantizer(QuantizationConfig(), (env.sonar.min_range, env.sonar.max_range),
                          max_goal_distance([open_world()]))
    untrained = np.zeros((quantizer.n_states, 4))
    eval_env = replace(env, max_steps=QLearningConfig().eval_max_steps)  # as train() evaluates
    start = GreedyEvaluator([open_world()], eval_env, RewardConfig(), quantizer)(untrained, untrained)
    assert start["success_rate"] < 0.9
    assert m["states_visited"] > 0 and m["n_states"] == 2304


def tiny_run(seed, progress=False):
    cfg = QLearningConfig(episodes=60, max_steps=200, eval_every=10, eval_max_steps=50, record_last=5)
    return train([open_world()], EnvConfig(), RewardConfig(), cfg, QuantizationConfig(), progress=progress, seed=seed)


def test_progress_bar_changes_nothing():
    a, b = tiny_run(2), tiny_run(2, progress=True)
    assert a.q.tobytes() == b.q.tobytes() and np.array_equal(a.table.recent_obs, b.table.recent_obs)
    assert len(a.table.recent_obs) > 0


def test_same_seed_same_table_bytes(tmp_path):
    a, b, c = tiny_run(3), tiny_run(3), tiny_run(4)
    assert a.q.tobytes() == b.q.tobytes() and a.visits.tobytes() == b.visits.tobytes()
    assert a.q.tobytes() != c.q.tobytes()
    a.table.save(tmp_path / "a.npz")
    b.table.save(tmp_path / "b.npz")
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    t = load_qtable(tmp_path / "a.npz")
    assert np.array_equal(t.q, a.q) and t.quantization == a.table.quantization


def test_recent_observations_survive_early_convergence():
    # tol = inf converges as soon as the window is full: the ANN still gets the last episodes.
    cfg = QLearningConfig(episodes=40, max_steps=100, eval_every=10, eval_max_steps=20, record_last=5,
                          convergence=ConvergenceConfig(window=10, tol=1e9))
    res = train([open_world()], EnvConfig(), RewardConfig(), cfg, QuantizationConfig())
    assert res.converged_at == 10 and res.episodes_run == 10
    assert len(res.table.recent_obs) > 0
    assert set(res.table.recent_meta[:, 1]) <= set(range(5))


def test_bad_qtable_files(tmp_path):
    good = tmp_path / "good.npz"
    tiny_run(0).table.save(good)
    data = good.read_bytes()
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(QTableError, match="truncated.npz: unreadable Q-table file"):
        load_qtable(truncated)
    with pytest.raises(MissingInputError, match="none.npz: no such Q-table file"):
        load_qtable(tmp_path / "none.npz")
    other = tmp_path / "other.npz"
    np.savez(other, q=np.zeros((3, 4)))
    with pytest.raises(QTableError, match="not a Q-table file"):
        load_qtable(other)
    z = dict(np.load(good))
    z["q"] = np.zeros((10, 4))
    wrong = tmp_path / "wrong.npz"
    np.savez(wrong, **z)
    with pytest.raises(QTableError, match=r"q has shape \(10, 4\), expected \(2304, 4\)"):
        load_qtable(wrong)


@pytest.mark.parametrize("data,pattern", [
    ({"gamma": 1.0}, r"qlearning\.gamma: must be in \[0, 1\)"),
    ({"alpha": {"schedule": "harmonic"}}, r"qlearning\.alpha\.schedule: must be one of"),
    ({"epsilon": {"start": 0.1, "end": 0.5}}, r"qlearning\.epsilon: need 0 <= end <= start"),
    ({"episodes": 0}, r"qlearning\.episodes: must be >= 1"),
    ({"max_step": 10}, r"qlearning\.max_step: unknown key"),
])
def test_bad_qlearning_config(data, pattern):
    with pytest.raises(ConfigError, match=pattern):
        parse(QLearningConfig, data, "qlearning")


@pytest.fixture(scope="module")
def debug_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("pipeline")
    cfg = yaml.safe_load(compose_params(ROOT / "conf", ["experiment=debug"]))
    paths = Paths(cfg, root)
    generate_worlds.run(cfg, paths, progress=False)
    m_q = qlearn.run(cfg, paths, progress=False)
    m_e = export_qtable.run(cfg, paths, progress=False)
    return cfg, paths, m_q, m_e


def test_qlearn_and_export_stages(debug_run):
    cfg, paths, m_q, m_e = debug_run
    seeds = cfg["seeds"]
    assert len(seeds) >= 2 and all(paths.seed(s).qtable.is_file() for s in seeds)
    assert sorted(m_q["seeds"]) == sorted(map(str, seeds))
    m0 = m_q["seeds"][str(seeds[0])]
    assert m0["episodes_run"] == 2 * cfg["qlearning"]["episodes"]
    assert 0 < m0["states_visited"] <= 2304
    assert m0["validation_tasks"] == cfg["worlds"]["validation"]["n_worlds"] * cfg["worlds"]["validation"]["goals_per_world"]
    curve = pd.read_csv(paths.qlearn_curve)
    assert list(curve.columns[:6]) == ["seed", "episode", "world", "task", "return", "steps"]
    assert {"success", "max_dq"} <= set(curve.columns) and len(curve[curve["seed"] == seeds[0]]) == m0["episodes_run"]
    # the seeds are different runs
    a, b = (load_qtable(paths.seed(s).qtable) for s in seeds[:2])
    assert not np.array_equal(a.q, b.q)
    paths = paths.seed(seeds[0])
    m_e = m_e["seeds"][str(seeds[0])]
    tables = pd.read_parquet(paths.tables)
    assert len(tables) == 2304 and tables["state_id"].tolist() == list(range(2304))
    assert {"q_forward", "q_left", "q_right", "q_rotate", "visits", "greedy_action", "l_sonar0", "l_goal_bearing"} <= set(tables.columns)
    samples = pd.read_parquet(paths.samples)
    assert len(samples) == m_e["samples"]["rows"] > 0
    assert set(samples["source"].astype(str)) == {"greedy", "training"}
    # Labels are the greedy action of the sample's state, or stop where the stop rule holds.
    stop = samples["goal_distance"] < cfg["env"]["goal_radius"]
    assert (samples.loc[stop, "label_name"] == "stop").all()
    merged = samples[~stop].merge(tables[["state_id", "greedy_action"]], on="state_id")
    assert (merged["label_name"].astype(str) == merged["greedy_action"].astype(str)).all()
    assert (paths.metrics / "export_qtable.json").is_file()
    val = pd.read_parquet(paths.validation_samples)  # the teacher's labels on the validation worlds
    assert len(val) == m_e["validation_samples"]["rows"] > 0 and set(val["source"].astype(str)) == {"greedy"}


def test_signed_preset_changes_state_count(tmp_path, debug_run):
    cfg, paths, _, _ = debug_run
    signed = yaml.safe_load(compose_params(ROOT / "conf", ["experiment=debug", "quantization=signed"]))
    spaths = Paths(signed, tmp_path)
    import shutil

    shutil.copytree(paths.train_worlds, spaths.train_worlds)
    shutil.copytree(paths.validation_worlds, spaths.validation_worlds)
    qlearn.run(signed, spaths, progress=False)
    export_qtable.run(signed, spaths, progress=False)
    assert len(pd.read_parquet(spaths.seed(signed["seeds"][0]).tables)) == 2**8 * 3 * 5

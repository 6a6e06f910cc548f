"""The compiled Q-learning loop against the one-step-at-a-time loop on the gymnasium env: the same
tables, visits, curves and recorded samples, bit for bit."""

from __future__ import annotations

import random

import numpy as np
import pytest

from qann_pipeline.envs.config import EnvConfig
from qann_pipeline.envs.reward import RewardConfig
from qann_pipeline.learners.qlearning import AlphaConfig, ConvergenceConfig, QLearningConfig, train
from qann_pipeline.learners.qlearning_loop import _mt_below4, _mt_random
from qann_pipeline.learners.quantize import QuantizationConfig
from qann_pipeline.worlds import WorldsConfig, generate_split


@pytest.fixture(scope="module")
def worlds():
    cfg = WorldsConfig()
    return generate_split(cfg, "train", 0.25), generate_split(cfg, "validation", 0.25)[:6]


def test_mersenne_twister_is_cpythons():
    rnd = random.Random(12345)
    state = rnd.getstate()
    mt = np.array(state[1][:624], dtype=np.uint64)
    pos = np.array([state[1][624]], dtype=np.int64)
    ours = []
    for k in range(3000):  # crosses several regenerations of the state
        ours.append(_mt_random(mt, pos) if k % 3 else float(_mt_below4(mt, pos)))
    theirs = [rnd.random() if k % 3 else float(rnd.randrange(4)) for k in range(3000)]
    assert ours == theirs


def _same_run(a, b):
    assert np.array_equal(a.q, b.q) and np.array_equal(a.visits, b.visits)
    assert a.curve == b.curve and a.greedy_curve == b.greedy_curve
    assert (a.converged_at, a.kept_episode, a.steps, a.episodes_run) == (b.converged_at, b.kept_episode, b.steps,
                                                                         b.episodes_run)
    for f in ("recent_obs", "recent_meta", "recent_labels", "obs_sum", "obs_count"):
        assert np.array_equal(getattr(a.table, f), getattr(b.table, f)), f


@pytest.mark.parametrize("variant", ["default", "constant_alpha_signed", "converges"])
def test_compiled_loop_is_the_env_loop(worlds, variant):
    train_w, val_w = worlds
    quant = QuantizationConfig()
    cfg = QLearningConfig(episodes=24, eval_every=40, record_last=25, max_steps=400)
    if variant == "constant_alpha_signed":
        cfg = QLearningConfig(episodes=24, eval_every=30, record_last=10, alpha=AlphaConfig(schedule="constant"),
                              gamma=0.95, init_q=0.5, max_steps=300)
        quant = QuantizationConfig(name="signed", bearing_edges=(-1.5, -0.3, 0.3, 1.5), bearing_signed=True)
    if variant == "converges":  # the max_dq rule stops the run mid-chunk
        cfg = QLearningConfig(episodes=200, eval_every=1000, max_steps=40,
                              convergence=ConvergenceConfig(rule="max_dq", window=3, tol=10.0))
    env, rc = EnvConfig(), RewardConfig()
    a = train(train_w, env, rc, cfg, quant, validation=val_w, seed=5, compiled=False)
    b = train(train_w, env, rc, cfg, quant, validation=val_w, seed=5, compiled=True)
    _same_run(a, b)
    if variant == "converges":
        assert b.converged_at is not None and b.episodes_run < 1000
    assert b.steps > (50 if variant == "converges" else 500)


def test_compiled_loop_refuses_a_noisy_sonar(worlds):
    from qann_pipeline.core.config import parse

    noisy = parse(EnvConfig, {"sonar": {"noise_std": 0.05}}, "env")
    with pytest.raises(ValueError, match="compiled Q-learning"):
        train(worlds[0], noisy, RewardConfig(), QLearningConfig(episodes=1), QuantizationConfig(), compiled=True)

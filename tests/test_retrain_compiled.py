"""The compiled retraining loop against the one-step-at-a-time loop on the gymnasium env: the same
weights, curves and evaluations, bit for bit, for every signal, with and without exploration and
the hidden gradient step, in both schedules (episodes, and a step budget as ANN-only runs it)."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from qann_pipeline.envs.config import EnvConfig
from qann_pipeline.envs.observation import obs_bounds
from qann_pipeline.envs.reward import RewardConfig
from qann_pipeline.learners.quantize import QuantizationConfig, Quantizer
from qann_pipeline.learners.retrain import RetrainConfig, TableCritic, random_qann, reward_learning
from qann_pipeline.worlds import WorldsConfig, generate_split


@pytest.fixture(scope="module")
def worlds():
    cfg = WorldsConfig()
    return generate_split(cfg, "train", 0.25), generate_split(cfg, "validation", 0.25)[:4]


@pytest.mark.parametrize("signal,hidden,epsilon,budget", [
    ("r", "frozen", 0.1, None), ("R", "reward_gradient", 0.0, None), ("td", "reward_gradient", 0.3, None),
    ("r", "frozen", 0.2, 3000)])
def test_compiled_retraining_is_the_env_loop(worlds, signal, hidden, epsilon, budget):
    train_w, val_w = worlds
    env = EnvConfig()
    low, high = obs_bounds(env.sonar, train_w)
    cfg = RetrainConfig(episodes=30, eval_every=10, signal=signal, hidden=hidden, epsilon=epsilon, lr=0.05,
                        lr_hidden=0.05, max_steps=150)
    quant = Quantizer(QuantizationConfig(), (env.sonar.min_range, env.sonar.max_range))
    critic = TableCritic(np.random.default_rng(0).normal(size=(quant.n_states, 4)), quant, 0.9)
    runs = []
    for compiled in (False, True):
        model = random_qann(8, low, high, 5.0, seed=3)
        kw = dict(step_budget=budget, n_evals=4) if budget else dict(episodes=cfg.episodes)
        res = reward_learning(model, train_w, env, RewardConfig(), cfg, validation=val_w, seed=2, critic=critic,
                              compiled=compiled, **kw)
        runs.append((res, copy.deepcopy(model.state_dict())))
    (a, sa), (b, sb) = runs
    assert a.curve == b.curve and a.evals == b.evals
    assert (a.updates, a.kept_episode, a.steps) == (b.updates, b.kept_episode, b.steps)
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert a.updates > 100

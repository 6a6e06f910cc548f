"""The lean DQN training (``dqn._lean_training``, ``_lean_adam``, ``_lean_forward``,
``_lean_policy_calls``) against stable-baselines3's own methods: the same seed gives the same
weights, optimizer state, replay buffer, counters, RNG states and evaluation curve, bit for bit."""

import numpy as np
import pytest
import torch

from qann_pipeline.envs.config import EnvConfig
from qann_pipeline.envs.reward import RewardConfig
from qann_pipeline.learners import dqn

HP = {"learning_rate": 0.001, "buffer_size": 700, "learning_starts": 100, "batch_size": 32, "gamma": 0.99,
      "train_freq": 4, "gradient_steps": 1, "target_update_interval": 50, "exploration_fraction": 0.3,
      "exploration_initial_eps": 1.0, "exploration_final_eps": 0.05, "max_grad_norm": 0.05,  # (clipping active: the norms reach 0.3)
      "policy_kwargs": {"net_arch": [16, 16]}}


def _train(world, n_envs: int, lean: bool, monkeypatch):
    with monkeypatch.context() as m:
        if not lean:  # SB3's own predict, set_training_mode, train, collect_rollouts and Adam step
            m.setattr(dqn, "_lean_policy_calls", lambda policy: None)
            m.setattr(dqn, "_lean_training", lambda model: (lambda: None))
        cfg = dqn.DQNConfig(total_timesteps=1200, max_steps=60, eval_freq=400, eval_tasks=2, n_envs=n_envs,
                            hyperparams=HP)
        model, curve, kept, _ = dqn.train_dqn([world], EnvConfig(), RewardConfig(), cfg, seed=5)
    return model, curve, kept, np.random.get_state()


@pytest.mark.parametrize("n_envs", [pytest.param(1, marks=pytest.mark.slow), 3])  # 1 env: 4 s, the slow set
def test_lean_dqn_training_is_sb3s_bit_for_bit(cluttered_world, n_envs, monkeypatch):
    ref, ref_curve, ref_kept, ref_rng = _train(cluttered_world, n_envs, False, monkeypatch)
    new, curve, kept, rng = _train(cluttered_world, n_envs, True, monkeypatch)
    assert "train" not in new.__dict__ and "collect_rollouts" not in new.__dict__  # model.save sees SB3's attributes
    assert curve == ref_curve and kept == ref_kept and len(curve) == 3
    a, b = ref.policy.state_dict(), new.policy.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    oa, ob = ref.policy.optimizer.state_dict()["state"], new.policy.optimizer.state_dict()["state"]
    assert oa.keys() == ob.keys() and all(torch.equal(oa[i][k], ob[i][k]) for i in oa for k in oa[i])
    for name in ("num_timesteps", "_n_updates", "_n_calls", "_episode_num", "exploration_rate",
                 "_current_progress_remaining"):
        assert getattr(new, name) == getattr(ref, name), name
    assert np.array_equal(new._last_obs, ref._last_obs) and np.array_equal(new._last_original_obs, ref._last_original_obs)
    rb, rr = new.replay_buffer, ref.replay_buffer
    assert (rb.pos, rb.full) == (rr.pos, rr.full) and rr.full  # the buffer wrapped around
    for name in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
        assert np.array_equal(getattr(rb, name), getattr(rr, name)), name
    assert list(new.ep_success_buffer) == list(ref.ep_success_buffer)
    assert all(np.array_equal(x, y) for x, y in zip(rng[1:3], ref_rng[1:3])) and rng[3:] == ref_rng[3:]
    sa, sr = new.action_space.np_random.bit_generator.state, ref.action_space.np_random.bit_generator.state
    assert sa == sr
    assert new.policy.training == ref.policy.training
    assert all(m.training == r.training for m, r in zip(new.policy.q_net.modules(), ref.policy.q_net.modules()))

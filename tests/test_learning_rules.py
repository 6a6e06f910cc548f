"""The learning rules as written in the docstrings: Q-learning's alpha and epsilon schedules, its
terminal/truncated updates and the kept table; retraining's hidden-layer step against autograd;
the reward under sonar noise; the straight-to-goal reference controller."""

import math

import numpy as np
import pytest
import torch

from qann_pipeline.envs import PioneerNavEnv
from qann_pipeline.envs.config import EnvConfig
from qann_pipeline.envs.observation import input_bounds
from qann_pipeline.envs.reward import RewardConfig, potential
from qann_pipeline.learners.ann import QANN
from qann_pipeline.learners.controllers import StraightToGoalController, run_episode
from qann_pipeline.learners.qlearning import (
    AlphaConfig,
    EpsilonConfig,
    QLearningConfig,
    bellman_update,
    train,
)
from qann_pipeline.learners.quantize import QuantizationConfig, Quantizer
from qann_pipeline.learners.retrain import RetrainConfig, RetrainingController
from qann_pipeline.worlds import Task, World

STOP = 4
FAR = 5.0


# -- eq. (2): terminal and truncated transitions ----------------------------------------------


def test_bellman_update_bootstraps_only_when_given_the_next_row():
    """Q = [1, 2, 3, 4], update action 1 with r = 0.5, gamma 0.9, alpha 0.5."""
    q = [1.0, 2.0, 3.0, 4.0]
    dq = bellman_update(q, None, 1, 0.5, 0.9, 0.5)  # terminal: target r = 0.5
    assert q == [1.0, 1.25, 3.0, 4.0] and dq == pytest.approx(-0.75)
    q = [1.0, 2.0, 3.0, 4.0]
    dq = bellman_update(q, [0.0, 3.0, -1.0, 2.0], 1, 0.5, 0.9, 0.5)  # target 0.5 + 0.9 * 3 = 3.2
    assert q[1] == pytest.approx(2.6) and dq == pytest.approx(0.6)
    assert q[0] == 1.0 and q[2:] == [3.0, 4.0]
    q = [1.0, 2.0, 3.0, 4.0]
    bellman_update(q, [-1.0, -2.0, -3.0, -4.0], 1, 0.5, 0.9, 0.5)  # the max, negative: 0.5 - 0.9 = -0.4
    assert q[1] == pytest.approx(2.0 + 0.5 * (-0.4 - 2.0))


# A robot 0.3 m from the east wall and facing it: its first forward step collides (terminal).
# The two goals give two different rewards from the same quantized start state.
WALL_WORLD = World((10.0, 10.0), (), (Task((9.55, 5.0), 0.0, (5.0, 5.0)), Task((9.55, 5.0), 0.0, (9.0, 9.0))))
OPEN_WORLD = World((10.0, 10.0), (), (Task((2.0, 5.0), 0.0, (8.0, 5.0)),))


def first_step(world, task):
    """State id, reward and end flags of a forward step from ``task``'s start (noise-free env)."""
    env = PioneerNavEnv(world=world, config=EnvConfig())
    quantizer = Quantizer(QuantizationConfig(), (0.1, 5.0), math.hypot(*world.size))
    obs, _ = env.reset(seed=0, options={"task": task})
    obs2, r, term, _, _ = env.step(0)
    return quantizer.state_id(obs.tolist()), quantizer.state_id(obs2.tolist()), r, term


def greedy_forward_cfg(**kw) -> QLearningConfig:
    """No exploration (epsilon 0); Q ties go to forward, so every step is forward."""
    base = {"episodes": 1, "max_steps": 5, "eval_every": 1000, "eval_max_steps": 5, "record_last": 0, "keep": "last",
            "epsilon": EpsilonConfig(0.0, 0.0, 1.0), "alpha": AlphaConfig(schedule="constant", value=0.5)}
    base.update(kw)
    return QLearningConfig(**base)


@pytest.mark.parametrize("init_q", [0.0, 2.0])
def test_a_terminal_step_in_train_does_not_bootstrap(init_q):
    """One episode, one colliding step: Q(s, forward) = Q0 + alpha (r - Q0), no gamma max Q(s')
    (with Q0 = 0 that is alpha * r; Q0 = 2 makes a bootstrap visible: max Q(s', .) would be 2)."""
    s, _, r, term = first_step(WALL_WORLD, 0)
    assert term
    res = train([World(WALL_WORLD.size, (), WALL_WORLD.tasks[:1])], EnvConfig(), RewardConfig(),
                greedy_forward_cfg(init_q=init_q), QuantizationConfig())
    assert res.steps == 1 and res.visits[s, 0] == 1
    assert res.q[s, 0] == pytest.approx(init_q + 0.5 * (r - init_q), abs=1e-12)
    if init_q == 0.0:
        assert res.q[s, 0] == pytest.approx(0.5 * r, abs=1e-12)


def test_a_truncated_step_in_train_bootstraps():
    """max_steps = 1 in an open room: the forward step is a time-out, and
    Q = Q0 + alpha (r + gamma max Q(s', .) - Q0) with max Q(s', .) = Q0 = 2."""
    s, _, r, term = first_step(OPEN_WORLD, 0)
    assert not term
    res = train([OPEN_WORLD], EnvConfig(), RewardConfig(), greedy_forward_cfg(init_q=2.0, max_steps=1),
                QuantizationConfig())
    assert res.steps == 1 and res.curve[0]["success"] == 0 and res.curve[0]["collision"] == 0
    assert res.q[s, 0] == pytest.approx(2.0 + 0.5 * (r + 0.9 * 2.0 - 2.0), abs=1e-12)


# -- alpha and epsilon schedules -----------------------------------------------------------------


@pytest.mark.parametrize("alpha,expected", [
    # visits: alpha_n = max(min, 1 / (1 + n)^omega), n = earlier updates of (s, a)
    (AlphaConfig(schedule="visits", omega=1.0, min=0.3), [1.0, 1 / 2, 1 / 3, 0.3, 0.3, 0.3, 0.3, 0.3]),
    (AlphaConfig(schedule="visits", omega=0.5, min=0.0), [1.0, 2**-0.5, 3**-0.5, 0.5, 5**-0.5, 6**-0.5, 7**-0.5,
                                                          8**-0.5]),
    # constant: alpha_n = value
    (AlphaConfig(schedule="constant", value=0.25, omega=1.0, min=0.9), [0.25] * 8),
], ids=["visits-omega1-floor", "visits-omega0.5", "constant"])
def test_alpha_schedule_at_hand_computed_points(alpha, expected):
    """``AlphaConfig.at(n)``, and what train does with it: 8 one-step (colliding, terminal)
    episodes alternating between two tasks that share the start state but not the reward:
    Q_{n+1} = Q_n + alpha_n (r_n - Q_n), from Q_0 = -100."""
    assert [alpha.at(n) for n in range(8)] == pytest.approx(expected, abs=1e-15)
    (s, _, r0, _), (s_b, _, r1, _) = first_step(WALL_WORLD, 0), first_step(WALL_WORLD, 1)
    assert s == s_b and abs(r0 - r1) > 0.05  # the schedule shows only when the targets differ
    cfg = greedy_forward_cfg(episodes=8, init_q=-100.0, alpha=alpha)
    res = train([WALL_WORLD], EnvConfig(), RewardConfig(), cfg, QuantizationConfig())
    assert [c["task"] for c in res.curve] == [0, 1] * 4 and all(c["steps"] == 1 for c in res.curve)
    q = -100.0
    for a, r in zip(expected, [r0, r1] * 4):
        q += a * (r - q)
    assert res.visits[s, 0] == 8
    assert res.q[s, 0] == pytest.approx(q, abs=1e-12)


def test_epsilon_schedule_is_linear_then_flat():
    """start 1.0, end 0.1 over decay_share 0.5 of 100 episodes: 1 - 0.9 e / 50, then 0.1."""
    eps = EpsilonConfig(start=1.0, end=0.1, decay_share=0.5)
    for episode, value in [(0, 1.0), (10, 0.82), (25, 0.55), (49, 0.118), (50, 0.1), (80, 0.1), (99, 0.1)]:
        assert eps.at(episode, 100) == pytest.approx(value, abs=1e-12), episode
    assert EpsilonConfig(start=0.5, end=0.5, decay_share=1.0).at(30, 100) == 0.5
    # train records the rate each episode used
    res = train([OPEN_WORLD], EnvConfig(), RewardConfig(),
                QLearningConfig(episodes=10, max_steps=3, eval_every=100, eval_max_steps=3, record_last=0,
                                epsilon=EpsilonConfig(start=1.0, end=0.1, decay_share=0.5)),
                QuantizationConfig())
    assert [c["epsilon"] for c in res.curve] == pytest.approx([1.0 - 0.9 * min(e / 5, 1.0) for e in range(10)])


# -- qlearning.keep -----------------------------------------------------------------------------------


FIVE_TASKS = World((10.0, 10.0), (), tuple(Task((1.0 + 1.5 * i, 1.0), 0.5 * i, (8.5 - i, 8.5)) for i in range(5)))


def keep_run(seed, keep):
    cfg = QLearningConfig(episodes=40, max_steps=150, eval_every=5, eval_max_steps=60, record_last=0, keep=keep)
    return train([FIVE_TASKS], EnvConfig(), RewardConfig(), cfg, QuantizationConfig(), seed=seed)


def test_keep_best_takes_the_later_best_evaluation_and_keep_last_the_last():
    """With keep: best the table is the one at the best greedy success (ties: the later); with
    keep: last the one at the last evaluation. The visit counts prove which episode a table is
    from: they sum to the steps of the episodes before it."""
    for seed in range(20):  # the first seed whose curve has a tie at its best, and a worse last one
        best = keep_run(seed, "best")
        rates = [g["success_rate"] for g in best.greedy_curve]
        top = max(rates)
        if rates.count(top) >= 2 and rates[-1] < top:
            break
    else:
        pytest.fail("no seed in 0..19 gives a tie at the best evaluation and a worse last one")
    last = keep_run(seed, "last")
    assert last.greedy_curve == best.greedy_curve  # keep changes what is returned, not the training
    later_best = max(g["episode"] for g in best.greedy_curve if g["success_rate"] == top)
    first_best = min(g["episode"] for g in best.greedy_curve if g["success_rate"] == top)
    assert first_best < later_best
    assert best.kept_episode == later_best
    assert last.kept_episode == last.greedy_curve[-1]["episode"] == last.episodes_run
    assert best.visits.sum() == sum(c["steps"] for c in best.curve[:later_best])
    assert last.visits.sum() == last.steps
    assert not np.array_equal(best.q, last.q)


def test_best_keeper_ties_rules_and_lazy_snapshots():
    """BestKeeper, the one selection rule: ``later`` keeps an equal score's newer snapshot,
    ``earlier`` the first; ``last`` keeps every offer; a snapshot is taken only when kept; the
    starting point stays when nothing beats it."""
    from qann_pipeline.core.selection import BestKeeper

    taken = []

    def snap(tag):
        return lambda: taken.append(tag) or tag

    later, earlier, last = BestKeeper("later"), BestKeeper("earlier"), BestKeeper(rule="last")
    for step, score in enumerate([0.2, 0.5, 0.5, 0.1]):
        for k in (later, earlier, last):
            k.offer(step, score, snap((id(k), step)))
    assert (later.step, later.score) == (2, 0.5)
    assert (earlier.step, earlier.score) == (1, 0.5)
    assert (last.step, last.score) == (3, 0.1)
    assert taken.count((id(earlier), 2)) == 0 and taken.count((id(later), 2)) == 1  # lazy: only kept ones copied
    start = BestKeeper("later", score=0.6, step=0, value="untrained")
    assert not start.offer(5, 0.5, snap("x")) and start.value == "untrained" and start.step == 0
    with pytest.raises(ValueError, match="ties"):
        BestKeeper("sometimes")


def test_numpy_prediction_mirror_agrees_with_the_torch_model():
    """The paper trainer's accuracies use the numpy forward pass (ann._np_predict); it must pick
    the actions QANN.predict picks, on inputs across and beyond the input box."""
    from qann_pipeline.learners.ann import _np_predict

    torch.manual_seed(1)
    model = QANN(8, LOW, HIGH)
    with torch.no_grad():
        model.prototypes.copy_(torch.rand(5, 8))
        model.hidden.weight.mul_(6.0)  # spread the activations: every action wins somewhere
    obs = np.random.default_rng(0).uniform(np.asarray(LOW) - 1, np.asarray(HIGH) + 1, (2000, 10)).astype(np.float32)
    with torch.no_grad():
        s = model.scale(torch.as_tensor(obs)).numpy()
    W, b, P = (t.detach().numpy() for t in (model.hidden.weight, model.hidden.bias, model.prototypes))
    ours, theirs = _np_predict(W, b, P, s), model.predict(obs)
    assert len(set(theirs.tolist())) >= 3
    assert np.array_equal(ours, theirs)


# -- retraining's hidden step (retrain.hidden = reward_gradient) ----------------------------------


LOW, HIGH = input_bounds((0.1, 5.0), 14.0)
OBS = [1.0, 2.0, 3.0, 4.0, 4.5, 3.5, 2.5, 1.5, 6.0, 0.4]


def small_model() -> QANN:
    torch.manual_seed(0)
    model = QANN(8, LOW, HIGH)
    with torch.no_grad():  # rows near h: scores well inside (0, 1), so the gradient is not tiny
        h = model.hidden_activations(torch.tensor([OBS]))[0]
        model.prototypes.copy_(h + 0.15 * torch.randn(5, 8))
    return model


@pytest.mark.parametrize("reward", [0.7, -1.3])
def test_reward_gradient_hidden_step_equals_autograd(reward):
    """W_ij <- W_ij - lr_hidden r dE_c/dW_ij, E_c = sum_m (y_m - [m = c])^2 / 2, y_m = exp(-beta
    ||h - W_m||^2) with the rows fixed (retrain.py); the rows: W_c += sign(r) lr (h - W_c)."""
    model = small_model()
    lr, lr_hidden = 0.05, 0.5
    ctl = RetrainingController(model, 0.3, RetrainConfig(lr=lr, hidden="reward_gradient", lr_hidden=lr_hidden))
    action = ctl.act(OBS)
    assert action < STOP
    w0 = model.hidden.weight.detach().double().clone().requires_grad_(True)
    b0 = model.hidden.bias.detach().double().clone().requires_grad_(True)
    rows0 = model.prototypes.detach().double().clone()
    beta = float(model.score_scale)
    x = ((torch.tensor(OBS, dtype=torch.float64) - torch.tensor(LOW, dtype=torch.float64))
         / (torch.tensor(HIGH, dtype=torch.float64) - torch.tensor(LOW, dtype=torch.float64))).clamp(0, 1)
    h = torch.sigmoid(w0 @ x + b0)
    y = torch.exp(-beta * ((h[None, :] - rows0) ** 2).sum(dim=1))
    target = torch.nn.functional.one_hot(torch.tensor(action), 5).double()
    (0.5 * ((y - target) ** 2).sum()).backward()
    expected_w = (w0 - lr_hidden * reward * w0.grad).detach().numpy()
    expected_b = (b0 - lr_hidden * reward * b0.grad).detach().numpy()
    expected_rows = rows0.numpy().copy()
    expected_rows[action] += math.copysign(1.0, reward) * lr * (h.detach().numpy() - expected_rows[action])

    ctl.observe(OBS, action, reward, None, False)
    assert np.abs(expected_w - w0.detach().numpy()).max() > 1e-3  # a real step, not a rounding
    np.testing.assert_allclose(ctl.w, expected_w, rtol=0, atol=1e-6)
    np.testing.assert_allclose(ctl.b, expected_b, rtol=0, atol=1e-6)
    np.testing.assert_allclose(ctl.rows, expected_rows, rtol=0, atol=1e-6)
    ctl.to_model(model)  # written back into the torch model (float32)
    np.testing.assert_allclose(model.hidden.weight.detach().numpy(), expected_w, rtol=0, atol=1e-6)

    frozen = RetrainingController(small_model(), 0.3, RetrainConfig(lr=lr, hidden="frozen", lr_hidden=lr_hidden))
    frozen.act(OBS)
    frozen.observe(OBS, action, reward, None, False)
    np.testing.assert_array_equal(frozen.w, w0.detach().numpy())


# -- the reward under sonar noise -----------------------------------------------------------------


def test_reward_uses_the_noise_free_ranges_under_sonar_noise(cluttered_world):
    """r_t = R(after) - R(before), eq. (4)-(5) (terminal and time terms off), from the env's
    noise-free ``sonar_ranges``, not from the noisy observation."""
    cfg = RewardConfig(collision=0.0, goal=0.0, time_cost=0.0)
    env = PioneerNavEnv(world=cluttered_world, config={"sonar": {"noise_std": 0.2}}, reward=cfg)
    obs, _ = env.reset(seed=3, options={"task": 0})
    for action in [0, 0, 1, 0, 2, 0]:
        before = (list(env.sonar_ranges), env.goal_distance, env.goal_bearing)
        noisy_before = obs.copy()
        obs, r, term, trunc, _ = env.step(action)
        assert not (term or trunc)
        clean = list(env.sonar_ranges)
        assert np.abs(obs[:8] - np.asarray(clean)).max() > 0.01  # the observation is noisy
        expected = potential(cfg.w, clean, env.goal_distance, env.goal_bearing) - potential(cfg.w, *before)
        from_noisy = (potential(cfg.w, obs[:8].tolist(), float(obs[8]), float(obs[9]))
                      - potential(cfg.w, noisy_before[:8].tolist(), float(noisy_before[8]), float(noisy_before[9])))
        assert r == pytest.approx(expected, abs=1e-9)
        assert abs(r - from_noisy) > 1e-4


# -- the straight-to-goal reference ---------------------------------------------------------------


def observation(bearing=0.0, goal_distance=5.0, sonars=None):
    s = [FAR] * 8 if sonars is None else list(sonars)
    return s + [goal_distance, bearing]


def test_straight_to_goal_turns_towards_the_goal_beyond_the_tolerance():
    ctl = StraightToGoalController(0.3, near=0.5, bearing_tolerance=0.3)
    assert ctl.act(observation(0.31)) == 1  # goal to the left: left
    assert ctl.act(observation(2.5)) == 1
    assert ctl.act(observation(-0.31)) == 2  # goal to the right: right
    assert ctl.act(observation(-2.5)) == 2
    for bearing in (0.0, 0.29, -0.29, 0.3, -0.3):  # within the tolerance: forward
        assert ctl.act(observation(bearing)) == 0, bearing


def test_straight_to_goal_turns_away_from_a_near_front_obstacle():
    ctl = StraightToGoalController(0.3, near=0.5, bearing_tolerance=0.3)
    for k in (2, 3, 4, 5):  # the front sonars, within 30 deg of the heading
        left_room = [FAR, FAR, FAR, FAR, FAR, FAR, 0.6, 0.6]  # more room on the left (#0, #1)
        left_room[k] = 0.49
        right_room = [0.6, 0.6, FAR, FAR, FAR, FAR, FAR, FAR]
        right_room[k] = 0.49
        assert ctl.act(observation(0.0, sonars=left_room)) == 1, k
        assert ctl.act(observation(0.0, sonars=right_room)) == 2, k
        # the obstacle rule comes before the goal: the goal on the left, the room on the right
        assert ctl.act(observation(1.0, sonars=right_room)) == 2, k
        nearly = list(left_room)
        nearly[k] = 0.51  # not nearer than `near`: straight on
        assert ctl.act(observation(0.0, sonars=nearly)) == 0, k
    for k in (0, 1, 6, 7):  # side sonars do not count as an obstacle ahead
        side = [FAR] * 8
        side[k] = 0.2
        assert ctl.act(observation(0.0, sonars=side)) == 0, k


def test_straight_to_goal_stops_inside_the_goal_radius():
    ctl = StraightToGoalController(0.3, near=0.5, bearing_tolerance=0.3)
    assert ctl.act(observation(2.0, goal_distance=0.29)) == STOP
    assert ctl.act(observation(0.0, goal_distance=0.29, sonars=[0.2] * 8)) == STOP
    assert ctl.act(observation(2.0, goal_distance=0.3)) == 1  # the rule is d_rg < goal radius


def test_straight_to_goal_reaches_the_goal_in_an_open_world():
    """Facing away from the goal: it turns round, then drives there."""
    world = World(size=(10, 10), tasks=(Task((2.0, 2.0), math.pi, (8.0, 7.0)),))
    env = PioneerNavEnv(world=world, config={"max_steps": 200})
    r = run_episode(env, StraightToGoalController(0.3), 0)
    assert r.success and not r.collision
    assert r.path_length < 1.3 * math.dist((2.0, 2.0), (8.0, 7.0))

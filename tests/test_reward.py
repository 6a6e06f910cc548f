
import pytest

from qann_pipeline.core.config import ConfigError, parse
from qann_pipeline.envs import PioneerNavEnv
from qann_pipeline.envs.reward import RewardConfig, potential, step_reward
from qann_pipeline.worlds import Task, World


def test_eq4_by_hand():
    w = [-0.1, -0.2, -0.3, -0.4, -0.5, -0.6, -0.7, -0.8, -1.5, -0.25]
    d = [1.0, 2.0, 3.0, 4.0, 5.0, 0.5, 0.25, 0.1]
    expected = -sum(wi * di for wi, di in zip(w, d)) + (-1.5) * 2.0 + (-0.25) * abs(-0.7)
    assert potential(w, d, 2.0, -0.7) == pytest.approx(expected)


def test_eq5_is_the_difference_plus_terminal_and_time_terms():
    cfg = RewardConfig(collision=-3.0, goal=7.0, time_cost=0.4)
    r, terms = step_reward(cfg, (1.0, -5.0, -0.2), (0.8, -4.5, -0.1), collision=False, success=True, duration=0.5)
    assert r == pytest.approx((0.8 - 1.0) + (-4.5 + 5.0) + (-0.1 + 0.2) + 7.0 - 0.2)
    assert sum(terms.values()) == pytest.approx(r)
    r, _ = step_reward(cfg, (1.0, -5.0, -0.2), (1.0, -5.0, -0.2), collision=True, success=False, duration=1.0)
    assert r == pytest.approx(-3.0 - 0.4)


def one_step(start, heading, goal, action=0):
    env = PioneerNavEnv(world=World((10.0, 10.0), (), (Task(start, heading, goal),)))
    env.reset(options={"task": 0})
    return env.step(action)


def test_step_towards_goal_in_open_world_is_positive():
    _, r, *_ = one_step((3.0, 5.0), 0.0, (8.0, 5.0))
    assert r > 0


def test_step_towards_wall_is_negative():
    # Facing the east wall 0.6 m away, goal off to the side: the sonars shorten, d_rg grows.
    _, r, term, _, info = one_step((9.15, 5.0), 0.0, (9.0, 1.0))
    assert not term
    assert info["reward_obstacle"] < 0
    assert r < 0


# The paper preset (conf/reward/paper.yaml: eq. 5 alone) is checked as the pipeline composes it:
# tests/test_pipeline_config.py, test_paper_reward_preset_is_eq5_alone.


@pytest.mark.parametrize("data,pattern", [
    ({"w": [-1.0] * 9}, r"reward\.w: needs 10 weights \(w0\.\.w9\), got 9"),
    ({"w": [-1.0] * 11}, r"reward\.w: needs 10 weights"),
    ({"w": ["a"] * 10}, r"reward\.w\[0\]: expected a number"),
    ({"time_cost": -1.0}, r"reward\.time_cost: must be >= 0"),
    ({"colision": -1.0}, r"reward\.colision: unknown key"),
])
def test_bad_reward_config(data, pattern):
    with pytest.raises(ConfigError, match=pattern):
        parse(RewardConfig, data, "reward")

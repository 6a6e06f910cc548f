"""Bug2, the reference that needs no learning (issue 16): tested by construction."""

import math

import numpy as np
import pytest

from qann_pipeline.core.config import ConfigError, parse
from qann_pipeline.envs import PioneerNavEnv
from qann_pipeline.envs.config import EnvConfig
from qann_pipeline.evaluation.evaluation import Bug2Config, EvaluateConfig
from qann_pipeline.evaluation.methods import BY_NAME
from qann_pipeline.learners.controllers import run_episode
from qann_pipeline.worlds import Rect, Task, World, WorldError, world_from_json

ENV = EnvConfig()


def bug2():
    return BY_NAME["bug2"].load(None, ENV, EvaluateConfig())


def straight():
    return BY_NAME["straight_to_goal"].load(None, ENV, EvaluateConfig())


def run(world, controller, task=0, max_steps=500):
    env = PioneerNavEnv(world=world, config={"max_steps": max_steps})
    return run_episode(env, controller, task, keep_trajectory=True)


@pytest.mark.parametrize("start,heading,goal", [
    ((2.0, 5.0), 0.0, (8.0, 5.0)),      # head-on: the side with less room decides
    ((2.0, 5.4), 0.2, (8.0, 4.6)),      # the obstacle nearer on one front side
    ((8.0, 4.7), math.pi, (2.0, 5.3)),  # the mirror image
])
def test_it_goes_round_a_box_between_start_and_goal(start, heading, goal):
    world = World((10.0, 10.0), (Rect((5.0, 5.0), (1.5, 3.0), 0.0),), (Task(start, heading, goal),))
    res = run(world, bug2())
    assert res.success and not res.collision
    xs = np.array(res.trajectory)
    # it went round the box: above or below it, not through
    passing = xs[(xs[:, 0] > 4.25) & (xs[:, 0] < 5.75)]
    assert len(passing) and (np.all(passing[:, 1] > 6.5) or np.all(passing[:, 1] < 3.5))


def u_world(start=(5.6, 5.0), heading=0.0):
    """A U (three walls) open to the left, away from the goal on the right; the robot starts in
    its cup facing the goal."""
    walls = (Rect((7.0, 5.0), (0.3, 4.0), 0.0), Rect((5.6, 6.85), (3.0, 0.3), 0.0), Rect((5.6, 3.15), (3.0, 0.3), 0.0))
    return World((12.0, 10.0), walls, (Task(start, heading, (10.5, 5.0)),))


@pytest.mark.parametrize("start,heading", [((5.6, 5.0), 0.0), ((5.0, 4.2), 0.5), ((6.2, 5.8), -0.4)])
def test_it_gets_out_of_a_u_open_away_from_the_goal(start, heading):
    world = u_world(start, heading)
    world_from_json(world.to_json())  # a valid world: the goal is reachable
    res = run(world, bug2())
    assert res.success and not res.collision
    xs = np.array(res.trajectory)
    assert xs[:, 0].min() < 4.1  # it left through the opening, behind the start
    # the memoryless reference does not: it turns back into the cup until it hits or times out
    assert not run(world, straight()).success


def test_a_goal_inside_an_enclosure_is_refused_by_validation():
    box = (Rect((7.0, 5.0), (0.3, 3.0), 0.0), Rect((9.0, 5.0), (0.3, 3.0), 0.0),
           Rect((8.0, 6.5), (2.3, 0.3), 0.0), Rect((8.0, 3.5), (2.3, 0.3), 0.0))
    world = World((12.0, 10.0), box, (Task((2.0, 5.0), 0.0, (8.0, 5.0)),))
    with pytest.raises(WorldError, match=r"tasks\[0\]\.goal: .* is unreachable"):
        world_from_json(world.to_json())


def test_its_dead_reckoned_position_is_the_true_one():
    # The heading from its own actions, with (d_rg, theta_rg), gives the robot's position
    # relative to the goal in the frame of the start heading: compared with the env's pose.
    world = World((10.0, 10.0), (Rect((5.0, 5.0), (1.5, 3.0), 0.0),), (Task((2.0, 4.0), 0.7, (8.0, 6.0)),))
    env = PioneerNavEnv(world=world)
    ctl = bug2()
    obs, info = env.reset(options={"task": 0})
    ctl.reset()
    h0 = 0.7
    for _ in range(40):
        o = obs.tolist()
        a = ctl.act(o)
        px, py = ctl._position(o)
        gx, gy = world.tasks[0].goal
        dx, dy = info["x"] - gx, info["y"] - gy
        c, s = math.cos(-h0), math.sin(-h0)
        assert (px, py) == pytest.approx((c * dx - s * dy, s * dx + c * dy), abs=1e-6)
        obs, r, term, trunc, info = env.step(a)
        ctl.observe(o, a, r, obs, term or trunc)
        if term or trunc:
            break


def test_it_is_deterministic_and_every_method_shares_its_stop_rule():
    world = u_world()
    a, b = run(world, bug2()), run(world, bug2())
    assert a.trajectory == b.trajectory and a.steps == b.steps
    ctl = bug2()
    ctl.reset()
    assert ctl.act([5.0] * 8 + [0.1, 0.0]) == 4  # within the goal radius: stop


@pytest.mark.parametrize("key,value", [("near", 0.0), ("lost_distance", 0.3), ("heading_tolerance", 4.0),
                                       ("min_follow_steps", 0)])
def test_its_parameters_are_checked(key, value):
    with pytest.raises(ConfigError, match=rf"^evaluate\.bug2\.{key}: "):
        parse(EvaluateConfig, {"bug2": {key: value}}, "evaluate")
    assert Bug2Config().lost_distance > Bug2Config().follow_distance

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import qann_pipeline  # noqa: F401  (registers the env)
from qann_pipeline.core.config import ConfigError
from qann_pipeline.envs import ENV_ID, PioneerNavEnv
from qann_pipeline.envs.config import ACTION_NAMES
from qann_pipeline.worlds import Rect, Task, World, save_world


def test_make_with_defaults_passes_gymnasium_check_env():
    env = gym.make(ENV_ID)
    gym_check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (10,)
    assert env.action_space.n == 5


def test_make_passes_sb3_check_env(cluttered_world):
    """SB3's checker raises on a broken API and only warns on what SB3 would handle badly (an
    unbounded or unnormalised space, a wrong dtype...): every warning fails the test too."""
    import warnings

    env = gym.make(ENV_ID, world=cluttered_world)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(env.unwrapped, warn=True)


def test_the_sb3_check_fails_on_a_space_sb3_warns_about(cluttered_world):
    """The check above can fail: an action space SB3 cannot handle (a non-zero start) is only a
    warning to SB3's checker, and an error here."""
    import warnings

    from gymnasium import spaces

    env = gym.make(ENV_ID, world=cluttered_world).unwrapped
    env.action_space = spaces.Discrete(5, start=1)
    with warnings.catch_warnings(), pytest.raises(UserWarning, match="non-zero start"):
        warnings.simplefilter("error")
        sb3_check_env(env, warn=True)


def test_make_with_world_file(tmp_path, cluttered_world):
    path = tmp_path / "w.json"
    save_world(cluttered_world, path)
    env = gym.make(ENV_ID, world=str(path))
    obs, info = env.reset(seed=0, options={"task": 1})
    assert info["task"] == 1
    assert info["x"] == pytest.approx(1.0) and info["y"] == pytest.approx(9.0)
    assert obs[8] == pytest.approx(math.dist((1.0, 9.0), (9.0, 1.0)), rel=1e-6)


def test_module_prefixed_id_registers_without_import():
    env = gym.make("qann_pipeline:qann/PioneerNav-v0")
    assert isinstance(env.unwrapped, PioneerNavEnv)


def rollout(env, seed, actions, task=None):
    obs, _ = env.reset(seed=seed, options=None if task is None else {"task": task})
    traj = [obs.copy()]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        traj.append(np.append(obs, [r, info["x"], info["y"], info["heading"]]))
        if term or trunc:
            break
    return traj


@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_same_seed_same_trajectory(noise):
    actions = np.random.default_rng(1).integers(0, 4, 200).tolist()
    cfg = {"sonar": {"noise_std": noise}}
    a = rollout(gym.make(ENV_ID, config=cfg), 7, actions)
    b = rollout(gym.make(ENV_ID, config=cfg), 7, actions)
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    c = rollout(gym.make(ENV_ID, config=cfg), 8, actions)
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))


def facing_wall_env(sonar_index, distance, rays=1, obstacle_wall=False, model="cone"):
    """A robot whose sonar ``sonar_index`` points straight at a wall ``distance`` m from its
    transducer (on the body rim)."""
    mount = [90, 50, 30, 10, -10, -30, -50, -90][sonar_index]
    heading = -math.radians(mount)  # so that the sonar points along +x
    r = 0.25
    if obstacle_wall:  # a thick rectangle whose face is at x = 12
        wall_x = 12.0
        obstacles = (Rect((13.0, 10.0), (2.0, 19.0), 0.0),)
    else:  # the world's east wall at x = 20
        wall_x = 20.0
        obstacles = ()
    start = (wall_x - distance - r, 10.0)
    world = World((20.0, 20.0), obstacles, (Task(start, heading, (2.0, 2.0)),))
    return PioneerNavEnv(world=world, config={"sonar": {"rays_per_cone": rays, "model": model}})


@pytest.mark.parametrize("index", range(8))
@pytest.mark.parametrize("obstacle_wall", [False, True])
def test_each_sonar_reads_known_wall_distance(index, obstacle_wall):
    distance = 2.3456789
    env = facing_wall_env(index, distance, obstacle_wall=obstacle_wall)
    obs, _ = env.reset(options={"task": 0})
    assert abs(env.sonar_ranges[index] - distance) < 1e-6
    assert abs(float(obs[index]) - distance) < 1e-6 * 4  # float32 observation


@pytest.mark.parametrize("rays", [3, 5])
def test_cone_takes_nearest_ray(rays):
    # Perpendicular wall: the central ray is the nearest; the outer rays read d / cos(15 deg).
    env = facing_wall_env(3, 1.5, rays=rays, model="ray")
    env.reset(options={"task": 0})
    assert abs(env.sonar_ranges[3] - 1.5) < 1e-6


def test_two_ray_cone_reads_the_outer_rays():
    # k = 2: rays at +-15 deg only, so a perpendicular wall reads d / cos(15 deg), not d.
    env = facing_wall_env(3, 1.5, rays=2, model="ray")
    env.reset(options={"task": 0})
    assert abs(env.sonar_ranges[3] - 1.5 / math.cos(math.radians(15))) < 1e-6


def test_cone_sees_obstacle_off_axis():
    # A small post 15 deg off sonar #3's axis: a single ray misses it, a 3-ray cone sees it.
    heading = -math.radians(10)
    start = (5.0, 5.0)
    a = heading + math.radians(10) + math.radians(14)
    rim = (start[0] + 0.25 * math.cos(heading + math.radians(10)), start[1] + 0.25 * math.sin(heading + math.radians(10)))
    post = (rim[0] + 2.0 * math.cos(a), rim[1] + 2.0 * math.sin(a))
    from qann_pipeline.worlds import Circle

    world = World((10.0, 10.0), (Circle(post, 0.1),), (Task(start, heading, (1.0, 1.0)),))
    one = PioneerNavEnv(world=world, config={"sonar": {"model": "ray"}})
    one.reset(options={"task": 0})
    cone = PioneerNavEnv(world=world, config={"sonar": {"model": "ray", "rays_per_cone": 3}})
    cone.reset(options={"task": 0})
    assert one.sonar_ranges[3] > 2.5
    assert 1.85 < cone.sonar_ranges[3] < 2.0


def test_readings_clipped_to_range(open_world):
    env = PioneerNavEnv(world=World((30.0, 30.0), (), (Task((15.0, 15.0), 0.0, (20.0, 20.0)),)))
    obs, _ = env.reset(options={"task": 0})
    assert np.all(obs[:8] == np.float32(5.0))
    # Against a wall: the reading never drops below 0.1 m.
    world = World((10.0, 10.0), (), (Task((9.7, 5.0), 0.0, (2.0, 2.0)),))
    env = PioneerNavEnv(world=world)
    obs, _ = env.reset(options={"task": 0})
    assert obs[3] == pytest.approx(0.1) and obs[4] == pytest.approx(0.1)


def test_goal_bearing_relative_to_heading():
    world = World((10.0, 10.0), (), (Task((2.0, 2.0), math.pi / 2, (8.0, 2.0)),))
    env = PioneerNavEnv(world=world)
    obs, _ = env.reset(options={"task": 0})
    assert obs[9] == pytest.approx(-math.pi / 2)  # goal to the right
    assert obs[8] == pytest.approx(6.0)


def test_forward_moves_exactly_and_reaches_goal_by_stop_rule(open_world):
    world = World((10.0, 10.0), (), (Task((2.0, 5.0), 0.0, (4.1, 5.0)),))
    env = PioneerNavEnv(world=world)
    env.reset(options={"task": 0})
    rewards = []
    for k in range(1, 20):
        obs, r, term, trunc, info = env.step(0)
        rewards.append(r)
        if term:
            break
        assert info["x"] == pytest.approx(2.0 + 0.25 * k)
    assert term and info["is_success"] and not info["collision"]
    assert info["path_length"] == pytest.approx(0.25 * k)
    assert env.goal_distance < 0.3
    assert all(r > 0 for r in rewards)  # each step towards the goal; the last adds the goal term
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)


def test_turns_and_rotation_follow_the_config():
    world = World((10.0, 10.0), (), (Task((5.0, 5.0), 0.0, (9.0, 9.0)),))
    env = PioneerNavEnv(world=world)
    env.reset(options={"task": 0})
    _, _, _, _, info = env.step(1)
    assert info["heading"] == pytest.approx(math.pi / 4)
    assert info["path_length"] == pytest.approx(0.15 * 0.5)
    _, _, _, _, info = env.step(3)
    assert info["heading"] == pytest.approx(math.pi / 4 + math.pi - 2 * math.pi)
    x, y = info["x"], info["y"]
    _, _, _, _, info = env.step(4)  # stop: stays put
    assert (info["x"], info["y"]) == (x, y)


def test_collision_ends_episode_before_the_wall():
    world = World((10.0, 10.0), (), (Task((8.0, 5.0), 0.0, (2.0, 2.0)),))
    env = PioneerNavEnv(world=world)
    env.reset(options={"task": 0})
    for _ in range(20):
        _, r, term, _, info = env.step(0)
        if term:
            break
    assert info["collision"] and not info["is_success"]
    assert info["x"] == pytest.approx(10.0 - 0.25, abs=1e-5)
    assert info["x"] <= 10.0 - 0.25
    assert info["reward_terminal"] == -5.0


@pytest.mark.parametrize("speed,duration", [(1.0, 2.0), (1.0, 0.5), (0.5, 4.0)])
def test_no_tunnelling_through_thin_wall(speed, duration):
    # A 1 cm wall 0.3 m ahead of the robot's front; one step moves 0.5-2 m, far more than
    # the wall's thickness.
    wall = Rect((5.555, 5.0), (0.01, 8.0), 0.0)
    world = World((10.0, 10.0), (wall,), (Task((5.0, 5.0), 0.0, (2.0, 8.0)),))
    actions = {n: {"v": 0.5, "omega": 0.0, "duration": 0.5} for n in ACTION_NAMES}
    actions["forward"] = {"v": speed, "omega": 0.0, "duration": duration}
    actions["stop"] = {"v": 0.0, "omega": 0.0, "duration": 0.5}
    env = PioneerNavEnv(world=world, config={"actions": actions})
    env.reset(options={"task": 0})
    _, _, term, _, info = env.step(0)
    assert term and info["collision"]
    assert info["x"] == pytest.approx(5.55 - 0.25, abs=1e-5)
    assert info["x"] <= 5.55 - 0.25


def test_arc_turn_collides_with_wall_it_sweeps():
    # Turning left on an arc next to a wall on the left: the arc's bulge must be checked.
    world = World((10.0, 10.0), (Rect((5.0, 5.6), (4.0, 0.2), 0.0),), (Task((5.0, 5.2), 0.0, (2.0, 2.0)),))
    env = PioneerNavEnv(world=world, config={"actions": {
        "forward": {"v": 0.5, "omega": 0.0, "duration": 0.5},
        "left": {"v": 1.0, "omega": 1.74, "duration": 1.0},
        "right": {"v": 0.15, "omega": -1.5707963267948966, "duration": 0.5},
        "rotate": {"v": 0.0, "omega": 1.5707963267948966, "duration": 2.0},
        "stop": {"v": 0.0, "omega": 0.0, "duration": 0.5}}})
    env.reset(options={"task": 0})
    _, _, term, _, info = env.step(1)
    assert term and info["collision"]
    assert world.clearance((info["x"], info["y"])) >= 0.25 - 1e-9


def test_truncation_at_max_steps(open_world):
    env = PioneerNavEnv(world=open_world, config={"max_steps": 7})
    env.reset(options={"task": 0})
    for _ in range(7):
        _, _, term, trunc, _ = env.step(3)
    assert trunc and not term


def test_reward_terms_sum_to_reward(cluttered_world):
    env = PioneerNavEnv(world=cluttered_world)
    env.reset(seed=3)
    for a in [0, 1, 0, 2, 0, 0]:
        _, r, term, trunc, info = env.step(a)
        parts = [info[k] for k in ("reward_obstacle", "reward_goal_distance", "reward_goal_bearing", "reward_terminal",
                                   "reward_time")]
        assert r == pytest.approx(sum(parts))
        if term or trunc:
            break


def test_world_without_tasks_samples_valid_reachable_task():
    world = World((10.0, 10.0), (Rect((5.0, 5.0), (1.0, 6.0), 0.0),), ())
    env = PioneerNavEnv(world=world)
    _, info = env.reset(seed=5)
    assert info["task"] == -1
    assert world.clearance(env.task.start) >= 0.25 and world.clearance(env.task.goal) >= 0.25
    _, info2 = PioneerNavEnv(world=world).reset(seed=5)
    assert (info["x"], info["y"]) == (info2["x"], info2["y"])


def test_bad_arguments_give_clear_errors(open_world):
    with pytest.raises(ConfigError, match=r"env\.actions\.forward\.v"):
        PioneerNavEnv(world=open_world, config={"actions": {n: {"v": 2.0 if n == "forward" else 0.0, "omega": 0.0,
                                                                "duration": 1.0} for n in ACTION_NAMES}})
    with pytest.raises(ConfigError, match=r"env\.sonar\.rayz"):
        PioneerNavEnv(world=open_world, config={"sonar": {"rayz": 3}})
    with pytest.raises(ConfigError, match=r"reward\.w"):
        PioneerNavEnv(world=open_world, reward={"w": [1.0, 2.0]})
    env = PioneerNavEnv(world=open_world)
    with pytest.raises(ValueError, match="out of range"):
        env.reset(options={"task": 3})
    env.reset(options={"task": 0})
    with pytest.raises(ValueError, match="action"):
        env.step(7)


def test_render_rgb_array(cluttered_world):
    env = gym.make(ENV_ID, world=cluttered_world, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(0)
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frame.std() > 10  # not a blank image

"""Property tests over random worlds and action sequences (hypothesis)."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from qann_pipeline.envs import PioneerNavEnv
from qann_pipeline.worlds import GeneratorConfig, generate_world

# Denser, smaller rooms than the default make contacts frequent.
GEN = GeneratorConfig(size=(6.0, 6.0), n_obstacles=(4, 12), min_start_goal_distance=2.0)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    world_seed=st.integers(0, 10_000),
    actions=st.lists(st.integers(0, 4), min_size=1, max_size=120),
    noise=st.sampled_from([0.0, 0.1]),
    rays=st.sampled_from([1, 3]),
)
@pytest.mark.slow
def test_robot_never_overlaps_and_readings_stay_in_range(world_seed, actions, noise, rays):
    world = generate_world(np.random.default_rng(world_seed), GEN, 0.25, 2, 2)
    env = PioneerNavEnv(world=world, config={"sonar": {"noise_std": noise, "rays_per_cone": rays}})
    obs, _ = env.reset(seed=world_seed)
    assert np.all((obs[:8] >= 0.1) & (obs[:8] <= 5.0))
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        # Independent of pymunk: exact geometry of every obstacle and wall.
        assert world.clearance((info["x"], info["y"])) >= env.radius - 1e-9
        assert np.all((obs[:8] >= np.float32(0.1)) & (obs[:8] <= np.float32(5.0)))
        assert env.observation_space.contains(obs)
        assert np.isfinite(r)
        if term or trunc:
            break

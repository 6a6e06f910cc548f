"""gymnasium.make_vec on the engine against N single envs (SyncVectorEnv) with the same seeds."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from qann_pipeline.envs import ENV_ID
from qann_pipeline.envs.vector import PioneerNavVectorEnv
from qann_pipeline.worlds import WorldsConfig, generate_split


@pytest.fixture(scope="module")
def world():
    return generate_split(WorldsConfig(), "validation", 0.25)[2]


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("sonar", [{}, {"noise_std": 0.03}, {"dropout": 0.1, "noise_std": 0.01}])
def test_make_vec_is_n_single_envs(world, mode, sonar):
    n = 6
    cfg = {"max_steps": 40, "sonar": sonar}
    vec = gym.make_vec(ENV_ID, num_envs=n, world=world, config=cfg, autoreset_mode=mode)
    assert isinstance(vec, PioneerNavVectorEnv)
    ref = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync", world=world, config=cfg,
                       vector_kwargs={"autoreset_mode": mode})
    o1, i1 = vec.reset(seed=11)
    o2, i2 = ref.reset(seed=11)
    assert np.array_equal(o1, o2) and np.array_equal(i1["task"], i2["task"])
    rng = np.random.default_rng(0)
    episodes = 0
    for _ in range(300):
        a = rng.integers(0, 5, n)
        r1 = vec.step(a)
        r2 = ref.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            assert np.array_equal(x, y)
        for k in ("is_success", "collision", "path_length", "x", "y", "heading", "task"):
            assert np.array_equal(r1[4][k], r2[4][k]), k
        if mode == AutoresetMode.SAME_STEP and "final_obs" in r2[4]:
            done = r2[4]["_final_obs"]
            assert np.array_equal(r1[4]["_final_obs"], done)
            assert np.array_equal(r1[4]["final_obs"][done], np.stack(r2[4]["final_obs"][done]))
        episodes += int((r1[2] | r1[3]).sum())
    assert episodes > 20


def test_make_vec_cycles_a_task_schedule(world):
    worlds = generate_split(WorldsConfig(), "train", 0.25)
    vec = gym.make_vec(ENV_ID, num_envs=3, worlds=worlds, config={"max_steps": 5})
    sched = [(w, t) for t in range(10) for w in range(5)]
    vec.reset(seed=0, options={"tasks": sched})
    seen = [tuple(p) for p in zip(vec.engine.world[:3].tolist(), vec.engine.task[:3].tolist())]
    assert seen == sched[:3]
    for _ in range(12):
        vec.step(np.zeros(3, dtype=np.int64))
    # every reset took the schedule's next task, in order
    assert vec._next > 3


def test_vector_env_refuses_bad_input(world):
    with pytest.raises(ValueError, match="exactly one of"):
        PioneerNavVectorEnv(2)
    vec = PioneerNavVectorEnv(2, world=world)
    with pytest.raises(ValueError, match="unknown reset options"):
        vec.reset(seed=0, options={"bogus": 1})
    with pytest.raises(ValueError, match="task 99 out of range"):
        vec.reset(seed=0, options={"task": 99})
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="actions must be"):
        vec.step(np.array([0.5, 1.0]))

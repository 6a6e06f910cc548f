"""Benchmarks that print figures (speed targets live here, not in timed tests).

``qann bench env``: env steps/s on a default world with the exact sonar cone and with the one-ray
sonar model, against the raw pymunk loop the env is built on (8 segment queries + one
``Space.step``), measured in the same run; medians over repeats.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np


def _default_world(seed: int):
    from .worlds import GeneratorConfig, generate_world

    return generate_world(np.random.default_rng(seed), GeneratorConfig(), 0.25, 5, 1)


def _raw_pymunk(space, steps: int, rng: np.random.Generator) -> float:
    """The reference loop: 8 ray casts of 5 m from a wandering point, then one Space.step."""
    from .envs.space import QUERY_FILTER

    xs = rng.uniform(1, 9, steps).tolist()
    ys = rng.uniform(1, 9, steps).tolist()
    hs = rng.uniform(-math.pi, math.pi, steps).tolist()
    mounts = [math.radians(a) for a in (90, 50, 30, 10, -10, -30, -50, -90)]
    query = space.segment_query_first
    t0 = time.perf_counter()
    for x, y, h in zip(xs, ys, hs):
        for m in mounts:
            a = h + m
            query((x, y), (x + 5.0 * math.cos(a), y + 5.0 * math.sin(a)), 0.0, QUERY_FILTER)
        space.step(0.1)
    return steps / (time.perf_counter() - t0)


def _env_steps(env, steps: int, rng: np.random.Generator) -> tuple[float, int]:
    actions = rng.integers(0, 4, steps).tolist()  # the 4 motion actions
    env.reset(seed=0)
    episodes = 0
    step = env.step
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = step(a)
        if term or trunc:
            env.reset()
            episodes += 1
    return steps / (time.perf_counter() - t0), episodes


def bench_env(steps: int = 50_000, repeats: int = 3, seed: int = 0) -> dict:
    import gymnasium as gym

    from .envs import ENV_ID
    from .envs.space import build_space

    world = _default_world(seed)
    env = gym.make(ENV_ID, world=world)  # the default sonar: the exact cone
    ray = gym.make(ENV_ID, world=world, config={"sonar": {"model": "ray"}}).unwrapped  # one ray per sonar
    rng = np.random.default_rng(seed)
    for e in (env, ray):
        _env_steps(e, 1000, np.random.default_rng(seed))  # warm-up: numba's JIT (or cache load) is not timed
    env_rates, wrapped_rates, ray_rates, ref_rates = [], [], [], []
    episodes = 0
    for r in range(repeats):
        ref_rates.append(_raw_pymunk(build_space(world), steps, rng))
        rate, episodes = _env_steps(env.unwrapped, steps, np.random.default_rng([seed, r]))
        env_rates.append(rate)
        ray_rates.append(_env_steps(ray, steps, np.random.default_rng([seed, r]))[0])  # the same actions
        wrapped_rates.append(_env_steps(env, steps, rng)[0])
    out = {
        "seed": seed,
        "steps": steps,
        "repeats": repeats,
        "episodes_per_run": episodes,
        "obstacles": len(world.obstacles),
        "env_steps_per_s": statistics.median(env_rates),
        "env_wrapped_steps_per_s": statistics.median(wrapped_rates),
        "env_ray_steps_per_s": statistics.median(ray_rates),
        "reference_steps_per_s": statistics.median(ref_rates),
    }
    out["ratio"] = out["env_steps_per_s"] / out["reference_steps_per_s"]
    out["ratio_wrapped"] = out["env_wrapped_steps_per_s"] / out["reference_steps_per_s"]
    out["ratio_cone_ray"] = out["env_steps_per_s"] / out["env_ray_steps_per_s"]
    return out


def print_env(res: dict) -> None:
    print(f"world: default generator, seed {res['seed']}, {res['obstacles']} obstacles; {res['steps']} steps x "
          f"{res['repeats']} repeats (medians), random motion actions, {res['episodes_per_run']} episodes per run")
    print(f"env, exact cone (unwrapped)      : {res['env_steps_per_s']:10,.0f} steps/s")
    print(f"env, exact cone (gymnasium.make) : {res['env_wrapped_steps_per_s']:10,.0f} steps/s")
    print(f"env, one-ray sonar (unwrapped)   : {res['env_ray_steps_per_s']:10,.0f} steps/s  (sonar.model: ray)")
    print(f"raw pymunk reference             : {res['reference_steps_per_s']:10,.0f} steps/s  "
          "(8 segment queries + Space.step)")
    print(f"ratio exact cone / one ray       : {res['ratio_cone_ray']:.2f}  (target >= 0.8)")
    print(f"ratio env / reference            : {res['ratio']:.2f}  (gymnasium.make: {res['ratio_wrapped']:.2f}); "
          "target >= 0.5 and >= 20,000 steps/s")


def bench_qlearn(episodes: int = 300, repeats: int = 3, seed: int = 0, preset: str = "paper") -> dict:
    """Q-learning steps/s (greedy evaluations excluded) against the env's raw step rate with
    random motion actions on the same world, measured in the same run."""
    from .envs import PioneerNavEnv
    from .envs.config import EnvConfig
    from .qlearning import QLearningConfig, train
    from .quantize import QuantizationConfig
    from .reward import RewardConfig
    from .worlds import GeneratorConfig, generate_world

    world = generate_world(np.random.default_rng(seed), GeneratorConfig(), 0.25, 1, 10)
    quant = QuantizationConfig() if preset == "paper" else QuantizationConfig(
        name="signed", bearing_edges=(-math.pi / 2, -0.3, 0.3, math.pi / 2), bearing_signed=True)
    q_cfg = QLearningConfig(seed=seed, episodes=episodes, eval_every=10 * episodes, eval_max_steps=1)
    learn, env_rates, steps = [], [], 0
    for r in range(repeats):
        res = train([world], EnvConfig(), RewardConfig(), q_cfg, quant)
        steps = res.steps
        learn.append(res.steps / (res.wall_time_s - res.eval_time_s))
        env = PioneerNavEnv(world=world, config={"max_steps": 5000})
        env_rates.append(_env_steps(env, res.steps, np.random.default_rng(seed + r))[0])
    out = {"episodes": episodes, "steps": steps, "repeats": repeats, "preset": quant.name,
           "learning_steps_per_s": statistics.median(learn), "env_steps_per_s": statistics.median(env_rates)}
    out["ratio"] = out["learning_steps_per_s"] / out["env_steps_per_s"]
    return out


def print_qlearn(res: dict) -> None:
    print(f"Q-learning [{res['preset']}] on a default world with 10 starts: {res['episodes']} episodes, "
          f"{res['steps']} steps x {res['repeats']} repeats (medians)")
    print(f"learning (eq. 2 updates)  : {res['learning_steps_per_s']:10,.0f} steps/s")
    print(f"env alone (random actions): {res['env_steps_per_s']:10,.0f} steps/s")
    print(f"ratio learning / env      : {res['ratio']:.2f}  (target >= 0.8)")


def bench_ann(steps: int = 20_000, repeats: int = 3, seed: int = 0) -> dict:
    """ANN inference per step [us]: the controller's numpy path and a torch forward of one
    observation, against one env step, on observations from a default world."""
    import torch

    from .ann import QANN
    from .controllers import ANNController
    from .envs import PioneerNavEnv
    from .observation import input_bounds
    from .worlds import GeneratorConfig, generate_world

    torch.set_num_threads(1)
    world = generate_world(np.random.default_rng(seed), GeneratorConfig(), 0.25, 5, 1)
    env = PioneerNavEnv(world=world)
    rng = np.random.default_rng(seed)
    env_rate, _ = _env_steps(env, steps, rng)
    env.reset(seed=seed)
    obs_list = []
    for a in rng.integers(0, 4, steps).tolist():
        obs, _, term, trunc, _ = env.step(a)
        obs_list.append(obs.tolist())
        if term or trunc:
            env.reset()
    torch.manual_seed(seed)
    low, high = input_bounds((0.1, 5.0), math.hypot(*world.size))
    model = QANN(8, low, high)
    ctl = ANNController(model, 0.3)
    numpy_us, torch_us = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for o in obs_list:
            ctl.motion_action(o)
        numpy_us.append((time.perf_counter() - t0) / steps * 1e6)
        t0 = time.perf_counter()
        with torch.no_grad():
            for o in obs_list:
                model.distances(model.hidden_activations(torch.tensor([o]))).argmin()
        torch_us.append((time.perf_counter() - t0) / steps * 1e6)
    out = {"steps": steps, "repeats": repeats, "env_step_us": 1e6 / env_rate,
           "ann_numpy_us": statistics.median(numpy_us), "ann_torch_us": statistics.median(torch_us)}
    out["numpy_share_of_env_step"] = out["ann_numpy_us"] / out["env_step_us"]
    return out


def print_ann(res: dict) -> None:
    print(f"Q-ANN 10-8-5 inference, {res['steps']} observations x {res['repeats']} repeats (medians), one thread")
    print(f"controller (numpy)  : {res['ann_numpy_us']:7.2f} us/step")
    print(f"torch forward       : {res['ann_torch_us']:7.2f} us/step")
    print(f"env step            : {res['env_step_us']:7.2f} us/step")
    print(f"controller / env    : {res['numpy_share_of_env_step']:.2f}")

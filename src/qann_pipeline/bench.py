"""Benchmarks that print figures (speed targets live here, not in timed tests).

``qann bench rollouts``: robot-steps/s of the batched rollout engine for each controller at N
robots in lockstep, on a 10 x 10 m world of 15 obstacles and a 100 x 100 m one of 2,000 (about the
same density), against the single-env path (the gymnasium env and a controller, one episode at a
time), measured in the same run; then one step's physics alone from random free poses.

``qann bench env``: env steps/s on a default world with the exact sonar cone and with the one-ray
sonar model, against the raw pymunk loop the env is built on (8 segment queries + one
``Space.step``), measured in the same run; medians over repeats.
"""

from __future__ import annotations

import math
import os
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


def bench_qlearn(episodes: int = 2000, repeats: int = 3, seed: int = 0, preset: str = "paper") -> dict:
    """Q-learning steps/s (greedy evaluations excluded) against the env's raw step rate with
    random motion actions on the same world and against the engine's physics alone there,
    measured in the same run."""
    from .envs import PioneerNavEnv
    from .envs.config import EnvConfig
    from .envs.reward import RewardConfig
    from .learners.qlearning import QLearningConfig, train
    from .learners.quantize import QuantizationConfig
    from .worlds import GeneratorConfig, generate_world

    world = generate_world(np.random.default_rng(seed), GeneratorConfig(), 0.25, 1, 10)
    quant = QuantizationConfig() if preset == "paper" else QuantizationConfig(
        name="signed", bearing_edges=(-math.pi / 2, -0.3, 0.3, math.pi / 2), bearing_signed=True)
    q_cfg = QLearningConfig(episodes=episodes, eval_every=10 * episodes, eval_max_steps=1)
    learn, env_rates, steps = [], [], 0
    for r in range(repeats):
        res = train([world], EnvConfig(), RewardConfig(), q_cfg, quant, seed=seed)
        steps = res.steps
        learn.append(res.steps / (res.wall_time_s - res.eval_time_s))
        env = PioneerNavEnv(world=world, config={"max_steps": 5000})
        env_rates.append(_env_steps(env, res.steps, np.random.default_rng(seed + r))[0])
    out = {"episodes": episodes, "steps": steps, "repeats": repeats, "preset": quant.name,
           "learning_steps_per_s": statistics.median(learn), "env_steps_per_s": statistics.median(env_rates),
           "physics_steps_per_s": statistics.median(_physics_rate(world, seed + r) for r in range(repeats + 1))}
    out["ratio"] = out["learning_steps_per_s"] / out["env_steps_per_s"]
    out["ratio_physics"] = out["learning_steps_per_s"] / out["physics_steps_per_s"]
    return out


def _physics_rate(world, seed: int, robots: int = 2000, steps: int = 50) -> float:
    """The engine's physics alone on ``world`` (robot-steps/s, per robot): ``robots`` robots
    from the world's task starts, random motion actions, one compiled call per step."""
    from .envs.config import EnvConfig
    from .envs.engine import RUNNING, RolloutEngine

    engine = RolloutEngine([world], EnvConfig(max_steps=5000), n_slots=robots)
    slots = np.arange(robots)
    rng = np.random.default_rng(seed)
    engine.reset(slots, 0, slots % len(world.tasks))
    n, t = 0, 0.0
    for _ in range(steps):
        live = slots[engine.outcome == RUNNING]
        if not live.size:
            break
        acts = rng.integers(0, 4, live.size)
        t0 = time.perf_counter()
        engine.step(live, acts)
        t += time.perf_counter() - t0
        n += live.size
    return n / t


def print_qlearn(res: dict) -> None:
    print(f"Q-learning [{res['preset']}] on a default world with 10 starts: {res['episodes']} episodes, "
          f"{res['steps']} steps x {res['repeats']} repeats (medians)")
    print(f"learning (eq. 2 updates)  : {res['learning_steps_per_s']:10,.0f} steps/s")
    print(f"env alone (random actions): {res['env_steps_per_s']:10,.0f} steps/s")
    print(f"engine physics alone      : {res['physics_steps_per_s']:10,.0f} robot-steps/s (batched, per robot)")
    print(f"ratio learning / env      : {res['ratio']:.2f}")
    print(f"ratio learning / physics  : {res['ratio_physics']:.2f}  (target >= 0.8: the compiled loop's overhead)")


def bench_ann(steps: int = 20_000, repeats: int = 3, seed: int = 0) -> dict:
    """ANN inference per step [us]: the controller's numpy path and a torch forward of one
    observation, against one env step, on observations from a default world."""
    import torch

    from .envs import PioneerNavEnv
    from .envs.observation import input_bounds
    from .learners.ann import QANN
    from .learners.controllers import ANNController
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


PLANNER_SIZES = (15, 100, 500, 2000)


def planner_world(n_obstacles: int, size: float = 100.0, seed: int = 0, n_tasks: int = 5,
                  robot_radius: float = 0.25):
    """A ``size`` x ``size`` m world of ``n_obstacles`` small circles (radius 0.2-0.5 m, placed
    uniformly, overlaps allowed) and ``n_tasks`` start-goal pairs at least half the side apart,
    each point clear of every obstacle by the robot radius plus 0.1 m. Seeded by (seed, n)."""
    from .worlds import Circle, Task, World
    from .worlds.model import CLEARANCE_MARGIN

    rng = np.random.default_rng([seed, n_obstacles])
    xy = rng.uniform(0.0, size, (n_obstacles, 2))
    radii = rng.uniform(0.2, 0.5, n_obstacles)
    world = World((size, size), tuple(Circle((float(x), float(y)), float(r)) for (x, y), r in zip(xy, radii)))
    need = robot_radius + CLEARANCE_MARGIN + 0.1

    def clear(p) -> bool:  # vectorised World.clearance
        walls = min(p[0], p[1], size - p[0], size - p[1])
        return walls >= need and (n_obstacles == 0 or float(np.min(np.hypot(*(xy - p).T) - radii)) >= need)

    tasks = []
    for _ in range(100_000):
        a, b = rng.uniform(need, size - need, (2, 2))
        if math.dist(a, b) >= 0.5 * size and clear(a) and clear(b):
            tasks.append(Task((float(a[0]), float(a[1])), 0.0, (float(b[0]), float(b[1]))))
            if len(tasks) == n_tasks:
                break
    return World(world.size, world.obstacles, tuple(tasks))


def _rss_mb() -> float:
    """The process's resident memory now [MB] (Linux /proc; peak is ru_maxrss)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * (os.sysconf("SC_PAGE_SIZE") / 1e6)


def _planner_case(n_obstacles: int, repeats: int, seed: int) -> dict:
    """One size, in its own process: build + every task's plan, then the whole validation."""
    import resource

    from .worlds.fileformat import world_problems
    from .worlds.planners import VisibilityGraphPlanner

    warm = planner_world(15, 20.0, seed, 2)  # load numba's compiled kernels before timing
    VisibilityGraphPlanner(warm, 0.25).plan(warm.tasks[0].start, warm.tasks[0].goal)
    world = planner_world(n_obstacles, seed=seed)
    base_mb = _rss_mb()
    build, plan, validate = [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        planner = VisibilityGraphPlanner(world, 0.25)
        t1 = time.perf_counter()
        results = [planner.plan(t.start, t.goal) for t in world.tasks]
        t2 = time.perf_counter()
        problems = world_problems(world, 0.25)
        validate.append(time.perf_counter() - t2)
        build.append(t1 - t0)
        plan.append(t2 - t1)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e6  # KiB on Linux
    return {"obstacles": n_obstacles, "vertices": len(planner.vertices), "tasks": len(world.tasks),
            "reachable": sum(r.reachable for r in results), "problems": len(problems),
            "mean_path_m": statistics.fmean([r.length for r in results if r.reachable] or [math.nan]),
            "build_s": statistics.median(build), "plan_s": statistics.median(plan),
            "total_s": statistics.median(b + p for b, p in zip(build, plan)),
            "validate_s": statistics.median(validate), "base_mb": base_mb, "peak_mb": peak_mb,
            "planner_mb": peak_mb - base_mb}


def growth_exponent(sizes, values) -> float:
    """Least-squares slope of log(value) against log(size): value ~ size^k."""
    x = np.log(np.asarray(sizes, dtype=float))
    y = np.log(np.maximum(np.asarray(values, dtype=float), 1e-9))
    return float(np.polyfit(x, y, 1)[0])


def bench_planner(sizes=PLANNER_SIZES, repeats: int = 3, seed: int = 0) -> dict:
    """Planner time and memory on 100 x 100 m circle fields (:func:`planner_world`), each size
    in a fresh process so that its peak memory is its own."""
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    rows = []
    for n in sizes:
        with ctx.Pool(1) as pool:
            rows.append(pool.apply(_planner_case, (int(n), repeats, seed)))
    fit = [r for r in rows if r["obstacles"] >= 100] or rows
    out = {"seed": seed, "repeats": repeats, "rows": rows}
    if len(fit) >= 2:
        out["time_exponent"] = growth_exponent([r["obstacles"] for r in fit], [r["total_s"] for r in fit])
        out["memory_exponent"] = growth_exponent([r["obstacles"] for r in fit],
                                                 [max(r["planner_mb"], 0.1) for r in fit])
    return out


def print_planner(res: dict) -> None:
    print(f"planner on 100 x 100 m worlds of circles (radius 0.2-0.5 m), robot radius 0.25 m, seed {res['seed']}; "
          f"time: medians of {res['repeats']} repeats; memory: the process's peak RSS (each size in its own process)")
    print("| obstacles | vertices | tasks reachable | build [s] | plan all tasks [s] | build + plan [s] | "
          "whole validation [s] | planner memory [MB] | process peak [MB] |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in res["rows"]:
        print(f"| {r['obstacles']:,} | {r['vertices']:,} | {r['reachable']}/{r['tasks']} | {r['build_s']:.3f} | "
              f"{r['plan_s']:.3f} | {r['total_s']:.3f} | {r['validate_s']:.3f} | {max(r['planner_mb'], 0.0):.0f} | "
              f"{r['peak_mb']:.0f} |")
    if "time_exponent" in res:
        print(f"growth exponent (least squares over >= 100 obstacles): time ~ n^{res['time_exponent']:.2f}, "
              f"planner memory ~ n^{res['memory_exponent']:.2f}")
    big = [r for r in res["rows"] if r["obstacles"] == 2000]
    if big:
        r = big[0]
        ok = r["validate_s"] <= 10.0 and r["peak_mb"] <= 1000.0
        print(f"target (2,000 obstacles validate in <= 10 s and <= 1 GB): "
              f"{r['validate_s']:.2f} s, {r['peak_mb']:.0f} MB -> {'met' if ok else 'NOT met'}")


ROLLOUT_SLOTS = (1, 100, 500, 1000)
ROLLOUT_CONTROLLERS = ("q_only", "q_ann", "dqn", "straight_to_goal", "bug2", "random")


def bench_controllers(env_cfg, seed: int = 0) -> dict:
    """One controller of each method, from seeded random parameters (a random Q-table and
    visits, the Q-ANN's and the DQN's random initialisations): the costs of their arithmetic."""
    from .evaluation import methods
    from .evaluation.evaluation import EvaluateConfig
    from .learners.controllers import QTableController
    from .learners.quantize import QuantizationConfig, Quantizer
    from .learners.retrain import random_qann

    rng = np.random.default_rng(seed)
    quant = Quantizer(QuantizationConfig(), (env_cfg.sonar.min_range, env_cfg.sonar.max_range))
    out = {"q_only": QTableController(rng.normal(size=(quant.n_states, 4)).tolist(),
                                      rng.integers(0, 3, (quant.n_states, 4)), quant, env_cfg.goal_radius)}
    from .envs.observation import input_bounds
    from .learners.controllers import ANNController
    from .learners.dqn import DQNController

    low, high = input_bounds((env_cfg.sonar.min_range, env_cfg.sonar.max_range), 150.0)
    out["q_ann"] = ANNController(random_qann(8, low, high, 5.0, seed), env_cfg.goal_radius)
    import torch
    from gymnasium import spaces
    from stable_baselines3.dqn.policies import DQNPolicy

    torch.manual_seed(seed)
    policy = DQNPolicy(spaces.Box(0.0, 1.0, shape=(10,), dtype=np.float32), spaces.Discrete(4),
                       lr_schedule=lambda _: 0.0, net_arch=[64, 64])
    out["dqn"] = DQNController(policy, env_cfg.goal_radius, low, high)
    ecfg = EvaluateConfig(seed=seed)
    for name in ("straight_to_goal", "bug2", "random"):
        out[name] = methods.BY_NAME[name].load(None, env_cfg, ecfg)
    return out


def _rollout_rate(world, env_cfg, controller, n_slots: int, episodes: int) -> float:
    """Robot-steps/s of the engine: ``episodes`` episodes (tasks cycled) on ``n_slots`` slots,
    every step computed (the cycle replay off: ``qann bench replay`` measures it)."""
    from .envs.engine import RolloutEngine
    from .learners.controllers import run_episodes

    engine = RolloutEngine([world], env_cfg, n_slots=n_slots)
    jobs = [(0, k % len(world.tasks), None) for k in range(episodes)]
    t0 = time.perf_counter()
    res = run_episodes(engine, controller, jobs, replay=False)
    return sum(r.steps for r in res) / (time.perf_counter() - t0)


def _env_rate(world, env_cfg, controller, episodes: int) -> float:
    """Robot-steps/s of the single-env path: PioneerNavEnv and ``run_episode``, one at a time."""
    from .envs import PioneerNavEnv
    from .learners.controllers import run_episode

    env = PioneerNavEnv(world=world, config=env_cfg)
    t0 = time.perf_counter()
    steps = sum(run_episode(env, controller, k % len(world.tasks)).steps for k in range(episodes))
    return steps / (time.perf_counter() - t0)


# (obstacles, side [m]): the pipeline's worlds' size and density (10 x 10 m, about 15 obstacles), and
# a map 100 times larger with about the same density: what differs is the number of obstacles
ROLLOUT_WORLDS = ((15, 10.0), (2000, 100.0))


def parse_world_spec(text: str) -> tuple[int, float]:
    """``COUNT:SIDE`` (e.g. ``2000:100``): that many circles on a SIDE x SIDE m world."""
    n, sep, side = text.partition(":")
    try:
        out = int(n), float(side) if sep else 100.0
    except ValueError:
        raise ValueError(f"{text!r} is not COUNT:SIDE (obstacles, metres)") from None
    if out[0] < 0 or not out[1] > 2:
        raise ValueError(f"{text!r}: need COUNT >= 0 and SIDE > 2 m")
    return out


def bench_rollouts(slots=ROLLOUT_SLOTS, controllers=ROLLOUT_CONTROLLERS, sizes=ROLLOUT_WORLDS, max_steps: int = 100,
                   episodes: int = 500, repeats: int = 1, seed: int = 0) -> dict:
    """Per world (``sizes``: (obstacles, side [m]) each, :func:`planner_world`) and controller:
    the engine's robot-steps/s at each N of ``slots`` (max(N, ``episodes``) episodes of at most
    ``max_steps`` steps) and the single-env path's (``episodes`` / 10 episodes), medians over
    ``repeats``; measured after a warm-up run (the compiled kernels' first call)."""
    from .envs.config import EnvConfig

    env_cfg = EnvConfig(max_steps=max_steps)
    ctls = bench_controllers(env_cfg, seed)
    out = {"max_steps": max_steps, "episodes": episodes, "repeats": repeats, "slots": list(slots), "worlds": {}}
    for n_obs, side in sizes:
        world = planner_world(n_obs, size=side, seed=seed)
        _rollout_rate(world, env_cfg, ctls["q_only"], 4, 8)  # compile
        rows = {}
        for name in controllers:
            ctl = ctls[name]
            row = {"env": statistics.median(_env_rate(world, env_cfg, ctl, max(1, episodes // 10))
                                            for _ in range(repeats))}
            for n in slots:
                row[n] = statistics.median(_rollout_rate(world, env_cfg, ctl, n, max(n, episodes))
                                           for _ in range(repeats))
            rows[name] = row
        out["worlds"][f"{n_obs} obstacles, {side:g} m"] = rows
    return out


def _free_poses(world, n: int, rng: np.random.Generator, clearance: float) -> np.ndarray:
    """``n`` poses (x, y, heading) clear of every circle of a :func:`planner_world` by ``clearance`` [m]."""
    c = np.array([o.center for o in world.obstacles]).reshape(-1, 2)
    r = np.array([o.radius for o in world.obstacles])
    out = []
    w, h = world.size
    while len(out) < n:
        p = rng.uniform([clearance, clearance], [w - clearance, h - clearance], (4 * n, 2))
        ok = np.ones(len(p), dtype=bool) if not len(c) else \
            (np.min(np.hypot(*(p[:, None, :] - c[None, :, :]).transpose(2, 0, 1)) - r, axis=1) >= clearance)
        out.extend(p[ok].tolist())
    xy = np.array(out[:n])
    return np.column_stack([xy, rng.uniform(-math.pi, math.pi, n)])


def bench_physics(sizes=ROLLOUT_WORLDS, poses: int = 20_000, repeats: int = 3, seed: int = 0) -> dict:
    """The cost of one step's physics alone (a move, the 8 cones, the reward), from the same number
    of random free poses with random motion actions on each world: the engine (all poses as
    slots, one compiled call) and the gymnasium env (one ``step`` per pose). Episode lengths do
    not enter, so the maps compare by their obstacles alone."""
    from .envs import PioneerNavEnv
    from .envs.config import EnvConfig
    from .envs.engine import RolloutEngine

    env_cfg = EnvConfig()
    out = {"poses": poses, "repeats": repeats, "worlds": {}}
    for n_obs, side in sizes:
        world = planner_world(n_obs, size=side, seed=seed)
        rng = np.random.default_rng([seed, n_obs])
        pose = _free_poses(world, poses, rng, env_cfg.robot.radius + 0.05)
        acts = rng.integers(0, 4, poses)
        engine = RolloutEngine([world], env_cfg, n_slots=poses)
        slots = np.arange(poses)
        eng_rates = []
        for _ in range(repeats + 1):  # the first: compile
            engine.reset(slots, 0, 0)
            engine.x[:], engine.y[:], engine.heading[:] = pose.T
            t0 = time.perf_counter()
            engine.step(slots, acts)
            eng_rates.append(poses / (time.perf_counter() - t0))
        env = PioneerNavEnv(world=world, config=env_cfg)
        m = min(poses, 5000)
        env_rates = []
        for _ in range(repeats):
            t = 0.0
            for (x, y, hd), a in zip(pose[:m].tolist(), acts[:m].tolist()):
                env.reset(options={"task": 0})
                env.x, env.y, env.heading = x, y, hd
                env._observe()
                t0 = time.perf_counter()
                env.step(a)
                t += time.perf_counter() - t0
            env_rates.append(m / t)
        out["worlds"][f"{n_obs} obstacles, {side:g} m"] = {"engine": statistics.median(eng_rates[1:]),
                                                           "env": statistics.median(env_rates)}
    return out


def print_physics(res: dict) -> None:
    sizes = list(res["worlds"])
    print(f"\nphysics of one step alone (move, 8 cones, reward) from {res['poses']:,} random free poses, "
          f"median of {res['repeats']}:")
    for name in sizes:
        r = res["worlds"][name]
        print(f"  {name:24s}: engine {r['engine']:10,.0f} robot-steps/s   env {r['env']:8,.0f} steps/s")
    if len(sizes) >= 2:
        a, b = res["worlds"][sizes[0]], res["worlds"][sizes[-1]]
        print(f"  rate on {sizes[0]} / on {sizes[-1]} (target <= 1.5): engine {a['engine'] / b['engine']:.2f}"
              f"   env {a['env'] / b['env']:.2f}")


def print_rollouts(res: dict) -> None:
    slots = res["slots"]
    print(f"batched rollout engine: robot-steps/s on one core (episodes of at most {res['max_steps']} steps, "
          f"at least {res['episodes']} per figure, median of {res['repeats']}); worlds of circles")
    head = f"{'controller':18s} {'world':>24s} {'env path':>10s}" + "".join(f" {'N=' + str(n):>10s}" for n in slots)
    print(head)
    sizes = list(res["worlds"])
    for name in next(iter(res["worlds"].values())):
        for n_obs in sizes:
            row = res["worlds"][n_obs][name]
            print(f"{name:18s} {n_obs:>24s} {row['env']:10,.0f}" + "".join(f" {row[n]:10,.0f}" for n in slots))
    if len(sizes) >= 2:
        lo, hi = sizes[0], sizes[-1]
        big = max(slots)
        print(f"\nrate on {lo} / on {hi} (target <= 1.5), engine at N = {big} and env path (episodes differ"
              " between maps: the physics alone below compares like with like):")
        for name in res["worlds"][lo]:
            a, b = res["worlds"][lo][name], res["worlds"][hi][name]
            print(f"  {name:18s} engine {a[big] / b[big]:.2f}   env {a['env'] / b['env']:.2f}")
    if 500 in slots:
        print("\ntargets at N = 500: Q-table and ANN >= 150,000 robot-steps/s, DQN >= 100,000")
        for n_obs in sizes:
            w = res["worlds"][n_obs]
            for name, target in (("q_only", 150_000), ("q_ann", 150_000), ("dqn", 100_000)):
                if name in w:
                    r = w[name][500]
                    print(f"  {name:8s} {n_obs:24s}: {r:10,.0f}  {'met' if r >= target else 'NOT met'}")


def bench_replay(tables: int = 3, repeats: int = 3, max_steps: int = 500, seed: int = 0) -> dict:
    """``qann bench replay``: greedy rollouts of every validation task of the default config (20
    worlds x 5 tasks, all at once on the engine, as ``qlearn``'s kept-table evaluation runs them)
    with the cycle replay (:mod:`.envs.replay`) on and off, in the same run, for ``tables`` random
    greedy tables (which oscillate, as trained ones do) and straight-to-goal (which rarely
    repeats a pose): medians of ``repeats``, the share of steps replayed, and whether the episodes
    were the same."""
    from .envs import replay as replay_module
    from .envs.config import EnvConfig
    from .envs.engine import RolloutEngine
    from .envs.reward import RewardConfig
    from .learners.controllers import QTableController, StraightToGoalController, run_episodes
    from .learners.quantize import QuantizationConfig, Quantizer
    from .worlds import WorldsConfig, generate_split

    cfg = EnvConfig(max_steps=max_steps)
    worlds = generate_split(WorldsConfig(), "validation", cfg.robot.radius)
    jobs = [(w, t, None) for w, world in enumerate(worlds) for t in range(len(world.tasks))]
    engine = RolloutEngine(worlds, cfg, RewardConfig(), n_slots=len(jobs))
    qz = Quantizer(QuantizationConfig(), (cfg.sonar.min_range, cfg.sonar.max_range), 30.0)
    ctls = {}
    for k in range(tables):
        rng = np.random.default_rng([seed, k])
        ctls[f"random table {k}"] = QTableController(rng.random((qz.n_states, 4)), np.ones((qz.n_states, 4)), qz,
                                                     cfg.goal_radius)
    ctls["straight_to_goal"] = StraightToGoalController(cfg.goal_radius)
    made = []

    class Counted(replay_module.CycleReplay):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            made.append(self)

    real = replay_module.CycleReplay
    rows = {}
    replay_module.CycleReplay = Counted
    try:
        run_episodes(engine, ctls["straight_to_goal"], jobs[:5])  # compiles the kernels
        for name, ctl in ctls.items():
            off, on = [], []
            for _ in range(repeats):
                t0 = time.perf_counter()
                a = run_episodes(engine, ctl, jobs, replay=False)
                t1 = time.perf_counter()
                b = run_episodes(engine, ctl, jobs, replay=True)
                on.append(time.perf_counter() - t1)
                off.append(t1 - t0)
            steps = sum(r.steps for r in a)
            rows[name] = {"steps": steps, "off_s": statistics.median(off), "on_s": statistics.median(on),
                          "replayed_share": made[-1].replayed / max(1, steps), "same": a == b,
                          "timeouts": sum(r.timeout for r in a)}
    finally:
        replay_module.CycleReplay = real
    return {"episodes": len(jobs), "max_steps": max_steps, "rows": rows}


def print_replay(res: dict) -> None:
    print(f"greedy rollouts of {res['episodes']} validation tasks (at most {res['max_steps']} steps), all at once "
          f"on the engine; medians, the same run")
    print(f"{'controller':20s} {'steps':>8s} {'time-outs':>9s} {'replay off':>11s} {'replay on':>10s} {'ratio':>6s} "
          f"{'replayed':>9s}  same episodes")
    for name, r in res["rows"].items():
        print(f"{name:20s} {r['steps']:8d} {r['timeouts']:9d} {r['off_s']:10.3f}s {r['on_s']:9.3f}s "
              f"{r['off_s'] / r['on_s']:5.2f}x {100 * r['replayed_share']:8.1f}%  {r['same']}")

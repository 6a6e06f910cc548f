"""The batched rollout engine against the gymnasium env (pymunk, the physics of record).

Side by side, step by step: the same actions give the same poses, contacts, observations
(float32, bit for bit), rewards and outcomes, on every task of the default config's validation
worlds; every built-in controller's batch form gives the same episodes as one at a time, or
differs only where the one-at-a-time decision was a near-tie (traced here).
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from qann_pipeline.core.seeds import int_seed
from qann_pipeline.envs import PioneerNavEnv
from qann_pipeline.envs.cone import ConeWorld
from qann_pipeline.envs.config import N_MOTION_ACTIONS, EnvConfig
from qann_pipeline.envs.engine import COLLISION, RUNNING, SUCCESS, RolloutEngine
from qann_pipeline.envs.physics import NO_HIT, WorldBank, py_hypot
from qann_pipeline.envs.reward import RewardConfig
from qann_pipeline.envs.sonar import SonarArray
from qann_pipeline.envs.space import QUERY_FILTER, build_space
from qann_pipeline.evaluation.evaluation import EvaluateConfig, PerturbationConfig
from qann_pipeline.evaluation.methods import BY_NAME
from qann_pipeline.learners.controllers import EpisodeResult, run_episode, run_episodes
from qann_pipeline.worlds import WorldsConfig, generate_split


@pytest.fixture(scope="module")
def validation_worlds():
    """The default config's 20 validation worlds (x 5 tasks), as generate_worlds makes them."""
    return generate_split(WorldsConfig(), "validation", EnvConfig().robot.radius)


@pytest.fixture(scope="module")
def circle_world():
    from qann_pipeline.bench import planner_world

    return planner_world(60, size=20.0, seed=3)


def test_py_hypot_is_cpythons():
    rng = np.random.default_rng(0)
    xy = np.concatenate([rng.uniform(-30, 30, (20000, 2)), rng.normal(0, 1e-3, (2000, 2)),
                         [[0.0, 0.0], [3.0, 4.0], [-0.0, 1e-310], [1e300, 1e300]]])
    assert all(py_hypot(x, y) == math.hypot(x, y) for x, y in xy)


def test_swept_queries_are_pymunks(validation_worlds, circle_world):
    """Random capsule queries: the engine's first-contact alpha equals Space.segment_query_first's
    to the bit (starts inside an obstacle, grazing radii and circles included)."""
    worlds = list(validation_worlds[:6]) + [circle_world]
    spaces = [build_space(w) for w in worlds]
    bank = WorldBank(spaces, 5.25)
    rng = random.Random(1)
    hits = 0
    for wi, (w, space) in enumerate(zip(worlds, spaces)):
        for _ in range(1500):
            a = (rng.uniform(-0.2, w.size[0] + 0.2), rng.uniform(-0.2, w.size[1] + 0.2))
            ang, length = rng.uniform(-math.pi, math.pi), rng.choice([0.25, 0.06, 0.5, 1e-7])
            b = (a[0] + length * math.cos(ang), a[1] + length * math.sin(ang))
            r = rng.choice([0.25, 0.25 + 1e-5, 0.3, 0.0])
            info = space.segment_query_first(a, b, r, QUERY_FILTER)
            assert bank.segment_alpha(wi, a, b, r) == (NO_HIT if info is None else info.alpha), (wi, a, b, r)
            hits += info is not None
            # the env's grid candidates find the same first contact through pymunk's shapes
            shapes = bank.segment_shapes(wi, a, b, r)
            best = min((q.alpha for q in (s.segment_query(a, b, r) for s in shapes) if q is not None and q.alpha < 1),
                       default=None)
            assert best == (None if info is None else info.alpha)
    assert hits > 1000  # the queries do meet obstacles


def test_grid_cone_is_the_full_cone(validation_worlds, circle_world):
    worlds = list(validation_worlds[:6]) + [circle_world]
    spaces = [build_space(w) for w in worlds]
    bank = WorldBank(spaces, 5.25)
    sonar = SonarArray(EnvConfig().sonar, 0.25)
    rng = random.Random(2)
    a, b = np.empty(8), np.empty(8)
    for wi, (w, space) in enumerate(zip(worlds, spaces)):
        full = ConeWorld.from_space(space)
        for _ in range(1500):
            x, y, h = rng.uniform(0, w.size[0]), rng.uniform(0, w.size[1]), rng.uniform(-math.pi, math.pi)
            assert np.array_equal(full.ranges(x, y, h, sonar.spec, a), bank.cone(wi, x, y, h, sonar.spec, b))


def _lockstep(worlds, env_cfg, rc, actions_of, seed: int = 0):
    """Every task of ``worlds``, the env and one engine slot side by side with the actions
    ``actions_of(rng, obs)`` chooses from the env's observation; asserts equality at every step.
    Returns (steps, collisions, successes)."""
    engine = RolloutEngine(worlds, env_cfg, rc, n_slots=3)
    counts = [0, 0, 0]
    rng = np.random.default_rng(seed)
    for wi, w in enumerate(worlds):
        env = PioneerNavEnv(world=w, config=env_cfg, reward=rc)
        for t in range(len(w.tasks)):
            s = (wi + t) % 3
            sd = 1000 * wi + t
            obs, info = env.reset(seed=sd, options={"task": t})
            engine.reset([s], [wi], [t], [sd])
            assert np.array_equal(obs, engine.obs[s])
            while True:
                a = actions_of(rng, obs)
                obs, r, term, trunc, info = env.step(a)
                engine.step([s], [a])
                assert (engine.x[s], engine.y[s], engine.heading[s]) == (info["x"], info["y"], info["heading"])
                assert np.array_equal(obs, engine.obs[s]) and engine.reward[s] == r
                assert engine.path_length[s] == info["path_length"] and engine.steps[s] == info["steps"]
                outcome = engine.outcome[s]
                assert (outcome == SUCCESS) == info["is_success"] and (outcome == COLLISION) == info["collision"]
                assert (outcome != RUNNING) == (term or trunc)
                counts[0] += 1
                if term or trunc:
                    counts[1] += info["collision"]
                    counts[2] += info["is_success"]
                    break
    return counts


# the nominal sensor in the default set; the perturbed ones (3 s each on 2 cores) in the slow set
@pytest.mark.parametrize("perturb", ["", *(pytest.param(p, marks=pytest.mark.slow)
                                          for p in ("noise=0.05", "dropout=0.1", "noise=0.02,dropout=0.1"))])
def test_engine_steps_as_the_env(validation_worlds, perturb):
    """Random motion actions (many collisions) on every validation task: the same states."""
    env_cfg = EnvConfig(max_steps=120)
    if perturb:
        env_cfg = EnvConfig(max_steps=120, sonar=PerturbationConfig.from_text(perturb).apply(env_cfg.sonar))
    steps, collisions, _ = _lockstep(validation_worlds, env_cfg, RewardConfig(),
                                     lambda rng, obs: int(rng.integers(5)))  # stop included
    assert steps > 2000 and collisions > 50


def test_engine_steps_as_the_env_towards_the_goal(validation_worlds, circle_world):
    """A goal-seeking policy (successes, grazing walls) on the validation worlds and a world of circles."""
    from qann_pipeline.learners.controllers import StraightToGoalController

    ctl = StraightToGoalController(0.3)
    _, _, successes = _lockstep(list(validation_worlds) + [circle_world], EnvConfig(max_steps=300), RewardConfig(),
                                lambda rng, obs: ctl.act(obs.tolist()))
    assert successes > 20


def _random_controllers(env_cfg, seed=0):
    from qann_pipeline.bench import bench_controllers

    return bench_controllers(env_cfg, seed)


def _near_tie(ctl, name, obs) -> float:
    """The one-at-a-time decision's margin: the gap between its best and second-best score."""
    o = np.asarray(obs, dtype=np.float64)
    if name == "dqn":
        scores = -ctl.q_values(o.tolist())
    else:
        h = ctl.hidden(o.tolist())
        scores = ((ctl.rows[:N_MOTION_ACTIONS] - h) ** 2).sum(axis=1)
    a, b = np.sort(scores)[:2]
    return (b - a) / max(1.0, abs(a))


def _same(a: EpisodeResult, b: EpisodeResult) -> bool:
    return (a.success, a.collision, a.timeout, a.steps, a.path_length, a.unvisited_steps, a.reward, a.trajectory) == \
        (b.success, b.collision, b.timeout, b.steps, b.path_length, b.unvisited_steps, b.reward, b.trajectory)


@pytest.mark.parametrize("name", ["q_only", *(pytest.param(n, marks=pytest.mark.slow) for n in ("q_ann", "dqn", "straight_to_goal", "bug2"))])
def test_batch_forms_give_the_same_episodes(validation_worlds, name):
    """Each built-in controller on every validation task, one at a time on the env and as a batch
    on the engine: identical episodes; for the networks, a differing episode is allowed only
    where the one-at-a-time decision at the first differing step was a near-tie."""
    env_cfg = EnvConfig(max_steps=300)
    ctl = _random_controllers(env_cfg)[name]
    jobs = [(wi, t, 7 * wi + t) for wi, w in enumerate(validation_worlds) for t in range(len(w.tasks))]
    ref = [run_episode(PioneerNavEnv(world=validation_worlds[wi], config=env_cfg), ctl, t, keep_trajectory=True, seed=sd)
           for wi, t, sd in jobs]
    engine = RolloutEngine(validation_worlds, env_cfg, n_slots=37)  # fewer slots than episodes: slots refill
    got = run_episodes(engine, ctl, jobs, keep_trajectory=[True] * len(jobs))
    differing = [k for k, (a, b) in enumerate(zip(ref, got)) if not _same(a, b)]
    if name in ("q_ann", "dqn"):
        for k in differing:  # trace each to its first differing action
            wi, t, sd = jobs[k]
            env = PioneerNavEnv(world=validation_worlds[wi], config=env_cfg)
            obs, _ = env.reset(seed=sd, options={"task": t})
            for (x, y), (x2, y2) in zip(ref[k].trajectory, got[k].trajectory):
                if (x, y) != (x2, y2):
                    break
                obs, *_ = env.step(ctl.act(obs.tolist()))
            assert _near_tie(ctl, name, obs) < 1e-9, f"episode {k} differs without a near-tie"
    else:
        assert differing == []
    assert sum(r.steps for r in ref) > 1000


def test_a_controller_without_batch_form_runs_one_at_a_time(validation_worlds):
    """A user's Controller subclass with per-episode state needs no batch form."""
    from qann_pipeline.learners.controllers import Controller

    class Zigzag(Controller):
        def reset(self):
            self.k = 0

        def motion_action(self, obs):
            self.k += 1
            return (0, 1, 0, 2)[self.k % 4]

    env_cfg = EnvConfig(max_steps=60)
    ctl = Zigzag(0.3)
    worlds = validation_worlds[:3]
    jobs = [(wi, t, None) for wi, w in enumerate(worlds) for t in range(len(w.tasks))]
    ref = [run_episode(PioneerNavEnv(world=worlds[wi], config=env_cfg), ctl, t) for wi, t, _ in jobs]
    got = run_episodes(RolloutEngine(worlds, env_cfg, n_slots=8), ctl, jobs)
    assert all(_same(a, b) for a, b in zip(ref, got))


def test_random_batch_keeps_its_distribution(validation_worlds):
    """`random` draws for the slots of a step together (another order than one episode after
    another): the episodes differ, not the stream nor the action frequencies."""
    ctl = BY_NAME["random"].load(None, EnvConfig(), EvaluateConfig(seed=3))
    policy = ctl.batch(50)
    draws = np.concatenate([policy.motion_actions(np.zeros((50, 10)), np.arange(50)) for _ in range(800)])
    stream = np.random.default_rng(int_seed(3, "evaluate.random_policy"))  # its named stream (core/seeds.py)
    assert np.array_equal(draws, stream.integers(N_MOTION_ACTIONS, size=draws.size))
    assert np.allclose(np.bincount(draws, minlength=4) / draws.size, 0.25, atol=0.01)
    engine = RolloutEngine(validation_worlds, EnvConfig(max_steps=50), n_slots=50)
    res = run_episodes(engine, BY_NAME["random"].load(None, EnvConfig(), EvaluateConfig(seed=3)),
                       [(wi, t, None) for wi in range(20) for t in range(5)])
    assert len(res) == 100 and all(r.steps >= 1 for r in res)


def test_engine_refuses_bad_input(validation_worlds):
    engine = RolloutEngine(validation_worlds[:2], EnvConfig(), n_slots=2)
    with pytest.raises(ValueError, match="task 9 out of range"):
        engine.reset([0], [0], [9])
    with pytest.raises(ValueError, match="world 5 out of range"):
        engine.reset([0], [5], [0])
    engine.reset([0], [0], [0])
    with pytest.raises(ValueError, match="actions must be integers"):
        engine.step([0], [7])
    noisy = EnvConfig(sonar=PerturbationConfig(noise_std=0.1).apply(EnvConfig().sonar))
    with pytest.raises(ValueError, match="needs a seed"):
        RolloutEngine(validation_worlds[:1], noisy, n_slots=1).reset([0], [0], [0])
    with pytest.raises(ValueError, match="cone"):
        RolloutEngine(validation_worlds[:1], {"sonar": {"model": "ray"}})


def test_env_cost_is_flat_in_obstacles():
    """The env's sonar and moves consult only the grid's nearby shapes: a query on a world of
    2,000 obstacles visits about as many shapes as on one of 15 (counted, not timed)."""
    from qann_pipeline.bench import planner_world

    counts = {}
    for n in (15, 2000):
        w = planner_world(n, seed=0)
        bank = WorldBank.from_worlds([w], 5.25)
        rng = random.Random(0)
        seen = []
        for _ in range(300):
            x, y = rng.uniform(5, 95), rng.uniform(5, 95)
            seen.append(len(bank.candidates(0, x - 5.25, y - 5.25, x + 5.25, y + 5.25)))
        counts[n] = np.mean(seen)
    # the full cone kernel visits every shape: 2,000; the grid's candidates within reach: a few dozen
    assert counts[2000] < 100 < 2000


def test_bench_rollouts_prints_every_controller(capsys):
    """`qann bench rollouts` at toy scale: a rate per controller, N and map, and the targets' lines."""
    from qann_pipeline.bench import bench_rollouts, print_rollouts

    res = bench_rollouts(slots=(1, 500), sizes=((15, 10.0), (200, 40.0)), max_steps=3, episodes=6)
    for rows in res["worlds"].values():
        assert set(rows) == {"q_only", "q_ann", "dqn", "straight_to_goal", "bug2", "random"}
        assert all(r["env"] > 0 and r[1] > 0 and r[500] > 0 for r in rows.values())
    print_rollouts(res)
    out = capsys.readouterr().out
    assert "targets at N = 500" in out and "rate on 15 obstacles, 10 m / on 200 obstacles, 40 m" in out

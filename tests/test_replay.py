"""The cycle replay of the rollout engine (envs/replay.py): a slot whose pose repeats, bit for bit,
and whose controller repeats its action gets the repeated step written from its record; every
episode, row, trajectory and controller counter is the same as with every step computed."""

from __future__ import annotations

import numpy as np
import pytest

from qann_pipeline.envs import replay as replay_module
from qann_pipeline.envs.config import EnvConfig, SonarConfig
from qann_pipeline.envs.engine import RolloutEngine
from qann_pipeline.envs.reward import RewardConfig
from qann_pipeline.learners.controllers import (
    BatchPolicy,
    Bug2Controller,
    ConstantController,
    Controller,
    QTableController,
    RandomController,
    StraightToGoalController,
    run_episodes,
)
from qann_pipeline.learners.quantize import QuantizationConfig, Quantizer
from qann_pipeline.worlds import WorldsConfig, generate_split

CFG = EnvConfig(max_steps=300)


@pytest.fixture(scope="module")
def worlds():
    """The default config's 20 validation worlds (x 5 tasks)."""
    return generate_split(WorldsConfig(), "validation", CFG.robot.radius)


@pytest.fixture
def spy(monkeypatch):
    """Every CycleReplay run_episodes makes, kept to read its counters."""
    made = []

    class Spy(replay_module.CycleReplay):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            made.append(self)

    monkeypatch.setattr(replay_module, "CycleReplay", Spy)
    return made


def _table(worlds, seed: int) -> QTableController:
    """A random greedy table: it oscillates (rotate, rotate; forward, rotate, ...) on many tasks."""
    qz = Quantizer(QuantizationConfig(), (CFG.sonar.min_range, CFG.sonar.max_range), 30.0)
    q = np.random.default_rng(seed).random((qz.n_states, 4))
    visits = np.random.default_rng(seed + 1).integers(0, 2, (qz.n_states, 4))
    return QTableController(q, visits, qz, CFG.goal_radius)


class RotateThenGo(Controller):
    """Stateful: rotates in place for its first 9 steps (a cycle of two), then the straight-to-goal
    rule; it leaves its cycle, and the physics must go on from the replayed pose."""

    def __init__(self, goal_radius):
        super().__init__(goal_radius)
        self.inner = StraightToGoalController(goal_radius)
        self.n = 0

    def reset(self):
        self.n = 0

    def motion_action(self, obs):
        self.n += 1
        return 3 if self.n <= 9 else self.inner.motion_action(obs)

    def batch(self, n_slots):
        ctl = self

        class Batch(BatchPolicy):
            def __init__(self):
                self.n = np.zeros(n_slots, dtype=np.int64)

            def reset(self, slot):
                self.n[slot] = 0

            def motion_actions(self, obs, slots):
                self.n[slots] += 1
                go = ctl.inner.batch(n_slots).motion_actions(obs, slots)
                return np.where(self.n[slots] <= 9, 3, go)

        return Batch()


def _controllers(worlds):
    return {
        "table": _table(worlds, 0),
        "table2": _table(worlds, 7),
        "rotate": ConstantController(CFG.goal_radius, 3),
        "left": ConstantController(CFG.goal_radius, 1),
        "straight": StraightToGoalController(CFG.goal_radius),
        "bug2": Bug2Controller(CFG.goal_radius, turns=[a.omega * a.duration for a in CFG.action_list()]),
        "rotate_then_go": RotateThenGo(CFG.goal_radius),
    }


@pytest.mark.slow  # 4 s on 2 cores
def test_replay_gives_the_same_episodes(worlds, spy):
    engine = RolloutEngine(worlds, CFG, RewardConfig(), n_slots=37)  # fewer slots than episodes: slots are reused
    jobs = [(w, t, None) for w, world in enumerate(worlds) for t in range(len(world.tasks))]
    keep = [k % 3 == 0 for k in range(len(jobs))]
    replayed = {}
    for name, ctl in _controllers(worlds).items():
        computed = run_episodes(engine, ctl, jobs, keep, replay=False)
        fast = run_episodes(engine, ctl, jobs, keep, replay=True)
        for a, b in zip(computed, fast):
            assert a == b, name  # outcome, steps, path length, unvisited steps, reward sum, trajectory
        replayed[name] = spy[-1].replayed
        assert spy[-1].replayed + spy[-1].computed == sum(r.steps for r in fast)
    # the oscillating tables and the rotation in place repeat exactly; their steps were replayed
    assert replayed["table"] > 0.3 * sum(r.steps for r in run_episodes(engine, _controllers(worlds)["table"], jobs))
    assert replayed["rotate"] > 0 and replayed["rotate_then_go"] > 0


def test_random_actions_replay_nothing_wrong(worlds, spy):
    """A generator-driven controller rarely repeats an action sequence; where it leaves a cycle
    the physics takes over, and the episodes equal the computed ones (the same draws)."""
    engine = RolloutEngine(worlds[:5], CFG, RewardConfig(), n_slots=25)
    jobs = [(w, t, None) for w in range(5) for t in range(5)]
    a = run_episodes(engine, RandomController(CFG.goal_radius, seed=3), jobs, replay=False)
    b = run_episodes(engine, RandomController(CFG.goal_radius, seed=3), jobs, replay=True)
    assert a == b


def test_no_replay_with_sonar_noise(worlds, spy):
    noisy = EnvConfig(max_steps=100, sonar=SonarConfig(noise_std=0.02))
    engine = RolloutEngine(worlds[:2], noisy, RewardConfig(), n_slots=10)
    with pytest.raises(ValueError, match="without sonar noise"):
        replay_module.CycleReplay(engine)
    jobs = [(w, t, 100 + 5 * w + t) for w in range(2) for t in range(5)]
    res = run_episodes(engine, ConstantController(CFG.goal_radius, 3), jobs)
    assert not spy and len(res) == 10 and all(r.steps == 100 for r in res)


def test_export_rollouts_on_the_engine_are_the_envs(worlds):
    """export's greedy rollouts: the engine path (every task at once, cycles replayed) gives the
    gymnasium env's observations and rows, in the env path's order."""
    from qann_pipeline.learners.export import _engine_observations, _env_observations

    ctl = _table(worlds, 3)
    qz = ctl.quantizer
    fast = _engine_observations(ctl, worlds[:6], CFG, 3, qz)
    slow = _env_observations(ctl, worlds[:6], CFG, 3, qz)
    assert fast[0].dtype == slow[0].dtype == np.float32 and len(fast[0]) > 100
    assert np.array_equal(fast[0], slow[0]) and np.array_equal(fast[1], slow[1])


def test_bench_replay_prints_both_timings(capsys):
    """`qann bench replay` at toy scale: one random table and straight-to-goal, both timings, the
    replayed share, and episodes that are the same."""
    from qann_pipeline.bench import bench_replay, print_replay

    res = bench_replay(tables=1, repeats=1, max_steps=120)
    assert set(res["rows"]) == {"random table 0", "straight_to_goal"}
    assert all(r["same"] for r in res["rows"].values())
    assert res["rows"]["random table 0"]["replayed_share"] > 0.2
    print_replay(res)
    out = capsys.readouterr().out
    assert "replay off" in out and "random table 0" in out and "True" in out

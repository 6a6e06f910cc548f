"""The ANN-only comparator (docs/design.md section 2): both layers adapt, its status (learned /
degenerate) against the policies that need no learning, and C1's ANN-only half reading
"untestable" when it is degenerate. On the `debug` experiment's worlds and budgets."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from qann_pipeline.core.config import section
from qann_pipeline.envs import PioneerNavEnv
from qann_pipeline.envs.config import STOP, EnvConfig
from qann_pipeline.envs.engine import RolloutEngine
from qann_pipeline.envs.observation import obs_bounds
from qann_pipeline.envs.reward import RewardConfig
from qann_pipeline.evaluation.claims import UNTESTABLE, claim_lines, claims
from qann_pipeline.evaluation.methods import BASELINE, MAIN
from qann_pipeline.learners.controllers import ANNController, ConstantController, run_episode, run_episodes
from qann_pipeline.learners.retrain import (
    REFERENCES,
    RetrainConfig,
    StatusTasks,
    ann_only,
    ann_only_config,
    random_qann,
    status_test,
)
from qann_pipeline.worlds import Task, World, load_split

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def debug(tmp_path_factory):
    """The debug experiment's config and worlds in a temporary folder, with the step counts the
    ANN-only budget reads (as qlearn and retrain_ann would write them)."""
    from qann_pipeline.cli import compose_params
    from qann_pipeline.core.io import atomic_write_json
    from qann_pipeline.core.paths import Paths
    from qann_pipeline.stages import generate_worlds

    root = tmp_path_factory.mktemp("ann_only")
    cfg = yaml.safe_load(compose_params(ROOT / "conf", ["experiment=debug"]))
    paths = Paths(cfg, root)
    generate_worlds.run(cfg, paths, progress=False)
    for stage, steps in (("qlearn", 1500), ("retrain_ann", 300)):
        atomic_write_json(paths.metrics_file(stage), {"seeds": {str(s): {"steps": steps + 10 * s} for s in cfg["seeds"]}})
    env = section(cfg, "env", EnvConfig)
    return cfg, paths, env, load_split(paths.train_worlds, env.robot.radius), load_split(paths.validation_worlds,
                                                                                          env.robot.radius)


def _constant_network(low, high, action: int = 0):
    """A network whose winner is ``action`` for every input: the other rows far from any h."""
    model = random_qann(8, low, high, 5.0, seed=0)
    with torch.no_grad():
        for m in range(4):
            if m != action:
                model.prototypes[m] = 100.0
    return model


def test_the_ann_only_rule_moves_both_layers_whatever_the_q_ann_retraining_does(debug):
    cfg, paths, env, worlds, validation = debug
    r_cfg = replace(section(cfg, "retrain", RetrainConfig), hidden="frozen", signal="td")
    arm = ann_only_config(r_cfg)
    assert (arm.hidden, arm.lr, arm.lr_hidden, arm.signal) == ("reward_gradient", r_cfg.ann_only_lr,
                                                                 r_cfg.ann_only_lr_hidden, "r")
    assert arm.epsilon == r_cfg.epsilon  # the exploration the config allows, no more
    low, high = obs_bounds(env.sonar, worlds)
    start = random_qann(8, low, high, 5.0, 3, start=r_cfg.ann_only_start)
    model, res = ann_only(worlds, env, RewardConfig(), r_cfg, 8, low, high, 5.0, 800, seed=3, validation=validation)
    assert res.updates > 0 and res.steps >= 800
    assert res.kept_episode > 0  # the kept weights are trained ones (ties go to the later evaluation)
    w0, w1 = start.hidden.weight.detach().numpy(), model.hidden.weight.detach().numpy()
    assert not np.allclose(w0, w1), "the hidden layer did not move"
    assert not np.allclose(start.prototypes.detach().numpy(), model.prototypes.detach().numpy())


def test_the_spread_start_gives_every_motion_action_a_region():
    model = random_qann(8, [0.0] * 10, [1.0] * 10, 5.0, seed=1, start="spread")
    ctl = ANNController(model, 0.3)
    x = np.random.default_rng(0).uniform(0, 1, (2000, 10))
    winners = np.array([ctl.motion_action(o) for o in x])
    assert set(winners.tolist()) == {0, 1, 2, 3}
    uniform = ANNController(random_qann(8, [0.0] * 10, [1.0] * 10, 5.0, seed=1, start="uniform"), 0.3)
    assert len({uniform.motion_action(o) for o in x}) <= 2  # one row nearest to every h: (nearly) constant
    with pytest.raises(ValueError):
        random_qann(8, [0.0] * 10, [1.0] * 10, 5.0, seed=1, start="nowhere")


def test_the_constant_controller_holds_its_action_and_stops_at_the_goal():
    world = World((10.0, 10.0), (), (Task((2.0, 5.0), 0.0, (8.0, 5.0)),))  # the goal straight ahead
    env_cfg = EnvConfig()
    ctl = ConstantController(env_cfg.goal_radius, 0)
    assert ctl.name == "constant_forward"
    obs = [5.0] * 8 + [4.0, 1.0]
    assert ctl.act(obs) == 0 and ctl.act([5.0] * 8 + [0.1, 1.0]) == STOP
    assert ConstantController(env_cfg.goal_radius, 3).act(obs) == 3
    with pytest.raises(ValueError):
        ConstantController(env_cfg.goal_radius, STOP)
    actions = []

    class Recorder(ConstantController):
        def observe(self, obs, action, reward, next_obs, done):
            actions.append(action)

    r = run_episode(PioneerNavEnv(world=world, config=env_cfg, reward=RewardConfig()), Recorder(env_cfg.goal_radius, 0), 0)
    # every step forward; the env ends the episode where the stop rule would fire (success)
    assert r.success and set(actions) == {0} and len(actions) == r.steps == 23
    engine = RolloutEngine([world], env_cfg, RewardConfig(), n_slots=2)
    batch = run_episodes(engine, ConstantController(env_cfg.goal_radius, 0), [(0, 0, None), (0, 0, None)])
    assert all(b.success and b.steps == r.steps and b.path_length == pytest.approx(r.path_length) for b in batch)
    # turning in place never arrives
    left = run_episodes(engine, ConstantController(env_cfg.goal_radius, 3), [(0, 0, None)])[0]
    assert not left.success and left.timeout


def test_a_constant_network_is_degenerate_and_c1s_ann_only_half_untestable(debug):
    cfg, paths, env, worlds, validation = debug
    r_cfg = section(cfg, "retrain", RetrainConfig)
    low, high = obs_bounds(env.sonar, worlds)
    tasks = StatusTasks(validation, env, RewardConfig(), r_cfg)
    success, counts = tasks.run(ANNController(_constant_network(low, high, 0), env.goal_radius), seed=0)
    refs = tasks.references(seed=0)
    assert list(refs) == list(REFERENCES)
    np.testing.assert_array_equal(success, refs["constant_forward"])  # the network is that policy
    assert counts[1:4].sum() == 0 and counts[0] > 0
    st = status_test(success, refs, tasks.world_of, n_boot=300, seed=0)
    assert st["status"] == "degenerate" and st["margin"]["ci95"][1] <= 0 <= st["margin"]["value"] + 1e-12

    # what the stage writes: per seed and pooled, with the evidence
    from qann_pipeline.learners.ann import save_model
    from qann_pipeline.stages.ann_only import with_status

    seeds = cfg["seeds"]
    for s in seeds:
        save_model(_constant_network(low, high, 0), paths.seed(s).ann_only)
    m = with_status({"seeds": {str(s): {"steps": 1} for s in seeds}}, validation, env, RewardConfig(),
                    replace(r_cfg, ann_only_bootstrap=200), seeds, paths)
    assert m["status"] == "degenerate" and m["overall"]["status"] == "degenerate" and m["status_text"]
    for s in seeds:
        v = m["seeds"][str(s)]["status"]
        assert v["status"] == "degenerate" and v["action_share"]["forward"] == 1.0
        assert v["best_reference"]["success_rate"] >= v["validation_success"]
        assert v["curve"].endswith("ann_only_evals.csv") and not Path(v["curve"]).is_absolute()
    assert m["overall"]["seeds"] == {str(s): "degenerate" for s in seeds}

    ev = {"seeds": [0, 1], "paired": {
        f"{MAIN}_vs_{BASELINE}": _pair(0.1, 0.3), f"{MAIN}_vs_ann_only": _pair(-0.4, -0.2)}}
    plain = claims(ev)
    assert plain["C1"]["verdict"] == "does not hold"  # no status: as before
    assert plain == claims(ev, ann_only_status=None) and plain["C1"]["halves"] == {"q_only": "holds",
                                                                                   "ann_only": "does not hold"}
    for status in ("degenerate", m, m["overall"]):
        c1 = claims(ev, ann_only_status=status)["C1"]
        assert c1["verdict"] == "holds" and c1["halves"] == {"q_only": "holds", "ann_only": UNTESTABLE}
        assert any("untestable" in f for f in c1["figures"]) and not any(f.startswith("success vs ANN-only")
                                                                          for f in c1["figures"])
    line = claim_lines(ev, ann_only_status=m)[0]
    assert "untestable" in line and "constant_forward" in line
    assert claim_lines(ev, claims(ev, ann_only_status="degenerate")) == claim_lines(ev, ann_only_status="degenerate")
    assert claims(ev, ann_only_status="learned")["C1"]["verdict"] == "does not hold"
    with pytest.raises(ValueError):
        claims(ev, ann_only_status="maybe")


def _pair(lo: float, hi: float) -> dict:
    from qann_pipeline.evaluation.metrics import holm_levels, level_key

    def fig(lo, hi):  # the same interval at every Holm level (the secondary figures are judged there)
        return {"value": (lo + hi) / 2, "ci95": [lo, hi], "ci_levels": {level_key(lv): [lo, hi] for lv in holm_levels()}}

    v = fig(lo, hi)
    return {"success_rate_diff": v, "spl_diff": v, "path_length_ratio": fig(0.8, 0.94), "tasks": 10, "both_solved": 5}


def test_the_status_bootstrap_is_seeded_and_finds_a_clear_margin():
    world_of = np.repeat(np.arange(6), 5)
    rng = np.random.default_rng(1)
    learner = (rng.random(30) < 0.7).astype(float)
    refs = {"constant_forward": (rng.random(30) < 0.05).astype(float), "random": np.zeros(30)}
    a, b = (status_test(learner, refs, world_of, n_boot=500, seed=[17, 0]) for _ in range(2))
    c = status_test(learner, refs, world_of, n_boot=500, seed=[17, 1])
    assert a == b and a["margin"]["ci95"] != c["margin"]["ci95"]
    assert a["status"] == "learned" and a["margin"]["ci95"][0] > 0 and a["best_reference"]["name"] == "constant_forward"
    # pooled: (seeds, tasks) rows are averaged over seeds per task
    pooled = status_test(np.stack([learner, learner]), {k: np.stack([v, v]) for k, v in refs.items()}, world_of,
                         n_boot=500, seed=[17, 0])
    assert pooled == a
    # the best reference is taken in each resample: a learner equal to one reference never clears it
    tie = status_test(refs["constant_forward"], refs, world_of, n_boot=500, seed=0)
    assert tie["status"] == "degenerate" and tie["margin"]["ci95"][1] <= 0


def test_the_ann_only_stage_writes_its_status(debug):
    from qann_pipeline.stages import ann_only as stage

    cfg, paths, env, worlds, validation = debug
    m = stage.run(cfg, paths, progress=False)
    assert m["status"] in ("learned", "degenerate") and m["overall"]["status"] == m["status"]
    on_disk = json.loads(paths.metrics_file("ann_only").read_text())
    assert on_disk == json.loads(json.dumps(m))
    for s in cfg["seeds"]:
        v = m["seeds"][str(s)]
        # the status's evaluation of the kept network is the kept validation evaluation
        assert v["status"]["validation_success"] == pytest.approx(v["after"]["success_rate"])
        assert set(v["status"]["references"]) == set(REFERENCES)
        assert sum(v["status"]["action_share"].values()) == pytest.approx(1.0)
        assert v["rule"]["hidden"] == "reward_gradient"
    assert "overall" in stage.describe(m)
    t = json.loads(paths.timings_file("ann_only").read_text())
    assert t["wall_time_s"] >= t["learning_s"] > 0


def test_a_diverging_signed_rule_never_keeps_non_finite_weights(debug_pipeline):
    """Retraining signed by R_t (mostly negative) at a high rate pushes rows away at every step
    until they overflow: the kept weights stay finite (the start's, if nothing finite was better),
    and the evaluations whose weights overflowed are counted."""
    import math
    from dataclasses import replace

    import torch

    from qann_pipeline.core.config import section
    from qann_pipeline.envs.config import EnvConfig
    from qann_pipeline.envs.reward import RewardConfig
    from qann_pipeline.learners.ann import load_model
    from qann_pipeline.learners.retrain import RetrainConfig, retrain
    from qann_pipeline.worlds import load_split

    cfg, paths, _ = debug_pipeline
    env, reward = section(cfg, "env", EnvConfig), section(cfg, "reward", RewardConfig)
    worlds = load_split(paths.train_worlds, env.robot.radius)
    model, _ = load_model(paths.seed(cfg["seeds"][0]).qann)
    with torch.no_grad():
        model.prototypes.mul_(1e30)  # rows far out: the signed rule's away-steps overflow at once
    r_cfg = replace(section(cfg, "retrain", RetrainConfig), lr=1.0, signal="R", epsilon=0.0, episodes=4, eval_every=2)
    res = retrain(model, worlds, env, reward, r_cfg, validation=worlds, seed=0)
    assert all(bool(v.isfinite().all()) for v in model.state_dict().values())
    assert res.non_finite_evaluations >= 1 and not math.isnan(res.after["success_rate"])  # it did diverge

"""The weak-copy diagnosis's measurements on tiny hand-made cases (qann_pipeline.evaluation.copy_diagnosis)."""

import math

import numpy as np
import pytest

from qann_pipeline.evaluation import copy_diagnosis as cd


def test_confusion_matrix_and_recalls():
    y = np.array([0, 0, 0, 1, 1, 2])
    p = np.array([0, 0, 1, 1, 0, 0])
    cm = cd.confusion_matrix(y, p)
    assert cm.shape == (5, 5)
    assert cm[0].tolist() == [2, 1, 0, 0, 0]  # rows: labels, columns: predictions
    assert cm[1].tolist() == [1, 1, 0, 0, 0]
    assert cm[2].tolist() == [1, 0, 0, 0, 0]
    assert cm.sum() == len(y)
    r = cd.recalls(cm)
    assert r[0] == pytest.approx(2 / 3) and r[1] == pytest.approx(0.5) and r[2] == 0.0
    assert math.isnan(r[3]) and math.isnan(r[4])  # no labels of rotate or stop
    with pytest.raises(ValueError):
        cd.confusion_matrix([0, 1], [0])


def test_class_shares():
    assert cd.class_shares([0, 0, 1, 4]).tolist() == [0.5, 0.25, 0.0, 0.0, 0.25]
    assert cd.class_shares([]).tolist() == [0.0] * 5


def test_front_sonars_and_near_split():
    front = cd.front_sonars((90.0, 50.0, 30.0, 10.0, -10.0, -30.0, -50.0, -90.0))
    assert front == [2, 3, 4, 5]
    x = np.full((4, 10), 5.0)
    x[0, 3] = 0.5  # a front sonar near: near
    x[1, 0] = 0.2  # a side sonar near only: far by the front rule
    x[2, 5] = 0.74  # just inside the edge
    x[3, 4] = 0.75  # on the edge: not below it
    near = cd.near_mask(x, front, 0.75)
    assert near.tolist() == [True, False, True, False]
    y = np.array([1, 0, 2, 0])  # near rows: the teacher turns
    p = np.array([0, 0, 2, 1])  # the copy goes forward at row 0 (a missed turn), right at row 2
    s = cd.split_accuracy(y, p, near)
    assert s["near"]["n"] == 2 and s["far"]["n"] == 2
    assert s["near"]["accuracy"] == 0.5 and s["far"]["accuracy"] == 0.5
    assert s["near"]["missed_turns"] == 0.5
    assert s["far"]["missed_turns"] is None  # no turn labels far
    assert s["near"]["label_forward_share"] == 0.0 and s["near"]["pred_forward_share"] == 0.5
    assert s["near_share"] == 0.5


def test_saturation_and_dead_units():
    h = np.array([[0.01, 0.5, 0.99], [0.02, 0.6, 0.98], [0.03, 0.4, 0.97], [0.5, 0.5, 0.999]])
    s = cd.saturation(h)
    assert s["low"] == pytest.approx(3 / 12) and s["high"] == pytest.approx(4 / 12)
    assert s["saturated"] == pytest.approx(7 / 12)
    assert s["dead_units"] == 1  # the third unit hardly varies
    assert s["n_hidden"] == 3


def test_row_spread():
    rows = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [3.0, 0.5]])
    h = np.array([[0.0, 0.0], [1.0, 1.0]])  # spread: RMS distance from (0.5, 0.5) = sqrt(0.5)
    r = cd.row_spread(rows, h)
    d = np.array(r["pairwise"])
    assert d[0, 1] == pytest.approx(1.0) and d[0, 3] == pytest.approx(math.sqrt(2))
    assert r["min_motion_distance"] == pytest.approx(1.0)
    assert r["mean_motion_distance"] == pytest.approx((4 * 1.0 + 2 * math.sqrt(2)) / 6)
    assert r["h_spread"] == pytest.approx(math.sqrt(0.5))
    assert r["ratio"] == pytest.approx(r["mean_motion_distance"] / math.sqrt(0.5))
    assert r["row_outside_unit_cube"][:4] == [0.0] * 4
    assert r["row_outside_unit_cube"][4] == pytest.approx(2.0)  # (3, 0.5) is 2 beyond x = 1
    assert r["max_abs_row"] == 3.0
    assert r["row_to_nearest_h"][0] == 0.0 and r["row_to_nearest_h"][1] == pytest.approx(1.0)


def test_best_epoch_keeps_the_first_maximum():
    curve = [{"epoch": e, "train_accuracy": 0.1 * e, "val_accuracy": v}
             for e, v in enumerate([0.3, 0.5, 0.5, 0.4], start=1)]
    b = cd.best_epoch(curve)
    assert b["best_epoch"] == 2 and b["epochs_run"] == 4
    assert b["val_accuracy_best"] == 0.5 and b["train_accuracy_best"] == pytest.approx(0.2)
    assert cd.best_epoch([])["best_epoch"] is None


def test_onpolicy_summary_finds_the_step_before_each_crash():
    # episode 0: success; 1: collision after forward (the table said left); 2: collision after right
    episode = np.array([0, 0, 1, 1, 1, 2, 2])
    actions = np.array([0, 4, 0, 0, 0, 1, 2])
    labels = np.array([0, 4, 0, 1, 1, 1, 2])
    near = np.array([False, False, False, True, True, False, True])
    s = cd.onpolicy_summary(np.zeros((7, 10)), actions, labels, episode, np.array([0, 1, 1]), near)
    assert s["steps"] == 7
    assert s["agreement"] == pytest.approx(5 / 7)
    assert s["agreement_near"] == pytest.approx(1 / 3) and s["agreement_far"] == pytest.approx(1.0)
    assert s["collisions"] == 2
    assert s["crash_action_shares"] == [0.5, 0.0, 0.5, 0.0, 0.0]
    assert s["crash_label_shares"] == [0.0, 0.5, 0.5, 0.0, 0.0]
    assert s["crash_disagree"] == 0.5


def test_parse_seeds_and_arms():
    assert cd.parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert cd.parse_seeds("0,2,5-6") == [0, 2, 5, 6]
    with pytest.raises(ValueError):
        cd.parse_seeds("1,1")
    name, changes, offset = cd.parse_arm("combo:input_scaling=standard,lr_kohonen=0.05,seed_offset=7")
    assert name == "combo" and changes == {"input_scaling": "standard", "lr_kohonen": 0.05} and offset == 7


def test_default_arms_change_one_thing_each():
    from qann_pipeline.learners.ann import ANNConfig

    base = ANNConfig()
    arms = cd.default_arms(base)
    assert arms[0] == ("baseline", {}, 0)
    for name, changes, offset in arms[1:]:
        assert len(changes) + (offset != 0) == 1, name
        import dataclasses

        dataclasses.replace(base, **changes).check("ann")  # every default arm is a valid config
    assert any(c.get("input_scaling") == "standard" for _, c, _ in arms)
    assert any(c.get("class_weights") == "balanced" for _, c, _ in arms)


def test_measure_copy_on_a_hand_made_network():
    import torch

    from qann_pipeline.learners.ann import QANN

    model = QANN(2, np.zeros(10), np.ones(10))
    with torch.no_grad():
        model.hidden.weight.zero_()
        model.hidden.bias.zero_()
        model.hidden.weight[0, 0] = 20.0  # h_0 follows input 0 (a step at 0.5), h_1 stays 0.5
        model.prototypes.copy_(torch.tensor([[1.0, 0.5], [0.0, 0.5], [0.0, 3.0], [5.0, 5.0], [-4.0, 0.5]]))
        model.hidden.bias[0] = -10.0
    x = np.full((4, 10), 0.5, dtype=np.float32)
    x[:, 0] = [1.0, 1.0, 0.0, 0.0]  # h_0 ~ 1, 1, 0, 0 -> winners 0, 0, 1, 1
    x[:, 3] = [0.2, 5.0, 0.2, 5.0]  # a front sonar near on rows 0 and 2
    y = np.array([1, 0, 1, 0])
    near = cd.near_mask(x, [2, 3, 4, 5], 0.75)
    m = cd.measure_copy(model, x, y, near, ["forward", "left", "right", "rotate", "stop"])
    assert m["pred_shares"][:2] == [0.5, 0.5]
    assert m["accuracy"] == 0.5  # rows 0 and 3 wrong
    assert m["confusion"][1][0] == 1 and m["confusion"][0][1] == 1
    assert m["near_far"]["near"]["accuracy"] == 0.5 and m["near_far"]["near"]["missed_turns"] == 0.5
    assert m["hidden"]["dead_units"] == 1  # h_1 is 0.5 everywhere
    assert m["rows"]["max_abs_row"] == 5.0


def test_recording_controller_keeps_each_episode_apart(open_world):
    """The recorder's k-th reset is episode k: its steps add up to each episode's steps."""
    from qann_pipeline.envs.config import EnvConfig
    from qann_pipeline.envs.engine import RolloutEngine
    from qann_pipeline.envs.observation import obs_bounds
    from qann_pipeline.envs.reward import RewardConfig
    from qann_pipeline.learners.ann import QANN
    from qann_pipeline.learners.controllers import run_episodes
    from qann_pipeline.worlds import Task, World

    world = World((10.0, 10.0), (), (Task((2.0, 2.0), 0.0, (8.0, 8.0)), Task((2.0, 8.0), 0.0, (8.0, 2.0)),
                                     Task((5.0, 5.0), 1.0, (9.0, 9.0))))
    env = EnvConfig(max_steps=40)
    low, high = obs_bounds(env.sonar, [world])
    import torch

    torch.manual_seed(0)
    model = QANN(3, low, high)
    log = {"episode": [], "obs": [], "action": []}
    ctl = cd._recording_controller(model, env.goal_radius, log)
    engine = RolloutEngine([world], env, RewardConfig(), n_slots=2)  # fewer slots than episodes: slots reused
    res = run_episodes(engine, ctl, [(0, t, None) for t in range(3)])
    ep = np.concatenate(log["episode"])
    assert [int(np.sum(ep == k)) for k in range(3)] == [r.steps for r in res]
    assert np.concatenate(log["obs"]).shape == (len(ep), 10)

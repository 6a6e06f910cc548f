import pickle
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml

from oracles import batch_lvq_step, kohonen_step
from qann_pipeline.cli import compose_params
from qann_pipeline.core.config import ConfigError, parse
from qann_pipeline.core.errors import MissingInputError
from qann_pipeline.core.paths import Paths
from qann_pipeline.envs.observation import input_bounds
from qann_pipeline.learners.ann import (
    FORMAT,
    QANN,
    ANNConfig,
    ModelFileError,
    hidden_size,
    load_model,
    paper_step,
    save_model,
    train_ann,
)
from qann_pipeline.learners.controllers import ANNController
from qann_pipeline.learners.retrain import RetrainConfig, RetrainingController
from qann_pipeline.stages import export_qtable, generate_worlds, qlearn, retrain_ann
from qann_pipeline.stages import train_ann as train_ann_stage

ROOT = Path(__file__).resolve().parents[1]
LOW, HIGH = input_bounds((0.1, 5.0), 14.0)


def test_eq1_hidden_size():
    # n = round(sqrt(10 + 5) + a), sqrt(15) = 3.873
    assert [hidden_size(a) for a in range(1, 11)] == [5, 6, 7, 8, 9, 10, 11, 12, 13, 14]
    assert hidden_size(4) == 8  # the paper's choice
    assert hidden_size(ANNConfig().a) == 8


@pytest.mark.parametrize("a", [0.5, 11, -1])
def test_a_outside_range_is_config_error(a):
    with pytest.raises(ConfigError, match=r"ann\.a: must be in \[1, 10\]"):
        parse(ANNConfig, {"a": a}, "ann")


def test_one_kohonen_step_moves_only_the_winner():
    rows = torch.tensor([[0.1, 0.2, 0.3], [0.5, 0.5, 0.5], [0.9, 0.1, 0.4]])
    before = rows.clone()
    p = torch.tensor([0.3, 0.7, 0.2])
    kohonen_step(rows, p, winner=1, lr=0.25)
    assert torch.equal(rows[0], before[0]) and torch.equal(rows[2], before[2])
    assert torch.allclose(rows[1], before[1] + 0.25 * (p - before[1]), atol=0, rtol=0)
    # The batch rule on a batch of one is the same step; a wrong winner moves away.
    again = before.clone()
    batch_lvq_step(again, p[None], torch.tensor([1]), torch.tensor([1.0]), 0.25)
    assert torch.allclose(again, rows)
    away = before.clone()
    batch_lvq_step(away, p[None], torch.tensor([2]), torch.tensor([-1.0]), 0.25)
    assert torch.allclose(away[2], before[2] - 0.25 * (p - before[2]))
    assert torch.equal(away[:2], before[:2])


@pytest.mark.parametrize("rule,weighted,soft", [("lvq1", False, False), ("lvq1", True, True), ("target_row", True, False)])
def test_paper_step_is_autograd_sgd_and_eq7(rule, weighted, soft):
    """The numpy step of the paper trainer against an independent torch one: autograd on the
    weighted MSE of eq. (6) with SGD on W_ij (the rows held fixed), then eq. (7) by
    batch_lvq_step from the activations before the step."""
    rng = np.random.default_rng(3)
    cfg = parse(ANNConfig, {"output_rule": rule, "lr_hidden": 0.7, "lr_kohonen": 0.05, "score_scale": 5.0}, "ann")
    W = rng.normal(0, 1, (8, 10)).astype(np.float32)
    b = rng.normal(0, 0.3, 8).astype(np.float32)
    P = rng.uniform(0.2, 0.8, (5, 8)).astype(np.float32)
    s = rng.uniform(0, 1, (32, 10)).astype(np.float32)
    y = rng.integers(0, 5, 32)
    y[:5] = [0, 1, 2, 3, 4]
    w = (rng.uniform(0.5, 2.0, 32) if weighted else np.ones(32)).astype(np.float32)
    t = (rng.uniform(0, 1, (32, 5)) if soft else np.eye(5)[y]).astype(np.float32)
    # the reference, in torch
    Wt, bt = torch.tensor(W, requires_grad=True), torch.tensor(b, requires_grad=True)
    Pt, st, wt, tt = torch.tensor(P), torch.tensor(s), torch.tensor(w), torch.tensor(t)
    h = torch.sigmoid(st @ Wt.T + bt)
    dist = ((h[:, None, :] - Pt[None]) ** 2).sum(dim=2)
    loss = (wt * 0.5 * ((torch.exp(-5.0 * dist) - tt) ** 2).sum(dim=1)).sum() / wt.sum()
    loss.backward()
    with torch.no_grad():
        W_ref, b_ref = Wt - 0.7 * Wt.grad, bt - 0.7 * bt.grad
        yt = torch.as_tensor(y)
        winners = dist.argmin(dim=1) if rule == "lvq1" else yt
        signs = (torch.where(winners == yt, 1.0, -1.0) * wt) if rule == "lvq1" else wt
        batch_lvq_step(Pt, h.detach(), winners, signs, 0.05, weights=wt)
    got = paper_step(W, b, P, s, y, w, t, cfg)
    assert got == pytest.approx(float(loss.detach()), rel=1e-5)
    assert np.allclose(W, W_ref.numpy(), atol=1e-5) and np.allclose(b, b_ref.numpy(), atol=1e-5)
    assert np.allclose(P, Pt.numpy(), atol=1e-6)
    assert not np.allclose(W, Wt.detach().numpy(), atol=1e-3)  # the step moved the weights


def toy_set(n=1200, seed=0):
    rng = np.random.default_rng(seed)
    x = np.column_stack([rng.uniform(0.1, 5, (n, 8)), rng.uniform(0, 14, n), rng.uniform(-3.1, 3.1, n)]).astype(np.float32)
    y = (x[:, 0] > 2.55).astype(int) + 2 * (x[:, 9] > 0).astype(int)  # 4 classes, linearly separable
    keep = (np.abs(x[:, 0] - 2.55) > 0.4) & (np.abs(x[:, 9]) > 0.4)
    return x[keep], y[keep]


def test_paper_trainer_learns_a_separable_toy_set():
    x, y = toy_set()
    res = train_ann(x, y, np.arange(len(y)), parse(ANNConfig, {"epochs": 60}, "ann"), LOW, HIGH)
    assert res.train_accuracy >= 0.95 and res.val_accuracy >= 0.95
    assert res.model.n_hidden == 8


def _cross_entropy_adam_epoch(model, x, y, lr, batch_size, perm):
    """The modern trainer written out: one epoch of cross-entropy on -d_m (the distances as logits)
    by Adam on every weight, the prototypes included, over the mini-batches of ``perm``."""
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    xt, yt = torch.as_tensor(x), torch.as_tensor(y)
    for lo in range(0, len(y), batch_size):
        idx = perm[lo: lo + batch_size]
        loss = torch.nn.functional.cross_entropy(-model.distances(model.hidden_activations(xt[idx])), yt[idx])
        opt.zero_grad()
        loss.backward()
        opt.step()
    return model


def test_modern_trainer_is_cross_entropy_and_adam_on_every_weight(monkeypatch):
    """``trainer: modern`` (the ablation) against its reference written out: one epoch from the
    same network, in the order train_ann drew, gives the same weights; every layer moved; the
    paper trainer from that start does not give them (the switch is read)."""
    import copy

    x, y = toy_set(n=300)
    torch.manual_seed(1)
    start = QANN(8, LOW, HIGH)
    cfg = {"lr_hidden": 0.02, "epochs": 1, "batch_size": 16}  # neither lr_kohonen (0.01) nor batch_size (32)
    perms, randperm = [], torch.randperm

    def recorded(*args, **kwargs):
        """torch.randperm, keeping each order it draws (the reference steps in the same one)."""
        perms.append(randperm(*args, **kwargs))
        return perms[-1]

    monkeypatch.setattr(torch, "randperm", recorded)

    def one_epoch(trainer):
        return train_ann(x, y, np.arange(len(y)), parse(ANNConfig, {**cfg, "trainer": trainer}, "ann"), LOW, HIGH,
                         validation=(x, y), init_model=copy.deepcopy(start), seed=3).model.state_dict()

    got = one_epoch("modern")
    assert len(perms) == 1 and sorted(perms[0].tolist()) == list(range(len(y)))  # the epoch's order
    want = _cross_entropy_adam_epoch(copy.deepcopy(start), x, y, 0.02, 16, perms[0]).state_dict()
    paper, before = one_epoch("paper"), start.state_dict()
    for k in ("hidden.weight", "hidden.bias", "prototypes"):
        assert torch.allclose(got[k], want[k], rtol=0, atol=1e-6), k
        assert not torch.allclose(got[k], before[k], rtol=0, atol=1e-3), k  # trained
    assert not all(torch.allclose(paper[k], want[k], rtol=0, atol=1e-3) for k in ("hidden.weight", "prototypes"))


@pytest.mark.slow
def test_modern_trainer_learns_the_separable_toy_set():
    x, y = toy_set()
    res = train_ann(x, y, np.arange(len(y)), parse(ANNConfig, {"epochs": 30, "trainer": "modern", "lr_hidden": 0.01}, "ann"), LOW, HIGH)
    assert res.val_accuracy >= 0.95


def test_training_is_seeded():
    x, y = toy_set()
    cfg = parse(ANNConfig, {"epochs": 5}, "ann")
    a = train_ann(x, y, np.arange(len(y)), cfg, LOW, HIGH).model.state_dict()
    b = train_ann(x, y, np.arange(len(y)), cfg, LOW, HIGH).model.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_validation_holds_out_whole_states():
    from qann_pipeline.learners.ann import split_by_state

    ids = np.repeat(np.arange(50), 7)
    val = split_by_state(ids, 0.2, 0)
    assert set(ids[val]).isdisjoint(set(ids[~val]))
    assert len(set(ids[val])) == 10


def score(model, obs, a):
    with torch.no_grad():
        return float(model(torch.tensor([obs]))[0, a])


def test_positive_rewards_raise_the_chosen_actions_score():
    torch.manual_seed(0)
    model = QANN(8, LOW, HIGH)
    with torch.no_grad():
        model.prototypes.copy_(torch.rand(5, 8))
    obs = [1.0, 2.0, 3.0, 4.0, 4.5, 3.5, 2.5, 1.5, 6.0, 0.4]
    ctl = RetrainingController(model, 0.3, RetrainConfig(lr=0.05))
    a = ctl.act(obs)
    score_before = score(model, obs, a)
    for _ in range(5):
        ctl.act(obs)
        ctl.observe(obs, a, 1.0, None, False)
    ctl.to_model(model)
    assert score(model, obs, a) > score_before
    # Negative rewards lower it.
    ctl2 = RetrainingController(model, 0.3, RetrainConfig(lr=0.05, hidden="reward_gradient"))
    s0 = score(model, obs, a)
    ctl2.act(obs)
    ctl2.observe(obs, a, -1.0, None, False)
    ctl2.to_model(model)
    assert score(model, obs, a) < s0


def test_controller_matches_torch_prediction():
    x, y = toy_set()
    model = train_ann(x, y, np.arange(len(y)), parse(ANNConfig, {"epochs": 5}, "ann"), LOW, HIGH).model
    ctl = ANNController(model, 0.3)
    pred = model.predict(x)
    for obs, p in zip(x[:200].tolist(), pred[:200]):
        if p < 4:
            assert ctl.motion_action(obs) == p


def test_model_file_round_trip(tmp_path):
    x, y = toy_set()
    model = train_ann(x, y, np.arange(len(y)), parse(ANNConfig, {"epochs": 3}, "ann"), LOW, HIGH).model
    path = tmp_path / "m.pt"
    save_model(model, path, extra={"note": "x"})
    payload = torch.load(path, weights_only=True)  # plain data only
    assert payload["arch"]["n_hidden"] == 8
    loaded, meta = load_model(path)
    assert meta == {"note": "x"}
    assert np.array_equal(loaded.predict(x), model.predict(x))


@pytest.mark.filterwarnings("ignore:Detected pickle protocol")
def test_bad_model_files(tmp_path):
    x, y = toy_set()
    model = train_ann(x, y, np.arange(len(y)), parse(ANNConfig, {"epochs": 1}, "ann"), LOW, HIGH).model
    good = tmp_path / "good.pt"
    save_model(model, good)
    data = good.read_bytes()
    (tmp_path / "trunc.pt").write_bytes(data[: len(data) // 3])
    with pytest.raises(ModelFileError, match=r"trunc\.pt: unreadable model file"):
        load_model(tmp_path / "trunc.pt")
    with pytest.raises(MissingInputError, match="none.pt: no such model file"):
        load_model(tmp_path / "none.pt")
    (tmp_path / "evil.pt").write_bytes(pickle.dumps(object()))
    with pytest.raises(ModelFileError, match=r"evil\.pt: not a model saved by this project"):
        load_model(tmp_path / "evil.pt")
    torch.save({"format": FORMAT, "arch": {"n_inputs": 10, "n_hidden": 8, "n_outputs": 5},
                "state_dict": {"hidden.weight": torch.zeros(3, 3)}}, tmp_path / "shape.pt")
    with pytest.raises(ModelFileError, match=r"shape\.pt: inconsistent model file"):
        load_model(tmp_path / "shape.pt")
    torch.save({"weights": torch.zeros(2)}, tmp_path / "other.pt")
    with pytest.raises(ModelFileError, match=r"other\.pt: not a qann-ann/2 model file"):
        load_model(tmp_path / "other.pt")
    sd = {k: v.clone() for k, v in model.state_dict().items()}
    sd["prototypes"][0, 0] = float("nan")
    torch.save({"format": FORMAT, "arch": {"n_inputs": 10, "n_hidden": 8, "n_outputs": 5}, "state_dict": sd},
               tmp_path / "nan.pt")
    with pytest.raises(ModelFileError, match="non-finite"):
        load_model(tmp_path / "nan.pt")


@pytest.mark.slow  # a second debug chain of its own (ann.a=1): 41 s on 2 cores
def test_train_and_retrain_stages(tmp_path):
    cfg = yaml.safe_load(compose_params(ROOT / "conf", ["experiment=debug", "ann.a=1"]))
    paths = Paths(cfg, tmp_path)
    generate_worlds.run(cfg, paths, progress=False)
    qlearn.run(cfg, paths, progress=False)
    export_qtable.run(cfg, paths, progress=False)
    s0 = str(cfg["seeds"][0])
    m = train_ann_stage.run(cfg, paths, progress=False)["seeds"][s0]
    assert m["hidden_size"] == 5 and m["n_train"] > 0 and m["epochs_run"] >= 1
    assert m["n_val"] > 0  # early stopping on the validation worlds' samples
    assert set(m["val_per_action_recall"]) == {"forward", "left", "right", "rotate", "stop"}
    sp = paths.seed(cfg["seeds"][0])
    assert torch.load(sp.qann, weights_only=True)["arch"]["n_hidden"] == 5
    r = retrain_ann.run(cfg, paths, progress=False)["seeds"][s0]
    assert r["episodes"] == 6 and r["updates"] > 0
    for key in ("success_rate", "mean_path_length", "collision_rate"):
        assert key in r["before"] and key in r["after"]
    # the kept weights are those of the best validation evaluation, the start included
    evals = pd.read_csv(paths.retrain_ann_evals)
    evals = evals[evals["seed"] == int(s0)]
    assert r["after"]["success_rate"] == evals["success_rate"].max()
    assert r["kept_episode"] == evals.loc[evals["success_rate"] == evals["success_rate"].max(), "episode"].max()
    model, meta = load_model(sp.qann_retrained)
    assert model.n_hidden == 5 and meta["retrain"]["episodes"] == 6
    assert paths.train_ann_curve.is_file() and paths.retrain_ann_curve.is_file()

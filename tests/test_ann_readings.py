"""The supervised trainer's output rules and per-sample steps (ann.py, learners/ann_rules.py) and
the readings study (readings.py), on tiny synthetic data."""

import numpy as np
import pandas as pd
import pytest
import torch

from qann_pipeline.core.config import ConfigError, parse
from qann_pipeline.envs.observation import input_bounds
from qann_pipeline.learners.ann import OUTPUT_RULES, ANNConfig, paper_step, train_ann
from qann_pipeline.learners.ann_rules import RULE_CODES, paper_epoch

LOW, HIGH = input_bounds((0.1, 5.0), 14.0)
BETA = 5.0


def problem(n=16, seed=3, weighted=False, soft=False):
    rng = np.random.default_rng(seed)
    W = rng.normal(0, 1, (8, 10)).astype(np.float32)
    b = rng.normal(0, 0.3, 8).astype(np.float32)
    P = rng.uniform(0.2, 0.8, (5, 8)).astype(np.float32)
    s = rng.uniform(0, 1, (n, 10)).astype(np.float32)
    y = rng.integers(0, 5, n)
    w = (rng.uniform(0.5, 2.0, n) if weighted else np.ones(n)).astype(np.float32)
    t = (rng.uniform(0, 1, (n, 5)) if soft else np.eye(5)[y]).astype(np.float32)
    return W, b, P, s, y, w, t


def cfg(rule, **kw):
    return parse(ANNConfig, {"output_rule": rule, "lr_hidden": 0.7, "lr_kohonen": 0.3, "score_scale": BETA, **kw}, "ann")


def forward(W, b, P, s):
    h = 1.0 / (1.0 + np.exp(-(s @ W.T + b)))
    return h, ((h[:, None, :] - P[None]) ** 2).sum(axis=2)


# -- what each rule does to the output rows ----------------------------------------------------------


def one_sample_step(rule, y_label):
    """A batch of one: the rows before and after, the hidden activation, the winner."""
    W, b, P, s, y, w, t = problem(n=1)
    h, d = forward(W, b, P, s)
    before = P.copy()
    y = np.array([y_label])
    paper_step(W, b, P, s, y, w, np.eye(5, dtype=np.float32)[y], cfg(rule))
    return before, P, h[0], int(d.argmin())


def test_winner_moves_only_the_winning_row_towards_h_whatever_the_label():
    _, _, _, c = one_sample_step("winner", 0)
    results = [one_sample_step("winner", label) for label in range(5)]
    for before, after, h, _ in results:
        assert np.allclose(after[c], before[c] + 0.3 * (h - before[c]), atol=1e-6)
        others = [m for m in range(5) if m != c]
        assert np.array_equal(after[others], before[others])
    assert all(np.array_equal(r[1], results[0][1]) for r in results)  # the label never enters


def test_target_row_moves_the_targets_row_towards_h():
    _, _, _, c = one_sample_step("target_row", 0)
    target = (c + 2) % 5  # not the winner
    before, after, h, _ = one_sample_step("target_row", target)
    assert np.allclose(after[target], before[target] + 0.3 * (h - before[target]), atol=1e-6)
    others = [m for m in range(5) if m != target]
    assert np.array_equal(after[others], before[others])  # the winner stays


def test_lvq1_is_unchanged_towards_if_right_away_if_wrong():
    _, _, _, c = one_sample_step("lvq1", 0)
    before, after, h, _ = one_sample_step("lvq1", c)
    assert np.allclose(after[c], before[c] + 0.3 * (h - before[c]), atol=1e-6)
    before, after, h, _ = one_sample_step("lvq1", (c + 1) % 5)
    assert np.allclose(after[c], before[c] - 0.3 * (h - before[c]), atol=1e-6)
    assert np.array_equal(np.delete(after, c, axis=0), np.delete(before, c, axis=0))


@pytest.mark.parametrize("weighted,soft", [(False, False), (True, True)])
def test_eq6_moves_every_weight_by_the_mse_gradient(weighted, soft):
    """Against torch autograd on the same weighted MSE, all of W, b and the rows P free."""
    W, b, P, s, y, w, t = problem(n=24, weighted=weighted, soft=soft)
    Wt, bt, Pt = (torch.tensor(a, requires_grad=True) for a in (W, b, P))
    h = torch.sigmoid(torch.tensor(s) @ Wt.T + bt)
    dist = ((h[:, None, :] - Pt[None]) ** 2).sum(dim=2)
    wt = torch.tensor(w)
    loss = (wt * 0.5 * ((torch.exp(-BETA * dist) - torch.tensor(t)) ** 2).sum(dim=1)).sum() / wt.sum()
    loss.backward()
    P0 = P.copy()
    got = paper_step(W, b, P, s, y, w, t, cfg("eq6"))
    assert got == pytest.approx(float(loss.detach()), rel=1e-5)
    with torch.no_grad():
        for mine, ref, g in ((W, Wt, Wt.grad), (b, bt, bt.grad), (P, Pt, Pt.grad)):
            assert np.allclose(mine, (ref - 0.7 * g).numpy(), atol=1e-6)
    assert not np.allclose(P, P0, atol=1e-4)  # the rows moved


# -- the compiled per-sample steps -------------------------------------------------------------------


@pytest.mark.parametrize("rule", OUTPUT_RULES)
@pytest.mark.parametrize("weighted,soft", [(False, False), (True, True)])
def test_compiled_per_sample_step_is_paper_step_on_batches_of_one(rule, weighted, soft):
    W, b, P, s, y, w, t = problem(n=40, seed=5, weighted=weighted, soft=soft)
    order = np.random.default_rng(0).permutation(len(y))
    ref = [W.copy(), b.copy(), P.copy()]
    c = cfg(rule, steps="sample")
    w_norm = float(w.mean())
    total = paper_epoch(W, b, P, s, y, w, t, order, RULE_CODES[rule], c.lr_hidden, c.lr_kohonen, BETA, w_norm)
    ref_total = 0.0
    for k in order:
        ref_total += paper_step(*ref, s[[k]], y[[k]], w[[k]], t[[k]], c, w_norm=w_norm)
    assert total == pytest.approx(ref_total, rel=1e-5)
    for mine, theirs in zip((W, b, P), ref):  # float64 in the loop, float32 in numpy: 40 steps apart by < 1e-4
        assert np.allclose(mine, theirs, atol=1e-4)
    assert not np.allclose(P, problem(n=40, seed=5)[2], atol=1e-4)  # the epoch moved the rows


@pytest.mark.parametrize("rule", OUTPUT_RULES)
def test_unit_weights_per_sample_step_is_the_batch_trainers_batch_of_one(rule):
    W, b, P, s, y, w, t = problem(n=1, seed=7)
    ref = [W.copy(), b.copy(), P.copy()]
    c = cfg(rule)
    paper_epoch(W, b, P, s, y, w, t, np.array([0]), RULE_CODES[rule], c.lr_hidden, c.lr_kohonen, BETA, 1.0)
    paper_step(*ref, s, y, w, t, c)  # w_norm None: the batch's weight sum, 1
    for mine, theirs in zip((W, b, P), ref):
        assert np.allclose(mine, theirs, atol=1e-6)


def toy(n=300, seed=0):
    rng = np.random.default_rng(seed)
    x = np.column_stack([rng.uniform(0.1, 5, (n, 8)), rng.uniform(0, 14, n), rng.uniform(-3.1, 3.1, n)]).astype(np.float32)
    y = (x[:, 0] > 2.55).astype(int) + 2 * (x[:, 9] > 0).astype(int)
    return x, y


@pytest.mark.parametrize("rule", OUTPUT_RULES)
def test_train_ann_per_sample_is_deterministic_and_matches_batch_size_one(rule):
    x, y = toy()
    c = parse(ANNConfig, {"output_rule": rule, "steps": "sample", "epochs": 3, "lr_hidden": 0.05,
                          "lr_kohonen": 0.05}, "ann")
    a = train_ann(x, y, np.arange(len(y)), c, LOW, HIGH, seed=4)
    b = train_ann(x, y, np.arange(len(y)), c, LOW, HIGH, seed=4)
    assert all(torch.equal(a.model.state_dict()[k], b.model.state_dict()[k]) for k in a.model.state_dict())
    assert a.curve == b.curve
    one = train_ann(x, y, np.arange(len(y)), parse(ANNConfig, {"output_rule": rule, "epochs": 3, "batch_size": 1,
                                                               "lr_hidden": 0.05, "lr_kohonen": 0.05}, "ann"),
                    LOW, HIGH, seed=4)
    for k, v in a.model.state_dict().items():
        assert torch.allclose(v, one.model.state_dict()[k], atol=1e-4), k
    other = train_ann(x, y, np.arange(len(y)), c, LOW, HIGH, seed=5)
    assert not torch.equal(other.model.prototypes, a.model.prototypes)


def test_per_sample_weights_and_soft_targets_enter():
    x, y = toy(n=200)
    c = parse(ANNConfig, {"steps": "sample", "epochs": 2, "lr_hidden": 0.05, "lr_kohonen": 0.05}, "ann")
    ids = np.arange(len(y))
    plain = train_ann(x, y, ids, c, LOW, HIGH, validation=(x, y)).model.state_dict()
    w = np.where(y == 0, 3.0, 0.5)
    weighted = train_ann(x, y, ids, c, LOW, HIGH, validation=(x, y), weights=w).model.state_dict()
    soft = train_ann(x, y, ids, c, LOW, HIGH, validation=(x, y), targets=np.full((len(y), 5), 0.2)).model.state_dict()
    assert not torch.allclose(plain["hidden.weight"], weighted["hidden.weight"])
    assert not torch.allclose(plain["hidden.weight"], soft["hidden.weight"])
    # weights enter relative to their mean: scaling them all changes nothing
    scaled = train_ann(x, y, ids, c, LOW, HIGH, validation=(x, y), weights=7.0 * w).model.state_dict()
    assert all(torch.allclose(weighted[k], scaled[k], atol=1e-5) for k in weighted)


# -- the config ---------------------------------------------------------------------------------------


def test_kohonen_is_refused_with_the_rename():
    with pytest.raises(ConfigError, match=r"^ann\.output_rule: .*renamed to 'target_row'"):
        parse(ANNConfig, {"output_rule": "kohonen"}, "ann")


@pytest.mark.parametrize("key,value", [("output_rule", "lvq2"), ("steps", "online")])
def test_unknown_values_list_the_allowed_ones(key, value):
    allowed = {"output_rule": "winner, target_row, lvq1, eq6", "steps": "batch, sample"}[key]
    with pytest.raises(ConfigError, match=rf"^ann\.{key}: must be one of \["):  # the type's check (config.py)
        parse(ANNConfig, {key: value}, "ann")
    with pytest.raises(ConfigError, match=rf"^ann\.{key}: must be one of {allowed}, got '{value}'"):
        ANNConfig(**{key: value}).check("ann")  # ANNConfig.check's


def test_defaults_and_modern_ignores_steps():
    assert ANNConfig().steps == "batch" and ANNConfig().output_rule == "lvq1"
    parse(ANNConfig, {"trainer": "modern", "steps": "sample"}, "ann")  # an arm's overlay may set it: ignored
    x, y = toy(n=120)
    runs = [train_ann(x, y, np.arange(len(y)), parse(ANNConfig, {"trainer": "modern", "lr_hidden": 0.01, "epochs": 1,
                                                                 "steps": steps}, "ann"), LOW, HIGH).model
            for steps in ("batch", "sample")]
    assert torch.equal(runs[0].prototypes, runs[1].prototypes)


def test_paper_step_refuses_the_old_name_when_built_directly():
    W, b, P, s, y, w, t = problem(n=2)
    with pytest.raises(ValueError, match="renamed to 'target_row'"):
        paper_step(W, b, P, s, y, w, t, ANNConfig(output_rule="kohonen"))


# -- the readings study -------------------------------------------------------------------------------


def test_bounds_lookup_and_majority():
    from qann_pipeline.evaluation.readings import SeedData, bounds
    from qann_pipeline.learners.ann_data import TrainingSet

    data = TrainingSet(np.zeros((6, 10), np.float32), np.array([0, 0, 1, 2, 2, 0]), np.array([5, 5, 5, 7, 7, 9]),
                       None, None, "toy")
    val_y = np.array([0, 1, 2, 0, 3])
    sd = SeedData(0, data, (np.zeros((5, 10), np.float32), val_y), np.array([5, 5, 7, 11, 9]))
    b = bounds(sd)
    # lookup: state 5 -> 0, 7 -> 2, 9 -> 0, unseen 11 -> the majority 0: predictions 0 0 2 0 0
    assert b["lookup_accuracy"] == pytest.approx(3 / 5)
    assert b["majority_action"] == "forward" and b["majority_accuracy"] == pytest.approx(2 / 5)
    assert b["lookup_unseen_share"] == pytest.approx(1 / 5)


def test_readings_cover_every_rule_steps_and_scaling():
    from qann_pipeline.evaluation.readings import all_readings, parse_seeds

    names = [r.name for r in all_readings({("eq6", "minmax"): 0.1, ("winner", "standard"): 0.01})]
    assert len(names) == 4 * 2 * 2 + 1 + 2 and len(set(names)) == len(names)
    assert "eq6 sample(tuned 0.1) minmax" in names and "modern standard" in names
    for r in all_readings():
        r.config(ANNConfig(), 5).check("ann")
    assert parse_seeds("0-2,5") == [0, 1, 2, 5]
    with pytest.raises(ConfigError, match="--seeds"):
        parse_seeds("1,1")


def test_readings_main_writes_its_tables(tmp_path, monkeypatch):
    """The study end to end on a tiny export folder (two seeds, three readings, two epochs)."""
    import yaml

    from qann_pipeline.evaluation import readings

    rng = np.random.default_rng(0)
    obs = ["sonar0", "sonar1", "sonar2", "sonar3", "sonar4", "sonar5", "sonar6", "sonar7", "goal_distance",
           "goal_bearing"]
    for seed in (0, 1):
        for name, n in (("samples", 120), ("validation_samples", 40)):
            x = np.column_stack([rng.uniform(0.1, 5, (n, 8)), rng.uniform(0, 14, n), rng.uniform(-3, 3, n)])
            df = pd.DataFrame(x.astype(np.float32), columns=obs)
            df["state_id"] = (x[:, 0] > 2.5).astype(int) + 2 * (x[:, 9] > 0)
            df["visits"] = 5
            df["label"] = df["state_id"].astype(np.int8)
            df["label_recorded"] = df["label"]
            (tmp_path / "export" / f"seed_{seed}").mkdir(parents=True, exist_ok=True)
            df.to_parquet(tmp_path / "export" / f"seed_{seed}" / f"{name}.parquet")
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    params = yaml.safe_load((root / "params.yaml").read_text())
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    monkeypatch.setattr(readings, "load_split", lambda folder, radius: [])  # no worlds: the toy's bounds
    monkeypatch.setattr(readings, "obs_bounds", lambda sonar, worlds: (LOW, HIGH))
    out = tmp_path / "out"
    assert readings.main(["--export", str(tmp_path / "export"), "--seeds", "0-1", "--out", str(out), "--params",
                          str(tmp_path / "params.yaml"), "--epochs", "2", "--no-tune",
                          "--only", "eq6 sample(0.01) minmax,winner batch minmax,modern minmax"]) == 0
    df = pd.read_csv(out / "readings.csv")
    assert len(df) == 3 * 2 and set(df["seed"]) == {0, 1}
    assert np.allclose(df[[f"pred_{a}" for a in ("forward", "left", "right", "rotate", "stop")]].sum(axis=1), 1.0)
    assert (df["lookup_accuracy"] == 1.0).all()  # the labels are the state here
    md = (out / "readings.md").read_text()
    assert "bound: state lookup" in md and "eq. (6) on every weight | 0.68" in md

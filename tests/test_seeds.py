"""Training seeds, the validation split's selections and the ANN-only arm."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from qann_pipeline.cli import compose_params
from qann_pipeline.core.config import ConfigError
from qann_pipeline.core.seeds import jobs_of, per_seed, seeds_of

ROOT = Path(__file__).resolve().parents[1]


def test_seeds_and_jobs_are_checked():
    assert seeds_of({"seeds": [3, 1]}) == (3, 1) and jobs_of({"jobs": 2}) == 2
    for bad, pattern in (([], "non-empty"), ([1, 1], "repeats"), ([-1], ">= 0"), ("0", "non-empty list")):
        with pytest.raises(ConfigError, match=f"seeds: .*{pattern}"):
            seeds_of({"seeds": bad})
    with pytest.raises(ConfigError, match="jobs: must be an integer >= 1"):
        jobs_of({"jobs": 0})


def _square(s):
    return s * s


def test_per_seed_is_the_same_in_processes():
    assert per_seed(_square, [3, 1, 2], jobs=2) == per_seed(_square, [3, 1, 2], jobs=1) == [9, 1, 4]


@pytest.mark.slow
def test_a_seed_trains_the_same_alone_or_beside_others_in_parallel(tmp_path):
    """A seed's run is a pure function of the config and the seed: the same bytes whether it runs
    alone in-process or with another seed on two worker processes."""
    from qann_pipeline.core.paths import Paths
    from qann_pipeline.stages import generate_worlds, qlearn

    base = yaml.safe_load(compose_params(ROOT / "conf", ["experiment=debug"]))
    alone = dict(base, seeds=[1], jobs=1)
    both = dict(base, seeds=[0, 1], jobs=2)
    pa, pb = Paths(alone, tmp_path / "a"), Paths(both, tmp_path / "b")
    for cfg, p in ((alone, pa), (both, pb)):
        generate_worlds.run(cfg, p, progress=False)
        qlearn.run(cfg, p, progress=False)
    assert pa.seed(1).qtable.read_bytes() == pb.seed(1).qtable.read_bytes()
    assert pa.seed(1).qtable.read_bytes() != pb.seed(0).qtable.read_bytes()


def test_the_kept_table_is_the_best_on_the_validation_tasks(debug_pipeline):
    cfg, paths, metrics = debug_pipeline
    greedy = pd.read_csv(paths.qlearn_greedy)
    for s in cfg["seeds"]:
        g = greedy[greedy["seed"] == s]
        m = metrics["qlearn"]["seeds"][str(s)]
        best = g["success_rate"].max()
        assert m["greedy_success_rate"] == best
        assert m["kept_episode"] == g.loc[g["success_rate"] == best, "episode"].max()  # ties: the later
        assert 0 <= m["train_greedy_success_rate"] <= 1


def test_dqn_keeps_the_checkpoint_of_its_best_validation_evaluation(debug_pipeline):
    cfg, paths, metrics = debug_pipeline
    curve = pd.read_csv(paths.train_dqn_curve)
    for s in cfg["seeds"]:
        c = curve[curve["seed"] == s].dropna(subset=["success_rate"])
        m = metrics["train_dqn"]["seeds"][str(s)]
        assert len(c) == m["evaluations"] >= 1
        best = c["success_rate"].max()
        assert m["kept_eval_success_rate"] == best
        assert m["kept_timestep"] == c.loc[c["success_rate"] == best, "timestep"].max()


def test_ann_only_gets_the_step_budget_of_q_learning_plus_retraining(debug_pipeline):
    from qann_pipeline.learners.ann import load_model

    cfg, paths, metrics = debug_pipeline
    for s in cfg["seeds"]:
        k = str(s)
        budget = metrics["qlearn"]["seeds"][k]["steps"] + metrics["retrain_ann"]["seeds"][k]["steps"]
        m = metrics["ann_only"]["seeds"][k]
        assert m["step_budget"] == budget and budget <= m["steps"] < budget + cfg["retrain"]["max_steps"]
        model, meta = load_model(paths.seed(s).ann_only)
        supervised, _ = load_model(paths.seed(s).qann)
        assert model.n_hidden == supervised.n_hidden and meta["seed"] == s
        # it starts from random weights, not from the Q-table's network
        assert not np.allclose(model.hidden.weight.detach().numpy(), supervised.hidden.weight.detach().numpy())
    evals = pd.read_csv(paths.ann_only_evals)
    assert set(evals["seed"]) == set(cfg["seeds"]) and (evals.groupby("seed").size() >= 2).all()


def test_random_qann_is_seeded():
    from qann_pipeline.learners.retrain import random_qann

    a, b, c = (random_qann(8, [0.0] * 10, [1.0] * 10, 5.0, s) for s in (3, 3, 4))
    sa, sb, sc = (m.state_dict() for m in (a, b, c))
    assert all(np.array_equal(sa[k].numpy(), sb[k].numpy()) for k in sa)
    assert not np.array_equal(sa["prototypes"].numpy(), sc["prototypes"].numpy())
    assert 0 <= float(sa["prototypes"].min()) and float(sa["prototypes"].max()) <= 1


def test_the_evaluation_reports_every_seed(debug_pipeline):
    cfg, paths, metrics = debug_pipeline
    ev = json.loads(paths.metrics_file("evaluate").read_text())
    assert ev["seeds"] == cfg["seeds"]
    for m in ("q_only", "q_ann_retrained", "ann_only", "dqn"):
        assert sorted(ev["methods"][m]["success_rate"]["per_seed"], key=int) == [str(s) for s in cfg["seeds"]]
        assert ev["methods"][m]["n_seeds"] == len(cfg["seeds"])
    assert ev["methods"]["random"]["n_seeds"] == 1


def _slow_square(s: int) -> int:
    import time

    time.sleep(0.3 if s == 3 else 0.0)  # seed 3 finishes after seeds 1 and 2
    return s * s


def test_seed_progress_off_a_terminal_is_a_line_per_seed_as_it_finishes(capsys):
    """Without a terminal, progress over the seeds is one line per finished seed, in the order
    they finish, with its time, the count and the elapsed time: no bar (whose carriage returns
    would make one long line in a log). The results keep the seeds' order."""
    assert per_seed(_slow_square, [3, 1, 2], jobs=2, desc="qlearn", progress=True) == [9, 1, 4]
    err = capsys.readouterr().err
    assert "\r" not in err
    lines = err.strip().splitlines()
    assert lines[0] == "qlearn: 3 seeds on 2 processes"
    done = [ln.split(":")[1].split()[1] for ln in lines[1:]]
    assert len(lines) == 4 and sorted(done) == ["1", "2", "3"] and done[-1] == "3"
    assert all(f"({k}/3 seeds, " in ln and " s elapsed)" in ln for k, ln in enumerate(lines[1:], start=1))
    assert per_seed(_square, [1], jobs=1, desc="x", progress=False) == [1] and capsys.readouterr().err == ""


def test_a_stage_summary_is_the_mean_over_seeds_of_the_named_figures():
    from qann_pipeline.stages.common import seed_summary

    per_seed = {"0": {"after": {"success_rate": 0.2}, "kept_episode": 10, "x": None},
                "1": {"after": {"success_rate": 0.5}, "kept_episode": 30, "x": None}}
    got = seed_summary(per_seed, {"val_success": "after.success_rate", "kept_episode": "kept_episode", "x": "x"})
    assert got == {"seeds": 2, "val_success": 0.35, "kept_episode": 20.0}  # a figure no seed has is left out
    with pytest.raises(ValueError, match="kept_episode missing for seeds"):
        seed_summary({**per_seed, "2": {"after": {"success_rate": 0.1}}}, {"kept_episode": "kept_episode"})


def test_no_bar_is_drawn_off_a_terminal(capsys):
    """A tqdm bar written to a file or pipe is one ever longer line of carriage returns: off a
    terminal the package's bars draw nothing."""
    from qann_pipeline.core.progress import progress_bar
    from qann_pipeline.worlds import generate_split
    from qann_pipeline.worlds.splits import WorldsConfig

    bar = progress_bar(True, total=3, desc="x")
    for _ in range(3):
        bar.update(1)
    bar.close()
    assert len(generate_split(WorldsConfig(), "train", 0.25, progress=True)) == 5
    assert capsys.readouterr().err == ""


def test_progress_iter_is_the_iterable_or_a_bar_over_the_same_items(capsys):
    from qann_pipeline.core.progress import progress_iter

    items = [3, 1, 2]
    assert progress_iter(False, items, desc="x") is items
    bar = progress_iter(True, items, desc="x")
    assert bar is not items and list(bar) == items
    assert capsys.readouterr().err == ""  # off a terminal: no bar drawn


def test_seed_progress_on_a_terminal_is_one_bar():
    import io

    from qann_pipeline.core.progress import SeedProgress

    class Tty(io.StringIO):
        def isatty(self):
            return True

    out = Tty()
    bar = SeedProgress("train_dqn", [0, 1], 2, True, stream=out)
    bar.seed_done(1, 2.0)
    bar.seed_done(0, 3.0)
    bar.close()
    text = out.getvalue()
    assert "train_dqn seeds" in text and "2/2" in text and "seed 0 done" in text and "\n" not in text.rstrip("\n")


def test_forked_workers_run_closures_raise_errors_and_do_not_nest():
    """The workers are forked: a local closure (which loky could not pickle) runs there; a seed's
    error reaches the caller with its message; per_seed inside a worker runs its seeds in-process
    (a pool's workers may not fork their own)."""
    import os

    from qann_pipeline.core.seeds import _can_fork

    if not _can_fork():
        pytest.skip("no fork here: loky's workers")
    offset = 10
    parent = os.getpid()
    assert per_seed(lambda s: (s + offset, os.getpid() != parent), [1, 2, 3], jobs=2) == [(11, True), (12, True),
                                                                                         (13, True)]

    def boom(s):
        if s == 2:
            raise ValueError(f"seed {s} failed")
        return s

    with pytest.raises(ValueError, match="seed 2 failed"):
        per_seed(boom, [1, 2, 3], jobs=2)
    nested = per_seed(lambda s: per_seed(lambda t: (t, os.getpid()), [s, s + 1], jobs=2), [0, 5], jobs=2)
    for (a, pa), (b, pb) in nested:
        assert pa == pb != parent and b == a + 1  # both inner seeds in the same worker


def test_named_streams_are_distinct_fixed_and_refuse_unknown_names():
    """One seeding helper (core/seeds.py): every stream has its own tag; the world streams keep
    the tags the committed worlds were generated with (their files must not change); two keys or
    two streams draw different numbers; an unknown name is an error naming it."""
    from qann_pipeline.core.seeds import STREAMS, int_seed, rng, seed_sequence

    assert len(set(STREAMS.values())) == len(STREAMS)
    from qann_pipeline.worlds.splits import SPLITS

    assert [STREAMS[f"worlds.{s}"] for s in (*SPLITS, "structured")] == [0, 1, 2, 3]  # the committed worlds' streams
    assert rng(5, "worlds.test", 7).random() == np.random.default_rng([5, SPLITS.index("test"), 7]).random()
    draws = {(name, k): int_seed(0, name, k) for name in STREAMS for k in range(3)}
    assert len(set(draws.values())) == len(draws)
    assert seed_sequence(3, "ann.init").entropy == [3, STREAMS["ann.init"]]
    with pytest.raises(KeyError, match="ann.initial"):
        int_seed(0, "ann.initial")


def test_one_seed_feeds_no_two_learners_the_same_draws():
    """The Q-table's exploration and the retraining's, and the ANN's initial weights and its
    epoch order, come from different streams of one training seed (they once shared it)."""
    import random

    from qann_pipeline.core.seeds import int_seed

    assert random.Random(int_seed(4, "qlearn.explore")).random() != random.Random(int_seed(4, "retrain.explore")).random()
    assert int_seed(4, "ann.init") != int_seed(4, "ann.epochs", 0)
    assert int_seed(4, "ann.epochs", 0) != int_seed(4, "ann.epochs", 1)  # a DAgger round reorders afresh

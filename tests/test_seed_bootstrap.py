"""Statistics over training seeds (DESIGN.md section 5, "Seeds"): the mean over seeds of the
per-seed figure, with a stratified two-level bootstrap (seeds, then worlds within each drawn seed),
against references; the pairing by (seed, world, task)."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from qann_pipeline.metrics import (
    bootstrap_mean,
    method_metrics,
    method_metrics_over_seeds,
    paired_over_seeds,
    seed_world_bootstrap,
)

COLUMNS = ["seed", "world", "task", "method", "success", "collision", "timeout", "path_length", "optimal_length"]


def episodes(rows) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=COLUMNS)


def frame(seeds, worlds) -> pd.DataFrame:
    return pd.DataFrame({"seed": np.asarray(seeds), "world": np.asarray(worlds)})


def two_level_reference(seeds, worlds, values, weights, n_boot, rng, wrong=None):
    """By hand, one replicate at a time: draw the seeds with replacement; each drawn seed (each
    copy independently) resamples its own worlds with replacement; the replicate is the mean over
    drawn seeds of their weighted means, a seed of zero resampled weight left out. ``wrong`` gives a
    wrong variant, for the tests to tell apart: "share_resample" (a seed drawn twice reuses one
    world resample) or "empty_as_zero" (a seed of zero resampled weight counts as 0)."""
    values = np.where(weights > 0, values, 0.0)
    names = np.unique(seeds)
    groups = {s: [np.flatnonzero((seeds == s) & (worlds == w)) for w in np.unique(worlds[seeds == s])]
              for s in names}
    out = []
    for _ in range(n_boot):
        ratios, cache = [], {}
        for s in names[rng.integers(0, len(names), len(names))]:
            g = groups[s]
            if wrong == "share_resample" and s in cache:
                idx = cache[s]
            else:
                idx = np.concatenate([g[k] for k in rng.integers(0, len(g), len(g))])
                cache[s] = idx
            if weights[idx].sum() > 0:
                ratios.append((weights[idx] * values[idx]).sum() / weights[idx].sum())
            elif wrong == "empty_as_zero":
                ratios.append(0.0)
        if ratios:
            out.append(np.mean(ratios))
    out = np.array(out)
    return np.percentile(out, [2.5, 97.5]), out.std()


def test_constant_worlds_reduce_to_the_percentile_bootstrap_over_seeds():
    """Every world of seed s holds v_s: the world level adds nothing, and the interval is the
    plain percentile bootstrap of the mean of the v_s. Half the seeds ran on 1 of the 20 worlds
    only: a seed resamples its own worlds (resampling all 20 would often leave it empty)."""
    v = np.random.default_rng(4).normal(0.6, 0.15, 12)
    rng = np.random.default_rng(6)
    names = [f"w{k:02d}" for k in range(20)]
    seeds, worlds = [], []
    for s in range(12):
        for w in rng.choice(names, 1 if s % 2 else 20, replace=False):
            seeds += [s, s]  # two tasks per world
            worlds += [w, w]
    seeds, worlds = np.array(seeds), np.array(worlds)
    n = 50_000
    ours = seed_world_bootstrap(frame(seeds, worlds), v[seeds], n_boot=n, seed=0)
    ref = stats.bootstrap((v,), np.mean, n_resamples=n, method="percentile", confidence_level=0.95,
                          random_state=np.random.default_rng(100))
    assert ours["value"] == pytest.approx(v.mean(), rel=1e-12)
    assert ours["per_seed"] == {s: pytest.approx(v[s]) for s in range(12)}
    assert ours["n_seeds"] == 12 and ours["n_worlds"] == 20
    tol = 0.07 * ref.standard_error  # about 4 sigma of the Monte-Carlo difference (see test_verdicts_and_stats)
    assert ours["ci95"][0] == pytest.approx(ref.confidence_interval.low, abs=tol)
    assert ours["ci95"][1] == pytest.approx(ref.confidence_interval.high, abs=tol)


@pytest.mark.parametrize("weighted", [False, True])
def test_one_seed_is_the_world_bootstrap(weighted):
    rng = np.random.default_rng(5)
    n_rows = rng.integers(1, 6, 25)
    worlds = np.repeat([f"w{k:02d}" for k in range(25)], n_rows)
    values = np.repeat(rng.normal(0, 2.0, 25), n_rows) + rng.normal(0, 0.3, len(worlds))
    weights = (rng.random(len(worlds)) < 0.6).astype(float) if weighted else None
    if weighted:
        values = np.where(weights > 0, values, np.nan)  # failed episodes may hold NaN
    df = frame(np.full(len(worlds), -1), worlds)
    n = 20_000
    ours = seed_world_bootstrap(df, values, weights=weights, n_boot=n, seed=0)
    ref = bootstrap_mean(df, values, weights=weights, n_boot=n, seed=123)
    assert ours["value"] == pytest.approx(ref["value"], rel=1e-12)
    assert ours["per_seed"] == {-1: pytest.approx(ref["value"], rel=1e-12)} and ours["n_seeds"] == 1
    sd = (ref["ci95"][1] - ref["ci95"][0]) / 3.92
    tol = 0.12 * sd  # about 4 sigma of the Monte-Carlo difference of two 2.5 % quantiles at 20,000
    assert ours["ci95"][0] == pytest.approx(ref["ci95"][0], abs=tol)
    assert ours["ci95"][1] == pytest.approx(ref["ci95"][1], abs=tol)


def design_duplicates(rng):
    """4 seeds on 6-12 of 12 worlds, a strong world effect shared by the seeds (the world level
    dominates, so a seed drawn twice must bring two independent world resamples), sparse weights on
    seed 3."""
    effect = {f"w{k:02d}": e for k, e in enumerate(rng.normal(0, 2.0, 12))}
    seeds, worlds = [], []
    for s, n_w in zip(range(4), (12, 9, 12, 6)):
        for w in rng.choice(list(effect), n_w, replace=False):
            for _ in range(int(rng.integers(1, 4))):
                seeds.append(s)
                worlds.append(w)
    seeds, worlds = np.array(seeds), np.array(worlds)
    values = np.array([effect[w] for w in worlds]) + rng.normal(0, 0.3, len(worlds))
    weights = (rng.random(len(worlds)) < np.where(seeds == 3, 0.15, 0.8)).astype(float)
    return seeds, worlds, values, weights, "share_resample"


def design_empty(rng):
    """5 seeds on 3-16 of 16 worlds, values around 3, and seed 4 with a single weighted row: a
    third of its resamples have zero weight, and leaving it out is not counting it as 0."""
    effect = {f"w{k:02d}": e for k, e in enumerate(rng.normal(3.0, 2.0, 16))}
    seeds, worlds = [], []
    for s, n_w in zip(range(5), (16, 11, 16, 3, 8)):
        for w in rng.choice(list(effect), n_w, replace=False):
            for _ in range(int(rng.integers(1, 4))):
                seeds.append(s)
                worlds.append(w)
    seeds, worlds = np.array(seeds), np.array(worlds)
    values = np.array([effect[w] for w in worlds]) + rng.normal(0, 0.3, len(worlds))
    weights = (rng.random(len(worlds)) < 0.8).astype(float)
    rows4 = np.flatnonzero(seeds == 4)
    weights[rows4] = 0.0
    weights[rows4[0]] = 1.0
    return seeds, worlds, values, weights, "empty_as_zero"


@pytest.mark.parametrize("design", [design_duplicates, design_empty])
def test_interval_matches_the_two_level_bootstrap_by_hand(design):
    """Seeds with different world sets and numbers of rows, weights with zeros (NaN values there):
    the interval is the hand-written two-level bootstrap's, and not a wrong variant's."""
    seeds, worlds, values, weights, wrong = design(np.random.default_rng(7))
    values = np.where(weights > 0, values, np.nan)
    n = 8000
    ours = seed_world_bootstrap(frame(seeds, worlds), values, weights=weights, n_boot=n, seed=0)
    names = np.unique(seeds)
    per = [np.average(np.nan_to_num(values[seeds == s]), weights=weights[seeds == s]) for s in names]
    assert ours["value"] == pytest.approx(np.mean(per), rel=1e-12)
    assert ours["n_seeds"] == len(names) and ours["n_worlds"] == len(np.unique(worlds))
    (lo, hi), sd = two_level_reference(seeds, worlds, values, weights, n, np.random.default_rng(11))
    tol = 0.17 * sd  # about 4 sigma of the Monte-Carlo difference at 8,000 resamples
    assert ours["ci95"][0] == pytest.approx(lo, abs=tol) and ours["ci95"][1] == pytest.approx(hi, abs=tol)
    (wlo, whi), _ = two_level_reference(seeds, worlds, values, weights, n, np.random.default_rng(11), wrong=wrong)
    assert abs(wlo - lo) > 2 * tol or abs(whi - hi) > 2 * tol  # the test tells the two apart


def test_stratified_interval_is_wider_than_pooling_all_rows():
    """Seeds with very different means on the same 60 worlds: the seed level dominates, which one
    world bootstrap over all rows pooled cannot see."""
    rng = np.random.default_rng(8)
    n_worlds, n_tasks = 60, 3
    seed_means = np.array([0.2, 0.35, 0.5, 0.65, 0.8])
    seeds = np.repeat(np.arange(5), n_worlds * n_tasks)
    worlds = np.tile(np.repeat([f"w{k:02d}" for k in range(n_worlds)], n_tasks), 5)
    values = seed_means[seeds] + rng.normal(0, 0.05, len(seeds))
    df = frame(seeds, worlds)
    ours = seed_world_bootstrap(df, values, n_boot=2000, seed=0)
    pooled = bootstrap_mean(df, values, n_boot=2000, seed=0)
    assert ours["value"] == pytest.approx(pooled["value"], rel=1e-12)  # same rows per seed: same value
    width, pooled_width = ours["ci95"][1] - ours["ci95"][0], pooled["ci95"][1] - pooled["ci95"][0]
    assert width > 10 * pooled_width
    # The bootstrap of the 5 seed means alone: SD 0.21 / sqrt(5), half-width about 0.18.
    assert width == pytest.approx(2 * 1.96 * seed_means.std() / np.sqrt(5), rel=0.25)


def test_value_is_the_mean_of_per_seed_values():
    # seed 0: 2 rows of 1; seed 1: 6 rows of 0 -> mean over seeds 0.5 (pooled would be 0.25)
    df = frame([0, 0, 1, 1, 1, 1, 1, 1], ["w0", "w1", "w0", "w0", "w1", "w1", "w2", "w2"])
    r = seed_world_bootstrap(df, [1, 1, 0, 0, 0, 0, 0, 0], n_boot=200)
    assert r["value"] == pytest.approx(0.5) and r["per_seed"] == {0: 1.0, 1: 0.0}
    assert r["n_seeds"] == 2 and r["n_worlds"] == 3
    # Weighted: per seed sum(v w) / sum(w); a seed of zero weight has no value and is left out.
    df = frame([0, 0, 0, 1, 1, 2, 2], ["w0", "w0", "w1", "w0", "w1", "w0", "w1"])
    r = seed_world_bootstrap(df, [2.0, 4.0, np.nan, 1.0, 3.0, np.nan, np.nan], weights=[1, 1, 0, 3, 1, 0, 0],
                             n_boot=500)
    assert r["per_seed"] == {0: pytest.approx(3.0), 1: pytest.approx(1.5), 2: None}
    assert r["value"] == pytest.approx((3.0 + 1.5) / 2)
    assert r["ci95"][0] is not None and np.isfinite(r["ci95"]).all()
    # No weight anywhere: no value, no interval (as bootstrap_mean).
    r = seed_world_bootstrap(df, np.zeros(7), weights=np.zeros(7), n_boot=100)
    assert r["value"] is None and r["ci95"] == [None, None] and r["per_seed"] == {0: None, 1: None, 2: None}


def test_seeded():
    rng = np.random.default_rng(2)
    seeds = np.repeat(np.arange(4), 30)
    worlds = np.tile([f"w{k}" for k in range(10)], 12)
    values = rng.normal(0, 1, 120) + seeds
    df = frame(seeds, worlds)
    assert seed_world_bootstrap(df, values, n_boot=1000, seed=5) == seed_world_bootstrap(df, values, n_boot=1000, seed=5)
    assert seed_world_bootstrap(df, values, n_boot=1000, seed=5) != seed_world_bootstrap(df, values, n_boot=1000, seed=6)


def seeded_episodes(n_seeds=3, n_worlds=8, n_tasks=3, seed=0, method="m"):
    rng = np.random.default_rng(seed)
    rows = []
    for s in range(n_seeds):
        p_success = rng.uniform(0.3, 0.9)
        for w in range(n_worlds):
            for t in range(n_tasks):
                ok = rng.random() < p_success
                collided = not ok and rng.random() < 0.5
                rows.append((s, f"w{w}", t, method, int(ok), int(collided), int(not ok and not collided),
                             float(rng.uniform(8, 14)), 7.5))
    return episodes(rows)


def test_method_metrics_over_seeds_is_the_mean_of_per_seed_method_metrics():
    df = seeded_episodes()
    m = method_metrics_over_seeds(df, n_boot=300, seed=0)
    per = {s: method_metrics(d, n_boot=10) for s, d in df.groupby("seed")}
    for key in ("success_rate", "collision_rate", "timeout_rate", "spl", "path_ratio"):
        assert m[key]["value"] == pytest.approx(np.mean([p[key]["value"] for p in per.values()]), rel=1e-12)
        assert m[key]["per_seed"] == {s: pytest.approx(p[key]["value"], rel=1e-12) for s, p in per.items()}
        lo, hi = m[key]["ci95"]
        assert lo <= m[key]["value"] <= hi
    assert m["path_ratio"]["n"] == int(df["success"].sum())
    assert m["n_episodes"] == 72 and m["n_worlds"] == 8 and m["n_seeds"] == 3
    # One seed: the values of method_metrics.
    one = method_metrics_over_seeds(df[df["seed"] == 1], n_boot=300)
    for key in ("success_rate", "spl", "path_ratio"):
        assert one[key]["value"] == pytest.approx(per[1][key]["value"], rel=1e-12)


def paired_example() -> pd.DataFrame:
    """Learner a (seeds 0, 1) against a reference b (seed -1) and a learner c (seeds 0, 1);
    optimal length 10 m everywhere."""
    rows = [
        # a, seed 0
        (0, "w0", 0, "a", 1, 0, 0, 10.0, 10.0),
        (0, "w0", 1, "a", 1, 0, 0, 12.0, 10.0),
        (0, "w1", 0, "a", 0, 1, 0, np.nan, 10.0),
        # a, seed 1
        (1, "w0", 0, "a", 1, 0, 0, 8.0, 10.0),
        (1, "w0", 1, "a", 1, 0, 0, 12.0, 10.0),
        (1, "w1", 0, "a", 1, 0, 0, 9.0, 10.0),
        (1, "w1", 1, "a", 1, 0, 0, 20.0, 10.0),  # b lacks this task: not common
        # b, the reference (one seed)
        (-1, "w0", 0, "b", 1, 0, 0, 11.0, 10.0),
        (-1, "w0", 1, "b", 0, 0, 1, 40.0, 10.0),
        (-1, "w1", 0, "b", 1, 0, 0, 10.0, 10.0),
        # c: seed 0 all solved in 10 m, seed 1 in 20 m, seed 2 (not in a) in 1 m
        *[(s, w, t, "c", 1, 0, 0, length, 10.0) for s, length in ((0, 10.0), (1, 20.0), (2, 1.0))
          for w in ("w0", "w1") for t in (0, 1)],
    ]
    return episodes(rows)


def test_paired_over_seeds_by_hand():
    df = paired_example()
    p = paired_over_seeds(df, "a", "b", n_boot=300)
    # the reference pairs with every seed: seed 0 has 3 common tasks, seed 1 has 3 ((w1, 1) not in b)
    assert p["tasks"] == 6 and p["n_seeds"] == 2
    # both solved: seed 0 (w0, 0); seed 1 (w0, 0) and (w1, 0)
    assert p["both_solved"] == 3
    assert p["path_length_diff_m"]["per_seed"] == {0: pytest.approx(-1.0), 1: pytest.approx((-3.0 - 1.0) / 2)}
    assert p["path_length_diff_m"]["value"] == pytest.approx((-1.0 - 2.0) / 2)  # not the pooled -5/3
    assert p["path_length_ratio"]["value"] == pytest.approx((10 / 11 + (8 / 11 + 9 / 10) / 2) / 2)
    assert p["a_shorter_share"]["value"] == 1.0
    # success a - b: seed 0 (0, 1, -1) / 3 = 0, seed 1 (0, 1, 0) / 3
    assert p["success_rate_diff"]["per_seed"] == {0: pytest.approx(0.0), 1: pytest.approx(1 / 3)}
    assert p["success_rate_diff"]["value"] == pytest.approx(1 / 6)
    # SPL a - b: seed 0 (1 - 10/11, 10/12 - 0, 0 - 1), seed 1 (1 - 10/11, 10/12 - 0, 1 - 1)
    spl0, spl1 = (1 - 10 / 11 + 10 / 12 - 1) / 3, (1 - 10 / 11 + 10 / 12) / 3
    assert p["spl_diff"]["per_seed"] == {0: pytest.approx(spl0), 1: pytest.approx(spl1)}
    assert p["spl_diff"]["value"] == pytest.approx((spl0 + spl1) / 2)
    for key in ("path_length_diff_m", "path_length_ratio", "success_rate_diff", "spl_diff"):
        lo, hi = p[key]["ci95"]
        assert lo <= p[key]["value"] <= hi
    # Mirrored: the reference first pairs with every seed of a just the same.
    q = paired_over_seeds(df, "b", "a", n_boot=300)
    assert q["tasks"] == 6 and q["both_solved"] == 3
    assert q["path_length_diff_m"]["value"] == pytest.approx(1.5)
    assert q["success_rate_diff"]["value"] == pytest.approx(-1 / 6)


def test_paired_over_seeds_pairs_learners_by_seed():
    """Two learners pair seed with seed: a's seed 0 with c's seed 0 only; c's seed 2 has no
    partner."""
    p = paired_over_seeds(paired_example(), "c", "a", n_boot=300)
    assert p["tasks"] == 3 + 4 and p["n_seeds"] == 2
    assert p["both_solved"] == 2 + 4
    # c - a, seed 0: 10 - 10, 10 - 12; seed 1: 20 - 8, 20 - 12, 20 - 9, 20 - 20
    per = {0: (0.0 - 2.0) / 2, 1: (12.0 + 8.0 + 11.0 + 0.0) / 4}
    assert p["path_length_diff_m"]["per_seed"] == {s: pytest.approx(v) for s, v in per.items()}
    assert p["path_length_diff_m"]["value"] == pytest.approx((per[0] + per[1]) / 2)
    assert p["success_rate_diff"]["per_seed"] == {0: pytest.approx(1 / 3), 1: pytest.approx(0.0)}
    assert paired_over_seeds(paired_example(), "a", "nobody") is None
    assert paired_over_seeds(paired_example(), "nobody", "a") is None

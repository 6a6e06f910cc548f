"""Statistics over training seeds (docs/design.md section 5, "Seeds"): the mean over seeds of the
per-seed figure, with a crossed bootstrap (seeds drawn, one world resample shared by every drawn
seed), against references and the variance it must carry; the pairing by (seed, world, task)."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from oracles import method_metrics
from qann_pipeline.evaluation.metrics import (
    bootstrap_mean,
    bootstrap_se,
    holm_levels,
    level_key,
    method_metrics_over_seeds,
    paired_over_seeds,
    seed_world_bootstrap,
)

COLUMNS = ["seed", "world", "task", "method", "success", "collision", "timeout", "path_length", "optimal_length"]


def episodes(rows) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=COLUMNS)


def frame(seeds, worlds) -> pd.DataFrame:
    return pd.DataFrame({"seed": np.asarray(seeds), "world": np.asarray(worlds)})


def crossed_by_hand(seeds, worlds, values, weights, n_boot, seed):
    """One replicate at a time, from the draws the docstring names (``default_rng(seed)``: the
    world indices (n_boot, n_worlds) over the union of worlds, then the seed indices (n_boot,
    n_seeds)): each drawn seed's ratio over its rows on the drawn worlds, concatenated with
    multiplicity (a world drawn twice brings its rows twice; a seed drawn twice is scored on the
    same worlds), a seed of zero resampled weight left out, a replicate with none left dropped.
    Returns the replicates of the crossed, seeds-only (all worlds) and worlds-only (every seed
    once) bootstraps, and crossed - seeds-only - worlds-only where all three are defined."""
    values = np.where(weights > 0, values, 0.0)
    names, world_names = np.unique(seeds), np.unique(worlds)
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, len(world_names), (n_boot, len(world_names)))
    drawn = rng.integers(0, len(names), (n_boot, len(names)))
    rows = {(s, w): np.flatnonzero((seeds == s) & (worlds == w)) for s in names for w in world_names}

    def ratio(s, ws):
        idx = np.concatenate([rows[(s, w)] for w in ws])
        return (weights[idx] * values[idx]).sum() / weights[idx].sum() if weights[idx].sum() > 0 else None

    def mean(rs):
        rs = [r for r in rs if r is not None]
        return float(np.mean(rs)) if rs else None

    out = ([], [], [], [])
    for b in range(n_boot):
        ws = world_names[picks[b]]
        three = (mean([ratio(s, ws) for s in names[drawn[b]]]), mean([ratio(s, world_names) for s in names[drawn[b]]]),
                 mean([ratio(s, ws) for s in names]))
        for xs, x in zip(out, three):
            if x is not None:
                xs.append(x)
        if None not in three:
            out[3].append(three[0] - three[1] - three[2])
    return [np.array(xs) for xs in out]


def design_unequal(rng):
    """4 seeds on 6-12 of 12 worlds, 1-3 tasks per world, a strong world effect, sparse weights on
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
    return seeds, worlds, values, weights


def design_single_row(rng):
    """5 seeds on 3-16 of 16 worlds, and seed 4 with a single weighted row: about a third of the
    world resamples leave it no weight, and it is then left out, not counted as 0."""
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
    return seeds, worlds, values, weights


def design_disjoint(rng):
    """2 seeds on the same 4 worlds, each weighted on one world only (seed 0 on w0, seed 1 on
    w1): many replicates hold no defined seed and are dropped."""
    seeds = np.repeat([0, 1], 8)
    worlds = np.tile(np.repeat(["w0", "w1", "w2", "w3"], 2), 2)
    values = rng.normal(0, 1, 16)
    weights = (((seeds == 0) & (worlds == "w0")) | ((seeds == 1) & (worlds == "w1"))).astype(float)
    return seeds, worlds, values, weights


@pytest.mark.parametrize("design", [design_unequal, design_single_row, design_disjoint])
def test_replicates_are_the_crossed_bootstrap_by_hand(design):
    """Seeds on different world sets, weights with zeros (NaN values there), seeds whose resampled
    weight is often 0: the interval, the Holm-level intervals and the four standard errors are the
    hand-written crossed bootstrap's on the same draws (so not the nested one, where each drawn seed
    resamples its own worlds, nor one counting an undefined seed as 0)."""
    seeds, worlds, values, weights = design(np.random.default_rng(7))
    values = np.where(weights > 0, values, np.nan)
    n = 300
    ours = seed_world_bootstrap(frame(seeds, worlds), values, weights=weights, n_boot=n, seed=3, levels=holm_levels())
    names = np.unique(seeds)
    per = [np.average(np.nan_to_num(values[seeds == s]), weights=weights[seeds == s]) for s in names]
    assert ours["value"] == pytest.approx(np.mean(per), rel=1e-12)
    assert ours["n_seeds"] == len(names) and ours["n_worlds"] == len(np.unique(worlds))
    crossed, seeds_only, worlds_only, interaction = crossed_by_hand(seeds, worlds, values, weights, n, 3)
    if design is design_disjoint:
        assert 0.2 * n < len(crossed) < 0.9 * n  # replicates with no defined seed were dropped
    assert ours["ci95"] == pytest.approx(list(np.percentile(crossed, [2.5, 97.5])), rel=1e-9)
    for lv in holm_levels():
        a = 100 * (1 - lv) / 2
        assert ours["ci_levels"][level_key(lv)] == pytest.approx(list(np.percentile(crossed, [a, 100 - a])), rel=1e-9)
    assert ours["boot_se"] == pytest.approx(crossed.std(ddof=1), rel=1e-9)
    assert ours["boot_se_seeds"] == pytest.approx(seeds_only.std(ddof=1), rel=1e-9)
    assert ours["boot_se_worlds"] == pytest.approx(worlds_only.std(ddof=1), rel=1e-9)
    assert ours["boot_se_interaction"] == pytest.approx(interaction.std(ddof=1), rel=1e-9)


@pytest.mark.parametrize("weighted", [False, True])
def test_one_seed_is_the_world_bootstrap(weighted):
    """One seed: the same world draws as bootstrap_mean at the same seed, so the same interval;
    the seeds-only bootstrap has no spread and the worlds-only one is the crossed one."""
    rng = np.random.default_rng(5)
    n_rows = rng.integers(1, 6, 25)
    worlds = np.repeat([f"w{k:02d}" for k in range(25)], n_rows)
    values = np.repeat(rng.normal(0, 2.0, 25), n_rows) + rng.normal(0, 0.3, len(worlds))
    weights = (rng.random(len(worlds)) < 0.6).astype(float) if weighted else None
    if weighted:
        values = np.where(weights > 0, values, np.nan)  # failed episodes may hold NaN
    df = frame(np.full(len(worlds), -1), worlds)
    ours = seed_world_bootstrap(df, values, weights=weights, n_boot=2000, seed=4)
    ref = bootstrap_mean(df, values, weights=weights, n_boot=2000, seed=4)
    assert ours["value"] == pytest.approx(ref["value"], rel=1e-12)
    assert ours["per_seed"] == {-1: pytest.approx(ref["value"], rel=1e-12)} and ours["n_seeds"] == 1
    assert ours["ci95"] == pytest.approx(ref["ci95"], rel=1e-9)
    assert ours["boot_se_seeds"] < 1e-12 and ours["boot_se_worlds"] == pytest.approx(ours["boot_se"], rel=1e-12)


def balanced(rng, S, W, T, sd_seed, sd_world, sd_task):
    """S seeds on the same W worlds, T tasks per seed and world: value = seed effect + world
    effect + task noise."""
    seeds = np.repeat(np.arange(S), W * T)
    worlds = np.tile(np.repeat(np.arange(W), T), S)
    v = (rng.normal(0, sd_seed, S)[seeds] + rng.normal(0, sd_world, W)[worlds]
         + rng.normal(0, sd_task, len(seeds)))
    return frame(seeds, worlds), v


def test_the_bootstrap_variance_splits_into_the_seed_world_and_interaction_shares():
    """Balanced design: with d the (S, W) cell means, alpha, beta, gamma its row, column and
    interaction effects, the crossed bootstrap's variance is exactly sum alpha^2 / S^2 +
    sum beta^2 / W^2 + sum gamma^2 / (S W)^2, the seeds-only one the first term and the
    worlds-only one the second, the interaction one the third (up to the Monte-Carlo error of
    20,000 replicates)."""
    S, W, T = 6, 30, 3
    df, v = balanced(np.random.default_rng(11), S, W, T, 0.2, 0.3, 0.5)
    d = v.reshape(S, W, T).mean(axis=2)
    alpha, beta = d.mean(axis=1) - d.mean(), d.mean(axis=0) - d.mean()
    gamma = d - d.mean(axis=1)[:, None] - d.mean(axis=0)[None, :] + d.mean()
    a, b, g = (alpha ** 2).sum() / S ** 2, (beta ** 2).sum() / W ** 2, (gamma ** 2).sum() / (S * W) ** 2
    r = seed_world_bootstrap(df, v, n_boot=20_000, seed=0)
    tol = 0.06  # 4 sigma of a variance estimated from 20,000 replicates, and some
    assert r["boot_se"] ** 2 == pytest.approx(a + b + g, rel=tol)
    assert r["boot_se_seeds"] ** 2 == pytest.approx(a, rel=tol)
    assert r["boot_se_worlds"] ** 2 == pytest.approx(b, rel=tol)
    assert r["boot_se_interaction"] ** 2 == pytest.approx(g, rel=tol)


def nested_se(df, v, S, W, T, n_boot, rng):
    """The old scheme on a balanced design: seeds drawn, then each drawn seed resampling its own
    worlds independently."""
    d = v.reshape(S, W, T).mean(axis=2)
    drawn = rng.integers(0, S, (n_boot, S))
    picks = rng.integers(0, W, (n_boot, S, W))
    return d[drawn[..., None], picks].mean(axis=(1, 2)).std(ddof=1)


def test_many_seeds_on_shared_worlds_keep_the_worlds_share():
    """50 seeds on the same 40 worlds with a large world effect: over 20 simulated data sets the
    crossed bootstrap's variance is the sampling variance var_seed / S + var_world / W +
    var_resid / (S W) (less the (S - 1) / S, (W - 1) / W of resampling) and its two parts are the
    seed and world shares, while the nested scheme would report a fifth of it."""
    S, W, T = 50, 40, 2
    sd_seed, sd_world, sd_task = 0.1, 0.2, 0.1
    vs, vw, ve = sd_seed ** 2, sd_world ** 2, sd_task ** 2 / T  # ve: of a cell mean
    rng = np.random.default_rng(2)
    boot, seeds_only, worlds_only, nested = [], [], [], []
    for k in range(20):
        df, v = balanced(rng, S, W, T, sd_seed, sd_world, sd_task)
        r = seed_world_bootstrap(df, v, n_boot=600, seed=k)
        boot.append(r["boot_se"] ** 2)
        seeds_only.append(r["boot_se_seeds"] ** 2)
        worlds_only.append(r["boot_se_worlds"] ** 2)
        nested.append(nested_se(df, v, S, W, T, 300, rng) ** 2)
    truth = vs / S + vw / W + ve / (S * W)
    assert np.mean(boot) == pytest.approx(truth, rel=0.15)
    assert np.mean(boot) == pytest.approx(bootstrap_se({"var_seed": vs, "var_world": vw, "var_resid": ve}, S, W) ** 2,
                                          rel=0.15)
    assert np.mean(seeds_only) == pytest.approx((S - 1) / S * (vs + ve / W) / S, rel=0.2)
    assert np.mean(worlds_only) == pytest.approx((W - 1) / W * (vw + ve / S) / W, rel=0.2)
    assert np.mean(nested) < 0.3 * truth  # the old scheme averaged the worlds' share away over seeds


def test_constant_worlds_reduce_to_the_percentile_bootstrap_over_seeds():
    """Every world of seed s holds v_s: the world resample changes no seed's figure, and the
    interval is the plain percentile bootstrap of the mean of the v_s."""
    v = np.random.default_rng(4).normal(0.6, 0.15, 12)
    seeds = np.repeat(np.arange(12), 40)
    worlds = np.tile(np.repeat([f"w{k:02d}" for k in range(20)], 2), 12)  # two tasks per world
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
    assert ours["boot_se_worlds"] < 1e-12 and ours["boot_se_seeds"] == pytest.approx(ours["boot_se"], rel=1e-9)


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
    assert all(np.isfinite(r[k]) for k in ("boot_se", "boot_se_seeds", "boot_se_worlds", "boot_se_interaction"))
    # No weight anywhere: no value, no interval, no standard errors (as bootstrap_mean).
    r = seed_world_bootstrap(df, np.zeros(7), weights=np.zeros(7), n_boot=100, levels=(0.95, 0.975))
    assert r["value"] is None and r["ci95"] == [None, None] and r["per_seed"] == {0: None, 1: None, 2: None}
    assert all(r[k] is None for k in ("boot_se", "boot_se_seeds", "boot_se_worlds", "boot_se_interaction"))
    assert r["ci_levels"] == {level_key(0.95): [None, None], level_key(0.975): [None, None]}
    # One replicate defined: no spread to report.
    r = seed_world_bootstrap(frame([0], ["w0"]), [1.0], n_boot=1)
    assert r["ci95"] == [1.0, 1.0] and r["boot_se"] is None and r["boot_se_worlds"] is None


def test_seeded():
    rng = np.random.default_rng(2)
    seeds = np.repeat(np.arange(4), 30)
    worlds = np.tile([f"w{k}" for k in range(10)], 12)
    values = rng.normal(0, 1, 120) + seeds
    df = frame(seeds, worlds)
    assert seed_world_bootstrap(df, values, n_boot=1000, seed=5) == seed_world_bootstrap(df, values, n_boot=1000, seed=5)
    a, b = seed_world_bootstrap(df, values, n_boot=1000, seed=5), seed_world_bootstrap(df, values, n_boot=1000, seed=6)
    assert all(a[k] != b[k] for k in ("ci95", "boot_se", "boot_se_seeds", "boot_se_worlds"))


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

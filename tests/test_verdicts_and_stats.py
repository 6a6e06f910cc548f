"""The report's verdict, computed from paired episodes; the bootstrap intervals against
references; the paired comparison on unequal task sets."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from qann_pipeline.metrics import bootstrap_mean, paired
from qann_pipeline.report import verdict

COLUMNS = ["world", "task", "method", "success", "collision", "timeout", "path_length", "optimal_length"]


def episodes(rows) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=COLUMNS)


def qann_vs_q_only(delta: float, noise: float, seed: int, q_only_solves: bool = True, n_worlds: int = 20,
                   n_tasks: int = 3) -> pd.DataFrame:
    """Every task solved by the retrained Q-ANN with a path ``delta`` m (plus Gaussian noise) longer
    than Q-learning only's, on ``n_worlds`` x ``n_tasks`` tasks."""
    rng = np.random.default_rng(seed)
    rows = []
    for w in range(n_worlds):
        for t in range(n_tasks):
            base = float(rng.uniform(8.0, 14.0))
            rows.append((f"w{w:02d}", t, "q_only", int(q_only_solves), int(not q_only_solves), 0, base, 7.5))
            rows.append((f"w{w:02d}", t, "q_ann_retrained", 1, 0, 0, base + delta + float(rng.normal(0, noise)), 7.5))
    return episodes(rows)


def test_verdict_holds_does_not_hold_and_not_shown_from_paired_episodes():
    """The rule of DESIGN.md section 5 on the 95 % interval of the paired path difference."""
    shorter = paired(qann_vs_q_only(-1.0, 0.3, seed=0), "q_ann_retrained", "q_only", n_boot=1000)
    assert shorter["path_length_diff_m"]["ci95"][1] < 0
    label, sentence = verdict(shorter)
    assert label == "holds" and "**holds**" in sentence
    assert f"{shorter['path_length_diff_m']['value']:+.2f} m" in sentence

    longer = paired(qann_vs_q_only(+1.0, 0.3, seed=1), "q_ann_retrained", "q_only", n_boot=1000)
    assert longer["path_length_diff_m"]["ci95"][0] > 0
    label, sentence = verdict(longer)
    assert label == "does not hold" and "**does not hold**" in sentence

    # Shorter on average, but the interval straddles 0: a sign test on the value would say "holds".
    noisy = paired(qann_vs_q_only(-0.1, 2.0, seed=2), "q_ann_retrained", "q_only", n_boot=1000)
    d = noisy["path_length_diff_m"]
    assert d["value"] < 0 and d["ci95"][0] < 0 < d["ci95"][1]
    label, sentence = verdict(noisy)
    assert label == "not shown" and "contains 0" in sentence

    # No task solved by both: nothing to compare.
    none_both = paired(qann_vs_q_only(-1.0, 0.3, seed=3, q_only_solves=False), "q_ann_retrained", "q_only", n_boot=1000)
    assert none_both["both_solved"] == 0 and none_both["tasks"] == 60
    assert verdict(none_both)[0] == "not shown"
    assert verdict(None)[0] == "not shown"

    # Solved by both, but without an interval: not shown either.
    no_ci = {**shorter, "path_length_diff_m": {"value": -1.0, "ci95": [None, None]}}
    label, sentence = verdict(no_ci)
    assert label == "not shown" and "no interval" in sentence


def test_bootstrap_with_one_row_per_world_matches_scipy_percentile_bootstrap():
    """One row per world: resampling worlds is the plain percentile bootstrap of the mean."""
    x = np.random.default_rng(1).exponential(2.0, 30)
    df = pd.DataFrame({"world": [f"w{i:02d}" for i in range(30)]})
    n = 50_000
    ours = bootstrap_mean(df, x, n_boot=n, seed=0)
    ref = stats.bootstrap((x,), np.mean, n_resamples=n, method="percentile", confidence_level=0.95,
                          random_state=np.random.default_rng(100))
    assert ours["value"] == pytest.approx(x.mean(), rel=1e-12)
    # Monte-Carlo error of a 2.5 % quantile from n resamples: about 0.02 standard errors each;
    # 0.07 SE is 4 sigma of the difference of two such estimates.
    tol = 0.07 * ref.standard_error
    assert ours["ci95"][0] == pytest.approx(ref.confidence_interval.low, abs=tol)
    assert ours["ci95"][1] == pytest.approx(ref.confidence_interval.high, abs=tol)
    # Seeded: the same seed gives the same interval, another seed another one.
    assert bootstrap_mean(df, x, n_boot=2000, seed=5) == bootstrap_mean(df, x, n_boot=2000, seed=5)
    assert bootstrap_mean(df, x, n_boot=2000, seed=5) != bootstrap_mean(df, x, n_boot=2000, seed=6)


def cluster_bootstrap_reference(worlds, values, weights, n_boot, rng):
    """Resample whole worlds with replacement; the statistic is the weighted mean over all rows
    of the drawn worlds (resamples with zero total weight are dropped)."""
    names = np.unique(worlds)
    groups = [np.flatnonzero(worlds == name) for name in names]
    values = np.where(weights > 0, values, 0.0)
    out = []
    for _ in range(n_boot):
        idx = np.concatenate([groups[k] for k in rng.integers(0, len(names), len(names))])
        if weights[idx].sum() > 0:
            out.append((weights[idx] * values[idx]).sum() / weights[idx].sum())
    out = np.array(out)
    return np.percentile(out, [2.5, 97.5]), out.std()


def row_bootstrap(values, weights, n_boot, rng):
    """The wrong reference: rows resampled as if they were independent."""
    values = np.where(weights > 0, values, 0.0)
    idx = rng.integers(0, len(values), (n_boot, len(values)))
    num, den = (weights[idx] * values[idx]).sum(axis=1), weights[idx].sum(axis=1)
    return np.percentile(num[den > 0] / den[den > 0], [2.5, 97.5])


@pytest.mark.parametrize("weighted", [False, True])
def test_bootstrap_with_several_rows_per_world_resamples_worlds(weighted):
    """12 worlds of 1-6 rows each, with a strong per-world effect: the interval must be the
    cluster bootstrap's (by hand below), much wider than a bootstrap of rows."""
    rng = np.random.default_rng(3)
    n_rows = rng.integers(1, 7, 12)
    worlds = np.repeat([f"w{k:02d}" for k in range(12)], n_rows)
    values = np.repeat(rng.normal(0, 2.0, 12), n_rows) + rng.normal(0, 0.3, len(worlds))
    weights = (rng.random(len(worlds)) < 0.7).astype(float) if weighted else np.ones(len(worlds))
    values = np.where(weights > 0, values, np.nan)  # failed episodes may hold NaN (path ratio)
    df = pd.DataFrame({"world": worlds})
    n = 10_000
    ours = bootstrap_mean(df, values, weights=weights if weighted else None, n_boot=n, seed=0)
    (lo, hi), sd = cluster_bootstrap_reference(worlds, values, weights, n, np.random.default_rng(9))
    assert ours["value"] == pytest.approx(np.average(np.nan_to_num(values), weights=weights), rel=1e-12)
    tol = 0.15 * sd  # about 4 sigma of the Monte-Carlo difference at 10,000 resamples
    assert ours["ci95"][0] == pytest.approx(lo, abs=tol) and ours["ci95"][1] == pytest.approx(hi, abs=tol)
    rlo, rhi = row_bootstrap(values, weights, n, np.random.default_rng(9))
    assert abs(rlo - lo) > 2 * tol or abs(rhi - hi) > 2 * tol  # the test tells the two apart


def test_paired_uses_only_the_tasks_both_methods_ran():
    rows = [
        # common tasks
        ("w0", 0, "a", 1, 0, 0, 9.0, 8.0), ("w0", 0, "b", 1, 0, 0, 10.0, 8.0),    # both solved: a - b = -1
        ("w0", 1, "a", 1, 0, 0, 7.0, 6.0), ("w0", 1, "b", 1, 0, 0, 10.0, 6.0),    # both solved: a - b = -3
        ("w1", 0, "a", 1, 0, 0, 12.0, 8.0), ("w1", 0, "b", 0, 1, 0, 30.0, 8.0),   # only a solved
        # a only: would pull the difference and the success difference if it entered
        ("w0", 2, "a", 1, 0, 0, 1.0, 1.0), ("w2", 0, "a", 1, 0, 0, 1.0, 1.0),
        # b only
        ("w1", 1, "b", 1, 0, 0, 100.0, 5.0), ("w3", 0, "b", 0, 0, 1, 50.0, 5.0),
    ]
    p = paired(episodes(rows), "a", "b", n_boot=500)
    assert p["tasks"] == 3 and p["both_solved"] == 2
    assert p["path_length_diff_m"]["value"] == pytest.approx((-1.0 - 3.0) / 2)
    assert p["path_length_ratio"]["value"] == pytest.approx((0.9 + 0.7) / 2)
    assert p["a_shorter_share"]["value"] == 1.0
    assert p["success_rate_diff"]["value"] == pytest.approx(1 / 3)  # (0 + 0 + 1) / 3 common tasks
    # b against a: the same common tasks, the difference mirrored
    q = paired(episodes(rows), "b", "a", n_boot=500)
    assert q["tasks"] == 3 and q["both_solved"] == 2
    assert q["path_length_diff_m"]["value"] == pytest.approx(2.0)
    assert q["success_rate_diff"]["value"] == pytest.approx(-1 / 3)

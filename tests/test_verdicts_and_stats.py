"""The report's verdict, computed from paired episodes; the bootstrap intervals against
references; the paired comparison on unequal task sets."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from qann_pipeline.metrics import bootstrap_mean, paired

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


def seeded_episodes(success_gap: float, path_factor: float, seeds=(0, 1, 2), n_worlds: int = 20, n_tasks: int = 3,
                    seed: int = 0) -> pd.DataFrame:
    """Q-only, ANN-only and the retrained Q-ANN on the same tasks of several seeds: Q-only and
    ANN-only succeed with probability 0.5; the Q-ANN with 0.5 + ``success_gap``, on paths
    ``path_factor`` times Q-only's; Q-only meets an unvisited state on every other task."""
    rng = np.random.default_rng(seed)
    rows = []
    for s in seeds:
        for w in range(n_worlds):
            for t in range(n_tasks):
                base = float(rng.uniform(8.0, 14.0))
                for m, p, length in (("q_only", 0.5, base), ("ann_only", 0.5, base),
                                     ("q_ann_retrained", 0.5 + success_gap, base * path_factor)):
                    ok = int(rng.random() < p)
                    rows.append({"seed": s, "world": f"w{w:02d}", "task": t, "method": m, "success": ok,
                                 "collision": 1 - ok, "timeout": 0, "steps": 40, "path_length": length,
                                 "optimal_length": 7.5,
                                 "unvisited_share": (0.1 if t % 2 else 0.0) if m == "q_only" else None})
    return pd.DataFrame(rows)


def verdicts(ep: pd.DataFrame) -> dict:
    from qann_pipeline.claims import claims
    from qann_pipeline.evaluation import EvaluateConfig, summarize

    ev = summarize(ep, EvaluateConfig(bootstrap_samples=1000))
    ev["seeds"] = sorted(set(ep["seed"]))
    return {k: c["verdict"] for k, c in claims(ev).items()}


def test_claims_hold_do_not_hold_and_are_not_shown_by_the_rule():
    """DESIGN.md section 5: every interval on the claimed side, one wholly on the other, or neither."""
    assert verdicts(seeded_episodes(+0.4, 0.8)) == {"C1": "holds", "C2": "holds", "C3": "holds"}
    assert verdicts(seeded_episodes(-0.4, 1.25)) == {"C1": "does not hold", "C2": "does not hold",
                                                    "C3": "does not hold"}
    assert set(verdicts(seeded_episodes(0.0, 1.0)).values()) == {"not shown"}


def test_judge_rule_on_intervals():
    from qann_pipeline.claims import judge

    assert judge([(0.1, 0.3, +1, 0.0), (0.05, 0.2, +1, 0.0)]) == "holds"
    assert judge([(0.1, 0.3, +1, 0.0), (-0.3, -0.1, +1, 0.0)]) == "does not hold"  # one wholly on the other side
    assert judge([(0.1, 0.3, +1, 0.0), (-0.1, 0.2, +1, 0.0)]) == "not shown"
    assert judge([(0.8, 0.95, -1, 1.0)]) == "holds" and judge([(1.05, 1.2, -1, 1.0)]) == "does not hold"
    assert judge([(None, None, +1, 0.0)]) == "not shown" and judge([]) == "not shown"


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

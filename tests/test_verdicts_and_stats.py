"""The report's verdict, computed from paired episodes; the bootstrap intervals against
references; the paired comparison on unequal task sets."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from oracles import paired
from qann_pipeline.evaluation.metrics import bootstrap_mean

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
    from qann_pipeline.evaluation.claims import claims
    from qann_pipeline.evaluation.evaluation import EvaluateConfig, summarize

    ev = summarize(ep, EvaluateConfig(bootstrap_samples=1000))
    ev["seeds"] = sorted(set(ep["seed"]))
    return {k: c["verdict"] for k, c in claims(ev).items()}


def test_claims_hold_do_not_hold_and_are_not_shown_by_the_rule():
    """docs/design.md section 5: every interval on the claimed side, one wholly on the other, or neither."""
    assert verdicts(seeded_episodes(+0.4, 0.8)) == {"C1": "holds", "C2": "holds", "C3": "holds"}
    # (40 worlds: enough tasks both solved, >= MIN_BOTH_SOLVED, for the path ratio to be judged)
    assert verdicts(seeded_episodes(-0.4, 1.25, n_worlds=40)) == {"C1": "does not hold", "C2": "does not hold",
                                                    "C3": "does not hold"}
    # no success gap on 3 seeds x 20 worlds: too few to decide; the same path length: no effect
    assert verdicts(seeded_episodes(0.0, 1.0)) == {"C1": "not shown", "C2": "no effect", "C3": "not shown"}


def test_a_null_effect_on_many_seeds_reads_no_effect_and_a_small_one_is_not_shown():
    """The four verdicts: an interval inside +-delta is "no effect"; with few seeds the same null
    effect is "not shown" and names the seeds a decision would need."""
    from qann_pipeline.evaluation.claims import claims
    from qann_pipeline.evaluation.evaluation import EvaluateConfig, summarize

    def run(seeds, n_worlds, same=True):
        ep = seeded_episodes(0.0, 1.0, seeds=seeds, n_worlds=n_worlds, n_tasks=5, seed=3)
        if not same:
            ev = summarize(ep, EvaluateConfig(bootstrap_samples=500))
            ev["seeds"], ev["worlds"] = list(seeds), n_worlds
            return ev
        # pair the Q-ANN with Q-only task by task: the same outcome, so the difference is exactly 0
        q = ep[ep["method"] == "q_only"].set_index(["seed", "world", "task"])["success"]
        main = ep["method"] == "q_ann_retrained"
        ep.loc[main, "success"] = q.loc[list(zip(ep.loc[main, "seed"], ep.loc[main, "world"], ep.loc[main, "task"]))].to_numpy()
        ev = summarize(ep, EvaluateConfig(bootstrap_samples=500))
        ev["seeds"] = list(seeds)
        return claims(ev)

    c1 = run((0, 1, 2, 3), 30)["C1"]
    prim = [t for t in c1["tests"] if t["role"] == "primary"]
    assert len(prim) == 1 and prim[0]["verdict"] == "no effect" and prim[0]["ci"] == [0.0, 0.0]
    assert c1["verdict"] == "no effect" and c1["seeds_needed"] is None  # the Q-only half decides C1
    # independent coin flips (sd of a task's difference ~0.7) on 3 seeds x 20 worlds: not shown; a
    # pilot that found no between-world variance leaves the seeds to decide it
    from qann_pipeline.evaluation.claims import PILOT_FIGURES

    pilot = {"figures": {key: {"var_world": 0.0} for key, *_ in PILOT_FIGURES}}
    ev = run((0, 1, 2), 20, same=False)
    c1 = claims(ev, pilot=pilot)["C1"]
    prim = [t for t in c1["tests"] if t["role"] == "primary"][0]
    assert prim["verdict"] == "not shown" and c1["verdict"] == "not shown"
    assert isinstance(prim["seeds_needed"], int) and prim["seeds_needed"] > 3
    assert c1["seeds_needed"] >= prim["seeds_needed"]
    # without a pilot the floor is the run's own estimate (20 worlds pin it poorly): a count or
    # the worlds it would take
    for t in claims(ev)["C1"]["tests"]:
        assert isinstance(t["seeds_needed"], int) or "worlds" in t["why_no_seeds"]
    assert {t["role"] for t in c1["tests"]} == {"primary", "secondary"}
    assert all(t["level"] > 0.95 for t in c1["tests"] if t["role"] == "secondary")  # Holm: none decided


def test_one_figure_verdicts_and_how_a_claim_combines_them():
    from qann_pipeline.evaluation.claims import combine, judge_one

    assert judge_one(-0.02, 0.025, +1, 0.0, 0.03) == "no effect"
    assert judge_one(0.005, 0.02, +1, 0.0, 0.03) == "no effect"  # clear of 0 but smaller than delta
    assert judge_one(0.01, 0.05, +1, 0.0, 0.03) == "holds"
    assert judge_one(-0.05, -0.01, +1, 0.0, 0.03) == "does not hold"
    assert judge_one(-0.05, 0.01, +1, 0.0, 0.03) == "not shown"
    assert judge_one(0.9, 0.97, -1, 1.0, 0.05) == "holds" and judge_one(0.97, 1.04, -1, 1.0, 0.05) == "no effect"
    assert judge_one(1.01, 1.2, -1, 1.0, 0.05) == "does not hold" and judge_one(None, None, +1, 0.0, 0.03) == "not shown"
    assert combine(["holds", "holds"]) == "holds"
    assert combine(["holds", "no effect"]) == "no effect"
    assert combine(["no effect", "does not hold"]) == "does not hold"
    assert combine(["holds", "not shown"]) == "not shown" and combine([]) == "not shown"


def test_holm_step_down_judges_each_figure_at_its_adjusted_level():
    from qann_pipeline.evaluation.claims import holm
    from qann_pipeline.evaluation.metrics import holm_levels, level_key

    def fig(**by_k):  # k -> interval at level 1 - 0.05 / k
        return {"side": +1, "line": 0.0, "delta": 0.03,
                "ci_levels": {level_key(lv): by_k.get(f"k{k}", [-1.0, 1.0]) for k, lv in enumerate(holm_levels(), 1)}}

    a = fig(k3=[0.05, 0.2], k2=[0.06, 0.19], k1=[0.07, 0.18])  # decided at the strictest level
    b = fig(k3=[-0.01, 0.2], k2=[0.01, 0.19], k1=[0.02, 0.18])  # decided once a has left the family
    c = fig(k3=[-0.5, 0.5], k2=[-0.4, 0.4], k1=[0.01, 0.3])  # decided only at 95 %, the last step
    holm([a, b, c])
    assert (a["verdict"], round(a["level"], 4)) == ("holds", round(1 - 0.05 / 3, 4))
    assert (b["verdict"], b["level"]) == ("holds", 0.975)
    assert (c["verdict"], c["level"]) == ("holds", 0.95)
    # a step that decides nothing ends the procedure: the rest stay "not shown" at that level
    d = fig(k2=[-0.1, 0.2], k1=[0.01, 0.3])
    e = fig(k2=[-0.1, 0.2], k1=[0.02, 0.3])
    holm([d, e])
    assert [x["verdict"] for x in (d, e)] == ["not shown", "not shown"] and d["level"] == 0.975


def test_the_power_of_a_decision_matches_a_simulation():
    from qann_pipeline.evaluation.metrics import decision_power

    delta, se = 0.03, 0.009
    rng = np.random.default_rng(0)
    worst = 1.0
    for d in (0.0, delta / 2, delta):  # simulate the interval m +- 1.96 se at each true difference
        m = rng.normal(d, se, 200_000)
        lo, hi = m - 1.96 * se, m + 1.96 * se
        decided = ((lo > -delta) & (hi < delta)) | (lo > 0) | (hi < 0)
        worst = min(worst, decided.mean())
    assert abs(decision_power(se, delta) - worst) < 0.01
    assert decision_power(delta / 4, delta) == 1.0  # half-width < delta / 2: every outcome decides


def test_variance_components_recover_a_simulated_design_and_predict_the_crossed_bootstrap():
    from qann_pipeline.evaluation.metrics import bootstrap_se, seed_world_bootstrap, variance_components

    rng = np.random.default_rng(1)
    S, W, T = 40, 50, 4
    a, b = rng.normal(0, 0.1, S), rng.normal(0, 0.15, W)
    rows = [{"seed": s, "world": f"w{w:02d}", "task": t, "value": 0.05 + a[s] + b[w] + rng.normal(0, 0.4)}
            for s in range(S) for w in range(W) for t in range(T)]
    df = pd.DataFrame(rows)
    c = variance_components(df, df["value"].to_numpy())
    assert c["n_seeds"] == S and c["n_worlds"] == W
    assert 0.5 * 0.01 < c["var_seed"] < 1.6 * 0.01
    assert 0.5 * 0.0225 < c["var_world"] < 1.6 * 0.0225
    assert 0.8 * 0.16 / T < c["var_resid"] < 1.2 * 0.16 / T  # cell means over T tasks
    boot = seed_world_bootstrap(df, df["value"].to_numpy(), n_boot=1000, seed=0)
    assert abs(bootstrap_se(c, S, W) / boot["boot_se"] - 1) < 0.1  # the nested scheme's formula: 35 % below
    with pytest.raises(ValueError, match="2 seeds"):
        variance_components(df[df["seed"] == 0], df[df["seed"] == 0]["value"].to_numpy())


def test_judge_rule_on_intervals():
    from qann_pipeline.evaluation.claims import judge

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


def _pilot_job(tmp_path, seeds=range(100, 106), n_worlds=12):
    """A pilot job's folder: episodes of Q-only, ANN-only and the retrained Q-ANN, and timings."""
    import json

    ep = seeded_episodes(0.1, 0.9, seeds=tuple(seeds), n_worlds=n_worlds, n_tasks=4, seed=5)
    (tmp_path / "reports" / "eval").mkdir(parents=True)
    ep.to_csv(tmp_path / "reports" / "eval" / "episodes.csv", index=False)
    (tmp_path / "reports" / "timings").mkdir()
    for stage in ("qlearn", "export_qtable", "train_ann", "retrain_ann", "ann_only"):
        (tmp_path / "reports" / "timings" / f"{stage}.json").write_text(json.dumps({"wall_time_s": 6.0}))
    return tmp_path


def test_qann_power_sizes_the_primary_figure_and_writes_the_conf_the_report_reads(tmp_path):
    import yaml

    from qann_pipeline.cli import main
    from qann_pipeline.evaluation.claims import PILOT_FIGURES, plan
    from qann_pipeline.reporting.report import pilot_lines

    job = _pilot_job(tmp_path / "job")
    conf = tmp_path / "conf" / "power.yaml"
    conf.parent.mkdir()
    assert main(["power", str(job), "--test-worlds", "50", "--out", str(tmp_path / "page"), "--conf", str(conf)]) == 0
    power = yaml.safe_load(conf.read_text())
    prim = power["figures"][PILOT_FIGURES[0][0]]
    # every seed on the same 50 test worlds: the seed and residual shares shrink with the seeds, the
    # worlds' share var_world / 50 does not
    assert abs(prim["per_seed_var_test"] - (prim["var_seed"] + prim["var_resid"] / 50)) < 1e-5
    assert abs(prim["world_floor_var_test"] - prim["var_world"] / 50) < 1e-5
    assert prim["seeds_needed"] == plan(prim["per_seed_var_test"], prim["world_floor_var_test"], 0.03)
    w2 = prim["worlds_planned"]
    assert w2 >= 2 * prim["min_worlds"] and prim["seeds_needed_at_planned_worlds"] == plan(
        prim["var_seed"] + prim["var_resid"] / w2, prim["var_world"] / w2, 0.03)
    assert power["pilot"]["seeds"] == list(range(100, 106)) and power["pilot"]["wall_s_per_seed"] == 5.0
    assert "seeds needed" in (tmp_path / "page" / "README.md").read_text()

    class P:
        reports, report = tmp_path / "reports", tmp_path / "reports" / "report.md"
    line = pilot_lines(power, 5, P)[0]
    assert "100-105" in line
    assert (f"about {prim['seeds_needed']} seeds" in line if prim["seeds_needed"] else
            f"below {prim['min_worlds']} worlds" in line)
    # no pilot: the report says how to run one; a folder without episodes: a clear error
    assert "qann power" in pilot_lines({}, 5, P)[0]
    assert main(["power", str(tmp_path / "nowhere")]) == 1


def test_qann_replication_finds_a_contradiction_between_seed_sets(tmp_path, capsys):
    import json

    from qann_pipeline.cli import main
    from qann_pipeline.evaluation.evaluation import EvaluateConfig, summarize

    def run(root, gap, seeds):
        ep = seeded_episodes(gap, 0.8 if gap > 0 else 1.25, seeds=seeds, n_worlds=20, seed=7)
        ev = summarize(ep, EvaluateConfig(bootstrap_samples=300))
        ev["seeds"] = list(seeds)
        (root / "reports" / "metrics").mkdir(parents=True)
        (root / "reports" / "metrics" / "evaluate.json").write_text(json.dumps(ev))
        return root

    a = run(tmp_path / "a", +0.4, (0, 1, 2))
    b = run(tmp_path / "b", -0.4, (10, 11, 12))
    c = run(tmp_path / "c", +0.4, (20, 21, 22))
    assert main(["replication", str(a), str(c), "--out", str(tmp_path / "ac")]) == 0
    assert "0 contradictions" in (tmp_path / "ac" / "README.md").read_text()
    assert main(["replication", str(a), str(b), "--out", str(tmp_path / "ab")]) == 0
    rows = json.loads((tmp_path / "ab" / "verdicts.json").read_text())["rows"]
    assert {r["agree"] for r in rows} == {"contradiction"} and len(rows) == 3
    assert main(["replication", str(a), str(a)]) == 1  # the same seeds: not a replication
    assert "disjoint" in capsys.readouterr().err


def test_a_path_ratio_on_one_task_is_not_judged_and_leaves_holms_family():
    from qann_pipeline.evaluation.claims import claims
    from qann_pipeline.evaluation.methods import BASELINE, MAIN
    from qann_pipeline.evaluation.metrics import holm_levels, level_key

    def fig(lo, hi, per=None):
        return {"value": (lo + hi) / 2, "ci95": [lo, hi], "ci_levels": {level_key(lv): [lo, hi] for lv in holm_levels()},
                "per_seed": per or {0: (lo + hi) / 2, 1: (lo + hi) / 2}}

    pair = {"success_rate_diff": fig(0.1, 0.2), "spl_diff": fig(0.05, 0.1), "tasks": 200, "both_solved": 1,
            "path_length_ratio": fig(1.3, 1.3, {0: None, 1: 1.3})}
    ev = {"seeds": [0, 1], "paired": {f"{MAIN}_vs_{BASELINE}": pair, f"{MAIN}_vs_ann_only": pair}}
    c = claims(ev)
    t = c["C2"]["tests"][0]
    assert c["C2"]["verdict"] == "not shown" and t["ci"] == [None, None] and "defined on 1 of 2 seeds" in t["not_judged"]
    assert t["seeds_needed"] is None and c["C1"]["verdict"] == "holds"
    # out of Holm's family: the four C1 figures and C3's (absent: n/a) leave k = 4 at the first step
    assert {round(x["level"], 4) for x in c["C1"]["tests"] if x["role"] == "secondary"} <= {round(1 - 0.05 / 4, 4), 0.9833, 0.975}
    pair["path_length_ratio"] = fig(0.8, 0.9)  # defined on both seeds, but one task both solved
    assert "1 tasks both solved" in claims(ev)["C2"]["tests"][0]["not_judged"]


def test_the_plan_counts_the_worlds_share_that_no_seed_count_removes():
    from qann_pipeline.evaluation.claims import max_se, plan
    from qann_pipeline.evaluation.metrics import decision_power

    delta = 0.03
    m = max_se(delta)
    assert abs(decision_power(m, delta) - 0.8) < 1e-3 and 3.3 < delta / m < 3.5
    s = plan(0.04, 0.0, delta)
    assert decision_power((0.04 / s) ** 0.5, delta) >= 0.8 > decision_power((0.04 / (s - 1)) ** 0.5, delta) - 1e-9
    assert plan(0.04, 0.5 * m * m, delta) > s  # a floor needs more seeds
    assert plan(0.04, 1.01 * m * m, delta) is None  # a floor above the target: no number of seeds
    assert plan(1e9, 0.0, delta) is None  # beyond max_seeds


def test_a_success_difference_at_the_floor_is_not_judged():
    """Both methods at 0-2 % success: "no effect" would only say that both fail."""
    from qann_pipeline.evaluation.claims import claims
    from qann_pipeline.evaluation.methods import BASELINE, MAIN
    from qann_pipeline.evaluation.metrics import holm_levels, level_key

    def fig(lo, hi):
        return {"value": (lo + hi) / 2, "ci95": [lo, hi], "ci_levels": {level_key(lv): [lo, hi] for lv in holm_levels()},
                "per_seed": {0: 0.0, 1: 0.0}, "boot_se": 0.002, "n_seeds": 2}

    pair = {"success_rate_diff": fig(-0.01, 0.01), "spl_diff": fig(-0.01, 0.01), "tasks": 200, "both_solved": 0,
            "path_length_ratio": {"value": None, "ci95": [None, None]}}
    methods = {m: {"success_rate": {"value": r}} for m, r in ((MAIN, 0.005), (BASELINE, 0.01), ("ann_only", 0.3))}
    ev = {"seeds": [0, 1], "worlds": 25, "methods": methods,
          "paired": {f"{MAIN}_vs_{BASELINE}": pair, f"{MAIN}_vs_ann_only": pair}}
    c1 = claims(ev)["C1"]
    first = c1["tests"][0]
    assert first["verdict"] == "not shown" and "2 % success" in first["not_judged"]
    assert "2 % success" in c1["tests"][1]["not_judged"]  # SPL at a success floor is a floor too
    assert c1["halves"]["q_only"] == "not shown"  # not "no effect": both fail
    assert c1["tests"][2]["not_judged"] is None  # vs ANN-only at 30 %: no floor


def test_the_run_shares_recover_the_per_seed_variance_and_the_world_floor():
    """5 seeds on the same 100 worlds, the residual share var_resid / (S W) as large as the
    worlds' var_world / W: over 20 simulated runs, claims.shares gives var_seed + var_resid / W per
    seed and var_world / W as the floor, where W / (W - 1) boot_se_worlds^2 alone would double it."""
    from qann_pipeline.evaluation.claims import shares
    from qann_pipeline.evaluation.metrics import seed_world_bootstrap

    S, W, T = 5, 100, 4
    vs, vw, ve = 0.03, 0.01, 0.05  # ve: of a cell mean
    seeds, worlds = np.repeat(np.arange(S), W * T), np.tile(np.repeat(np.arange(W), T), S)
    df = pd.DataFrame({"seed": seeds, "world": worlds})
    rng = np.random.default_rng(4)
    per, floor, raw = [], [], []
    for k in range(20):
        v = (rng.normal(0, vs ** 0.5, S)[seeds] + rng.normal(0, vw ** 0.5, W)[worlds]
             + rng.normal(0, (ve * T) ** 0.5, len(seeds)))
        r = seed_world_bootstrap(df, v, n_boot=1000, seed=k)
        p, fl = shares(r)
        per.append(p)
        floor.append(fl)
        raw.append(W / (W - 1) * r["boot_se_worlds"] ** 2)
    assert np.mean(floor) == pytest.approx(vw / W, rel=0.25)
    assert np.mean(raw) == pytest.approx(vw / W + ve / (S * W), rel=0.25)
    assert np.mean(per) == pytest.approx(vs + ve / W, rel=0.4)  # 4 degrees of freedom per run


def test_seeds_needed_take_the_world_floor_from_the_pilot_or_else_from_the_run():
    """claims._need: the per-seed part from boot_se_seeds; the floor from the pilot where it sized
    the figure, else from the run's boot_se_worlds less its interaction share; a floor above the
    target: no number of seeds, and the worlds it would take."""
    import math

    from qann_pipeline.evaluation.claims import PILOT_FIGURES, _need, max_se, plan, shares

    S, W = 5, 100
    f = {"claim": "C2", "figure": "path_length_ratio", "half": "", "delta": 0.05, "level": 0.975, "n_seeds": S,
         "n_worlds": W, "boot_se": 0.016, "boot_se_seeds": 0.012, "boot_se_worlds": 0.01, "boot_se_interaction": 0.003}
    per, floor = shares(f)
    assert per == pytest.approx(S * S / (S - 1) * 0.012 ** 2)
    assert floor == pytest.approx(W / (W - 1) * 0.01 ** 2 - S * W / ((S - 1) * (W - 1)) * 0.003 ** 2)
    s, why = _need(f)  # no pilot: the run's own floor, not 0
    assert s == plan(per, floor, 0.05, 0.975) and why is None and s > plan(per, 0.0, 0.05, 0.975)
    assert _need({**f, "boot_se_interaction": None})[0] == plan(per, W / (W - 1) * 0.01 ** 2, 0.05, 0.975)
    # the worlds' share alone above the target: more worlds, not more seeds
    big = {**f, "boot_se_worlds": 0.02}
    target = max_se(0.05, 0.975) ** 2
    s, why = _need(big, n_worlds=W)
    assert s is None and f"at least {math.ceil(shares(big)[1] * W / target)} worlds" in why
    # a figure the pilot sized: the pilot's var_world over the run's worlds, whatever the run's floor
    c1 = {**big, "claim": "C1", "figure": "success_rate_diff", "half": "q_only", "delta": 0.03, "level": 0.95}
    pilot = {"figures": {PILOT_FIGURES[0][0]: {"var_world": 0.002}}}
    assert _need(c1, pilot, W)[0] == plan(per, 0.002 / W, 0.03, 0.95)
    # metrics written before the crossed bootstrap: say so rather than guess
    assert "rerun the evaluate stage" in _need({**f, "has_shares": False})[1]
    assert _need({**f, "n_seeds": 1}) == (None, "no estimate from this run")

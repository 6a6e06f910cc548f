"""Aggregate metrics of the evaluation (docs/design.md section 5), with bootstrap intervals over worlds.

- success, collision and time-out rates: shares of episodes;
- SPL (Anderson et al. 2018, "On Evaluation of Embodied Navigation Agents"):
  mean_i S_i * l_i / max(p_i, l_i), with S_i success, l_i the optimal and p_i the path length;
- path ratio: mean of p_i / l_i over the successful episodes.

Each comes with a 95 % percentile bootstrap interval from resampling *worlds* with replacement
(tasks of one world are not independent), from a seeded generator.
A ratio over a subset (the path ratio over successes) is undefined on a resample that holds
none of the subset; such resamples are left out, so its interval is conditional on at least one
success in the resample (with few successes it is wide, and says so).

Over training seeds (docs/design.md section 5, "Seeds"; the method of Agarwal et al. 2021, "Deep RL at
the edge of the statistical precipice", written on numpy): a figure is the mean over seeds of each
seed's figure, and its interval comes from a crossed bootstrap over seeds and worlds: each replicate
draws the seeds and one resample of the worlds shared by every drawn seed, since every seed is scored
on the same test worlds (``seed_world_bootstrap``, ``method_metrics_over_seeds``,
``paired_over_seeds``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd


def spl_values(success, path_length, optimal_length) -> np.ndarray:
    s = np.asarray(success, dtype=float)
    p = np.asarray(path_length, dtype=float)
    ell = np.asarray(optimal_length, dtype=float)
    return s * ell / np.maximum(p, ell)


def _grouped(df: pd.DataFrame, value: np.ndarray, weight: np.ndarray, worlds: np.ndarray):
    """Per-world sums of value*weight and of weight, over the full list of worlds."""
    idx = {w: k for k, w in enumerate(worlds)}
    g = np.array([idx[w] for w in df["world"]], dtype=np.int64)
    num = np.bincount(g, weights=value * weight, minlength=len(worlds))
    den = np.bincount(g, weights=weight, minlength=len(worlds))
    return num, den


def _ratio_with_ci(num: np.ndarray, den: np.ndarray, n_boot: int, rng: np.random.Generator) -> dict:
    total = den.sum()
    value = float(num.sum() / total) if total > 0 else None
    if total == 0 or len(num) == 0:
        return {"value": value, "ci95": [None, None]}
    picks = rng.integers(0, len(num), size=(n_boot, len(num)))
    bn, bd = num[picks].sum(axis=1), den[picks].sum(axis=1)
    ok = bd > 0
    if not ok.any():
        return {"value": value, "ci95": [None, None]}
    stats = bn[ok] / bd[ok]
    lo, hi = np.percentile(stats, [2.5, 97.5])
    return {"value": value, "ci95": [float(lo), float(hi)]}


def bootstrap_mean(df: pd.DataFrame, values, weights=None, n_boot: int = 2000, seed: int = 0, worlds=None) -> dict:
    """Mean of ``values`` over the rows of ``df`` (optionally weighted, e.g. by success) with a
    95 % bootstrap interval over ``df['world']``."""
    values = np.asarray(values, dtype=float)
    weights = np.ones(len(values)) if weights is None else np.asarray(weights, dtype=float)
    values = np.where(weights > 0, values, 0.0)  # unweighted rows may hold NaN (failed episodes)
    worlds = np.unique(df["world"]) if worlds is None else worlds
    num, den = _grouped(df, values, weights, worlds)
    return _ratio_with_ci(num, den, n_boot, np.random.default_rng(seed))


# --- Statistics over training seeds -------------------------------------------------------------


def _seed_world_sums(df: pd.DataFrame, value: np.ndarray, weight: np.ndarray):
    """Per (seed, world) sums of value*weight and of weight, as (n_seeds, n_worlds) arrays over the
    union of worlds, with the mask of the (seed, world) pairs that hold at least one row."""
    seeds, s_idx = np.unique(df["seed"].to_numpy(), return_inverse=True)
    worlds, w_idx = np.unique(df["world"].to_numpy(), return_inverse=True)
    cell = s_idx.reshape(-1) * len(worlds) + w_idx.reshape(-1)
    size = len(seeds) * len(worlds)
    num = np.bincount(cell, weights=value * weight, minlength=size).reshape(len(seeds), len(worlds))
    den = np.bincount(cell, weights=weight, minlength=size).reshape(len(seeds), len(worlds))
    present = np.bincount(cell, minlength=size).reshape(len(seeds), len(worlds)) > 0
    return seeds, worlds, num, den, present


def _spl_or_zero(success, path_length, optimal_length) -> np.ndarray:
    """``spl_values``, with 0 on failures whatever their path length (a failed episode may hold NaN)."""
    s = np.asarray(success, dtype=float)
    with np.errstate(invalid="ignore"):
        return np.where(s > 0, spl_values(s, path_length, optimal_length), 0.0)


ALPHA = 0.05  # the 95 % intervals; the Holm levels are 1 - ALPHA / k
HOLM_MAX = 8  # the largest family the paired figures carry Holm-level intervals for (``ci_levels``)


def holm_levels(k_max: int = HOLM_MAX, alpha: float = ALPHA) -> tuple[float, ...]:
    """The interval levels of Holm's step-down over a family of up to ``k_max`` tests at
    family-wise ``alpha``: 1 - alpha / k for k = 1 .. k_max (k = 1: the plain 95 % level)."""
    return tuple(1.0 - alpha / k for k in range(1, k_max + 1))


def level_key(level: float) -> str:
    """The key of an interval level in ``ci_levels`` (e.g. ``"0.975"``)."""
    return f"{level:.6g}"


def _counts(picks: np.ndarray, n: int) -> np.ndarray:
    """How often each of ``n`` items is drawn in each row of ``picks`` (indices in [0, n)), as a
    float (rows, n) matrix."""
    rows = picks.shape[0]
    flat = (picks + n * np.arange(rows)[:, None]).ravel()
    return np.bincount(flat, minlength=rows * n).reshape(rows, n).astype(float)


def _mean_of_drawn(copies: np.ndarray, bn: np.ndarray, bd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per replicate (row), the mean over the drawn seeds (``copies``: how often each seed is
    drawn) of their ratios bn / bd, a seed with bd = 0 left out, and the mask of the replicates
    where some seed is left (the mean is 0 elsewhere). All three broadcast to (replicates, seeds)."""
    defined = bd > 0
    ratio = np.divide(bn, bd, out=np.zeros(np.broadcast(bn, bd).shape), where=defined)
    weight = copies * defined
    total = weight.sum(axis=1)
    ok = total > 0
    return np.divide((weight * ratio).sum(axis=1), total, out=np.zeros(total.shape), where=ok), ok


def _sd(stats: np.ndarray) -> float | None:
    return float(stats.std(ddof=1)) if stats.size > 1 else None


def seed_world_bootstrap(df: pd.DataFrame, values, weights=None, n_boot: int = 2000, seed: int = 0,
                         levels: tuple[float, ...] = ()) -> dict:
    """Mean over ``df['seed']`` of each seed's weighted mean of ``values``, with a 95 % crossed
    bootstrap interval over seeds and worlds (every seed is scored on the same test worlds).

    Per seed s, over its rows i: r_s = sum_i v_i w_i / sum_i w_i (``weights`` default 1; rows of
    weight 0 may hold NaN). The figure is mean_s r_s over the seeds where r_s is defined (sum of
    weights > 0); ``None`` if there is none. Units are those of ``values``.

    Each of the ``n_boot`` replicates draws the worlds (the union over all seeds, n_worlds of them)
    with replacement ONCE, and n_seeds seeds with replacement; every drawn seed (each copy of a seed
    drawn twice alike) is scored on that one world resample: its r_s is the sum over the drawn worlds,
    with multiplicity, of its sums of v w over the sum of its sums of w (a seed with no rows on a
    drawn world gets nothing from it). The replicate is the mean of those r_s over the drawn seeds.
    The worlds' share of the variance is so shared by all seeds and does not shrink with their
    number (Owen 2007, "The pigeonhole bootstrap": mildly conservative, see :func:`bootstrap_se`).
    As in ``bootstrap_mean``, a drawn seed whose resampled weight is 0 has no r_s: it is left out of
    that replicate's mean, and a replicate with none left is dropped (the interval is then
    conditional on a defined ratio). The interval is the 2.5 and 97.5 percentiles of the replicates.

    Random numbers: ``np.random.default_rng(seed)`` draws the worlds first (an (n_boot, n_worlds)
    array of indices, as ``bootstrap_mean`` draws them), then the seeds ((n_boot, n_seeds)); with one
    seed this is therefore exactly ``bootstrap_mean`` at the same ``seed``. The one-factor
    bootstraps below reuse those draws (no further random numbers): replicate b of
    ``boot_se_seeds`` takes replicate b's seeds on all worlds, replicate b of ``boot_se_worlds``
    every seed once on replicate b's worlds.

    Returns ``{"value", "ci95": [lo, hi], "per_seed": {seed: r_s or None}, "n_seeds", "n_worlds",
    "boot_se", "boot_se_seeds", "boot_se_worlds", "boot_se_interaction"}`` (``n_worlds``: distinct
    worlds over all seeds; ``boot_se``: the standard deviation of the crossed replicates; ``boot_se_seeds``: that of the
    replicates resampling the seeds only, the worlds held fixed, the part that shrinks as 1 / S;
    ``boot_se_worlds``: that of the replicates resampling the worlds only, the seeds held fixed,
    the part no number of seeds removes; ``boot_se_interaction``: that of crossed - seeds-only -
    worlds-only, replicate by replicate, the seed x world interaction share, which the worlds-only
    part also carries over S seeds; each None with fewer than two defined replicates; the seeds
    needed are planned from the last three, :func:`qann_pipeline.evaluation.claims.shares`). With
    ``levels``, also ``ci_levels``: {level_key(level): [lo, hi]}, the percentile intervals of the
    crossed replicates at those levels (Holm's adjusted levels).
    """
    values = np.asarray(values, dtype=float)
    weights = np.ones(len(values)) if weights is None else np.asarray(weights, dtype=float)
    values = np.where(weights > 0, values, 0.0)  # unweighted rows may hold NaN (failed episodes)
    seeds, _worlds, num, den, _present = _seed_world_sums(df, values, weights)
    tot_num, tot_den = num.sum(axis=1), den.sum(axis=1)
    out = _seed_figure(seeds, num.shape[1], tot_num, tot_den, levels)
    if out["value"] is None:
        return out
    reps = _replicates(num, den, tot_num, tot_den, n_boot, np.random.default_rng(seed))
    out["boot_se_seeds"], out["boot_se_worlds"] = _sd(reps.by_seeds[reps.ok_s]), _sd(reps.by_worlds[reps.ok_w])
    both = reps.ok & reps.ok_s & reps.ok_w
    out["boot_se_interaction"] = _sd((reps.crossed - reps.by_seeds - reps.by_worlds)[both])
    stats = reps.crossed[reps.ok]
    if stats.size == 0:
        return out
    _fill_intervals(out, stats, levels)
    return out


def _seed_figure(seeds: np.ndarray, n_worlds: int, tot_num: np.ndarray, tot_den: np.ndarray,
                 levels: tuple[float, ...]) -> dict:
    """``seed_world_bootstrap``'s answer before any resampling: the mean over seeds of r_s, the
    per-seed r_s and the counts, every interval and spread still None."""
    n_seeds = len(seeds)
    has = tot_den > 0  # seeds whose ratio is defined (a NaN in a weighted row propagates, as in bootstrap_mean)
    per = np.divide(tot_num, tot_den, out=np.zeros(n_seeds), where=has)
    out = {
        "value": float(per[has].mean()) if has.any() else None,
        "ci95": [None, None],
        "per_seed": {s: (float(r) if h else None) for s, r, h in zip(seeds.tolist(), per, has)},
        "n_seeds": int(n_seeds),
        "n_worlds": int(n_worlds),
        "boot_se": None,
        "boot_se_seeds": None,
        "boot_se_worlds": None,
        "boot_se_interaction": None,
    }
    if levels:
        out["ci_levels"] = {level_key(lv): [None, None] for lv in levels}
    return out


@dataclass(frozen=True)
class _Replicates:
    """The bootstrap replicates of ``seed_world_bootstrap``, each with the mask of the replicates
    where it is defined: crossed (seeds and worlds drawn), seeds only (the worlds held fixed) and
    worlds only (every seed once)."""

    crossed: np.ndarray
    ok: np.ndarray
    by_seeds: np.ndarray
    ok_s: np.ndarray
    by_worlds: np.ndarray
    ok_w: np.ndarray


def _replicates(num: np.ndarray, den: np.ndarray, tot_num: np.ndarray, tot_den: np.ndarray, n_boot: int,
                rng: np.random.Generator) -> _Replicates:
    """The crossed and the one-factor replicates, from the worlds drawn first, then the seeds
    (the order of random numbers ``seed_world_bootstrap`` documents)."""
    n_seeds, n_worlds = num.shape
    world_copies = _counts(rng.integers(0, n_worlds, size=(n_boot, n_worlds)), n_worlds)  # one world draw per replicate
    seed_copies = _counts(rng.integers(0, n_seeds, size=(n_boot, n_seeds)), n_seeds)
    bn, bd = world_copies @ num.T, world_copies @ den.T  # (n_boot, n_seeds): each seed's sums on the drawn worlds
    crossed, ok = _mean_of_drawn(seed_copies, bn, bd)
    by_seeds, ok_s = _mean_of_drawn(seed_copies, tot_num[None, :], tot_den[None, :])
    by_worlds, ok_w = _mean_of_drawn(np.ones((1, n_seeds)), bn, bd)
    return _Replicates(crossed, ok, by_seeds, ok_s, by_worlds, ok_w)


def _fill_intervals(out: dict, stats: np.ndarray, levels: tuple[float, ...]) -> None:
    """Set ``out``'s percentile intervals (``ci95``, ``ci_levels``) and ``boot_se`` from the
    defined crossed replicates ``stats``."""
    lo, hi = np.percentile(stats, [2.5, 97.5])
    out["ci95"] = [float(lo), float(hi)]
    out["boot_se"] = _sd(stats)
    for lv in levels:
        a = 100 * (1 - lv) / 2
        lo, hi = np.percentile(stats, [a, 100 - a])
        out["ci_levels"][level_key(lv)] = [float(lo), float(hi)]


# Each figure's bootstrap draws from its own key of the ``bootstrap`` stream
# (:mod:`qann_pipeline.core.seeds`): one figure's resamples are never another's.
BOOTSTRAP_KEYS = {"success_rate": 0, "collision_rate": 1, "timeout_rate": 2, "spl": 3, "path_ratio": 4,
                  "path_length_diff_m": 5, "path_length_ratio": 6, "a_shorter_share": 7, "success_rate_diff": 8,
                  "spl_diff": 9}


def _boot(seed: int, figure: str) -> np.random.SeedSequence:
    """The bootstrap stream of ``figure`` for the evaluation's ``seed``."""
    from ..core.seeds import seed_sequence

    return seed_sequence(seed, "bootstrap", BOOTSTRAP_KEYS[figure])


def method_metrics_over_seeds(df: pd.DataFrame, n_boot: int = 2000, seed: int = 0) -> dict:
    """``method_metrics`` over training seeds: success_rate, collision_rate, timeout_rate, spl,
    path_ratio (on successes, with its "n"), each the mean over seeds of the per-seed figure with
    the interval of ``seed_world_bootstrap``; n_episodes, n_worlds, n_seeds."""
    out = {}
    for col in ("success", "collision", "timeout"):
        out[f"{col}_rate"] = seed_world_bootstrap(df, df[col].astype(float), n_boot=n_boot,
                                                  seed=_boot(seed, f"{col}_rate"))
    out["spl"] = seed_world_bootstrap(df, _spl_or_zero(df["success"], df["path_length"], df["optimal_length"]),
                                      n_boot=n_boot, seed=_boot(seed, "spl"))
    ratio = df["path_length"].to_numpy(float) / df["optimal_length"].to_numpy(float)
    out["path_ratio"] = seed_world_bootstrap(df, ratio, weights=df["success"].astype(float), n_boot=n_boot,
                                             seed=_boot(seed, "path_ratio"))
    out["path_ratio"]["n"] = int(df["success"].sum())
    out["n_episodes"] = len(df)
    out["n_worlds"] = int(df["world"].nunique())
    out["n_seeds"] = int(df["seed"].nunique())
    return out


def paired_over_seeds(df: pd.DataFrame, a: str, b: str, n_boot: int = 2000, seed: int = 0,
                      levels: tuple[float, ...] = holm_levels()) -> dict | None:
    """Method ``a`` against ``b`` paired by task within each training seed, each figure the mean over
    seeds with the interval of ``seed_world_bootstrap``; ``None`` if either method is absent.

    The rows are joined on (seed, world, task); when one of the two methods has a single seed (a
    reference that needs no training) and the other several, on (world, task), so that the
    reference's episode pairs with every seed of the other, under that method's seed. Figures:
    ``success_rate_diff`` and ``spl_diff`` (a - b, over all common tasks), and on the tasks both
    solved ``path_length_diff_m`` (a - b) [m], ``path_length_ratio`` (a / b) and
    ``a_shorter_share``; ``tasks`` (common tasks per seed, summed over seeds), ``both_solved``
    (summed over seeds) and ``n_seeds`` (seeds of the joined frame). The figures the claims rest
    on (the success and SPL differences, the path ratio) carry intervals at ``levels`` too
    (``ci_levels``: Holm's step-down, :mod:`qann_pipeline.evaluation.claims`)."""
    da, db = df[df["method"] == a], df[df["method"] == b]
    if da.empty or db.empty:
        return None
    sa, sb = da["seed"].nunique(), db["seed"].nunique()
    if sa > 1 and sb == 1:
        j = da.merge(db.drop(columns="seed"), on=["world", "task"], suffixes=("_a", "_b"), how="inner")
    elif sa == 1 and sb > 1:
        j = da.drop(columns="seed").merge(db, on=["world", "task"], suffixes=("_a", "_b"), how="inner")
    else:
        j = da.merge(db, on=["seed", "world", "task"], suffixes=("_a", "_b"), how="inner")
    sa_, sb_ = j["success_a"].astype(float).to_numpy(), j["success_b"].astype(float).to_numpy()
    both = ((sa_ > 0) & (sb_ > 0)).astype(float)
    pa, pb = j["path_length_a"].to_numpy(float), j["path_length_b"].to_numpy(float)
    with np.errstate(divide="ignore", invalid="ignore"):  # failed episodes may hold 0 or NaN lengths
        diff, rel = pa - pb, pa / pb
    spl_a = _spl_or_zero(sa_, pa, j["optimal_length_a"])
    spl_b = _spl_or_zero(sb_, pb, j["optimal_length_b"])
    return {
        "both_solved": int(both.sum()),
        "tasks": len(j),
        "n_seeds": int(j["seed"].nunique()),
        "path_length_diff_m": seed_world_bootstrap(j, diff, weights=both, n_boot=n_boot,
                                                   seed=_boot(seed, "path_length_diff_m")),
        "path_length_ratio": seed_world_bootstrap(j, rel, weights=both, n_boot=n_boot,
                                                  seed=_boot(seed, "path_length_ratio"), levels=levels),
        "a_shorter_share": seed_world_bootstrap(j, (diff < 0).astype(float), weights=both, n_boot=n_boot,
                                                seed=_boot(seed, "a_shorter_share")),
        "success_rate_diff": seed_world_bootstrap(j, sa_ - sb_, n_boot=n_boot, seed=_boot(seed, "success_rate_diff"),
                                                  levels=levels),
        "spl_diff": seed_world_bootstrap(j, spl_a - spl_b, n_boot=n_boot, seed=_boot(seed, "spl_diff"),
                                         levels=levels),
    }


def t_half_width(vals) -> float | None:
    """The half-width of the 95 % t-interval of the mean of ``vals`` (None and non-finite values
    left out); None below two values. The standard deviation is numpy's ``std(ddof=1)``, so that
    the report's learning-speed band and the sweep summary's ``_ci95`` keep their bits."""
    import math

    from scipy import stats

    x = np.array([float(v) for v in vals if v is not None and math.isfinite(v)], dtype=float)
    if len(x) < 2:
        return None
    return float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))


# --- Power analysis: how many seeds decide a paired figure ----------------------------------------
#
# After Colas, Sigaud and Oudeyer 2018 ("How many random seeds? Statistical power analysis in deep
# reinforcement learning experiments"), adapted to the verdicts of :mod:`qann_pipeline.evaluation.claims`: a
# figure is *decided* when its interval excludes the line (holds / does not hold) or lies inside the
# equivalence band line +- delta (no effect). With half-width h, an outcome m is undecided exactly when
# delta - h <= |m - line| <= h, which is impossible once h < delta / 2; the power to decide at a true
# difference d is P(m outside that zone) with m ~ N(d, se^2), and the planning power is its minimum
# over d (the worst case sits at |d| = delta / 2).


def variance_components(df: pd.DataFrame, values) -> dict:
    """Between-seed, between-world and residual variance of ``values`` (one per row: a paired
    difference per seed, world and task), from the two-way random-effects ANOVA of the
    (seed, world) cell means (tasks averaged within a cell) with one cell per seed and world
    (Searle, Casella, McCulloch 1992, ch. 4; negative estimates clipped at 0).

    Returns ``{"mean", "var_seed", "var_world", "var_resid", "n_seeds", "n_worlds"}`` (units:
    those of ``values``, squared). Needs at least two seeds and two worlds, every seed on the
    same worlds."""
    seeds, worlds, num, den, present = _seed_world_sums(df, np.asarray(values, dtype=float),
                                                        np.ones(len(df)))
    if len(seeds) < 2 or len(worlds) < 2:
        raise ValueError(f"variance_components: needs >= 2 seeds and >= 2 worlds, got {len(seeds)} and {len(worlds)}")
    if not present.all():
        raise ValueError("variance_components: every seed needs rows on every world")
    d = num / den
    S, W = d.shape
    m = d.mean()
    ms, mw = d.mean(axis=1), d.mean(axis=0)
    ms_seed = W * ((ms - m) ** 2).sum() / (S - 1)
    ms_world = S * ((mw - m) ** 2).sum() / (W - 1)
    resid = d - ms[:, None] - mw[None, :] + m
    ms_resid = (resid ** 2).sum() / ((S - 1) * (W - 1))
    return {"mean": float(m), "var_seed": float(max(0.0, (ms_seed - ms_resid) / W)),
            "var_world": float(max(0.0, (ms_world - ms_resid) / S)), "var_resid": float(ms_resid),
            "n_seeds": int(S), "n_worlds": int(W)}


def bootstrap_se(components: dict, n_seeds: int, n_worlds: int) -> float:
    """The standard error the crossed bootstrap (:func:`seed_world_bootstrap`: seeds drawn, one
    world resample shared by every drawn seed) is expected to give a mean over ``n_seeds`` seeds
    and ``n_worlds`` worlds, every seed on every world, from :func:`variance_components`.

    The sampling variance of that mean is var_seed / S + var_world / W + var_resid / (S W). The
    bootstrap's, over the seed x world cell means d = m + a_s + b_w + e_sw, splits exactly into
    the seed means' spread over S, the world means' over W and the interaction's over S W
    (resampling S seeds sees (S - 1) / S of their variance, W worlds (W - 1) / W of theirs):
    se^2 = (S-1)/S (var_seed + var_resid / W) / S + (W-1)/W (var_world + var_resid / S) / W
    + (S-1)(W-1)/(S W) var_resid / (S W). The residual enters about three times instead of once
    (the seed means and the world means carry it too): the bootstrap is mildly conservative
    (Owen 2007, "The pigeonhole bootstrap")."""
    vs, vw, ve = components["var_seed"], components["var_world"], components["var_resid"]
    S, W = float(n_seeds), float(n_worlds)
    var = ((S - 1) / S * (vs + ve / W) / S + (W - 1) / W * (vw + ve / S) / W
           + (S - 1) * (W - 1) / (S * W) * ve / (S * W))
    return float(np.sqrt(var))


def decision_power(se: float, delta: float, level: float = 1 - ALPHA) -> float:
    """The worst case over the true difference of the probability that an interval at ``level``
    (half-width z * se) decides against the band +- ``delta`` (see above); 1.0 when se is 0."""
    from scipy import stats

    if se <= 0:
        return 1.0
    z = float(stats.norm.ppf(0.5 + level / 2))
    h = z * se
    if h < delta / 2:
        return 1.0
    # P(undecided | d) = P(delta - h <= |m| <= h), m ~ N(d, se^2); worst case over a grid of d
    d = np.linspace(0.0, 2.0 * delta, 401)
    lo, hi = max(delta - h, 0.0) / se, h / se  # undecided: lo <= |m| / se <= hi
    und = (stats.norm.cdf(hi - d / se) - stats.norm.cdf(lo - d / se)
           + stats.norm.cdf(-lo - d / se) - stats.norm.cdf(-hi - d / se))
    return float(1.0 - und.max())

"""Aggregate metrics of the evaluation (DESIGN.md section 5), with bootstrap intervals over worlds.

- success, collision and time-out rates: shares of episodes;
- SPL (Anderson et al. 2018, "On Evaluation of Embodied Navigation Agents"):
  mean_i S_i * l_i / max(p_i, l_i), with S_i success, l_i the optimal and p_i the path length;
- path ratio: mean of p_i / l_i over the successful episodes.

Each comes with a 95 % percentile bootstrap interval from resampling *worlds* with replacement
(tasks of one world are not independent), from a seeded generator.
A ratio over a subset (the path ratio over successes) is undefined on a resample that holds
none of the subset; such resamples are left out, so its interval is conditional on at least one
success in the resample (with few successes it is wide, and says so).

Over training seeds (DESIGN.md section 5, "Seeds"; the method of Agarwal et al. 2021, "Deep RL at
the edge of the statistical precipice", written on numpy): a figure is the mean over seeds of each
seed's figure, and its interval comes from a stratified two-level bootstrap, seeds then worlds
within each drawn seed (``seed_world_bootstrap``, ``method_metrics_over_seeds``,
``paired_over_seeds``).
"""

from __future__ import annotations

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


def method_metrics(df: pd.DataFrame, n_boot: int = 2000, seed: int = 0) -> dict:
    """success_rate, collision_rate, timeout_rate, spl, path_ratio (each value + ci95), n_episodes."""
    worlds = np.unique(df["world"])
    out = {}
    for k, col in enumerate(("success", "collision", "timeout")):
        out[f"{col}_rate"] = bootstrap_mean(df, df[col].astype(float), n_boot=n_boot, seed=seed + k, worlds=worlds)
    out["spl"] = bootstrap_mean(df, spl_values(df["success"], df["path_length"], df["optimal_length"]),
                                n_boot=n_boot, seed=seed + 3, worlds=worlds)
    ratio = df["path_length"].to_numpy(float) / df["optimal_length"].to_numpy(float)
    out["path_ratio"] = bootstrap_mean(df, ratio, weights=df["success"].astype(float), n_boot=n_boot, seed=seed + 4,
                                       worlds=worlds)
    out["path_ratio"]["n"] = int(df["success"].sum())
    out["n_episodes"] = int(len(df))
    out["n_worlds"] = int(len(worlds))
    return out


def paired(df: pd.DataFrame, a: str, b: str, n_boot: int = 2000, seed: int = 0) -> dict | None:
    """Method ``a`` against ``b`` on the same tasks: path length difference (a - b) [m] and its
    ratio on the tasks both solved, and the success-rate difference on all tasks."""
    da = df[df["method"] == a].set_index(["world", "task"])
    db = df[df["method"] == b].set_index(["world", "task"])
    if da.empty or db.empty:
        return None
    j = da.merge(db, left_index=True, right_index=True, suffixes=("_a", "_b"), how="inner").reset_index()
    worlds = np.unique(j["world"])
    both = (j["success_a"].astype(bool) & j["success_b"].astype(bool)).astype(float)
    diff = (j["path_length_a"] - j["path_length_b"]).to_numpy(float)
    rel = (j["path_length_a"] / j["path_length_b"]).to_numpy(float)
    out = {
        "both_solved": int(both.sum()),
        "tasks": int(len(j)),
        "path_length_diff_m": bootstrap_mean(j, diff, weights=both, n_boot=n_boot, seed=seed, worlds=worlds),
        "path_length_ratio": bootstrap_mean(j, rel, weights=both, n_boot=n_boot, seed=seed + 1, worlds=worlds),
        "a_shorter_share": bootstrap_mean(j, (diff < 0).astype(float), weights=both, n_boot=n_boot, seed=seed + 2,
                                          worlds=worlds),
        "success_rate_diff": bootstrap_mean(j, (j["success_a"].astype(float) - j["success_b"].astype(float)).to_numpy(),
                                            n_boot=n_boot, seed=seed + 3, worlds=worlds),
    }
    return out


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


def seed_world_bootstrap(df: pd.DataFrame, values, weights=None, n_boot: int = 2000, seed: int = 0) -> dict:
    """Mean over ``df['seed']`` of each seed's weighted mean of ``values``, with a 95 % stratified
    two-level bootstrap interval (seeds, then worlds within each drawn seed).

    Per seed s, over its rows i: r_s = sum_i v_i w_i / sum_i w_i (``weights`` default 1; rows of
    weight 0 may hold NaN). The figure is mean_s r_s over the seeds where r_s is defined (sum of
    weights > 0); ``None`` if there is none. Units are those of ``values``.

    Each of the ``n_boot`` replicates draws n_seeds seeds with replacement; for each drawn seed,
    independently (a seed drawn twice gets two independent resamples), it draws that seed's worlds
    (the worlds the seed has rows in) with replacement, each drawn world bringing all its rows of
    that seed, and recomputes the seed's r_s; the replicate is the mean of those r_s over the drawn
    seeds. As in ``bootstrap_mean``, a drawn seed whose resampled weight is 0 has no r_s: it is left
    out of that replicate's mean, and a replicate with none left is dropped (the interval is then
    conditional on a defined ratio). The interval is the 2.5 and 97.5 percentiles of the replicates,
    from ``np.random.default_rng(seed)``. With one seed this is the world bootstrap of
    ``bootstrap_mean``.

    Returns ``{"value", "ci95": [lo, hi], "per_seed": {seed: r_s or None}, "n_seeds", "n_worlds"}``
    (``n_worlds``: distinct worlds over all seeds).
    """
    values = np.asarray(values, dtype=float)
    weights = np.ones(len(values)) if weights is None else np.asarray(weights, dtype=float)
    values = np.where(weights > 0, values, 0.0)  # unweighted rows may hold NaN (failed episodes)
    seeds, worlds, num, den, present = _seed_world_sums(df, values, weights)
    n_seeds = len(seeds)
    tot_num, tot_den = num.sum(axis=1), den.sum(axis=1)
    has = tot_den > 0  # seeds whose ratio is defined (a NaN in a weighted row propagates, as in bootstrap_mean)
    per = np.divide(tot_num, tot_den, out=np.zeros(n_seeds), where=has)
    out = {
        "value": float(per[has].mean()) if has.any() else None,
        "ci95": [None, None],
        "per_seed": {s: (float(r) if h else None) for s, r, h in zip(seeds.tolist(), per, has)},
        "n_seeds": int(n_seeds),
        "n_worlds": len(worlds),
    }
    if out["value"] is None:
        return out
    rng = np.random.default_rng(seed)
    drawn = rng.integers(0, n_seeds, size=(n_boot, n_seeds))  # level 1: seeds
    ratio = np.zeros(drawn.shape)  # r_s of each drawn seed in each replicate
    defined = np.zeros(drawn.shape, dtype=bool)  # ... where its resampled weight is > 0
    for k in range(n_seeds):  # level 2: each drawn copy of seed k resamples its own worlds
        slots = np.flatnonzero(drawn == k)
        if slots.size == 0:
            continue
        own = np.flatnonzero(present[k])
        picks = own[rng.integers(0, own.size, size=(slots.size, own.size))]
        bn, bd = num[k, picks].sum(axis=1), den[k, picks].sum(axis=1)
        ratio.flat[slots] = np.divide(bn, bd, out=np.zeros(slots.size), where=bd > 0)
        defined.flat[slots] = bd > 0
    ok = defined.any(axis=1)
    if not ok.any():
        return out
    stats = np.where(defined, ratio, 0.0)[ok].sum(axis=1) / defined[ok].sum(axis=1)
    lo, hi = np.percentile(stats, [2.5, 97.5])
    out["ci95"] = [float(lo), float(hi)]
    return out


def method_metrics_over_seeds(df: pd.DataFrame, n_boot: int = 2000, seed: int = 0) -> dict:
    """``method_metrics`` over training seeds: success_rate, collision_rate, timeout_rate, spl,
    path_ratio (on successes, with its "n"), each the mean over seeds of the per-seed figure with
    the interval of ``seed_world_bootstrap``; n_episodes, n_worlds, n_seeds."""
    out = {}
    for k, col in enumerate(("success", "collision", "timeout")):
        out[f"{col}_rate"] = seed_world_bootstrap(df, df[col].astype(float), n_boot=n_boot, seed=seed + k)
    out["spl"] = seed_world_bootstrap(df, _spl_or_zero(df["success"], df["path_length"], df["optimal_length"]),
                                      n_boot=n_boot, seed=seed + 3)
    ratio = df["path_length"].to_numpy(float) / df["optimal_length"].to_numpy(float)
    out["path_ratio"] = seed_world_bootstrap(df, ratio, weights=df["success"].astype(float), n_boot=n_boot,
                                             seed=seed + 4)
    out["path_ratio"]["n"] = int(df["success"].sum())
    out["n_episodes"] = len(df)
    out["n_worlds"] = int(df["world"].nunique())
    out["n_seeds"] = int(df["seed"].nunique())
    return out


def paired_over_seeds(df: pd.DataFrame, a: str, b: str, n_boot: int = 2000, seed: int = 0) -> dict | None:
    """Method ``a`` against ``b`` paired by task within each training seed, each figure the mean over
    seeds with the interval of ``seed_world_bootstrap``; ``None`` if either method is absent.

    The rows are joined on (seed, world, task); when one of the two methods has a single seed (a
    reference that needs no training) and the other several, on (world, task), so that the
    reference's episode pairs with every seed of the other, under that method's seed. Figures:
    ``success_rate_diff`` and ``spl_diff`` (a - b, over all common tasks), and on the tasks both
    solved ``path_length_diff_m`` (a - b) [m], ``path_length_ratio`` (a / b) and
    ``a_shorter_share``; ``tasks`` (common tasks per seed, summed over seeds), ``both_solved``
    (summed over seeds) and ``n_seeds`` (seeds of the joined frame)."""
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
        "path_length_diff_m": seed_world_bootstrap(j, diff, weights=both, n_boot=n_boot, seed=seed),
        "path_length_ratio": seed_world_bootstrap(j, rel, weights=both, n_boot=n_boot, seed=seed + 1),
        "a_shorter_share": seed_world_bootstrap(j, (diff < 0).astype(float), weights=both, n_boot=n_boot,
                                                seed=seed + 2),
        "success_rate_diff": seed_world_bootstrap(j, sa_ - sb_, n_boot=n_boot, seed=seed + 3),
        "spl_diff": seed_world_bootstrap(j, spl_a - spl_b, n_boot=n_boot, seed=seed + 4),
    }


def t_half_width(vals) -> float | None:
    """The half-width of the 95 % t-interval of the mean of ``vals``; None below two values."""
    import math

    from scipy import stats

    x = [float(v) for v in vals if v is not None and math.isfinite(v)]
    if len(x) < 2:
        return None
    mean = sum(x) / len(x)
    sd = math.sqrt(sum((v - mean) ** 2 for v in x) / (len(x) - 1))
    return float(stats.t.ppf(0.975, len(x) - 1) * sd / math.sqrt(len(x)))

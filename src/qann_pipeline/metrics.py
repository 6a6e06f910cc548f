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

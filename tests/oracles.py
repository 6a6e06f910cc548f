"""Reference implementations the tests check the library against (they are not used by the
pipeline itself): eq. (7) one sample at a time and on a batch in torch, against the compiled rules
of :mod:`qann_pipeline.learners.ann_rules` and the batch trainer; one seed's method metrics and
paired comparison, against the over-seeds statistics of :mod:`qann_pipeline.evaluation.metrics`."""

from __future__ import annotations

import numpy as np
import pandas as pd
import torch

from qann_pipeline.evaluation.metrics import bootstrap_mean, spl_values


def kohonen_step(prototypes: torch.Tensor, h: torch.Tensor, winner: int, lr: float, sign: float = 1.0) -> None:
    """Eq. (7) for one sample, in place: W_c <- W_c + sign * lr * (h - W_c), winner row only."""
    with torch.no_grad():
        prototypes[winner] += sign * lr * (h - prototypes[winner])


def batch_lvq_step(prototypes: torch.Tensor, h: torch.Tensor, winners: torch.Tensor, signs: torch.Tensor,
                   lr: float, weights: torch.Tensor | None = None) -> None:
    """Eq. (7) on a batch: each row moves by the (``weights``-weighted) mean of the per-sample
    steps of the samples it won (equal to :func:`kohonen_step` for a batch of one). ``signs``
    carry the LVQ sign (and the weight, when weighted)."""
    with torch.no_grad():
        wts = torch.ones_like(signs) if weights is None else weights
        steps = signs[:, None] * (h - prototypes[winners])
        total = torch.zeros_like(prototypes).index_add_(0, winners, steps)
        count = torch.zeros(prototypes.shape[0], dtype=h.dtype).index_add_(0, winners, wts)
        prototypes += lr * total / count.clamp(min=1e-12)[:, None] * (count > 0)[:, None]


def method_metrics(df: pd.DataFrame, n_boot: int = 2000, seed: int = 0) -> dict:
    """One seed's success_rate, collision_rate, timeout_rate, spl, path_ratio (each value + ci95),
    n_episodes: the per-seed figure whose mean over seeds the library's
    ``method_metrics_over_seeds`` reports."""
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
    """One seed's method ``a`` against ``b`` on the same tasks: path length difference (a - b) [m]
    and its ratio on the tasks both solved, and the success-rate difference on all tasks."""
    da = df[df["method"] == a].set_index(["world", "task"])
    db = df[df["method"] == b].set_index(["world", "task"])
    if da.empty or db.empty:
        return None
    j = da.merge(db, left_index=True, right_index=True, suffixes=("_a", "_b"), how="inner").reset_index()
    worlds = np.unique(j["world"])
    both = (j["success_a"].astype(bool) & j["success_b"].astype(bool)).astype(float)
    diff = (j["path_length_a"] - j["path_length_b"]).to_numpy(float)
    rel = (j["path_length_a"] / j["path_length_b"]).to_numpy(float)
    return {
        "both_solved": int(both.sum()),
        "tasks": int(len(j)),
        "path_length_diff_m": bootstrap_mean(j, diff, weights=both, n_boot=n_boot, seed=seed, worlds=worlds),
        "path_length_ratio": bootstrap_mean(j, rel, weights=both, n_boot=n_boot, seed=seed + 1, worlds=worlds),
        "a_shorter_share": bootstrap_mean(j, (diff < 0).astype(float), weights=both, n_boot=n_boot, seed=seed + 2,
                                          worlds=worlds),
        "success_rate_diff": bootstrap_mean(j, (j["success_a"].astype(float) - j["success_b"].astype(float)).to_numpy(),
                                            n_boot=n_boot, seed=seed + 3, worlds=worlds),
    }

"""The observation's bounds and its scaling to [0, 1], as every network sees it (the Q-ANN, its
retraining and the DQN): one definition for numpy arrays and torch tensors alike."""

from __future__ import annotations

import math

N_OBS = 10  # 8 sonar ranges [m], d_rg [m], theta_rg [rad]


def input_bounds(sonar_range: tuple[float, float], max_goal_distance: float) -> tuple[list[float], list[float]]:
    """Per input, the value [env units] mapped to 0 and the one mapped to 1: the sonar range,
    d_rg in [0, the largest world diagonal], theta_rg in [-pi, pi]."""
    low = [sonar_range[0]] * 8 + [0.0, -math.pi]
    high = [sonar_range[1]] * 8 + [max_goal_distance, math.pi]
    return low, high


def scale(obs, low, span):
    """(obs - low) / span clipped to [0, 1]; numpy arrays or torch tensors (``span`` = high - low)."""
    return ((obs - low) / span).clip(0.0, 1.0)


def max_goal_distance(worlds) -> float:
    """[m] the largest diagonal among ``worlds``: no goal is farther away."""
    return max(math.hypot(*w.size) for w in worlds)


def obs_bounds(sonar_cfg, worlds) -> tuple[list[float], list[float]]:
    """:func:`input_bounds` for a sonar config and a set of worlds."""
    return input_bounds((sonar_cfg.min_range, sonar_cfg.max_range), max_goal_distance(worlds))


LOG_FLOOR = 1e-3  # [m] log inputs are taken of max(x, LOG_FLOOR)


def transform(obs, low, span, log_mask, clip: bool):
    """The Q-ANN's input map: ``log`` on the inputs where ``log_mask`` is 1, then (x - low) / span,
    clipped to [0, 1] when ``clip`` (a min-max scaling), left free otherwise (standardisation).
    numpy arrays or torch tensors alike."""
    if hasattr(obs, "clamp"):  # torch
        import torch

        x = torch.where(log_mask > 0, torch.log(obs.clamp(min=LOG_FLOOR)), obs)
    else:
        import numpy as np

        x = np.where(log_mask > 0, np.log(np.maximum(obs, LOG_FLOOR)), obs)
    z = (x - low) / span
    return z.clip(0.0, 1.0) if clip else z

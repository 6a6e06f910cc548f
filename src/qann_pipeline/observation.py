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

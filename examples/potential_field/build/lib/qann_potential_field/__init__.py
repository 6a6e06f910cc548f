"""A potential-field controller for qann-pipeline, packaged from outside the project.

The goal attracts with a unit force along its bearing; each sonar reading nearer than
``influence`` [m] repels along its beam with (1/r - 1/influence) (Khatib 1986). The robot turns
towards the resultant's direction, or goes forward when it lies within ``tolerance`` [rad] of the
heading; with the resultant behind it (a wall dead ahead) it rotates in place.

The observation is the project's (docs/env.md): 8 sonar ranges [m], left (+90 deg) to right
(-90 deg), then the goal's distance [m] and bearing [rad, + to the left]. Actions: 0 forward,
1 left, 2 right, 3 rotate; the stop rule is the host's.
"""

from __future__ import annotations

import math

import numpy as np

from qann_pipeline.learners.controllers import BatchPolicy, Controller

SONAR_ANGLES = np.radians([90.0, 50.0, 30.0, 10.0, -10.0, -30.0, -50.0, -90.0])  # Pioneer 3's front ring


def _actions(obs: np.ndarray, influence: float, gain: float, tolerance: float) -> np.ndarray:
    """Motion actions for observations ``obs`` (n, 10)."""
    r = np.maximum(obs[:, :8], 1e-3)
    push = np.where(r < influence, gain * (1.0 / r - 1.0 / influence), 0.0)
    fx = np.cos(obs[:, 9]) - (push * np.cos(SONAR_ANGLES)).sum(axis=1)
    fy = np.sin(obs[:, 9]) - (push * np.sin(SONAR_ANGLES)).sum(axis=1)
    theta = np.arctan2(fy, fx)
    turn = np.where(theta > 0, 1, 2)
    return np.where(np.abs(theta) <= tolerance, 0, np.where(np.abs(theta) > 0.75 * math.pi, 3, turn))


class PotentialFieldController(Controller):
    """The rule above, one robot at a time, and its batch form for the rollout engine."""

    name = "potential_field"

    def __init__(self, goal_radius: float, influence: float = 1.0, gain: float = 0.5, tolerance: float = 0.35):
        super().__init__(goal_radius)
        self.influence, self.gain, self.tolerance = influence, gain, tolerance

    def motion_action(self, obs) -> int:
        return int(_actions(np.asarray(obs, dtype=np.float64)[None, :], self.influence, self.gain, self.tolerance)[0])

    def batch(self, n_slots: int) -> BatchPolicy:
        return _Batch(self)


class _Batch(BatchPolicy):
    def __init__(self, c: PotentialFieldController):
        self.c = c

    def motion_actions(self, obs, slots):
        return _actions(obs, self.c.influence, self.c.gain, self.c.tolerance)


def make_controller(env_cfg, eval_cfg) -> PotentialFieldController:
    """The factory the registry calls: (the env's config, the evaluation's config) -> Controller."""
    return PotentialFieldController(env_cfg.goal_radius)


make_controller.label = "potential field (example plug-in)"

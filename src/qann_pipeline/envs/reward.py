"""The shaped difference reward of the paper, eq. (4) and (5), with our reading of its signs.

    R_t = -sum_{i=0..7} w_i d_roi + w_8 d_rg + w_9 |theta_rg|      eq. (4)
    r_t = R_{t+1} - R_t  (+ a terminal term on collision or goal,
                          - time_cost * the action's duration)      eq. (5)

Xiao, Liao, Zhou, "Mobile Robot Path Planning Based on Q-ANN", section IV.B. The formula is kept
literally with *signed* weights (docs/design.md section 2): w_0..w_7 < 0 make far from obstacles
better, w_8 < 0 makes near the goal better, w_9 < 0 (on |theta_rg|) makes facing the goal
better. Sonar distances are clipped to the sonar range. The paper names no terminal events;
``collision`` and ``goal`` are optional terminal terms, both 0 in the ``paper`` preset.

``time_cost`` [1/s] charges each action for its duration. The paper's task is "to arrive at the
goal in the shortest time", but a pure difference reward makes every closed loop worth zero: with
aliased states and gamma = 0.9 a greedy table then prefers rotating in place for ever to any
detour that pays off later. A time cost makes every loop cost something. 0 in the ``paper`` preset.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..core.config import require

TERM_NAMES = ("obstacle", "goal_distance", "goal_bearing")


@dataclass(frozen=True)
class RewardConfig:
    w: tuple[float, ...] = (-0.02,) * 8 + (-1.0, -0.2)  # w_0..w_7 (sonars), w_8 (d_rg), w_9 (|theta_rg|)
    collision: float = -5.0  # added on the step that ends in a collision
    goal: float = 5.0  # added on the step where the stop rule fires (d_rg < goal radius)
    time_cost: float = 0.3  # [1/s] subtracted per second of each action's duration


    def check(self, prefix: str) -> None:
        require(len(self.w) == 10, f"{prefix}.w", f"needs 10 weights (w0..w9), got {len(self.w)}")
        require(self.time_cost >= 0, f"{prefix}.time_cost", f"must be >= 0, got {self.time_cost}")


def potential_terms(w, sonar_ranges, goal_distance: float, goal_bearing: float) -> tuple[float, float, float]:
    """The three parts of eq. (4): obstacle, goal distance, goal bearing. ``sonar_ranges`` [m]
    already clipped to the sonar range; ``goal_bearing`` [rad], its magnitude is used."""
    obstacle = 0.0
    for wi, d in zip(w, sonar_ranges):
        obstacle -= wi * d
    return obstacle, w[8] * goal_distance, w[9] * abs(goal_bearing)


def potential(w, sonar_ranges, goal_distance: float, goal_bearing: float) -> float:
    """R_t of eq. (4)."""
    return sum(potential_terms(w, sonar_ranges, goal_distance, goal_bearing))


def step_reward(cfg: RewardConfig, before: tuple[float, float, float], after: tuple[float, float, float],
                collision: bool, success: bool, duration: float) -> tuple[float, dict[str, float]]:
    """r_t of eq. (5) from the eq. (4) terms before and after a step of ``duration`` [s], plus
    the terminal and time terms. Returns the reward and its named parts (they sum to it)."""
    terms = {f"reward_{n}": a - b for n, a, b in zip(TERM_NAMES, after, before)}
    terminal = (cfg.collision if collision else 0.0) + (cfg.goal if success else 0.0)
    terms["reward_terminal"] = terminal
    terms["reward_time"] = -cfg.time_cost * duration
    return sum(terms.values()), terms

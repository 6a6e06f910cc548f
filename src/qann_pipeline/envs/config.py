"""The environment's configuration (``env`` in conf/env/): robot, sonar, actions, episode.

Defaults follow docs/design.md section 1: a Pioneer 3 (radius 0.25 m) with its 8 front sonars in
ARIA order, 0.1-5.0 m range, 30 degree cones; each action a (v, omega, duration) within the
p3dx limits of MobileSim (1.0 m/s, 1.74 rad/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from ..core.config import require

ACTION_NAMES = ("forward", "left", "right", "rotate", "stop")  # the paper's m_f, m_l, m_r, m_o, m_s
STOP = ACTION_NAMES.index("stop")
N_MOTION_ACTIONS = 4  # the learnable ones; stop fires by rule (docs/design.md section 2)


@dataclass(frozen=True)
class RobotConfig:
    radius: float = 0.25  # [m] body radius, also where the sonar transducers sit
    max_speed: float = 1.0  # [m/s] |v| limit for every action (p3dx)
    max_turn_rate: float = 1.74  # [rad/s] |omega| limit for every action (p3dx)

    def check(self, prefix: str) -> None:
        require(self.radius > 0, f"{prefix}.radius", f"must be > 0, got {self.radius}")
        require(self.max_speed > 0, f"{prefix}.max_speed", "must be > 0")
        require(self.max_turn_rate > 0, f"{prefix}.max_turn_rate", "must be > 0")


@dataclass(frozen=True)
class SonarConfig:
    angles_deg: tuple[float, ...] = (90.0, 50.0, 30.0, 10.0, -10.0, -30.0, -50.0, -90.0)  # [deg] ARIA #0..#7
    min_range: float = 0.1  # [m] readings are clipped to [min_range, max_range]
    max_range: float = 5.0  # [m]
    cone_deg: float = 30.0  # [deg] full opening of each sonar's cone
    model: Literal["ray", "cone"] = "cone"  # cone: exact nearest point in the sector; ray: ray casts
    rays_per_cone: int = 1  # model ray: rays cast across the cone; the nearest hit is the reading
    noise_std: float = 0.0  # [m] Gaussian noise on each reading, from the env's seeded generator
    dropout: float = 0.0  # probability that a reading is lost (reads max_range), from the same generator

    def check(self, prefix: str) -> None:
        require(len(self.angles_deg) == 8, f"{prefix}.angles_deg", f"needs 8 sonars, got {len(self.angles_deg)}")
        require(all(-180 <= a <= 180 for a in self.angles_deg), f"{prefix}.angles_deg", "angles in [-180, 180]")
        require(0 <= self.min_range < self.max_range, f"{prefix}.min_range",
                f"need 0 <= min_range < max_range, got {self.min_range}, {self.max_range}")
        require(0 < self.cone_deg < 180, f"{prefix}.cone_deg", f"must be in (0, 180), got {self.cone_deg}")
        require(self.rays_per_cone >= 1, f"{prefix}.rays_per_cone", "must be >= 1")
        require(self.noise_std >= 0, f"{prefix}.noise_std", "must be >= 0")
        require(0 <= self.dropout < 1, f"{prefix}.dropout", f"must be in [0, 1), got {self.dropout}")


@dataclass(frozen=True)
class ActionSpec:
    v: float  # [m/s] forward speed
    omega: float  # [rad/s] turn rate, counter-clockwise positive
    duration: float  # [s] how long the action runs

    def check(self, prefix: str) -> None:
        require(self.duration > 0, f"{prefix}.duration", f"must be > 0, got {self.duration}")


def _default_actions() -> dict[str, ActionSpec]:
    return {
        "forward": ActionSpec(0.5, 0.0, 0.5),  # 0.25 m straight
        "left": ActionSpec(0.15, math.pi / 2, 0.5),  # 45 deg left on a short arc
        "right": ActionSpec(0.15, -math.pi / 2, 0.5),  # 45 deg right
        "rotate": ActionSpec(0.0, math.pi / 2, 2.0),  # 180 deg in place
        "stop": ActionSpec(0.0, 0.0, 0.5),  # stays put
    }


@dataclass(frozen=True)
class EnvConfig:
    robot: RobotConfig = RobotConfig()
    sonar: SonarConfig = SonarConfig()
    actions: dict[str, ActionSpec] = field(default_factory=_default_actions)
    goal_radius: float = 0.3  # [m] the stop rule fires when d_rg < goal_radius: success
    max_steps: int = 500  # steps before the episode is truncated
    max_chord_angle: float = 0.2  # [rad] an arc is swept as chords turning at most this much

    def check(self, prefix: str) -> None:
        names = tuple(self.actions)
        require(set(names) == set(ACTION_NAMES), f"{prefix}.actions",
                f"needs exactly {list(ACTION_NAMES)}, got {list(names)}")
        for name, a in self.actions.items():
            key = f"{prefix}.actions.{name}"
            require(abs(a.v) <= self.robot.max_speed + 1e-12, f"{key}.v",
                    f"|v| = {abs(a.v)} exceeds env.robot.max_speed = {self.robot.max_speed}")
            require(abs(a.omega) <= self.robot.max_turn_rate + 1e-12, f"{key}.omega",
                    f"|omega| = {abs(a.omega)} exceeds env.robot.max_turn_rate = {self.robot.max_turn_rate}")
        stop = self.actions["stop"]
        require(stop.v == 0 and stop.omega == 0, f"{prefix}.actions.stop", "must not move (v = omega = 0)")
        require(self.goal_radius > 0, f"{prefix}.goal_radius", "must be > 0")
        require(self.max_steps >= 1, f"{prefix}.max_steps", "must be >= 1")
        require(0 < self.max_chord_angle <= math.pi / 2, f"{prefix}.max_chord_angle", "must be in (0, pi/2]")

    def action_list(self) -> list[ActionSpec]:
        return [self.actions[n] for n in ACTION_NAMES]

"""``qann/PioneerNav-v0``: a simulated Pioneer 3 reaching a goal among unknown obstacles.

The platform of Xiao, Liao, Zhou, "Mobile Robot Path Planning Based on Q-ANN", section II: a
differential-drive robot with 8 front sonars (180 degree field of view), an encoder that gives
its position, and a known goal position.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..core.config import parse
from ..worlds import (
    CLEARANCE_MARGIN,
    GeneratorConfig,
    Task,
    World,
    WorldError,
    generate_world,
    load_world,
    world_problems,
)
from .config import ACTION_NAMES, STOP, EnvConfig
from .reward import RewardConfig, potential_terms, step_reward
from .robot import move
from .sonar import SonarArray
from .space import NearbyShapes, build_space

TWO_PI = 2.0 * math.pi


def wrap_angle(a: float) -> float:
    """Wrap to [-pi, pi)."""
    return (a + math.pi) % TWO_PI - math.pi


class PioneerNavEnv(gym.Env):
    """Goal reaching with a Pioneer 3 and its 8 front sonars, in a world of convex obstacles.

    ## Action Space

    ``Discrete(5)``, the paper's M = {m_f, m_l, m_r, m_o, m_s}. Each action runs a
    (v [m/s], omega [rad/s], duration [s]) from ``config.actions``; the defaults:

    | Num | Action  | v [m/s] | omega [rad/s] | duration [s] | effect                      |
    |-----|---------|---------|---------------|--------------|-----------------------------|
    | 0   | forward | 0.5     | 0             | 0.5          | 0.25 m straight ahead       |
    | 1   | left    | 0.15    | +pi/2         | 0.5          | 45 deg left on a short arc  |
    | 2   | right   | 0.15    | -pi/2         | 0.5          | 45 deg right on a short arc |
    | 3   | rotate  | 0       | +pi/2         | 2.0          | 180 deg in place            |
    | 4   | stop    | 0       | 0             | 0.5          | stays put                   |

    Stop is never needed to succeed: the stop rule (d_rg < ``goal_radius``) ends the episode
    whatever the action, so learners choose among the 4 motion actions (docs/design.md section 2).

    ## Observation Space

    ``Box(10, float32)``:

    | Num | Observation                                   | Min   | Max          | Unit |
    |-----|-----------------------------------------------|-------|--------------|------|
    | 0-7 | sonar ranges d_ro0..d_ro7 (#0 +90 deg ... #7 -90 deg) | 0.1 | 5.0      | m    |
    | 8   | distance to the goal d_rg                     | 0     | world diagonal | m  |
    | 9   | goal bearing theta_rg relative to the heading | -pi   | pi (excl.)   | rad  |

    Sonar ranges are measured from each transducer on the body rim, clipped to the sonar range,
    optionally with Gaussian noise (``sonar.noise_std``) and lost echoes (``sonar.dropout``: a
    reading reads max_range with that probability). theta_rg is positive when the goal is
    to the robot's left.

    ## Rewards

    Eq. (4)-(5) of the paper (``qann_pipeline.envs.reward``): r_t = R_{t+1} - R_t with
    R_t = -sum_i w_i d_roi + w_8 d_rg + w_9 |theta_rg| on the noise-free ranges, plus
    ``reward.collision`` on a collision and ``reward.goal`` on success. ``info`` carries the
    named parts: ``reward_obstacle``, ``reward_goal_distance``, ``reward_goal_bearing``,
    ``reward_terminal``, ``reward_time`` (``-reward.time_cost`` per second of the action).

    ## Starting State

    ``reset(seed=, options={"task": i})`` places the robot at task i's start and heading. Without
    ``task`` a task is drawn from the env's generator; a world with no tasks gets a random valid
    start and goal (clearance and reachability as in world files).

    ## Episode End

    Terminated on success (d_rg < ``goal_radius``: the stop rule m_s fires) or on a collision with
    an obstacle or wall (the robot stops at the contact). Truncated after ``max_steps`` steps.
    ``info``: ``is_success``, ``collision``, ``path_length`` [m] so far, ``steps``, the pose
    ``x``, ``y``, ``heading``, and the reward parts.

    ## Arguments

    ``gymnasium.make("qann/PioneerNav-v0", world=None, config=None, reward=None,
    generator=None, render_mode=None)``

    - ``world``: a ``qann-world/1`` file path, a :class:`~qann_pipeline.worlds.World`, or None:
      a world generated from the seed (a new one on every seeded reset).
    - ``config``: the ``env`` section (mapping or ``EnvConfig``); ``reward``: the ``reward``
      section; ``generator``: ``worlds.generator`` for generated worlds and sampled tasks.
    - ``render_mode``: ``"rgb_array"`` draws the world, robot, heading, sonar beams, goal and trail.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, world: World | str | Path | None = None, config: Any = None, reward: Any = None,
                 generator: Any = None, render_mode: str | None = None):
        self.cfg: EnvConfig = parse(EnvConfig, config, "env")
        self.reward_cfg: RewardConfig = parse(RewardConfig, reward, "reward")
        self.gen_cfg: GeneratorConfig = parse(GeneratorConfig, generator, "worlds.generator")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self.radius = self.cfg.robot.radius
        self.sonar = SonarArray(self.cfg.sonar, self.radius)
        self._actions = [(a.v, a.omega, a.duration) for a in self.cfg.action_list()]
        self._w = self.reward_cfg.w
        self._procedural = world is None
        if isinstance(world, (str, Path)):
            world = load_world(world, robot_radius=self.radius)
        elif isinstance(world, World):
            probs = world_problems(world, self.radius)
            if probs:
                raise WorldError("<world>", probs)
        elif world is not None:
            raise TypeError(f"world must be a path, a World or None, got {type(world).__name__}")
        size = world.size if world is not None else self.gen_cfg.size
        self._set_world(world)
        s = self.cfg.sonar
        diag = math.hypot(*size)
        self.observation_space = spaces.Box(
            low=np.array([s.min_range] * 8 + [0.0, -math.pi], dtype=np.float32),
            high=np.array([s.max_range] * 8 + [diag, math.pi], dtype=np.float32),
            dtype=np.float32,
        )
        self.action_space = spaces.Discrete(len(ACTION_NAMES))
        self._done = True

    # -- world and task ---------------------------------------------------------------------

    def _set_world(self, world: World | None) -> None:
        self.world = world
        self.space = build_space(world) if world is not None else None

    def _shapes(self):
        """What the moves query: the grid's nearby shapes (pymunk's per-shape queries), or the
        space itself where the sonar model keeps no grid."""
        bank = self.sonar.bank(self.space)
        if bank is None:
            return self.space
        if getattr(self, "_nearby", None) is None or self._nearby.bank is not bank:
            self._nearby = NearbyShapes(bank)
        return self._nearby

    def _sample_task(self) -> Task:
        from ..worlds.planners import VisibilityGraphPlanner

        rng = self.np_random
        need = self.radius + max(self.gen_cfg.start_clearance, CLEARANCE_MARGIN)
        w, h = self.world.size
        planner = None
        for _ in range(self.gen_cfg.max_attempts):
            pts = [(float(rng.uniform(need, w - need)), float(rng.uniform(need, h - need))) for _ in range(2)]
            if min(self.world.clearance(p) for p in pts) < need:
                continue
            if math.dist(*pts) < min(self.gen_cfg.min_start_goal_distance, 0.5 * math.hypot(w, h)):
                continue
            planner = planner or VisibilityGraphPlanner(self.world, self.radius)
            if planner.plan(pts[0], pts[1]).reachable:
                return Task(pts[0], float(rng.uniform(-math.pi, math.pi)), pts[1])
        raise RuntimeError(f"no reachable start and goal found in {self.gen_cfg.max_attempts} tries")

    # -- gymnasium API ----------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        if self._procedural and (seed is not None or self.world is None):
            self._set_world(generate_world(self.np_random, self.gen_cfg, self.radius, 1, 5))
        task_index = options.pop("task", None)
        if options:
            raise ValueError(f"unknown reset options {sorted(options)} (known: task)")
        tasks = self.world.tasks
        if task_index is not None:
            if isinstance(task_index, bool) or not isinstance(task_index, (int, np.integer)):
                raise ValueError(f"options['task'] must be an integer, got {task_index!r}")
            if not 0 <= task_index < len(tasks):
                raise ValueError(f"options['task'] = {task_index} out of range: the world has {len(tasks)} tasks")
            task = tasks[int(task_index)]
        elif tasks:
            task_index = int(self.np_random.integers(len(tasks)))
            task = tasks[task_index]
        else:
            task_index, task = -1, self._sample_task()
        self.task_index = int(task_index)
        self.task = task
        self.x, self.y = task.start
        self.heading = wrap_angle(task.heading)
        self.goal = task.goal
        self.steps = 0
        self.path_length = 0.0
        self.trail = [(self.x, self.y)]
        self._done = False
        obs, self._terms = self._observe()
        return obs, self._info(False, False, {})

    def _observe(self):
        ranges = self.sonar.read(self.space, self.x, self.y, self.heading)
        self.sonar_ranges = ranges
        dx, dy = self.goal[0] - self.x, self.goal[1] - self.y
        self.goal_distance = math.hypot(dx, dy)
        self.goal_bearing = wrap_angle(math.atan2(dy, dx) - self.heading)
        terms = potential_terms(self._w, ranges, self.goal_distance, self.goal_bearing)
        s = self.cfg.sonar
        if s.noise_std > 0 or s.dropout > 0:
            noisy = np.asarray(ranges)
            if s.noise_std > 0:
                noisy = np.clip(noisy + self.np_random.normal(0.0, s.noise_std, 8), s.min_range, s.max_range)
            if s.dropout > 0:  # a lost echo reads as nothing in range
                noisy = np.where(self.np_random.random(8) < s.dropout, s.max_range, noisy)
            obs = np.empty(10, dtype=np.float32)
            obs[:8] = noisy
            obs[8] = self.goal_distance
            obs[9] = self.goal_bearing
        else:
            obs = np.array(ranges + [self.goal_distance, self.goal_bearing], dtype=np.float32)
        return obs, terms

    def _info(self, success: bool, collision: bool, terms: dict) -> dict:
        info = {
            "is_success": success,
            "collision": collision,
            "path_length": self.path_length,
            "steps": self.steps,
            "x": self.x,
            "y": self.y,
            "heading": self.heading,
            "task": self.task_index,
        }
        info.update(terms)
        return info

    def step(self, action):
        if self._done:
            raise RuntimeError("step() called after the episode ended: call reset() first")
        if not (isinstance(action, (int, np.integer)) and not isinstance(action, bool)):
            if isinstance(action, np.ndarray) and action.shape == () and np.issubdtype(action.dtype, np.integer):
                action = int(action)
            else:
                raise ValueError(f"action must be an integer in [0, 5), got {action!r}")
        if not 0 <= action < 5:
            raise ValueError(f"action must be an integer in [0, 5), got {action!r}")
        v, omega, duration = self._actions[action]
        collided = False
        if action != STOP:
            res = move(self._shapes(), self.radius, self.x, self.y, self.heading, v, omega, duration,
                       self.cfg.max_chord_angle)
            self.x, self.y, self.heading = res.x, res.y, wrap_angle(res.heading)
            self.path_length += abs(v) * duration * res.fraction
            collided = res.collided
            self.trail.append((self.x, self.y))
        self.steps += 1
        before = self._terms
        obs, self._terms = self._observe()
        success = (not collided) and self.goal_distance < self.cfg.goal_radius  # the stop rule (m_s)
        reward, terms = step_reward(self.reward_cfg, before, self._terms, collided, success, duration)
        terminated = success or collided
        truncated = (not terminated) and self.steps >= self.cfg.max_steps
        self._done = terminated or truncated
        return obs, reward, terminated, truncated, self._info(success, collided, terms)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from .render import render_state

        return render_state(self)


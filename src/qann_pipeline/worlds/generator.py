"""A seeded generator of valid random worlds (``worlds.generator`` in conf/worlds/)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.config import check_range, require
from ..core.errors import QannError
from .model import CLEARANCE_MARGIN, Circle, Obstacle, Polygon, Rect, Task, World


@dataclass(frozen=True)
class ShapeMix:
    rect: float = 1.0  # relative weight of rectangles
    circle: float = 1.0  # relative weight of circles
    polygon: float = 1.0  # relative weight of random convex polygons

    def check(self, prefix: str) -> None:
        for k in ("rect", "circle", "polygon"):
            require(getattr(self, k) >= 0, f"{prefix}.{k}", "weights must be >= 0")
        require(self.rect + self.circle + self.polygon > 0, prefix, "at least one weight must be > 0")


@dataclass(frozen=True)
class GeneratorConfig:
    """How one random world looks (``worlds.generator`` in conf/worlds/)."""

    size: tuple[float, float] = (10.0, 10.0)  # [m] width, height
    n_obstacles: tuple[int, int] = (10, 16)  # inclusive range
    shape_mix: ShapeMix = ShapeMix()
    rect_side: tuple[float, float] = (0.4, 2.0)  # [m] each side uniform in range
    circle_radius: tuple[float, float] = (0.25, 0.8)  # [m]
    polygon_radius: tuple[float, float] = (0.4, 1.0)  # [m] circumradius of the random polygon
    polygon_vertices: tuple[int, int] = (3, 7)  # inclusive range
    min_start_goal_distance: float = 4.0  # [m] straight-line distance between start and goal
    start_clearance: float = 0.15  # [m] beyond the robot radius, for generated starts and goals
    max_attempts: int = 200  # worlds tried (and points tried per task) before giving up

    def check(self, prefix: str) -> None:
        require(self.size[0] > 0 and self.size[1] > 0, f"{prefix}.size", "must be positive")
        check_range(self.n_obstacles, f"{prefix}.n_obstacles", 0)
        check_range(self.rect_side, f"{prefix}.rect_side", 1e-6)
        check_range(self.circle_radius, f"{prefix}.circle_radius", 1e-6)
        check_range(self.polygon_radius, f"{prefix}.polygon_radius", 1e-6)
        check_range(self.polygon_vertices, f"{prefix}.polygon_vertices", 3)
        require(self.min_start_goal_distance >= 0, f"{prefix}.min_start_goal_distance", "must be >= 0")
        require(self.min_start_goal_distance < math.hypot(*self.size), f"{prefix}.min_start_goal_distance",
                "exceeds the world's diagonal")
        require(self.start_clearance >= 0, f"{prefix}.start_clearance", "must be >= 0")
        require(self.max_attempts >= 1, f"{prefix}.max_attempts", "must be >= 1")


class GenerationError(QannError, RuntimeError):
    """No valid world within the attempt budget."""


def _random_obstacle(rng: np.random.Generator, cfg: GeneratorConfig) -> Obstacle:
    w, h = cfg.size
    mix = np.array([cfg.shape_mix.rect, cfg.shape_mix.circle, cfg.shape_mix.polygon])
    kind = rng.choice(3, p=mix / mix.sum())
    center = (float(rng.uniform(0, w)), float(rng.uniform(0, h)))
    if kind == 0:
        size = (float(rng.uniform(*cfg.rect_side)), float(rng.uniform(*cfg.rect_side)))
        return Rect(center, size, float(rng.uniform(-math.pi / 2, math.pi / 2)))
    if kind == 1:
        return Circle(center, float(rng.uniform(*cfg.circle_radius)))
    n = int(rng.integers(cfg.polygon_vertices[0], cfg.polygon_vertices[1] + 1))
    radius = float(rng.uniform(*cfg.polygon_radius))
    # Points on a circle at sorted angles are convex; a minimum gap keeps them non-degenerate.
    while True:
        ang = np.sort(rng.uniform(0, 2 * math.pi, n))
        gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * math.pi]))
        if gaps.min() > 0.3 * (2 * math.pi / n) and gaps.max() < math.pi:
            break
    pts = tuple((center[0] + radius * math.cos(a), center[1] + radius * math.sin(a)) for a in ang)
    return Polygon(pts)


def _free_point(rng, world: World, need: float, tries: int):
    w, h = world.size
    for _ in range(tries):
        p = (float(rng.uniform(need, w - need)), float(rng.uniform(need, h - need)))
        if world.clearance(p) >= need:
            return p
    return None


def generate_world(rng: np.random.Generator, cfg: GeneratorConfig, robot_radius: float,
                   n_goals: int, starts_per_goal: int) -> World:
    """A valid random world with ``n_goals * starts_per_goal`` tasks (``starts_per_goal``
    starts sharing each goal). Retries up to ``cfg.max_attempts`` worlds, then raises
    :class:`GenerationError`. All randomness comes from ``rng``."""
    from .planners import VisibilityGraphPlanner

    need = robot_radius + max(cfg.start_clearance, CLEARANCE_MARGIN)
    for _attempt in range(cfg.max_attempts):
        n_obs = int(rng.integers(cfg.n_obstacles[0], cfg.n_obstacles[1] + 1))
        world = World(cfg.size, tuple(_random_obstacle(rng, cfg) for _ in range(n_obs)))
        planner = VisibilityGraphPlanner(world, robot_radius)
        tasks: list[Task] = []
        for _g in range(n_goals):
            goal = _free_point(rng, world, need, cfg.max_attempts)
            if goal is None:
                break
            for _s in range(starts_per_goal):
                for _try in range(cfg.max_attempts):
                    start = _free_point(rng, world, need, cfg.max_attempts)
                    if start is None:
                        break
                    if math.dist(start, goal) < cfg.min_start_goal_distance:
                        continue
                    if planner.plan(start, goal).reachable:
                        tasks.append(Task(start, float(rng.uniform(-math.pi, math.pi)), goal))
                        break
                else:
                    break
        if len(tasks) == n_goals * starts_per_goal:
            return World(world.size, world.obstacles, tuple(tasks))
    raise GenerationError(
        f"no valid world in {cfg.max_attempts} attempts (size {list(cfg.size)}, obstacles "
        f"{list(cfg.n_obstacles)}, min start-goal distance {cfg.min_start_goal_distance} m): "
        "fewer or smaller obstacles, or a shorter min_start_goal_distance, would help"
    )

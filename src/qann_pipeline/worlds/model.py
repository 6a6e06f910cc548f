"""The world model: a rectangle with walls on its border, convex obstacles and navigation tasks.

Metres and radians, origin at the lower-left corner (docs/design.md section 4). The file format is
:mod:`.fileformat`, the generator :mod:`.generator`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from numbers import Real

import numpy as np

from ..core.config import ConfigError
from . import geometry

SCHEMA = "qann-world/1"  # the file format's name, written into every world file (see .fileformat)
# [m] beyond the robot radius. Twice the planner's largest corner bulge, so that a start or goal
# that passes this check is never inside the planner's (slightly larger) inflated obstacles.
CLEARANCE_MARGIN = 0.02
DEFAULT_ROBOT_RADIUS = 0.25  # [m] the Pioneer 3: env.robot.radius's default (RobotConfig's, a test checks)
RADIUS_KEY = "env.robot.radius (--robot-radius)"  # where a robot radius comes from, for its errors


def check_robot_radius(radius: float, max_size: float = math.inf) -> float:
    """``radius`` [m] as a float when it is a finite number in (0, ``max_size`` / 2), else a
    one-line :class:`~..config.ConfigError` naming the key and the option. NaN or inf would reach
    the planner's compiled kernels (a crash), a radius <= 0 passes every clearance check, and a
    robot of ``max_size`` / 2 or more fits in no world whose sides are at most ``max_size`` [m]
    (``worlds.limits.max_size``)."""
    if isinstance(radius, bool) or not isinstance(radius, Real):
        raise ConfigError(f"{RADIUS_KEY}: expected a number [m], got {type(radius).__name__}")
    r = float(radius)
    if not (math.isfinite(r) and r > 0):
        raise ConfigError(f"{RADIUS_KEY}: must be a finite number > 0 [m], got {r:g}")
    if r >= max_size / 2:
        raise ConfigError(f"{RADIUS_KEY}: {r:g} m fits in no world within worlds.limits.max_size "
                          f"({max_size:g} m): must be < {max_size / 2:g} m")
    return r


@dataclass(frozen=True)
class Rect:
    center: tuple[float, float]
    size: tuple[float, float]  # [m] width, height
    angle: float = 0.0  # [rad] counter-clockwise
    type: str = field(default="rect", init=False)

    def vertices(self) -> np.ndarray:
        return geometry.rect_vertices(self.center, self.size, self.angle)

    def signed_distance(self, point) -> float:
        return geometry.polygon_signed_distance(point, self.vertices())

    def to_json(self) -> dict:
        return {"type": "rect", "center": list(self.center), "size": list(self.size), "angle": self.angle}


@dataclass(frozen=True)
class Circle:
    center: tuple[float, float]
    radius: float  # [m]
    type: str = field(default="circle", init=False)

    def signed_distance(self, point) -> float:
        return geometry.circle_signed_distance(point, self.center, self.radius)

    def to_json(self) -> dict:
        return {"type": "circle", "center": list(self.center), "radius": self.radius}


@dataclass(frozen=True)
class Polygon:
    points: tuple[tuple[float, float], ...]  # convex, either orientation
    type: str = field(default="polygon", init=False)

    def vertices(self) -> np.ndarray:
        return geometry.as_ccw(np.array(self.points, dtype=float))

    def signed_distance(self, point) -> float:
        return geometry.polygon_signed_distance(point, self.vertices())

    def to_json(self) -> dict:
        return {"type": "polygon", "vertices": [list(p) for p in self.points]}


Obstacle = Rect | Circle | Polygon


@dataclass(frozen=True)
class Task:
    start: tuple[float, float]  # [m] robot centre
    heading: float  # [rad] counter-clockwise from +x
    goal: tuple[float, float]  # [m]

    def to_json(self) -> dict:
        return {"start": list(self.start), "heading": self.heading, "goal": list(self.goal)}


@dataclass(frozen=True)
class World:
    size: tuple[float, float]
    obstacles: tuple[Obstacle, ...] = ()
    tasks: tuple[Task, ...] = ()
    # [m] where the world's lower-left corner lies in the frame of the map it came from (a ROS
    # map's `origin`, kept by `qann world import`); every coordinate of the world is relative to it
    origin: tuple[float, float] = (0.0, 0.0)

    def to_json(self) -> dict:
        out = {
            "schema": SCHEMA,
            "size": list(self.size),
            "obstacles": [o.to_json() for o in self.obstacles],
            "tasks": [t.to_json() for t in self.tasks],
        }
        if tuple(self.origin) != (0.0, 0.0):  # generated worlds' files stay as they were
            out["origin"] = list(self.origin)
        return out

    def clearance(self, point) -> float:
        """Distance [m] from ``point`` to the nearest obstacle or wall (negative inside)."""
        d = geometry.box_clearance(point, self.size)
        for ob in self.obstacles:
            d = min(d, ob.signed_distance(point))
        return d


def task_cycle(worlds) -> list[tuple[int, int]]:
    """(world, task) pairs with the worlds interleaved and each world's tasks cycled until the
    largest world's are all used: one pass over the training tasks that favours no world."""
    n = max(len(w.tasks) for w in worlds)
    return [(k, i % len(w.tasks)) for i in range(n) for k, w in enumerate(worlds)]

"""Worlds: the ``qann-world/1`` file format (DESIGN.md section 4), its validation, and a seeded
generator of valid worlds.

A world is a rectangle ``size = [width, height]`` [m] with walls on its border, origin at the
lower-left corner, convex obstacles (``rect``, ``circle``, ``polygon``) and navigation tasks
(``start``, ``heading`` [rad], ``goal``). Users write their own maps in this format, so every
problem is reported with the file and the field (``tasks[2].goal: ...``).

A world is valid when every start and goal lies inside the world and clear of every obstacle and
wall by at least the robot radius plus :data:`CLEARANCE_MARGIN`, and every goal is reachable
from its start (proved by :mod:`qann_pipeline.planners`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import geometry
from .config import check_range, from_mapping, require
from .io import atomic_write_text

SCHEMA = "qann-world/1"
# [m] beyond the robot radius. Twice the planner's largest corner bulge, so that a start or goal
# that passes this check is never inside the planner's (slightly larger) inflated obstacles.
CLEARANCE_MARGIN = 0.02
DEFAULT_ROBOT_RADIUS = 0.25  # [m] Pioneer 3 (conf/env/default.yaml: env.robot.radius)


class WorldError(ValueError):
    """A world file or world object is invalid. ``problems`` holds one ``(field, message)``
    pair per problem; ``source`` names the file."""

    def __init__(self, source: str, problems: list[tuple[str, str]]):
        self.source = source
        self.problems = problems
        super().__init__("\n".join(f"{source}: {f}: {m}" if f else f"{source}: {m}" for f, m in problems))


# -- the world model ------------------------------------------------------------------------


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

    def to_json(self) -> dict:
        return {
            "schema": SCHEMA,
            "size": list(self.size),
            "obstacles": [o.to_json() for o in self.obstacles],
            "tasks": [t.to_json() for t in self.tasks],
        }

    def clearance(self, point) -> float:
        """Distance [m] from ``point`` to the nearest obstacle or wall (negative inside)."""
        d = geometry.box_clearance(point, self.size)
        for ob in self.obstacles:
            d = min(d, ob.signed_distance(point))
        return d


# -- parsing ----------------------------------------------------------------------------------


class _Problems:
    def __init__(self) -> None:
        self.items: list[tuple[str, str]] = []

    def add(self, fld: str, msg: str) -> None:
        self.items.append((fld, msg))


def _number(value: Any, fld: str, probs: _Problems, positive: bool = False) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        probs.add(fld, f"expected a number, got {type(value).__name__} {json.dumps(value)[:40]}")
        return None
    if not math.isfinite(value):
        probs.add(fld, f"must be finite, got {value}")
        return None
    if positive and value <= 0:
        probs.add(fld, f"must be positive, got {value}")
        return None
    return float(value)


def _point(value: Any, fld: str, probs: _Problems, positive: bool = False) -> tuple[float, float] | None:
    if not isinstance(value, list) or len(value) != 2:
        probs.add(fld, f"expected a list of 2 numbers, got {json.dumps(value)[:60]}")
        return None
    x = _number(value[0], f"{fld}[0]", probs, positive)
    y = _number(value[1], f"{fld}[1]", probs, positive)
    return None if x is None or y is None else (x, y)


def _keys(obj: dict, fld: str, required: set[str], optional: set[str], probs: _Problems) -> bool:
    ok = True
    for k in sorted(set(obj) - required - optional):
        probs.add(f"{fld}.{k}" if fld else k, f"unknown key (allowed: {', '.join(sorted(required | optional))})")
        ok = False
    for k in sorted(required - set(obj)):
        probs.add(f"{fld}.{k}" if fld else k, "missing")
        ok = False
    return ok


def _obstacle(obj: Any, fld: str, probs: _Problems) -> Obstacle | None:
    if not isinstance(obj, dict):
        probs.add(fld, f"expected an object, got {type(obj).__name__}")
        return None
    kind = obj.get("type")
    if kind == "rect":
        if not _keys(obj, fld, {"type", "center", "size"}, {"angle"}, probs):
            return None
        c = _point(obj["center"], f"{fld}.center", probs)
        s = _point(obj["size"], f"{fld}.size", probs, positive=True)
        a = _number(obj.get("angle", 0.0), f"{fld}.angle", probs)
        return None if c is None or s is None or a is None else Rect(c, s, a)
    if kind == "circle":
        if not _keys(obj, fld, {"type", "center", "radius"}, set(), probs):
            return None
        c = _point(obj["center"], f"{fld}.center", probs)
        r = _number(obj["radius"], f"{fld}.radius", probs, positive=True)
        return None if c is None or r is None else Circle(c, r)
    if kind == "polygon":
        if not _keys(obj, fld, {"type", "vertices"}, set(), probs):
            return None
        verts = obj["vertices"]
        if not isinstance(verts, list):
            probs.add(f"{fld}.vertices", f"expected a list of [x, y] points, got {type(verts).__name__}")
            return None
        pts = [_point(v, f"{fld}.vertices[{i}]", probs) for i, v in enumerate(verts)]
        if any(p is None for p in pts):
            return None
        reason = geometry.convexity_problem(np.array(pts, dtype=float).reshape(-1, 2))
        if reason:
            probs.add(f"{fld}.vertices", f"polygon {reason}")
            return None
        return Polygon(tuple(pts))
    if "type" not in obj:
        probs.add(f"{fld}.type", "missing (one of rect, circle, polygon)")
    else:
        probs.add(f"{fld}.type", f"unknown obstacle type {json.dumps(kind)} (one of rect, circle, polygon)")
    return None


def _task(obj: Any, fld: str, probs: _Problems) -> Task | None:
    if not isinstance(obj, dict):
        probs.add(fld, f"expected an object, got {type(obj).__name__}")
        return None
    if not _keys(obj, fld, {"start", "goal"}, {"heading"}, probs):
        return None
    s = _point(obj["start"], f"{fld}.start", probs)
    g = _point(obj["goal"], f"{fld}.goal", probs)
    h = _number(obj.get("heading", 0.0), f"{fld}.heading", probs)
    return None if s is None or g is None or h is None else Task(s, h, g)


def parse_world(data: Any, probs: _Problems) -> World | None:
    """Structure and types only; :func:`world_problems` adds the geometric checks."""
    if not isinstance(data, dict):
        probs.add("", f"expected a JSON object at the top level, got {type(data).__name__}")
        return None
    _keys(data, "", {"schema", "size", "obstacles"}, {"tasks"}, probs)
    if "schema" in data and data["schema"] != SCHEMA:
        probs.add("schema", f"expected {json.dumps(SCHEMA)}, got {json.dumps(data['schema'])[:40]}")
    size = _point(data["size"], "size", probs, positive=True) if "size" in data else None
    obstacles: list[Obstacle] = []
    raw_obs = data.get("obstacles", [])
    if not isinstance(raw_obs, list):
        probs.add("obstacles", f"expected a list, got {type(raw_obs).__name__}")
        raw_obs = []
    for i, o in enumerate(raw_obs):
        ob = _obstacle(o, f"obstacles[{i}]", probs)
        if ob is not None:
            obstacles.append(ob)
    tasks: list[Task] = []
    raw_tasks = data.get("tasks", [])
    if not isinstance(raw_tasks, list):
        probs.add("tasks", f"expected a list, got {type(raw_tasks).__name__}")
        raw_tasks = []
    for i, t in enumerate(raw_tasks):
        task = _task(t, f"tasks[{i}]", probs)
        if task is not None:
            tasks.append(task)
    if probs.items or size is None:
        return None
    return World(size, tuple(obstacles), tuple(tasks))


def world_problems(world: World, robot_radius: float = DEFAULT_ROBOT_RADIUS,
                   check_reachable: bool = True) -> list[tuple[str, str]]:
    """Geometric problems of a structurally valid world: clearance and reachability."""
    probs: list[tuple[str, str]] = []
    need = robot_radius + CLEARANCE_MARGIN
    planner = None
    for i, task in enumerate(world.tasks):
        bad = False
        for name, p in (("start", task.start), ("goal", task.goal)):
            fld = f"tasks[{i}].{name}"
            w, h = world.size
            if not (0 < p[0] < w and 0 < p[1] < h):
                probs.append((fld, f"{list(p)} lies outside the world [0, {w}] x [0, {h}]"))
                bad = True
                continue
            inside = [k for k, ob in enumerate(world.obstacles) if ob.signed_distance(p) < 0]
            if inside:
                probs.append((fld, f"{list(p)} lies inside obstacles[{inside[0]}]"))
                bad = True
                continue
            c = world.clearance(p)
            if c < need:
                probs.append((fld, f"{list(p)} has clearance {c:.3f} m; the robot needs "
                                   f"{need:.3f} m (radius {robot_radius} + margin {CLEARANCE_MARGIN})"))
                bad = True
        if bad or not check_reachable:
            continue
        if planner is None:
            from .planners import VisibilityGraphPlanner

            planner = VisibilityGraphPlanner(world, robot_radius)
        if not planner.plan(task.start, task.goal).reachable:
            probs.append((f"tasks[{i}].goal", f"{list(task.goal)} is unreachable from start "
                                              f"{list(task.start)} for a robot of radius {robot_radius} m"))
    return probs


def world_from_json(data: Any, source: str = "<world>", robot_radius: float = DEFAULT_ROBOT_RADIUS,
                    check_reachable: bool = True) -> World:
    """Parse and validate; raise :class:`WorldError` listing every problem."""
    probs = _Problems()
    world = parse_world(data, probs)
    if world is None:
        raise WorldError(source, probs.items or [("", "invalid world")])
    geo = world_problems(world, robot_radius, check_reachable)
    if geo:
        raise WorldError(source, geo)
    return world


def load_world(path: str | Path, robot_radius: float = DEFAULT_ROBOT_RADIUS,
               check_reachable: bool = True) -> World:
    """Read and validate a world file; errors name the file and the field."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise WorldError(str(path), [("", "no such file")]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise WorldError(str(path), [("", f"cannot read: {exc}")]) from None
    if not text.strip():
        raise WorldError(str(path), [("", "empty file")])
    try:
        data = json.loads(text, parse_constant=lambda c: float(c))
    except json.JSONDecodeError as exc:
        raise WorldError(str(path), [("", f"invalid JSON (truncated?): {exc.msg} at line {exc.lineno} "
                                          f"column {exc.colno}")]) from None
    return world_from_json(data, str(path), robot_radius, check_reachable)


def save_world(world: World, path: str | Path) -> None:
    """Write atomically (a reader never sees half a file)."""
    atomic_write_text(path, json.dumps(world.to_json(), indent=1, allow_nan=False) + "\n")


def task_cycle(worlds) -> list[tuple[int, int]]:
    """(world, task) pairs with the worlds interleaved and each world's tasks cycled until the
    largest world's are all used: one pass over the training tasks that favours no world."""
    n = max(len(w.tasks) for w in worlds)
    return [(k, i % len(w.tasks)) for i in range(n) for k, w in enumerate(worlds)]


def world_files(paths: Iterable[str | Path]) -> list[Path]:
    """Expand folders into their ``*.json`` files (sorted); keep files as given."""
    out: list[Path] = []
    for p in map(Path, paths):
        out.extend(sorted(p.glob("*.json")) if p.is_dir() else [p])
    return out


# -- generation -------------------------------------------------------------------------------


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


class GenerationError(RuntimeError):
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


def generator_config(data: Any, prefix: str = "worlds.generator") -> GeneratorConfig:
    return from_mapping(GeneratorConfig, data, prefix)


@dataclass(frozen=True)
class SplitConfig:
    n_worlds: int  # worlds in this split
    goals_per_world: int  # distinct goals in each world
    starts_per_goal: int  # start points per goal: tasks = goals x starts

    def check(self, prefix: str) -> None:
        for k in ("n_worlds", "goals_per_world", "starts_per_goal"):
            require(getattr(self, k) >= 1, f"{prefix}.{k}", f"must be >= 1, got {getattr(self, k)}")


@dataclass(frozen=True)
class WorldsConfig:
    """The ``worlds`` section: the seed, the two splits and the generator."""

    seed: int = 0  # base seed; split k, world i uses default_rng([seed, k, i])
    train: SplitConfig = SplitConfig(5, 1, 10)
    unseen: SplitConfig = SplitConfig(100, 5, 1)
    generator: GeneratorConfig = GeneratorConfig()

    def check(self, prefix: str) -> None:
        require(self.seed >= 0, f"{prefix}.seed", "must be >= 0")


SPLITS = ("train", "unseen")


def worlds_config(data: Any = None, prefix: str = "worlds") -> WorldsConfig:
    return from_mapping(WorldsConfig, data, prefix)


def split_rng(seed: int, split: str, index: int) -> np.random.Generator:
    """The generator of world ``index`` of ``split``: streams of the two splits never meet."""
    return np.random.default_rng([seed, SPLITS.index(split), index])


def generate_split(cfg: WorldsConfig, split: str, robot_radius: float, progress: bool = False) -> list[World]:
    spl: SplitConfig = getattr(cfg, split)
    it = range(spl.n_worlds)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc=f"{split} worlds", unit="world")
    return [
        generate_world(split_rng(cfg.seed, split, i), cfg.generator, robot_radius, spl.goals_per_world,
                       spl.starts_per_goal)
        for i in it
    ]

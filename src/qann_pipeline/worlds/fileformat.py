"""The ``qann-world/1`` file format (DESIGN.md section 4) and its validation.

Users write their own maps in this format, so every problem is reported with the file and the
field (``tasks[2].goal: ...``). A world is valid when every start and goal lies inside the world
and clear of every obstacle and wall by at least the robot radius plus
:data:`~.model.CLEARANCE_MARGIN`, and every goal is reachable from its start (proved by
:mod:`qann_pipeline.planners`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import geometry
from ..config import require
from ..errors import QannError
from ..io import atomic_write_text
from .model import (
    CLEARANCE_MARGIN,
    DEFAULT_ROBOT_RADIUS,
    Circle,
    Obstacle,
    Polygon,
    Rect,
    Task,
    World,
)

SCHEMA = "qann-world/1"


@dataclass(frozen=True)
class WorldLimits:
    """``worlds.limits``: the largest world a file may describe. A file over a limit is refused
    with one line naming the field and the limit before it is parsed further, planned or
    simulated, so that no input makes the process exhaust memory. Defaults are generous: the
    pipeline's own worlds are 10 m rooms with 16 obstacles; ``qann bench planner`` plans 2,000
    obstacles on 100 x 100 m in seconds."""

    max_obstacles: int = 20_000  # obstacles in one world
    max_polygon_vertices: int = 256  # vertices of one polygon obstacle
    max_size: float = 1000.0  # [m] the world's width and height, and a circle's radius or a rect's side
    max_tasks: int = 10_000  # tasks in one world
    max_file_mb: float = 100.0  # [MB] a world file's size, checked before it is read
    max_map_pixels: int = 64_000_000  # pixels of a ROS map's image (qann world import), checked on its header

    def check(self, prefix: str) -> None:
        for name in ("max_obstacles", "max_polygon_vertices", "max_tasks"):
            require(getattr(self, name) >= 1, f"{prefix}.{name}", "must be >= 1")
        require(self.max_polygon_vertices >= 3, f"{prefix}.max_polygon_vertices", "must be >= 3")
        require(self.max_size > 0, f"{prefix}.max_size", "must be > 0")
        require(self.max_file_mb > 0, f"{prefix}.max_file_mb", "must be > 0")
        require(self.max_map_pixels >= 1, f"{prefix}.max_map_pixels", "must be >= 1")


DEFAULT_LIMITS = WorldLimits()


def _num_text(v: float) -> str:
    return f"{int(v):,}" if float(v).is_integer() and abs(v) < 1e15 else f"{v:,g}"


def _over(what: str, count: float, limit: float, key: str, unit: str = "") -> str:
    return f"{_num_text(count)}{unit} {what}, over the limit of {_num_text(limit)}{unit} (worlds.limits.{key})"


def _far(point, fld: str, probs: "_Problems", limits: WorldLimits) -> bool:
    """A coordinate beyond 2 x ``max_size`` from the origin: refused (it would only be far
    outside any world the limits allow)."""
    bound = 2.0 * limits.max_size
    for k, v in enumerate(point):
        if abs(v) > bound:
            probs.add(f"{fld}[{k}]", f"coordinate {_num_text(v)} m is beyond +-{_num_text(bound)} m "
                                     "(2 x worlds.limits.max_size)")
            return True
    return False


class WorldError(QannError, ValueError):
    """A world file or world object is invalid. ``problems`` holds one ``(field, message)``
    pair per problem; ``source`` names the file."""

    def __init__(self, source: str, problems: list[tuple[str, str]]):
        self.source = source
        self.problems = problems
        super().__init__("\n".join(f"{source}: {f}: {m}" if f else f"{source}: {m}" for f, m in problems))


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


def _obstacle(obj: Any, fld: str, probs: _Problems, limits: WorldLimits = DEFAULT_LIMITS) -> Obstacle | None:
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
        if s is not None and max(s) > limits.max_size:
            probs.add(f"{fld}.size", _over("side", max(s), limits.max_size, "max_size", " m"))
            return None
        if c is not None and _far(c, f"{fld}.center", probs, limits):
            return None
        return None if c is None or s is None or a is None else Rect(c, s, a)
    if kind == "circle":
        if not _keys(obj, fld, {"type", "center", "radius"}, set(), probs):
            return None
        c = _point(obj["center"], f"{fld}.center", probs)
        r = _number(obj["radius"], f"{fld}.radius", probs, positive=True)
        if r is not None and r > limits.max_size:
            probs.add(f"{fld}.radius", _over("radius", r, limits.max_size, "max_size", " m"))
            return None
        if c is not None and _far(c, f"{fld}.center", probs, limits):
            return None
        return None if c is None or r is None else Circle(c, r)
    if kind == "polygon":
        if not _keys(obj, fld, {"type", "vertices"}, set(), probs):
            return None
        verts = obj["vertices"]
        if not isinstance(verts, list):
            probs.add(f"{fld}.vertices", f"expected a list of [x, y] points, got {type(verts).__name__}")
            return None
        if len(verts) > limits.max_polygon_vertices:
            probs.add(f"{fld}.vertices", _over("vertices", len(verts), limits.max_polygon_vertices,
                                               "max_polygon_vertices"))
            return None
        pts = [_point(v, f"{fld}.vertices[{i}]", probs) for i, v in enumerate(verts)]
        if any(p is None for p in pts):
            return None
        if any(_far(p, f"{fld}.vertices[{i}]", probs, limits) for i, p in enumerate(pts)):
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


def _limit_problems(data: dict, limits: WorldLimits) -> list[tuple[str, str]]:
    """The counts over a limit, read before anything is parsed."""
    out = []
    for key, what, limit in (("obstacles", "obstacles", "max_obstacles"), ("tasks", "tasks", "max_tasks")):
        items = data.get(key)
        if isinstance(items, list) and len(items) > getattr(limits, limit):
            out.append((key, _over(what, len(items), getattr(limits, limit), limit)))
    size = data.get("size")
    if isinstance(size, list):
        big = [v for v in size if _is_num(v) and v > limits.max_size]
        if big:
            out.append(("size", _over("side", max(big), limits.max_size, "max_size", " m")))
    return out


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def parse_world(data: Any, probs: _Problems, limits: WorldLimits = DEFAULT_LIMITS) -> World | None:
    """Structure and types only; :func:`world_problems` adds the geometric checks. A world over
    ``limits`` is refused on its counts alone (the problems say which limit)."""
    if not isinstance(data, dict):
        probs.add("", f"expected a JSON object at the top level, got {type(data).__name__}")
        return None
    over = _limit_problems(data, limits)
    if over:
        for fld, msg in over:
            probs.add(fld, msg)
        return None
    _keys(data, "", {"schema", "size", "obstacles"}, {"tasks", "origin"}, probs)
    if "schema" in data and data["schema"] != SCHEMA:
        probs.add("schema", f"expected {json.dumps(SCHEMA)}, got {json.dumps(data['schema'])[:40]}")
    size = _point(data["size"], "size", probs, positive=True) if "size" in data else None
    obstacles: list[Obstacle] = []
    raw_obs = data.get("obstacles", [])
    if not isinstance(raw_obs, list):
        probs.add("obstacles", f"expected a list, got {type(raw_obs).__name__}")
        raw_obs = []
    for i, o in enumerate(raw_obs):
        ob = _obstacle(o, f"obstacles[{i}]", probs, limits)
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
    origin = _point(data["origin"], "origin", probs) if "origin" in data else (0.0, 0.0)
    if probs.items or size is None or origin is None:
        return None
    return World(size, tuple(obstacles), tuple(tasks), origin)


def _bounding_boxes(obstacles) -> np.ndarray:
    """(n, 4) [x0, y0, x1, y1] of each obstacle."""
    out = np.zeros((len(obstacles), 4))
    for k, ob in enumerate(obstacles):
        if ob.type == "circle":
            (cx, cy), r = ob.center, ob.radius
            out[k] = (cx - r, cy - r, cx + r, cy + r)
        else:
            v = ob.vertices()
            out[k] = (*v.min(axis=0), *v.max(axis=0))
    return out


def world_problems(world: World, robot_radius: float = DEFAULT_ROBOT_RADIUS,
                   check_reachable: bool = True) -> list[tuple[str, str]]:
    """Geometric problems of a structurally valid world: clearance and reachability."""
    probs: list[tuple[str, str]] = []
    need = robot_radius + CLEARANCE_MARGIN
    planner = None
    boxes = _bounding_boxes(world.obstacles)
    for i, task in enumerate(world.tasks):
        bad = False
        for name, p in (("start", task.start), ("goal", task.goal)):
            fld = f"tasks[{i}].{name}"
            w, h = world.size
            if not (0 < p[0] < w and 0 < p[1] < h):
                probs.append((fld, f"{list(p)} lies outside the world [0, {w}] x [0, {h}]"))
                bad = True
                continue
            # Only an obstacle whose bounding box lies within `need` of p can contain p or come
            # nearer than `need`: the exact distances of those decide (in index order, as before).
            near = np.flatnonzero((boxes[:, 0] - need <= p[0]) & (p[0] <= boxes[:, 2] + need)
                                  & (boxes[:, 1] - need <= p[1]) & (p[1] <= boxes[:, 3] + need)).tolist()
            dist = [world.obstacles[k].signed_distance(p) for k in near]
            inside = [k for k, d in zip(near, dist) if d < 0]
            if inside:
                probs.append((fld, f"{list(p)} lies inside obstacles[{inside[0]}]"))
                bad = True
                continue
            c = min([geometry.box_clearance(p, world.size), *dist])
            if c < need:
                probs.append((fld, f"{list(p)} has clearance {c:.3f} m; the robot needs "
                                   f"{need:.3f} m (radius {robot_radius} + margin {CLEARANCE_MARGIN})"))
                bad = True
        if bad or not check_reachable:
            continue
        if planner is None:
            from ..planners import VisibilityGraphPlanner

            planner = VisibilityGraphPlanner(world, robot_radius)
        if not planner.plan(task.start, task.goal).reachable:
            probs.append((f"tasks[{i}].goal", f"{list(task.goal)} is unreachable from start "
                                              f"{list(task.start)} for a robot of radius {robot_radius} m"))
    return probs


def world_from_json(data: Any, source: str = "<world>", robot_radius: float = DEFAULT_ROBOT_RADIUS,
                    check_reachable: bool = True, limits: WorldLimits = DEFAULT_LIMITS) -> World:
    """Parse and validate; raise :class:`WorldError` listing every problem."""
    probs = _Problems()
    world = parse_world(data, probs, limits)
    if world is None:
        raise WorldError(source, probs.items or [("", "invalid world")])
    geo = world_problems(world, robot_radius, check_reachable)
    if geo:
        raise WorldError(source, geo)
    return world


def load_world(path: str | Path, robot_radius: float = DEFAULT_ROBOT_RADIUS,
               check_reachable: bool = True, limits: WorldLimits = DEFAULT_LIMITS) -> World:
    """Read and validate a world file; errors name the file and the field (or the limit)."""
    path = Path(path)
    try:
        mb = path.stat().st_size / 1e6
    except FileNotFoundError:
        raise WorldError(str(path), [("", "no such file")]) from None
    except OSError as exc:
        raise WorldError(str(path), [("", f"cannot read: {exc}")]) from None
    if mb > limits.max_file_mb:
        raise WorldError(str(path), [("", _over("file", round(mb, 1), limits.max_file_mb, "max_file_mb", " MB"))])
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
    except RecursionError:
        raise WorldError(str(path), [("", "invalid JSON: nested too deeply")]) from None
    return world_from_json(data, str(path), robot_radius, check_reachable, limits)


def save_world(world: World, path: str | Path) -> None:
    """Write atomically (a reader never sees half a file)."""
    atomic_write_text(path, json.dumps(world.to_json(), indent=1, allow_nan=False) + "\n")


def world_files(paths: Iterable[str | Path]) -> list[Path]:
    """Expand folders into their ``*.json`` files (sorted); keep files as given."""
    out: list[Path] = []
    for p in map(Path, paths):
        out.extend(sorted(p.glob("*.json")) if p.is_dir() else [p])
    return out

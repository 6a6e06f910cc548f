"""The ``qann-world/1`` file format (docs/design.md section 4) and its validation.

Users write their own maps in this format, so every problem is reported with the file and the
field (``tasks[2].goal: ...``). A world is valid when every start and goal lies inside the world
and clear of every obstacle and wall by at least the robot radius plus
:data:`~.model.CLEARANCE_MARGIN`, and every goal is reachable from its start (proved by
:mod:`qann_pipeline.worlds.planners`).
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from ..core.config import require
from ..core.errors import QannError
from ..core.io import atomic_write_text
from . import geometry
from .model import (
    CLEARANCE_MARGIN,
    DEFAULT_ROBOT_RADIUS,
    Circle,
    Obstacle,
    Polygon,
    Rect,
    Task,
    World,
    check_robot_radius,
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
    max_file_mb: float = 100.0  # [MB] a world file's size, checked before it is read; no more is ever read
    max_map_pixels: int = 64_000_000  # pixels of a ROS map's image (qann world import), checked on its header

    def check(self, prefix: str) -> None:
        for name in ("max_obstacles", "max_polygon_vertices", "max_tasks"):
            require(getattr(self, name) >= 1, f"{prefix}.{name}", "must be >= 1")
        require(self.max_polygon_vertices >= 3, f"{prefix}.max_polygon_vertices", "must be >= 3")
        require(self.max_size > 0, f"{prefix}.max_size", "must be > 0")
        require(self.max_file_mb > 0, f"{prefix}.max_file_mb", "must be > 0")
        require(self.max_map_pixels >= 1, f"{prefix}.max_map_pixels", "must be >= 1")


DEFAULT_LIMITS = WorldLimits()


_RELATIVE_SIDE = 1e-9  # a rect's side must be at least this x max(1, |center|) [m], far above rounding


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


MAX_SHOWN_PROBLEMS = 20  # lines of a WorldError's message; a hostile file can have 100,000 problems


class WorldError(QannError, ValueError):
    """A world file or world object is invalid. ``problems`` holds one ``(field, message)``
    pair per problem; ``source`` names the file. The message has one line per problem, the first
    :data:`MAX_SHOWN_PROBLEMS` of them and then a count of the rest."""

    def __init__(self, source: str, problems: list[tuple[str, str]]):
        self.source = source
        self.problems = problems
        lines = [f"{source}: {f}: {m}" if f else f"{source}: {m}" for f, m in problems[:MAX_SHOWN_PROBLEMS]]
        if len(problems) > MAX_SHOWN_PROBLEMS:
            lines.append(f"{source}: {len(problems) - MAX_SHOWN_PROBLEMS:,} more problems not shown")
        super().__init__("\n".join(lines))


def _short(value: Any, limit: int = 60) -> str:
    """``value`` as JSON text cut to ``limit`` characters, rendering no more of it than that: a
    value in a file can be 100 MB long or nested a thousand deep (``json.dumps`` would build all
    of it, or fail on the depth)."""
    parts: list[str] = []
    room = [limit + 1]

    def put(text: str) -> None:
        parts.append(text)
        room[0] -= len(text)

    def walk(v: Any) -> None:  # each level costs a character of room: the depth stays <= limit
        if room[0] <= 0:
            return
        if isinstance(v, (list, dict)):
            put("{" if isinstance(v, dict) else "[")
            for i, (k, x) in enumerate(v.items() if isinstance(v, dict) else ((None, x) for x in v)):
                if room[0] <= 0:
                    return
                put(", " if i else "")
                put("" if k is None else json.dumps(k[:limit]) + ": ")
                walk(x)
            put("}" if isinstance(v, dict) else "]")
        else:
            put(json.dumps(v[:limit + 1] if isinstance(v, str) else v))

    walk(value)
    text = "".join(parts)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _name(key: str) -> str:
    """A key as it may appear in a field: as written when short and plain, else quoted, escaped and
    cut (a key can hold a newline or a megabyte)."""
    return key if re.fullmatch(r"[\w.-]{1,40}", key, re.ASCII) else _short(key, 40)


def _field(path: str, key: str) -> str:
    return f"{path}.{_name(key)}" if path else _name(key)


class _Problems:
    def __init__(self) -> None:
        self.items: list[tuple[str, str]] = []

    def add(self, fld: str, msg: str) -> None:
        self.items.append((fld, msg))


def _number(value: Any, fld: str, probs: _Problems, positive: bool = False) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        probs.add(fld, f"expected a number, got {type(value).__name__} {_short(value, 40)}")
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
        probs.add(fld, f"expected a list of 2 numbers, got {_short(value)}")
        return None
    x = _number(value[0], f"{fld}[0]", probs, positive)
    y = _number(value[1], f"{fld}[1]", probs, positive)
    return None if x is None or y is None else (x, y)


def _keys(obj: dict, fld: str, required: set[str], optional: set[str], probs: _Problems) -> bool:
    ok = True
    for k in sorted(set(obj) - required - optional):
        probs.add(_field(fld, k), f"unknown key (allowed: {', '.join(sorted(required | optional))})")
        ok = False
    for k in sorted(required - set(obj)):
        probs.add(_field(fld, k), "missing")
        ok = False
    return ok


def _rect(obj: dict, fld: str, probs: _Problems, limits: WorldLimits) -> Obstacle | None:
    """A ``rect`` obstacle: center, size (each side within ``max_size``) and an optional angle."""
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
    if c is None or s is None or a is None:
        return None
    # A side of 1e-300 m at 5 m leaves corners that coincide in floating point: no shape.
    least = _RELATIVE_SIDE * max(1.0, abs(c[0]), abs(c[1]))
    if min(s) < least:
        probs.add(f"{fld}.size", f"side {_num_text(min(s))} m is below {least:g} m, too small to keep "
                                 f"the corners apart at center {_short(list(c))}")
        return None
    return Rect(c, s, a)


def _circle(obj: dict, fld: str, probs: _Problems, limits: WorldLimits) -> Obstacle | None:
    """A ``circle`` obstacle: center and radius (within ``max_size``)."""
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


def _polygon(obj: dict, fld: str, probs: _Problems, limits: WorldLimits) -> Obstacle | None:
    """A ``polygon`` obstacle: at most ``max_polygon_vertices`` [x, y] vertices of a convex polygon."""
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


def _obstacle(obj: Any, fld: str, probs: _Problems, limits: WorldLimits = DEFAULT_LIMITS) -> Obstacle | None:
    """An obstacle object by its ``type`` (rect, circle, polygon); None, with its problems, if invalid."""
    if not isinstance(obj, dict):
        probs.add(fld, f"expected an object, got {type(obj).__name__}")
        return None
    kind = obj.get("type")
    if kind == "rect":
        return _rect(obj, fld, probs, limits)
    if kind == "circle":
        return _circle(obj, fld, probs, limits)
    if kind == "polygon":
        return _polygon(obj, fld, probs, limits)
    if "type" not in obj:
        probs.add(f"{fld}.type", "missing (one of rect, circle, polygon)")
    else:
        probs.add(f"{fld}.type", f"unknown obstacle type {_short(kind, 40)} (one of rect, circle, polygon)")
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
        probs.add("schema", f"expected {json.dumps(SCHEMA)}, got {_short(data['schema'], 40)}")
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
                   check_reachable: bool = True, limits: WorldLimits = DEFAULT_LIMITS) -> list[tuple[str, str]]:
    """Geometric problems of a structurally valid world: clearance and reachability. A robot
    radius that is not finite, not > 0 or too large for ``limits.max_size`` is a
    :class:`~..config.ConfigError` (it is no problem of the world)."""
    check_robot_radius(robot_radius, limits.max_size)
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
            from .planners import VisibilityGraphPlanner

            planner = VisibilityGraphPlanner(world, robot_radius)
        if not planner.plan(task.start, task.goal).reachable:
            probs.append((f"tasks[{i}].goal", f"{list(task.goal)} is unreachable from start "
                                              f"{list(task.start)} for a robot of radius {robot_radius} m"))
    return probs


def world_from_json(data: Any, source: str = "<world>", robot_radius: float = DEFAULT_ROBOT_RADIUS,
                    check_reachable: bool = True, limits: WorldLimits = DEFAULT_LIMITS) -> World:
    """Parse and validate; raise :class:`WorldError` listing every problem (a bad robot radius:
    :class:`~..config.ConfigError`, before the world is looked at)."""
    check_robot_radius(robot_radius, limits.max_size)
    probs = _Problems()
    world = parse_world(data, probs, limits)
    if world is None:
        raise WorldError(source, probs.items or [("", "invalid world")])
    geo = world_problems(world, robot_radius, check_reachable, limits)
    if geo:
        raise WorldError(source, geo)
    return world


def load_world(path: str | Path, robot_radius: float = DEFAULT_ROBOT_RADIUS,
               check_reachable: bool = True, limits: WorldLimits = DEFAULT_LIMITS) -> World:
    """Read and validate a world file; errors name the file and the field (or the limit)."""
    check_robot_radius(robot_radius, limits.max_size)
    data = _parse_json(_read_text(Path(path), limits), str(path), limits)
    return world_from_json(data, str(path), robot_radius, check_reachable, limits)


_KINDS = {stat.S_IFIFO: "pipe", stat.S_IFCHR: "character device", stat.S_IFBLK: "block device"}


def _open(path: Path, limits: WorldLimits) -> tuple[BinaryIO, os.stat_result]:
    """The file, open, and its status. A folder, or a regular file over ``limits.max_file_mb``
    by its size, is refused before a byte is read."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    except FileNotFoundError:
        raise WorldError(str(path), [("", "no such file")]) from None
    except OSError as exc:
        raise WorldError(str(path), [("", f"cannot read: {exc.strerror}")]) from None
    st = os.fstat(fd)
    problem = None
    if stat.S_ISDIR(st.st_mode):
        problem = "is a folder, not a world file"
    elif stat.S_ISREG(st.st_mode) and st.st_size > limits.max_file_mb * 1e6:
        problem = _over("file", round(st.st_size / 1e6, 1), limits.max_file_mb, "max_file_mb", " MB")
    if problem:
        os.close(fd)
        raise WorldError(str(path), [("", problem)])
    return open(fd, "rb"), st


def _read_text(path: Path, limits: WorldLimits) -> str:
    """The file's text, never more than the limit + 1 bytes read: ``stat`` bounds a regular file
    before it is read, but a pipe or a device (``/dev/zero``) reports no size, and a file can
    grow after ``stat``. A UTF-8 byte order mark is skipped, as RFC 8259 allows."""
    cap = int(limits.max_file_mb * 1e6)
    f, st = _open(path, limits)
    with f:
        try:
            data = f.read(cap + 1)
        except OSError as exc:
            raise WorldError(str(path), [("", f"cannot read: {exc.strerror}")]) from None
    if len(data) > cap:
        kind, mb = _KINDS.get(stat.S_IFMT(st.st_mode), "file"), _num_text(limits.max_file_mb)
        raise WorldError(str(path), [("", f"{kind} of more than {mb} MB, over the limit of {mb} MB "
                                          "(worlds.limits.max_file_mb)")])
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise WorldError(str(path), [("", f"not UTF-8 text: byte 0x{data[exc.start]:02x} at offset "
                                          f"{exc.start:,}")]) from None


def _json_budget(limits: WorldLimits) -> dict[str, tuple[str, int, str]]:
    """The most objects and arrays (``{``, ``[``), keys (``:``) and commas that a valid world
    file within ``limits`` holds, keyed by the character counted: a polygon is ``{"type",
    "vertices": [[x, y], ...]}``, a rect ``{"type", "center": [..], "size": [..], "angle"}``, a
    task ``{"start": [..], "heading", "goal": [..]}``, the top level has 5 keys. No string of a
    valid file holds these characters, so counting them in the raw text bounds, before parsing,
    what the parse would allocate (a 100 MB file of ``{},`` is 2 GB of dicts). Each entry:
    what is counted, the most, and the limits it follows from."""
    n, v, m = limits.max_obstacles, limits.max_polygon_vertices, limits.max_tasks
    all_three = "max_obstacles, max_polygon_vertices and max_tasks"
    return {"{[": ("JSON objects and arrays", 5 + n * (v + 2) + 3 * m, all_three),
            ":": ("keys", 5 + 4 * n + 3 * m, "max_obstacles and max_tasks"),
            ",": ("commas", 6 + n * (2 * v + 1) + 5 * m, all_three)}


def _structure_problem(text: str, limits: WorldLimits) -> str | None:
    """Over the budget of :func:`_json_budget`: the one-line reason, else None."""
    for chars, (what, most, keys) in _json_budget(limits).items():
        count = sum(text.count(c) for c in chars)
        if count > most:
            return f"{count:,} {what}, more than any world within worlds.limits has ({most:,}, from {keys})"
    return None


class _OutOfRange(float):
    """A JSON integer beyond the float range (401 digits): infinite to every check, and named so
    in messages (``int`` refuses more than 4,300 digits with a ValueError; ``float`` of a longer
    int overflows). A float literal such as ``1e999`` reads as inf already."""

    def __new__(cls, text: str) -> "_OutOfRange":
        return super().__new__(cls, -math.inf if text.startswith("-") else math.inf)

    def __repr__(self) -> str:
        return "a number beyond the float range (+-1.8e308)"

    __str__ = __repr__


def _json_int(text: str) -> int | float:
    return int(text) if len(text) <= 300 else _OutOfRange(text)  # 300 digits < 1e300: a float holds it


def _pairs_hook(duplicates: list[tuple[dict, list[str]]]):
    """An ``object_pairs_hook`` that builds the dict and notes the keys given more than once
    (plain ``json`` keeps the last silently; other readers keep the first)."""

    def hook(pairs: list[tuple[str, Any]]) -> dict:
        obj = dict(pairs)
        if len(obj) < len(pairs):
            seen: set[str] = set()
            dup = [k for k, _ in pairs if k in seen or seen.add(k)]
            duplicates.append((obj, list(dict.fromkeys(dup))))
        return obj

    return hook


def _containers(fld: str, value: dict | list):
    """The objects and arrays inside ``value``, each with its field."""
    if isinstance(value, dict):
        return ((_field(fld, k), v) for k, v in value.items() if isinstance(v, (dict, list)))
    return ((f"{fld}[{i}]", v) for i, v in enumerate(value) if isinstance(v, (dict, list)))


def _duplicate_problems(data: Any, duplicates: list[tuple[dict, list[str]]]) -> list[tuple[str, str]]:
    """One problem per repeated key, at its object's field: a depth-first walk (memory: the
    nesting depth) that stops once every such object is found. An object dropped by its parent's
    own repeated key is not found; that key is reported."""
    wanted = {id(obj): keys for obj, keys in duplicates}
    out: list[tuple[str, str]] = []
    stack = [iter([("", data)])]
    while stack and wanted:
        step = next(stack[-1], None)
        if step is None:
            stack.pop()
            continue
        fld, value = step
        for key in wanted.pop(id(value), ()):
            out.append((_field(fld, key), "duplicate key (JSON readers differ on which value counts)"))
        stack.append(_containers(fld, value))
    return out


def _parse_json(text: str, source: str, limits: WorldLimits) -> Any:
    """The parsed JSON, or a :class:`WorldError`: empty, over the structure budget, invalid, too
    deep, or with a key repeated. Integers that a float cannot hold become :class:`_OutOfRange`
    (the field check names them), ``NaN`` and ``Infinity`` floats (refused the same way). Floats
    keep ``json``'s own parser: a Python hook per float makes a large world's parse a third slower."""
    if not text or text.isspace():
        raise WorldError(source, [("", "empty file")])
    over = _structure_problem(text, limits)
    if over:
        raise WorldError(source, [("", over)])
    duplicates: list[tuple[dict, list[str]]] = []
    try:
        data = json.loads(text, parse_int=_json_int, parse_constant=float, object_pairs_hook=_pairs_hook(duplicates))
    except json.JSONDecodeError as exc:
        raise WorldError(source, [("", f"invalid JSON (truncated?): {exc.msg} at line {exc.lineno} "
                                       f"column {exc.colno}")]) from None
    except RecursionError:
        raise WorldError(source, [("", "invalid JSON: nested too deeply")]) from None
    if duplicates:
        raise WorldError(source, _duplicate_problems(data, duplicates))
    return data


def save_world(world: World, path: str | Path) -> None:
    """Write atomically (a reader never sees half a file)."""
    atomic_write_text(path, json.dumps(world.to_json(), indent=1, allow_nan=False) + "\n")


def world_files(paths: Iterable[str | Path]) -> list[Path]:
    """Expand folders into their ``*.json`` files (sorted); keep files as given."""
    out: list[Path] = []
    for p in map(Path, paths):
        out.extend(sorted(p.glob("*.json")) if p.is_dir() else [p])
    return out

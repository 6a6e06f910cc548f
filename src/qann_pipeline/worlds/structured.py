"""A seeded generator of *structured* test worlds: rooms with doors, serpentine corridors, U-traps
and long walls with one gap.

Random-box worlds (:mod:`.generator`) rarely block the straight line for long, so a learner that
mostly drives towards the goal does well on them. These families test navigation structure:

- ``rooms``: the world split into a 2 x 2 or 3 x 2 grid of rooms (either orientation) by interior
  walls, each wall between two neighbouring rooms with one door; start and goal in two rooms that
  are not neighbours, so every path goes through at least two doors;
- ``corridor``: a serpentine corridor of 2 to 4 parallel interior walls whose gaps alternate
  between the two ends; start at the far end of the first lane, goal at the far end of the last;
- ``u_trap``: a U of three walls whose open side faces the start, the goal behind its closed side
  (a robot that drives straight to the goal drives into the U), plus up to three small boxes away
  from the U and the passes around it;
- ``wall``: one long wall between start and goal across the whole world but for one gap near one
  end (random side), plus up to three small boxes away from the wall.

Walls are axis-aligned :class:`~.model.Rect` obstacles (angle 0) that touch but never overlap.
Each layout is drawn in a canonical frame and then mapped by a random symmetry of the world's box
(a transposition and mirror images), so walls run either way and every side gets the start.

Every task's start and goal lie in free space with clearance ``robot_radius + max(start_clearance,
CLEARANCE_MARGIN)`` (as :func:`.generator.generate_world` draws them), at least
``min_start_goal_distance`` apart; the goal is reachable (:class:`~..planners.VisibilityGraphPlanner`)
and the straight start-goal segment is not free for the robot (the optimal path is longer than
the straight line), so no task of these families is solved by driving straight. A world for which
no such tasks are found is redrawn, up to ``max_attempts`` times, then
:class:`~.generator.GenerationError` says which settings would help.

World ``i`` of :func:`generate_structured` comes from the named stream ``worlds.structured`` (key
``i``; :func:`qann_pipeline.core.seeds.rng`), apart from the random-box splits' streams, so they
never meet, and the same seed gives identical worlds.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..core.config import check_range, require
from ..core.progress import progress_iter
from ..core.seeds import rng
from .generator import GenerationError
from .model import CLEARANCE_MARGIN, Rect, Task, World

KINDS = ("rooms", "corridor", "u_trap", "wall")
STREAM = "worlds.structured"  # world i: qann_pipeline.core.seeds.rng(seed, STREAM, i)

_DOOR_MARGIN = 0.25  # [m] a door keeps this far from the wall it meets (and from the border)
_MIN_PIECE = 0.1  # [m] a wall piece shorter than this is left out: its gap reaches the border
_MIN_STUB = 0.3  # [m] the wall kind's gap is at least this far from the border, or reaches it
_LANE_MIN = 1.2  # [m] the narrowest nominal corridor lane
_MAX_BOXES = 3  # small boxes of the u_trap and wall kinds: 0 to this many
_BLOCKED_TOL = 1e-6  # [m] the optimal path must be longer than the straight line by this

Region = tuple[float, float, float, float]  # [m] x0, y0, x1, y1: where a start or goal is drawn


@dataclass(frozen=True)
class StructuredConfig:
    """How the structured test worlds look (``worlds.structured``)."""

    n_worlds: int = 24  # worlds, kinds in turn
    tasks_per_world: int = 3  # tasks in each world
    kinds: tuple[str, ...] = KINDS  # world i is of kind kinds[i % len(kinds)]
    size: tuple[float, float] = (10.0, 10.0)  # [m] width, height
    wall_thickness: float = 0.2  # [m] of every interior wall
    door_width: tuple[float, float] = (0.9, 1.4)  # [m] inclusive range of a door's or gap's width
    min_start_goal_distance: float = 4.0  # [m] straight-line distance between start and goal
    start_clearance: float = 0.15  # [m] beyond the robot radius, for starts and goals
    max_attempts: int = 200  # worlds tried (and points and tasks tried per world) before giving up
    # ROS map_server maps (YAML; relative to the working folder) added to the family as map_<stem>,
    # each with map_tasks tasks sampled from the family's stream (qann_pipeline.worlds.rosmap)
    maps: tuple[str, ...] = ("examples/maps/office.yaml",)
    map_tasks: int = 10

    def check(self, prefix: str) -> None:
        require(self.map_tasks >= 1 or not self.maps, f"{prefix}.map_tasks", f"must be >= 1, got {self.map_tasks}")
        stems = [m.rsplit("/", 1)[-1].rsplit(".", 1)[0] for m in self.maps]
        require(len(set(stems)) == len(stems), f"{prefix}.maps", f"two maps of the same name: {list(self.maps)}")
        require(self.n_worlds >= 1, f"{prefix}.n_worlds", f"must be >= 1, got {self.n_worlds}")
        require(self.tasks_per_world >= 1, f"{prefix}.tasks_per_world", f"must be >= 1, got {self.tasks_per_world}")
        require(len(self.kinds) >= 1, f"{prefix}.kinds", f"needs at least one kind (known: {', '.join(KINDS)})")
        for i, kind in enumerate(self.kinds):
            require(kind in KINDS, f"{prefix}.kinds[{i}]", f"unknown kind {kind!r} (known: {', '.join(KINDS)})")
        require(len(self.size) == 2 and all(math.isfinite(v) and v > 0 for v in self.size), f"{prefix}.size",
                f"must be two finite numbers > 0 [m], got {list(self.size)}")
        side = min(self.size)
        require(math.isfinite(self.wall_thickness) and 0 < self.wall_thickness < side / 4,
                f"{prefix}.wall_thickness", f"must be > 0 and < min(size) / 4 = {side / 4:g} m, "
                                            f"got {self.wall_thickness}")
        require(len(self.door_width) == 2 and all(math.isfinite(v) for v in self.door_width),
                f"{prefix}.door_width", f"must be two finite numbers [m], got {list(self.door_width)}")
        check_range(self.door_width, f"{prefix}.door_width", 0.0)
        require(self.door_width[0] > 0, f"{prefix}.door_width", f"must be > 0 [m], got {list(self.door_width)}")
        require(self.door_width[1] < side / 2, f"{prefix}.door_width",
                f"must be < min(size) / 2 = {side / 2:g} m, got {list(self.door_width)}")
        require(math.isfinite(self.min_start_goal_distance) and self.min_start_goal_distance >= 0,
                f"{prefix}.min_start_goal_distance", f"must be >= 0, got {self.min_start_goal_distance}")
        require(self.min_start_goal_distance < math.hypot(*self.size), f"{prefix}.min_start_goal_distance",
                "exceeds the world's diagonal")
        require(math.isfinite(self.start_clearance) and self.start_clearance >= 0, f"{prefix}.start_clearance",
                f"must be >= 0, got {self.start_clearance}")
        require(self.max_attempts >= 1, f"{prefix}.max_attempts", f"must be >= 1, got {self.max_attempts}")


@dataclass(frozen=True)
class _Layout:
    """A kind's obstacles and the (start region, goal region) pairs its tasks are drawn from."""

    obstacles: tuple[Rect, ...]
    pairs: tuple[tuple[Region, Region], ...]


# -- wall pieces -------------------------------------------------------------------------------------


def _pieces(lo: float, hi: float, gaps) -> list[tuple[float, float]]:
    """[lo, hi] less the ``gaps`` (intervals), as intervals of at least :data:`_MIN_PIECE`."""
    out, at = [], lo
    for a, b in sorted(gaps):
        if a - at >= _MIN_PIECE:
            out.append((at, a))
        at = max(at, b)
    if hi - at >= _MIN_PIECE:
        out.append((at, hi))
    return out


def _vwall(x: float, y0: float, y1: float, t: float) -> Rect:
    return Rect((x, (y0 + y1) / 2), (t, y1 - y0))


def _hwall(y: float, x0: float, x1: float, t: float) -> Rect:
    return Rect(((x0 + x1) / 2, y), (x1 - x0, t))


def _door(rng, lo: float, hi: float, dw: tuple[float, float]) -> tuple[float, float] | None:
    """A door of random width in ``dw`` at a random place within [lo, hi], or None if none fits."""
    width = float(rng.uniform(*dw))
    a, b = lo + _DOOR_MARGIN + width / 2, hi - _DOOR_MARGIN - width / 2
    if a > b:
        return None
    c = float(rng.uniform(a, b))
    return (c - width / 2, c + width / 2)


def _jittered(rng, length: float, n: int, jitter: float) -> list[float]:
    """0, n - 1 interior cuts of [0, length] near the even ones (each moved by up to ``jitter``
    of a part), and length."""
    part = length / n
    return [0.0, *(part * i + float(rng.uniform(-jitter, jitter)) * part for i in range(1, n)), length]


def _boxes(rng, w: float, h: float, keep_out: list[Region], side: tuple[float, float]) -> list[Rect]:
    """Up to :data:`_MAX_BOXES` small axis-aligned boxes inside the world, none meeting a keep-out
    region."""
    out = []
    for _ in range(int(rng.integers(0, _MAX_BOXES + 1))):
        for _try in range(20):
            sx, sy = float(rng.uniform(*side)), float(rng.uniform(*side))
            cx, cy = float(rng.uniform(sx / 2, w - sx / 2)), float(rng.uniform(sy / 2, h - sy / 2))
            box = (cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2)
            if not any(box[0] < k[2] and k[0] < box[2] and box[1] < k[3] and k[1] < box[3] for k in keep_out):
                out.append(Rect((cx, cy), (sx, sy)))
                keep_out = [*keep_out, box]
                break
    return out


# -- the kinds, in a canonical frame of width w and height h --------------------------------------------


def _rooms(rng, w: float, h: float, cfg: StructuredConfig) -> _Layout | None:
    t = cfg.wall_thickness
    nx, ny = (2, 2) if rng.integers(2) == 0 else (3, 2)
    xs, ys = _jittered(rng, w, nx, 0.15), _jittered(rng, h, ny, 0.15)
    obstacles: list[Rect] = []
    for i in range(1, nx):  # vertical lines, one door per room-to-room segment
        gaps = []
        for j in range(ny):
            door = _door(rng, ys[j] + (t / 2 if j > 0 else 0.0), ys[j + 1] - (t / 2 if j < ny - 1 else 0.0),
                         cfg.door_width)
            if door is None:
                return None
            gaps.append(door)
        obstacles += [_vwall(xs[i], a, b, t) for a, b in _pieces(0.0, h, gaps)]
    crossings = [(xs[i] - t / 2, xs[i] + t / 2) for i in range(1, nx)]
    for j in range(1, ny):  # horizontal lines, stopping at the vertical walls they cross
        gaps = list(crossings)
        for i in range(nx):
            door = _door(rng, xs[i] + (t / 2 if i > 0 else 0.0), xs[i + 1] - (t / 2 if i < nx - 1 else 0.0),
                         cfg.door_width)
            if door is None:
                return None
            gaps.append(door)
        obstacles += [_hwall(ys[j], a, b, t) for a, b in _pieces(0.0, w, gaps)]
    rooms = {(i, j): (xs[i] + (t / 2 if i > 0 else 0.0), ys[j] + (t / 2 if j > 0 else 0.0),
                      xs[i + 1] - (t / 2 if i < nx - 1 else 0.0), ys[j + 1] - (t / 2 if j < ny - 1 else 0.0))
             for i in range(nx) for j in range(ny)}
    # Rooms that are not neighbours: a 2 x 2 or 3 x 2 grid always has some.
    pairs = tuple((rooms[a], rooms[b]) for a in rooms for b in rooms
                  if abs(a[0] - b[0]) + abs(a[1] - b[1]) >= 2)
    return _Layout(tuple(obstacles), pairs)


def _corridor(rng, w: float, h: float, cfg: StructuredConfig) -> _Layout | None:
    t = cfg.wall_thickness
    k_max = min(4, int((h + t) // (_LANE_MIN + t)) - 1)  # interior walls that leave lanes of _LANE_MIN
    if k_max < 1:
        return None
    k = int(rng.integers(min(2, k_max), k_max + 1))
    lanes = 1.0 + rng.uniform(-0.15, 0.15, k + 1)
    lanes = lanes / lanes.sum() * (h - k * t)
    bottoms = np.concatenate([[0.0], np.cumsum(lanes[:-1] + t)])  # each lane's lower edge
    first_right = bool(rng.integers(2))  # whether the first wall's gap is at the right end
    obstacles = []
    right = first_right
    for j in range(k):
        y = float(bottoms[j] + lanes[j] + t / 2)
        gap = float(rng.uniform(*cfg.door_width))
        obstacles.append(_hwall(y, 0.0, w - gap, t) if right else _hwall(y, gap, w, t))
        right = not right
    last_right = not right  # the last wall's gap side
    third = w / 3
    start = (0.0, 0.0, third, float(lanes[0])) if first_right else (w - third, 0.0, w, float(lanes[0]))
    top = float(bottoms[k])
    goal = (0.0, top, third, h) if last_right else (w - third, top, w, h)
    return _Layout(tuple(obstacles), ((start, goal), (goal, start)))


def _u_trap(rng, w: float, h: float, cfg: StructuredConfig) -> _Layout | None:
    t = cfg.wall_thickness
    inner = float(rng.uniform(0.3, 0.5)) * h  # the U's inner width
    depth = float(rng.uniform(0.2, 0.35)) * w  # its arms' length
    xb = float(rng.uniform(0.55, 0.75)) * w  # its closed side's centre line
    passage = cfg.door_width[1]  # the least room between the U and the border, on both sides
    half = inner / 2 + t
    if h - 2 * (half + passage) < 0:
        return None
    yc = float(rng.uniform(half + passage, h - half - passage))
    x_open = xb - t / 2 - depth
    if x_open < 1.0 or w - (xb + t / 2) < 1.0:
        return None
    obstacles = [
        _vwall(xb, yc - half, yc + half, t),
        _hwall(yc - inner / 2 - t / 2, x_open, xb - t / 2, t),
        _hwall(yc + inner / 2 + t / 2, x_open, xb - t / 2, t),
    ]
    keep_out = [(x_open - passage, yc - half - passage, xb + t / 2 + passage, yc + half + passage)]
    obstacles += _boxes(rng, w, h, keep_out, (0.3, 0.8))
    start = (0.0, yc - inner / 2, x_open, yc + inner / 2)  # in front of the opening
    goal = (xb + t / 2, yc - inner / 2, w, yc + inner / 2)  # behind the closed side
    return _Layout(tuple(obstacles), ((start, goal),))


def _wall(rng, w: float, h: float, cfg: StructuredConfig) -> _Layout | None:
    t = cfg.wall_thickness
    xw = float(rng.uniform(0.4, 0.6)) * w
    gap = float(rng.uniform(*cfg.door_width))
    offset = float(rng.uniform(0.0, 0.15)) * h  # of the gap from its end of the wall
    offset = 0.0 if offset < _MIN_STUB else offset
    at_top = bool(rng.integers(2))
    a, b = (h - offset - gap, h - offset) if at_top else (offset, offset + gap)
    obstacles = [_vwall(xw, y0, y1, t) for y0, y1 in _pieces(0.0, h, [(a, b)])]
    # Starts and goals well away from the gap: the straight line between them meets the wall.
    y0, y1 = (0.0, a - 0.5) if at_top else (b + 0.5, h)
    if y1 - y0 < h / 3:
        return None
    band = 1.0  # [m] boxes keep this far from the wall: no pockets beside it
    obstacles += _boxes(rng, w, h, [(xw - t / 2 - band, 0.0, xw + t / 2 + band, h)], (0.3, 0.6))
    left, right = (0.0, y0, xw - t / 2, y1), (xw + t / 2, y0, w, y1)
    return _Layout(tuple(obstacles), ((left, right), (right, left)))


_BUILDERS: dict[str, Callable] = {"rooms": _rooms, "corridor": _corridor, "u_trap": _u_trap, "wall": _wall}


# -- symmetry, sampling, the world ---------------------------------------------------------------------


def _symmetry(rng, size: tuple[float, float]):
    """A random symmetry of the world's box: (the canonical frame's size, a map of a canonical
    point to the world, of a canonical axis-aligned rect, of a canonical region)."""
    width, height = size
    transpose, flip_x, flip_y = (bool(v) for v in rng.integers(0, 2, 3))

    def point(x: float, y: float) -> tuple[float, float]:
        if transpose:
            x, y = y, x
        return (width - x if flip_x else x, height - y if flip_y else y)

    def rect(r: Rect) -> Rect:
        sx, sy = r.size
        return Rect(point(*r.center), (sy, sx) if transpose else (sx, sy))

    def region(g: Region) -> Region:
        (ax, ay), (bx, by) = point(g[0], g[1]), point(g[2], g[3])
        return (min(ax, bx), min(ay, by), max(ax, bx), max(ay, by))

    canonical = (height, width) if transpose else (width, height)
    return canonical, rect, region


def _free_in(rng, world: World, need: float, region: Region, tries: int):
    """A point of ``region`` with clearance ``need`` (as :func:`.generator._free_point`), or None."""
    w, h = world.size
    x0, y0 = max(region[0], need), max(region[1], need)
    x1, y1 = min(region[2], w - need), min(region[3], h - need)
    if x0 > x1 or y0 > y1:
        return None
    for _ in range(tries):
        p = (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)))
        if world.clearance(p) >= need:
            return p
    return None


def _describe(cfg: StructuredConfig, robot_radius: float) -> str:
    return (f"size {list(cfg.size)} m, wall_thickness {cfg.wall_thickness} m, door_width {list(cfg.door_width)} m, "
            f"min_start_goal_distance {cfg.min_start_goal_distance} m, start_clearance {cfg.start_clearance} m, "
            f"tasks_per_world {cfg.tasks_per_world}, robot radius {robot_radius} m")


def structured_world(rng: np.random.Generator, kind: str, cfg: StructuredConfig, robot_radius: float) -> World:
    """A valid world of ``kind`` (one of :data:`KINDS`) with ``cfg.tasks_per_world`` tasks, all
    randomness from ``rng``. Retries up to ``cfg.max_attempts`` worlds, then raises
    :class:`~.generator.GenerationError` naming the kind and the settings that would help."""
    from .fileformat import world_problems
    from .planners import MAX_SLACK, VisibilityGraphPlanner

    if kind not in _BUILDERS:
        raise ValueError(f"unknown structured world kind {kind!r} (known: {', '.join(KINDS)})")
    if cfg.door_width[1] <= 2 * (robot_radius + MAX_SLACK):
        raise GenerationError(
            f"structured {kind} worlds: door_width {list(cfg.door_width)} m is too narrow for a robot of radius "
            f"{robot_radius} m: the widest door must exceed {2 * (robot_radius + MAX_SLACK):g} m")
    need = robot_radius + max(cfg.start_clearance, CLEARANCE_MARGIN)
    for _attempt in range(cfg.max_attempts):
        canonical, rect, region = _symmetry(rng, cfg.size)
        layout = _BUILDERS[kind](rng, canonical[0], canonical[1], cfg)
        if layout is None:
            continue
        world = World(tuple(cfg.size), tuple(rect(o) for o in layout.obstacles))
        pairs = [(region(s), region(g)) for s, g in layout.pairs]
        planner = VisibilityGraphPlanner(world, robot_radius)
        tasks: list[Task] = []
        for _task in range(cfg.tasks_per_world):
            for _try in range(cfg.max_attempts):
                s_region, g_region = pairs[int(rng.integers(len(pairs)))]
                start = _free_in(rng, world, need, s_region, cfg.max_attempts)
                goal = _free_in(rng, world, need, g_region, cfg.max_attempts)
                if start is None or goal is None:
                    continue
                straight = math.dist(start, goal)
                if straight < cfg.min_start_goal_distance:
                    continue
                plan = planner.plan(start, goal)
                if plan.reachable and plan.length > straight + _BLOCKED_TOL:
                    tasks.append(Task(start, float(rng.uniform(-math.pi, math.pi)), goal))
                    break
            else:
                break
        if len(tasks) < cfg.tasks_per_world:
            continue
        world = World(world.size, world.obstacles, tuple(tasks))
        if not world_problems(world, robot_radius, check_reachable=False):  # reachability: planned above
            return world
    raise GenerationError(
        f"no valid structured {kind} world in {cfg.max_attempts} attempts ({_describe(cfg, robot_radius)}): "
        "a larger size, a thinner wall_thickness, a wider door_width, a shorter min_start_goal_distance or a "
        "smaller start_clearance would help")


def generate_structured(cfg: StructuredConfig, seed: int, robot_radius: float,
                        progress: bool = False) -> list[tuple[str, World]]:
    """[(name, World)]: world i is of kind cfg.kinds[i % len(cfg.kinds)], named f"{kind}_{i:03d}", from
    the stream ``worlds.structured`` with key i."""
    it = progress_iter(progress, range(cfg.n_worlds), desc="structured worlds", unit="world")
    out = []
    for i in it:
        kind = cfg.kinds[i % len(cfg.kinds)]
        out.append((f"{kind}_{i:03d}", structured_world(rng(seed, STREAM, i), kind, cfg, robot_radius)))
    return out

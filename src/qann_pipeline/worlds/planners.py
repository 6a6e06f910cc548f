"""Shortest collision-free paths for the disk robot on a known map.

**The space.** Each obstacle's Minkowski sum with the robot's disk (radius r) is replaced by a
convex polygon that *contains* it: the offset edges plus tangent pieces around each rounded
corner (``geometry.inflate_polygon``). The free space is the world box shrunk by r minus these
polygons. Shortest paths in such a space bend only at polygon vertices, so the shortest path in
the visibility graph of the vertices (plus start and goal) is the exact shortest path in the
approximated space.

**Accuracy.** The approximation only adds length where a path wraps a corner, by a factor of at
most tan(s/2)/(s/2) for the piece angle s (``max_step``, default pi/8: at most 1.3 % of the
wrapped part), and it never admits a path that the exact shape forbids. Gaps narrower than 2r
plus at most ``2 * max_slack`` may be reported closed: the conservative side for proving
reachability.

**The search** (near-linear memory in the map's size; nothing is quadratic in the vertices):

- the graph is never built: A* with the straight-line distance to the goal (admissible and
  consistent, so the first time the goal is popped its distance is the graph's shortest) finds
  a vertex's neighbours when it expands it. A neighbour must be a *tangent* edge at both ends
  (the line leaves both polygon neighbours of each end vertex on one side: only such edges lie on
  shortest paths), must improve on the neighbour's tentative distance, and must not be blocked;
- blocked-segment tests walk a uniform grid of cells (Amanatides-Woo), each cell listing the
  polygons whose bounding box meets it, and stop at the first polygon whose interior the segment
  crosses (Cyrus-Beck clipping). Memory: the grid and the polygons, O(map);
- a vertex's candidates are scanned in one compiled pass over the vertices, cheapest tests
  first (closed, no improvement, the f-bound of the best goal distance so far, tangency at each
  end), so the blocked test, the only costly one, runs on few; the scan is O(vertices) per
  expansion, the one part that grows faster than the map (``qann bench planner`` prints it);
- reachability is decided first by the free space's connected components (shapely, GEOS: the
  box minus the union of the inflated polygons, each shrunk by twice the segment test's
  tolerance so that GEOS never closes a gap the search would pass), so a goal cut off from its
  start costs one lookup, not a search of the start's whole component. Where GEOS says
  connected, the search decides.

Numba compiles the kernels (``cache=True``: compiled once per machine). Used to prove that a
world's goals are reachable (``worlds.world_problems``) and as the optimal-path reference of the
evaluation (docs/design.md section 5); ``qann bench planner`` measures its time and memory.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numba
import numpy as np

from ..core.errors import QannError
from . import geometry
from .model import check_robot_radius

MAX_STEP = math.pi / 8  # [rad] largest turn of one tangent piece around a corner
MAX_SLACK = 0.01  # [m] largest bulge of the polygon beyond the exact rounded corner
_EPS = 1e-7  # [m] touching a polygon's boundary does not count as entering it
_GRID_MARGIN = 1e-6  # [m] polygons are listed in the cells of their bounding box grown by this
_MAX_CELLS = 1 << 20  # the grid's cell count stays under this, whatever the map's size
_INF = math.inf


@dataclass(frozen=True)
class PlanResult:
    """The shortest path: ``length`` [m] (``math.inf`` when none exists) and its waypoints."""

    length: float
    waypoints: tuple[tuple[float, float], ...]

    @property
    def reachable(self) -> bool:
        return math.isfinite(self.length)


# -- kernels ------------------------------------------------------------------------------------


@numba.njit(cache=True)
def _crosses(ax, ay, dx, dy, k, pstart, pn, pc):
    """Whether the segment a + t d, t in [0, 1], enters the interior of polygon k (Cyrus-Beck)."""
    t_enter = 0.0
    t_exit = 1.0
    for e in range(pstart[k], pstart[k + 1]):
        num = pc[e] - (pn[e, 0] * ax + pn[e, 1] * ay)
        den = pn[e, 0] * dx + pn[e, 1] * dy
        if den == 0.0:
            if num <= 0.0:
                return False
        elif den < 0.0:
            t = num / den
            if t > t_enter:
                t_enter = t
        else:
            t = num / den
            if t < t_exit:
                t_exit = t
        if t_enter >= t_exit:
            return False
    return t_enter < t_exit


@numba.njit(cache=True)
def _cell(x, h, n):
    t = x / h  # clamped as a float: far coordinates must not overflow the integer
    if t <= 0.0:
        return 0
    if t >= n:
        return n - 1
    return int(t)


@numba.njit(cache=True)
def _blocked(ax, ay, bx, by, h, nx, ny, cstart, citems, bbox, pstart, pn, pc, stamp, tick):  # noqa: C901  (a numba kernel: one compiled loop)
    """Whether the segment a -> b crosses some polygon's interior. ``stamp``/``tick``: each
    polygon is tested once per segment (``tick`` must be new for each call)."""
    dx = bx - ax
    dy = by - ay
    sx0 = min(ax, bx)
    sx1 = max(ax, bx)
    sy0 = min(ay, by)
    sy1 = max(ay, by)
    ix = _cell(ax, h, nx)
    iy = _cell(ay, h, ny)
    jx = _cell(bx, h, nx)
    jy = _cell(by, h, ny)
    if dx > 0.0:
        sx, tmx, tdx = 1, ((ix + 1) * h - ax) / dx, h / dx
    elif dx < 0.0:
        sx, tmx, tdx = -1, (ix * h - ax) / dx, -h / dx
    else:
        sx, tmx, tdx = 0, _INF, _INF
    if dy > 0.0:
        sy, tmy, tdy = 1, ((iy + 1) * h - ay) / dy, h / dy
    elif dy < 0.0:
        sy, tmy, tdy = -1, (iy * h - ay) / dy, -h / dy
    else:
        sy, tmy, tdy = 0, _INF, _INF
    while True:
        c = iy * nx + ix
        for q in range(cstart[c], cstart[c + 1]):
            k = citems[q]
            if stamp[k] == tick:
                continue
            stamp[k] = tick
            if bbox[k, 0] > sx1 or bbox[k, 2] < sx0 or bbox[k, 1] > sy1 or bbox[k, 3] < sy0:
                continue
            if _crosses(ax, ay, dx, dy, k, pstart, pn, pc):
                return True
        if ix == jx and iy == jy:
            return False
        if tmx <= tmy:
            if tmx > 1.0:
                return False
            ix += sx
            tmx += tdx
        else:
            if tmy > 1.0:
                return False
            iy += sy
            tmy += tdy
        if ix < 0 or ix >= nx or iy < 0 or iy >= ny:
            return False


@numba.njit(cache=True)
def _inside_poly(x, y, k, pstart, pn, pc):
    for e in range(pstart[k], pstart[k + 1]):
        if pn[e, 0] * x + pn[e, 1] * y >= pc[e]:
            return False
    return True


@numba.njit(cache=True)
def _inside_any(xs, ys, skip, h, nx, ny, cstart, citems, pstart, pn, pc):
    """Which points lie strictly inside some polygon other than ``skip[i]`` (-1: none)."""
    out = np.zeros(len(xs), dtype=np.bool_)
    for i in range(len(xs)):
        c = _cell(ys[i], h, ny) * nx + _cell(xs[i], h, nx)
        for q in range(cstart[c], cstart[c + 1]):
            k = citems[q]
            if k != skip[i] and _inside_poly(xs[i], ys[i], k, pstart, pn, pc):
                out[i] = True
                break
    return out


@numba.njit(cache=True)
def _register(bbox, h, nx, ny, margin):
    """The grid in CSR form: the polygons listed in each cell their grown bounding box meets."""
    n_poly = bbox.shape[0]
    counts = np.zeros(nx * ny + 1, dtype=np.int64)
    for k in range(n_poly):
        x0 = _cell(bbox[k, 0] - margin, h, nx)
        x1 = _cell(bbox[k, 2] + margin, h, nx)
        y0 = _cell(bbox[k, 1] - margin, h, ny)
        y1 = _cell(bbox[k, 3] + margin, h, ny)
        for iy in range(y0, y1 + 1):
            for ix in range(x0, x1 + 1):
                counts[iy * nx + ix + 1] += 1
    cstart = np.cumsum(counts)
    fill = cstart[:-1].copy()
    citems = np.empty(cstart[-1], dtype=np.int64)
    for k in range(n_poly):
        x0 = _cell(bbox[k, 0] - margin, h, nx)
        x1 = _cell(bbox[k, 2] + margin, h, nx)
        y0 = _cell(bbox[k, 1] - margin, h, ny)
        y1 = _cell(bbox[k, 3] + margin, h, ny)
        for iy in range(y0, y1 + 1):
            for ix in range(x0, x1 + 1):
                c = iy * nx + ix
                citems[fill[c]] = k
                fill[c] += 1
    return cstart, citems


@numba.njit(cache=True)
def _tangent(v, ox, oy, X, Y, PX, PY, QX, QY):
    """Whether the line from vertex ``v`` to ``(ox, oy)`` leaves both of its polygon neighbours
    (P: previous, Q: next) on one side."""
    dx = ox - X[v]
    dy = oy - Y[v]
    pvx = PX[v] - X[v]
    pvy = PY[v] - Y[v]
    qvx = QX[v] - X[v]
    qvy = QY[v] - Y[v]
    c1 = dx * pvy - dy * pvx
    c2 = dx * qvy - dy * qvx
    scale = math.sqrt(dx * dx + dy * dy) * 1e-9
    return c1 * c2 >= -scale * (abs(c1) + abs(c2))


@numba.njit(cache=True)
def _astar(X, Y, PX, PY, QX, QY, h, nx, ny, cstart, citems, bbox,  # noqa: C901  (a numba kernel: one compiled loop)
           pstart, pn, pc, stamp, tick):
    """A* from node n (the start) to node n + 1 (the goal) over the visibility graph of the
    vertices 0..n-1, generated lazily. Returns (length, parent); length inf when unreachable."""
    n = len(X) - 2
    src = n
    dst = n + 1
    gx = X[dst]
    gy = Y[dst]
    g = np.full(n + 2, np.inf)
    parent = np.full(n + 2, -1, dtype=np.int64)
    closed = np.zeros(n + 2, dtype=np.bool_)
    g[src] = 0.0
    heap = [(math.hypot(X[src] - gx, Y[src] - gy), src)]
    while len(heap) > 0:
        f, u = heapq.heappop(heap)
        if closed[u]:
            continue
        if u == dst:
            break
        closed[u] = True
        ux = X[u]
        uy = Y[u]
        gu = g[u]
        # u -> goal
        dug = math.hypot(gx - ux, gy - uy)
        if gu + dug < g[dst] and (u == src or _tangent(u, gx, gy, X, Y, PX, PY, QX, QY)):
            tick[0] += 1
            if not _blocked(ux, uy, gx, gy, h, nx, ny, cstart, citems, bbox, pstart, pn, pc, stamp, tick[0]):
                g[dst] = gu + dug
                parent[dst] = u
                heapq.heappush(heap, (g[dst], dst))
        # u -> vertices: candidates in the cells of the walk (see _candidates)
        for v in range(n):
            if closed[v]:
                continue
            vx = X[v]
            vy = Y[v]
            nd = gu + math.hypot(vx - ux, vy - uy)
            if nd >= g[v]:
                continue
            hv = math.hypot(gx - vx, gy - vy)
            if nd + hv >= g[dst]:
                continue
            if u != src and not _tangent(u, vx, vy, X, Y, PX, PY, QX, QY):
                continue
            if not _tangent(v, ux, uy, X, Y, PX, PY, QX, QY):
                continue
            tick[0] += 1
            if _blocked(ux, uy, vx, vy, h, nx, ny, cstart, citems, bbox, pstart, pn, pc, stamp, tick[0]):
                continue
            g[v] = nd
            parent[v] = u
            heapq.heappush(heap, (nd + hv, v))
    return g[dst], parent


# -- the planner ---------------------------------------------------------------------------------


def _world_size(world) -> tuple[float, float]:
    """The world's width and height [m], refused unless finite and > 0: NaN or inf would reach
    the kernels' cell arithmetic (an out-of-bounds index). A world read from a file has passed
    this already; this guards one built in Python."""
    width, height = (float(v) for v in world.size)
    if not all(math.isfinite(v) and v > 0 for v in (width, height)):
        raise QannError(f"world size: must be finite and > 0 [m], got {[width, height]}")
    return width, height


def _bounds(ob, k: int) -> tuple[float, float, float, float]:
    """Obstacle ``k``'s bounding box [m], refused unless the numbers that define it (a rect's
    angle among them) are finite (see :func:`_world_size`)."""
    if ob.type == "circle":
        numbers = [*ob.center, ob.radius]
    elif ob.type == "rect":
        numbers = [*ob.center, *ob.size, ob.angle]
    else:
        numbers = [v for p in ob.points for v in p]
    if not all(math.isfinite(v) for v in numbers):
        raise QannError(f"world obstacles[{k}]: a number of the {ob.type} is not finite")
    if ob.type == "circle":
        (cx, cy), rad = ob.center, ob.radius
        return (cx - rad, cy - rad, cx + rad, cy + rad)
    v = ob.vertices()
    return (*v.min(axis=0).tolist(), *v.max(axis=0).tolist())


def _meets(ob, k: int, width: float, height: float, margin: float) -> bool:
    """Whether obstacle ``k``'s bounding box meets the world [0, width] x [0, height] grown by
    ``margin`` [m]."""
    x0, y0, x1, y1 = _bounds(ob, k)
    return x0 <= width + margin and y0 <= height + margin and x1 >= -margin and y1 >= -margin


def _inflate(ob, k: int, r: float, max_step: float, max_slack: float) -> np.ndarray:
    """Obstacle ``k`` grown by the robot radius ``r`` [m] into a convex polygon; refused unless it
    keeps an area (a rect whose corners coincide in floating point leaves no polygon)."""
    if ob.type == "circle":
        poly = geometry.inflate_circle(ob.center, ob.radius + r, max_step, max_slack)
    else:
        poly = geometry.inflate_polygon(ob.vertices(), r, max_step, max_slack)
    if poly.ndim != 2 or len(poly) < 3 or not np.all(np.isfinite(poly)):
        raise QannError(f"world obstacles[{k}]: the {ob.type} is no shape of positive size")
    return poly


class VisibilityGraphPlanner:
    """Build once per world and robot radius; query :meth:`plan` for any start and goal. A
    radius that is not finite and > 0, or a world with a number that is not finite, is refused
    in one line (a :class:`~.errors.QannError`): the kernels index their grid by coordinates,
    and NaN there is an out-of-bounds write."""

    def __init__(self, world, robot_radius: float, max_step: float = MAX_STEP,
                 max_slack: float = MAX_SLACK):
        self.robot_radius = r = check_robot_radius(robot_radius)
        width, height = _world_size(world)
        self.box = (r, r, width - r, height - r)  # free box for the robot's centre
        # Only obstacles that meet the world can meet the free box (an inflated polygon lies
        # within r + max_slack of its obstacle), and a robot that fits nowhere needs none:
        # inflating the others would only cost vertices (a huge radius makes millions).
        fits = 2 * r <= min(width, height) + 2e-9
        near = [(k, ob) for k, ob in enumerate(world.obstacles) if _meets(ob, k, width, height, 2 * max_slack)]
        polys = [_inflate(ob, k, r, max_step, max_slack) for k, ob in near] if fits else []
        self.polygons = polys
        sizes = np.array([len(p) for p in polys], dtype=np.int64)
        self._pstart = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        if polys:
            flat = np.concatenate(polys)
            normals, offsets = zip(*(geometry.half_planes(p) for p in polys))
            self._pn = np.ascontiguousarray(np.concatenate(normals))
            self._pc = np.concatenate(offsets) - _EPS
            self._bbox = np.array([[p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max()] for p in polys])
        else:
            flat = np.zeros((0, 2))
            self._pn = np.zeros((0, 2))
            self._pc = np.zeros(0)
            self._bbox = np.zeros((0, 4))
        # The grid: about one polygon per cell, at most _MAX_CELLS cells.
        area = max(width * height, 1e-12)
        h = math.sqrt(area / max(len(polys), 1))
        h = max(h, max(width, height) / math.sqrt(_MAX_CELLS), 1e-6)
        self._h = h
        self._nx = max(1, math.ceil(width / h))
        self._ny = max(1, math.ceil(height / h))
        self._cstart, self._citems = _register(self._bbox, h, self._nx, self._ny, _GRID_MARGIN)
        self._stamp = np.zeros(len(polys), dtype=np.int64)
        self._tick = np.zeros(1, dtype=np.int64)
        self._build_vertices(flat)
        self._components = None  # shapely's free-space components, built on first need

    def _grid(self):
        return (self._h, self._nx, self._ny, self._cstart, self._citems)

    def _polys(self):
        return (self._pstart, self._pn, self._pc)

    # -- geometry -------------------------------------------------------------------------

    def _in_box(self, points: np.ndarray) -> np.ndarray:
        x0, y0, x1, y1 = self.box
        tol = 1e-9
        return (
            (points[:, 0] >= x0 - tol) & (points[:, 0] <= x1 + tol)
            & (points[:, 1] >= y0 - tol) & (points[:, 1] <= y1 + tol)
        )

    def _inside_any(self, points: np.ndarray, skip: np.ndarray | None = None) -> np.ndarray:
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        skip = np.full(len(points), -1, dtype=np.int64) if skip is None else np.asarray(skip, dtype=np.int64)
        return _inside_any(np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1]), skip,
                           *self._grid(), *self._polys())

    def _blocked_one(self, a, b) -> bool:
        self._tick[0] += 1
        return bool(_blocked(float(a[0]), float(a[1]), float(b[0]), float(b[1]), *self._grid(), self._bbox,
                             *self._polys(), self._stamp, self._tick[0]))

    def _build_vertices(self, flat: np.ndarray) -> None:
        owner = np.repeat(np.arange(len(self.polygons)), [len(p) for p in self.polygons])
        prev = np.concatenate([np.roll(p, 1, axis=0) for p in self.polygons]) if self.polygons else flat
        nxt = np.concatenate([np.roll(p, -1, axis=0) for p in self.polygons]) if self.polygons else flat
        # Only the vertices in the box can be path vertices: test those alone against the other
        # polygons (obstacles far outside the world have many vertices, none of them useful).
        keep = self._in_box(flat)
        if keep.any():
            keep[keep] = ~self._inside_any(flat[keep], skip=owner[keep])
        self.vertices = flat[keep]
        self._owner = owner[keep].astype(np.int64)
        self._prev = prev[keep]
        self._next = nxt[keep]

    def point_is_free(self, point) -> bool:
        p = np.asarray([point], dtype=float)
        return bool(self._in_box(p)[0] and not self._inside_any(p)[0])

    # -- reachability -------------------------------------------------------------------------

    def _component_of(self, point) -> int | None:
        """Index of the free-space component holding ``point`` (None: numerically on none)."""
        import shapely

        if self._components is None:
            x0, y0, x1, y1 = self.box
            free = shapely.box(x0, y0, x1, y1)
            if self.polygons:
                # Shrunk by twice the segment test's tolerance: an obstacle here lies inside the one
                # the search sees, so "not connected" here implies no path for the search either
                # (two polygons that only touch, as a gap of exactly 2r does, stay connected).
                shapes = shapely.buffer([shapely.Polygon(p) for p in self.polygons], -2 * _EPS, join_style="mitre")
                free = shapely.difference(free, shapely.union_all(shapes))
            parts = list(getattr(free, "geoms", [free]))
            self._components = (parts, shapely.STRtree(parts))
        parts, tree = self._components
        hits = tree.query(shapely.Point(point), predicate="dwithin", distance=1e-9)
        return int(hits[0]) if len(hits) == 1 else None

    def connected(self, start, goal) -> bool:
        """False when ``start`` and ``goal`` lie in different components of the free space."""
        a, b = self._component_of(start), self._component_of(goal)
        return a is None or b is None or a == b

    # -- queries --------------------------------------------------------------------------

    def plan(self, start, goal) -> PlanResult:
        """Shortest path from ``start`` to ``goal`` (robot-centre points [m])."""
        s = np.asarray(start, dtype=float)
        g = np.asarray(goal, dtype=float)
        if not (self.point_is_free(s) and self.point_is_free(g)):
            return PlanResult(math.inf, ())
        if not self._blocked_one(s, g):
            return PlanResult(float(np.hypot(*(g - s))), (tuple(s.tolist()), tuple(g.tolist())))
        if not self.connected(s, g):
            return PlanResult(math.inf, ())
        pts = np.concatenate([self.vertices, s[None], g[None]])
        X = np.ascontiguousarray(pts[:, 0])
        Y = np.ascontiguousarray(pts[:, 1])
        length, parent = _astar(
            X, Y, np.ascontiguousarray(self._prev[:, 0]), np.ascontiguousarray(self._prev[:, 1]),
            np.ascontiguousarray(self._next[:, 0]), np.ascontiguousarray(self._next[:, 1]),
            *self._grid(), self._bbox, *self._polys(), self._stamp, self._tick)
        if not math.isfinite(length):
            return PlanResult(math.inf, ())
        n = len(self.vertices)
        path = [n + 1]
        while path[-1] != n:
            path.append(int(parent[path[-1]]))
        waypoints = tuple(tuple(pts[k].tolist()) for k in reversed(path))
        return PlanResult(float(length), waypoints)


def shortest_path(world, start, goal, robot_radius: float) -> PlanResult:
    """One-off query; build a :class:`VisibilityGraphPlanner` to answer many on one world."""
    return VisibilityGraphPlanner(world, robot_radius).plan(start, goal)

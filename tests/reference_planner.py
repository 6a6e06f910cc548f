"""The dense visibility-graph planner that `qann_pipeline.worlds.planners` replaced (every vertex pair
tested against every polygon, O(V^2 P) time and memory): kept as the reference the scalable
planner is tested against (tests/test_planner.py). Not used by the package.

Its original description:

Shortest collision-free paths for the disk robot on a known map.

A visibility graph over the robot-inflated obstacles. Each obstacle's Minkowski sum with the
robot's disk (radius r) is replaced by a convex polygon that *contains* it: the offset edges
plus tangent pieces around each rounded corner (``geometry.inflate_polygon``). The free space is
the world box shrunk by r minus these polygons. Shortest paths in such a space bend only at
polygon vertices, so Dijkstra over the mutually visible vertices (plus start and goal) gives the
exact shortest path in the approximated space.

Accuracy: the approximation only adds length where a path wraps a corner, by a factor of at most
tan(s/2)/(s/2) for the piece angle s (``max_step``, default pi/8: at most 1.3 % of the wrapped
part), and it never admits a path that the exact shape forbids. Gaps narrower than 2r plus at
most ``2 * max_slack`` may be reported closed: the conservative side for proving reachability.

Used to prove that a world's goals are reachable (``worlds.world_problems``) and as the optimal-
path reference of the evaluation (docs/design.md section 5).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from qann_pipeline.worlds import geometry

MAX_STEP = math.pi / 8  # [rad] largest turn of one tangent piece around a corner
MAX_SLACK = 0.01  # [m] largest bulge of the polygon beyond the exact rounded corner
_EPS = 1e-7  # [m] touching a polygon's boundary does not count as entering it
_CHUNK = 4096  # segments tested at once (memory: chunk * polygons * edges floats)


@dataclass(frozen=True)
class PlanResult:
    """The shortest path: ``length`` [m] (``math.inf`` when none exists) and its waypoints."""

    length: float
    waypoints: tuple[tuple[float, float], ...]

    @property
    def reachable(self) -> bool:
        return math.isfinite(self.length)


class VisibilityGraphPlanner:
    """Build once per world and robot radius; query :meth:`plan` for any start and goal."""

    def __init__(self, world, robot_radius: float, max_step: float = MAX_STEP,
                 max_slack: float = MAX_SLACK):
        self.robot_radius = float(robot_radius)
        width, height = world.size
        r = self.robot_radius
        self.box = (r, r, width - r, height - r)  # free box for the robot's centre
        polys = []
        for ob in world.obstacles:
            if ob.type == "circle":
                polys.append(geometry.inflate_circle(ob.center, ob.radius + r, max_step, max_slack))
            else:
                polys.append(geometry.inflate_polygon(ob.vertices(), r, max_step, max_slack))
        self.polygons = polys
        n_edges = max((len(p) for p in polys), default=1)
        # Padded half-planes: padding rows (n = 0, c = 1) constrain nothing.
        self._normals = np.zeros((len(polys), n_edges, 2))
        self._offsets = np.ones((len(polys), n_edges))
        for k, p in enumerate(polys):
            n, c = geometry.half_planes(p)
            self._normals[k, : len(p)] = n
            self._offsets[k, : len(p)] = c - _EPS
        self._build_vertices()
        self._build_edges()

    # -- geometry -------------------------------------------------------------------------

    def _inside_any(self, points: np.ndarray, skip: np.ndarray | None = None) -> np.ndarray:
        """Which points lie strictly inside some polygon (optionally skipping one per point)."""
        if not self.polygons:
            return np.zeros(len(points), dtype=bool)
        dots = np.einsum("pmk,sk->spm", self._normals, points)  # (S, P, M)
        inside = np.all(dots < self._offsets[None], axis=2)  # (S, P)
        if skip is not None:
            inside[np.arange(len(points)), skip] = False
        return inside.any(axis=1)

    def _in_box(self, points: np.ndarray) -> np.ndarray:
        x0, y0, x1, y1 = self.box
        tol = 1e-9
        return (
            (points[:, 0] >= x0 - tol) & (points[:, 0] <= x1 + tol)
            & (points[:, 1] >= y0 - tol) & (points[:, 1] <= y1 + tol)
        )

    def _blocked(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Which segments a->b pass through the interior of some polygon (Cyrus-Beck)."""
        out = np.zeros(len(a), dtype=bool)
        if not self.polygons or len(a) == 0:
            return out
        for lo in range(0, len(a), _CHUNK):
            sa, sb = a[lo: lo + _CHUNK], b[lo: lo + _CHUNK]
            d = sb - sa
            num = self._offsets[None] - np.einsum("pmk,sk->spm", self._normals, sa)
            den = np.einsum("pmk,sk->spm", self._normals, d)
            with np.errstate(divide="ignore", invalid="ignore"):
                t = num / den
            t_enter = np.max(np.where(den < 0, t, 0.0), axis=2)
            t_exit = np.min(np.where(den > 0, t, 1.0), axis=2)
            parallel_out = np.any((den == 0) & (num <= 0), axis=2)
            hit = (t_enter < t_exit) & ~parallel_out
            out[lo: lo + _CHUNK] = hit.any(axis=1)
        return out

    # -- graph ----------------------------------------------------------------------------

    def _build_vertices(self) -> None:
        pts, owner, prev_pts, next_pts = [], [], [], []
        for k, p in enumerate(self.polygons):
            pts.append(p)
            owner.append(np.full(len(p), k))
            prev_pts.append(np.roll(p, 1, axis=0))
            next_pts.append(np.roll(p, -1, axis=0))
        if pts:
            pts_a = np.concatenate(pts)
            owner_a = np.concatenate(owner)
            keep = self._in_box(pts_a) & ~self._inside_any(pts_a, skip=owner_a)
            self.vertices = pts_a[keep]
            self._prev = np.concatenate(prev_pts)[keep]
            self._next = np.concatenate(next_pts)[keep]
        else:
            self.vertices = np.zeros((0, 2))
            self._prev = self._next = np.zeros((0, 2))

    def _tangent_at(self, idx: np.ndarray, other: np.ndarray) -> np.ndarray:
        """Whether the line from vertex ``idx`` to ``other`` leaves both of its polygon
        neighbours on one side: only such edges can lie on a shortest path."""
        v = self.vertices[idx]
        d = other - v
        pv = self._prev[idx] - v
        nv = self._next[idx] - v
        c1 = d[:, 0] * pv[:, 1] - d[:, 1] * pv[:, 0]
        c2 = d[:, 0] * nv[:, 1] - d[:, 1] * nv[:, 0]
        scale = np.hypot(d[:, 0], d[:, 1]) * 1e-9
        return c1 * c2 >= -scale * (np.abs(c1) + np.abs(c2))

    def _build_edges(self) -> None:
        n = len(self.vertices)
        self._adj: list[list[tuple[int, float]]] = [[] for _ in range(n)]
        if n < 2:
            return
        i, j = np.triu_indices(n, k=1)
        keep = self._tangent_at(i, self.vertices[j]) & self._tangent_at(j, self.vertices[i])
        i, j = i[keep], j[keep]
        free = ~self._blocked(self.vertices[i], self.vertices[j])
        i, j = i[free], j[free]
        w = np.hypot(*(self.vertices[i] - self.vertices[j]).T)
        for a, b, length in zip(i.tolist(), j.tolist(), w.tolist()):
            self._adj[a].append((b, length))
            self._adj[b].append((a, length))

    def point_is_free(self, point) -> bool:
        p = np.asarray([point], dtype=float)
        return bool(self._in_box(p)[0] and not self._inside_any(p)[0])

    def _endpoint_edges(self, point: np.ndarray) -> list[tuple[int, float]]:
        n = len(self.vertices)
        if n == 0:
            return []
        idx = np.arange(n)
        cand = self._tangent_at(idx, np.broadcast_to(point, (n, 2)))
        idx = idx[cand]
        free = ~self._blocked(np.broadcast_to(point, (len(idx), 2)), self.vertices[idx])
        idx = idx[free]
        w = np.hypot(*(self.vertices[idx] - point).T)
        return list(zip(idx.tolist(), w.tolist()))

    def plan(self, start, goal) -> PlanResult:
        """Shortest path from ``start`` to ``goal`` (robot-centre points [m])."""
        s = np.asarray(start, dtype=float)
        g = np.asarray(goal, dtype=float)
        if not (self.point_is_free(s) and self.point_is_free(g)):
            return PlanResult(math.inf, ())
        if not self._blocked(s[None], g[None])[0]:
            return PlanResult(float(np.hypot(*(g - s))), (tuple(s), tuple(g)))
        n = len(self.vertices)
        src, dst = n, n + 1
        extra = {src: self._endpoint_edges(s)}
        goal_edges = self._endpoint_edges(g)
        to_goal = {v: w for v, w in goal_edges}
        dist = {src: 0.0}
        parent: dict[int, int] = {}
        heap = [(0.0, src)]
        done = set()
        while heap:
            d, u = heapq.heappop(heap)
            if u in done:
                continue
            done.add(u)
            if u == dst:
                break
            nbrs = extra[src] if u == src else self._adj[u]
            for v, w in nbrs:
                nd = d + w
                if nd < dist.get(v, math.inf):
                    dist[v] = nd
                    parent[v] = u
                    heapq.heappush(heap, (nd, v))
            if u != src and u in to_goal:
                nd = d + to_goal[u]
                if nd < dist.get(dst, math.inf):
                    dist[dst] = nd
                    parent[dst] = u
                    heapq.heappush(heap, (nd, dst))
        if dst not in dist:
            return PlanResult(math.inf, ())
        path = [dst]
        while path[-1] != src:
            path.append(parent[path[-1]])
        pts = {src: tuple(s.tolist()), dst: tuple(g.tolist())}
        waypoints = tuple(pts[k] if k in pts else tuple(self.vertices[k].tolist()) for k in reversed(path))
        return PlanResult(dist[dst], waypoints)


def shortest_path(world, start, goal, robot_radius: float) -> PlanResult:
    """One-off query; build a :class:`VisibilityGraphPlanner` to answer many on one world."""
    return VisibilityGraphPlanner(world, robot_radius).plan(start, goal)

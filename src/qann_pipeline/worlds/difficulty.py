"""Difficulty metrics of a navigation task, after BARN.

D. Perille, A. Truong, X. Xiao, P. Stone, "Benchmarking Metric Ground Navigation", IEEE SSRR 2020
(the Benchmark for Autonomous Robot Navigation, BARN), rank environments by five metrics averaged
over the task's optimal path: distance to the closest obstacle, average visibility, dispersion,
characteristic dimension and tortuosity. Here they are computed per task of a :class:`~.model.World`:

- the world is rasterised into an occupancy grid of ``resolution`` [m] cells (a cell is occupied
  when its centre lies inside an obstacle or outside the world; the border walls are a frame of
  occupied cells just outside the box, so a ray or a distance reaches a border wall exactly where
  the world ends);
- the path is the planner's optimal path for the robot's centre
  (:class:`~..planners.VisibilityGraphPlanner` with the robot radius), or the ``waypoints`` given,
  resampled at steps of at most ``resolution``;
- ``n_rays`` rays leave each path point at angles 2 pi k / n_rays and run through the grid cell by
  cell (exact grid traversal) to the first occupied cell or ``max_range``.

Metrics (each a mean over the path points, but tortuosity):

``closest_obstacle_distance`` [m]
    distance to the nearest occupied cell, walls included: the distance from the point to that
    cell's centre, less half a cell (the obstacle's edge lies on average half a cell before an
    occupied centre), at least 0.
``average_visibility`` [m]
    the mean length of the rays, each capped at ``max_range`` (the sonar's range).
``dispersion`` [1]
    BARN's dispersion: a ray is *open* when it reaches ``max_range`` without meeting an occupied
    cell, *blocked* otherwise; the number of changes between open and blocked from each ray to
    the next around the full circle, divided by ``n_rays``. Twice the number of openings around
    the point per ray: 0 in the open or in a closed room, large where many gaps surround it.
``characteristic_dimension`` [m]
    the width of the narrowest passage at the point: the least, over the ``n_rays / 2`` axes, of
    the ray length at angle theta plus that at theta + pi (each capped at ``max_range``, so at most
    ``2 * max_range``).
``tortuosity`` [1]
    optimal path length / straight-line distance from start to goal (>= 1; 1 when they coincide).

Departures from BARN, which computes on its 30 x 30 cell C-space grid (obstacles inflated by the
robot) at cell centres: the grid here is the world's own occupancy (what the sonar sees; the robot
radius shapes only the optimal path) at ``resolution``; distances are in metres; visibility uses
``n_rays`` rays capped at ``max_range`` (BARN: 8 rays to the first obstacle, unbounded);
dispersion uses the same ``n_rays`` rays out to ``max_range`` and is normalised by ``n_rays``
(BARN: 16 rays within a radius of 3 cells, the raw count); the characteristic dimension uses
``n_rays / 2`` axes (BARN: 4). Path points are resampled along the continuous path instead of
BARN's grid path.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .model import Task, World

METRICS = ("closest_obstacle_distance", "average_visibility", "dispersion", "characteristic_dimension", "tortuosity")


# -- the grid ---------------------------------------------------------------------------------------


class _Grid:
    """The occupancy grid of a world: ``occ[ix, iy]`` for the cell whose lower-left corner is at
    ((ix - 1) * res, (iy - 1) * res) [m]; row and column 0 and the last ones are the border frame."""

    def __init__(self, world: World, resolution: float):
        from scipy.ndimage import distance_transform_edt

        if not (math.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution: must be a finite number > 0 [m], got {resolution}")
        width, height = (float(v) for v in world.size)
        self.res = res = float(resolution)
        nx = max(1, math.ceil(width / res - 1e-9))
        ny = max(1, math.ceil(height / res - 1e-9))
        cx = (np.arange(nx) + 0.5) * res
        cy = (np.arange(ny) + 0.5) * res
        occ = np.ones((nx + 2, ny + 2), dtype=np.bool_)
        inner = np.zeros((nx, ny), dtype=np.bool_)
        inner |= (cx >= width)[:, None] | (cy >= height)[None, :]  # partial cells past the far border
        for ob in world.obstacles:
            inner |= _raster(ob, cx, cy, res)
        occ[1:-1, 1:-1] = inner
        self.occ = occ
        # Index of the nearest occupied cell of each cell (ties: scipy's choice).
        _, self.nearest = distance_transform_edt(~occ, return_indices=True)

    def closest(self, pts: np.ndarray) -> np.ndarray:
        """Distance [m] from each point to the nearest occupied cell's centre, less half a cell.
        The nearest occupied cells of the point's cell and its 8 neighbours are the candidates."""
        res = self.res
        ix = np.clip(np.floor(pts[:, 0] / res).astype(np.int64) + 1, 0, self.occ.shape[0] - 1)
        iy = np.clip(np.floor(pts[:, 1] / res).astype(np.int64) + 1, 0, self.occ.shape[1] - 1)
        best = np.full(len(pts), np.inf)
        for ox in (-1, 0, 1):
            for oy in (-1, 0, 1):
                jx = np.clip(ix + ox, 0, self.occ.shape[0] - 1)
                jy = np.clip(iy + oy, 0, self.occ.shape[1] - 1)
                qx = (self.nearest[0, jx, jy] - 0.5) * res  # the occupied cell's centre [m]
                qy = (self.nearest[1, jx, jy] - 0.5) * res
                best = np.minimum(best, np.hypot(pts[:, 0] - qx, pts[:, 1] - qy))
        inside = self.occ[ix, iy]
        return np.where(inside, 0.0, np.maximum(best - res / 2, 0.0))


def _raster(ob, cx: np.ndarray, cy: np.ndarray, res: float) -> np.ndarray:
    """Cells whose centre lies inside obstacle ``ob``: a (len(cx), len(cy)) mask, tested only
    within the obstacle's bounding box."""
    from . import geometry

    out = np.zeros((len(cx), len(cy)), dtype=np.bool_)
    if ob.type == "circle":
        (ox, oy), r = ob.center, ob.radius
        box = (ox - r, oy - r, ox + r, oy + r)
    else:
        verts = ob.vertices()
        box = (*verts.min(axis=0), *verts.max(axis=0))
    i0, i1 = max(0, math.floor(box[0] / res - 0.5)), min(len(cx), math.ceil(box[2] / res + 0.5))
    j0, j1 = max(0, math.floor(box[1] / res - 0.5)), min(len(cy), math.ceil(box[3] / res + 0.5))
    if i0 >= i1 or j0 >= j1:
        return out
    X, Y = np.meshgrid(cx[i0:i1], cy[j0:j1], indexing="ij")
    if ob.type == "circle":
        inside = np.hypot(X - ox, Y - oy) < r
    else:
        normals, offsets = geometry.half_planes(verts)
        inside = np.ones(X.shape, dtype=np.bool_)
        for (nx_, ny_), c in zip(normals, offsets):
            inside &= nx_ * X + ny_ * Y < c
    out[i0:i1, j0:j1] = inside
    return out


@numba.njit(cache=True)
def _cast(occ, res, px, py, cos_a, sin_a, max_range):  # noqa: C901  (a numba kernel: one compiled loop)
    """(points, rays) lengths [m] of the rays from each point to the entry of the first occupied
    cell (Amanatides-Woo traversal), capped at ``max_range``; 0 from a point in an occupied cell."""
    nx, ny = occ.shape
    n_pts = px.shape[0]
    n_rays = cos_a.shape[0]
    limit = max_range / res  # in cells
    out = np.empty((n_pts, n_rays))
    for i in range(n_pts):
        x = px[i] / res + 1.0  # grid units, the frame cell first
        y = py[i] / res + 1.0
        x0 = int(math.floor(x))
        y0 = int(math.floor(y))
        if x0 < 0 or x0 >= nx or y0 < 0 or y0 >= ny or occ[x0, y0]:
            for k in range(n_rays):
                out[i, k] = 0.0
            continue
        for k in range(n_rays):
            dx = cos_a[k]
            dy = sin_a[k]
            ix = x0
            iy = y0
            if dx > 0.0:
                sx, tmx, tdx = 1, (ix + 1 - x) / dx, 1.0 / dx
            elif dx < 0.0:
                sx, tmx, tdx = -1, (ix - x) / dx, -1.0 / dx
            else:
                sx, tmx, tdx = 0, np.inf, np.inf
            if dy > 0.0:
                sy, tmy, tdy = 1, (iy + 1 - y) / dy, 1.0 / dy
            elif dy < 0.0:
                sy, tmy, tdy = -1, (iy - y) / dy, -1.0 / dy
            else:
                sy, tmy, tdy = 0, np.inf, np.inf
            hit = limit
            while True:
                if tmx <= tmy:
                    t = tmx
                    ix += sx
                    tmx += tdx
                else:
                    t = tmy
                    iy += sy
                    tmy += tdy
                if t >= limit:
                    break
                if ix < 0 or ix >= nx or iy < 0 or iy >= ny or occ[ix, iy]:
                    hit = t
                    break
            out[i, k] = hit * res
    return out


# -- the metrics ------------------------------------------------------------------------------------


def _resample(waypoints: np.ndarray, step: float) -> np.ndarray:
    """Points along the polyline, its vertices among them, at most ``step`` apart."""
    pts = [waypoints[:1]]
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        n = max(1, math.ceil(float(np.hypot(*(b - a))) / step))
        s = np.arange(1, n + 1)[:, None] / n
        pts.append(a + s * (b - a))
    return np.concatenate(pts)


def _check_rays(n_rays: int, max_range: float) -> None:
    if isinstance(n_rays, bool) or not isinstance(n_rays, (int, np.integer)) or n_rays < 2 or n_rays % 2:
        raise ValueError(f"n_rays: must be an even integer >= 2, got {n_rays!r}")
    if not (math.isfinite(max_range) and max_range > 0):
        raise ValueError(f"max_range: must be a finite number > 0 [m], got {max_range}")


def _metrics(grid: _Grid, waypoints, n_rays: int, max_range: float) -> dict[str, float]:
    wp = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    if len(wp) == 0:
        raise ValueError("waypoints: needs at least one point")
    pts = _resample(wp, grid.res)
    angles = 2 * math.pi * np.arange(n_rays) / n_rays
    rays = _cast(grid.occ, grid.res, np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1]),
                 np.cos(angles), np.sin(angles), float(max_range))
    blocked = rays < max_range - 1e-9
    changes = np.count_nonzero(blocked != np.roll(blocked, -1, axis=1), axis=1)
    half = n_rays // 2
    widths = (rays[:, :half] + rays[:, half:]).min(axis=1)
    length = float(np.sum(np.hypot(*np.diff(wp, axis=0).T)))
    chord = float(np.hypot(*(wp[-1] - wp[0])))
    return {
        "closest_obstacle_distance": float(grid.closest(pts).mean()),
        "average_visibility": float(rays.mean()),
        "dispersion": float(changes.mean() / n_rays),
        "characteristic_dimension": float(widths.mean()),
        "tortuosity": max(1.0, length / chord) if chord > 0 else 1.0,
    }


def _optimal_path(planner, task: Task, robot_radius: float, name: str):
    plan = planner.plan(task.start, task.goal)
    if not plan.reachable:
        raise ValueError(f"{name}: goal {list(task.goal)} is unreachable from start {list(task.start)} for a "
                         f"robot of radius {robot_radius} m: it has no optimal path to measure")
    return plan.waypoints


def task_difficulty(world: World, task: Task, robot_radius: float, waypoints=None, resolution: float = 0.05,
                    n_rays: int = 36, max_range: float = 5.0) -> dict[str, float]:
    """The BARN difficulty metrics (:data:`METRICS`, defined in the module docstring) of ``task``
    in ``world``, along the planner's optimal path for a robot of ``robot_radius`` [m] or along
    ``waypoints`` (a polyline [m], start to goal). ``resolution`` [m]: the grid's cells and the
    path's sampling step; ``n_rays`` (even): rays per point; ``max_range`` [m]: the rays' reach.
    An unreachable task raises :class:`ValueError` naming it."""
    _check_rays(n_rays, max_range)
    grid = _Grid(world, resolution)
    if waypoints is None:
        from .planners import VisibilityGraphPlanner

        waypoints = _optimal_path(VisibilityGraphPlanner(world, robot_radius), task, robot_radius,
                                  f"task (start {list(task.start)}, goal {list(task.goal)})")
    return _metrics(grid, waypoints, n_rays, max_range)


def world_difficulty(world: World, robot_radius: float, **kw) -> list[dict[str, float]]:
    """:func:`task_difficulty` of each of the world's tasks (``tasks[i]`` named in errors), the grid
    and the planner built once. Keywords: ``resolution``, ``n_rays``, ``max_range``."""
    from .planners import VisibilityGraphPlanner

    unknown = sorted(set(kw) - {"resolution", "n_rays", "max_range"})
    if unknown:
        raise TypeError(f"world_difficulty: unknown keyword {unknown[0]!r} (known: resolution, n_rays, max_range)")
    resolution = kw.get("resolution", 0.05)
    n_rays = kw.get("n_rays", 36)
    max_range = kw.get("max_range", 5.0)
    _check_rays(n_rays, max_range)
    grid = _Grid(world, resolution)
    planner = VisibilityGraphPlanner(world, robot_radius) if world.tasks else None
    return [_metrics(grid, _optimal_path(planner, t, robot_radius, f"tasks[{i}]"), n_rays, max_range)
            for i, t in enumerate(world.tasks)]

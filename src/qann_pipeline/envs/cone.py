"""The exact sonar cone: distance [m] to the nearest obstacle point inside each sonar's sector.

A sonar's sector has its apex o at the transducer (on the body rim), its axis along
heading + mount angle, half-angle h = cone_deg / 2 (< 90 deg) and radius max_range. With h < 90
deg the infinite cone is the intersection of two half-planes through o (left of the right
boundary ray b2, right of the left one b1), so per shape the nearest point is exact:

- segment: the cone cuts it to one interval [t0, t1] (clipped against the two half-planes) and
  |p(t) - o| is convex in t, so the minimum is at the segment's closest point to o clamped to
  [t0, t1] (an end of the segment or a crossing with a boundary ray otherwise);
- disk: if o -> centre lies in the cone, |c - o| - r; else the minimum lies on a boundary ray,
  at the ray's first crossing with the circle;
- o inside a disk or convex polygon (or touching it): 0.

A shape counts when that distance is <= max_range. All 8 readings come from one numba call
(:func:`cone_ranges`) on the float64 arrays of a :class:`ConeWorld`, built once per world. Each
polygon carries a bounding disk: its distance in the cone is a lower bound of the polygon's, so a
polygon whose bound is no nearer than the best reading so far is skipped, never one that could
be nearer (an exact cull; it also drops polygons beyond max_range or outside the cone).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pymunk

INF = math.inf


@numba.njit(cache=True)
def _disk(ox, oy, b1x, b1y, b2x, b2y, cx, cy, r):
    """Distance [m] from o to the nearest point of the disk (c, r) in the cone between the unit
    boundary directions b2 (right) and b1 (left); inf when they do not meet."""
    dx, dy = cx - ox, cy - oy
    d2 = dx * dx + dy * dy
    if d2 <= r * r:
        return 0.0
    if b2x * dy - b2y * dx >= 0.0 and dx * b1y - dy * b1x >= 0.0:
        return math.sqrt(d2) - r
    best = INF
    for k in range(2):
        bx, by = (b1x, b1y) if k == 0 else (b2x, b2y)
        t = bx * dx + by * dy  # [m] along the ray to the foot of the centre
        q = r * r - (d2 - t * t)  # [m^2] (half chord)^2
        if t > 0.0 and q >= 0.0:
            best = min(best, t - math.sqrt(q))
    return best


@numba.njit(cache=True)
def _clip(f0, f1, lo, hi):
    """Clip [lo, hi] to where f0 + t (f1 - f0) >= 0, for t the segment's parameter (0 at P, 1 at Q;
    f in m^2); lo > hi when nothing is left."""
    if f0 >= 0.0 and f1 >= 0.0:
        return lo, hi
    if f0 < 0.0 and f1 < 0.0:
        return 1.0, 0.0
    t = f0 / (f0 - f1)  # signs differ, so f0 != f1
    return (max(lo, t), hi) if f0 < 0.0 else (lo, min(hi, t))


@numba.njit(cache=True)
def _segment(ox, oy, b1x, b1y, b2x, b2y, px, py, qx, qy):
    """Distance [m] from o to the nearest point of segment PQ in the cone (as :func:`_disk`)."""
    ax, ay, cx, cy = px - ox, py - oy, qx - ox, qy - oy
    lo, hi = _clip(b2x * ay - b2y * ax, b2x * cy - b2y * cx, 0.0, 1.0)
    lo, hi = _clip(ax * b1y - ay * b1x, cx * b1y - cy * b1x, lo, hi)
    if lo > hi:
        return INF
    ex, ey = qx - px, qy - py
    ee = ex * ex + ey * ey
    t = -(ax * ex + ay * ey) / ee if ee > 0.0 else 0.0
    t = min(max(t, lo), hi)
    return math.hypot(ax + t * ex, ay + t * ey)


@numba.njit(cache=True)
def cone_ranges(x, y, heading, spec, segments, polygons, bounds, circles, out):
    """Writes the noise-free reading [m] of each sonar into ``out``.

    Robot at (x, y) [m], ``heading`` [rad]. ``spec``: rim radius [m], cone half-angle [rad],
    min_range, max_range [m], then one mount angle [rad] per sonar. ``segments`` (n, 4) [m]
    x1, y1, x2, y2: the edges of the convex polygons, then free segments (walls);
    ``polygons`` (k, 2) int: [start, end) rows of each polygon's edges, counter-clockwise;
    ``bounds`` (k, 3) [m] a disk (cx, cy, r) containing each polygon; ``circles`` (m, 3) [m].
    """
    rim, half, rmin, rmax = spec[0], spec[1], spec[2], spec[3]
    ch, sh = math.cos(half), math.sin(half)
    n_edges = polygons[-1, 1] if polygons.shape[0] > 0 else 0
    for i in range(spec.shape[0] - 4):
        a = heading + spec[4 + i]
        ux, uy = math.cos(a), math.sin(a)
        ox, oy = x + rim * ux, y + rim * uy  # the transducer
        b1x, b1y = ux * ch - uy * sh, ux * sh + uy * ch  # left boundary ray
        b2x, b2y = ux * ch + uy * sh, uy * ch - ux * sh  # right boundary ray
        best = rmax
        for j in range(circles.shape[0]):
            best = min(best, _disk(ox, oy, b1x, b1y, b2x, b2y, circles[j, 0], circles[j, 1], circles[j, 2]))
        for j in range(n_edges, segments.shape[0]):
            s = segments[j]
            best = min(best, _segment(ox, oy, b1x, b1y, b2x, b2y, s[0], s[1], s[2], s[3]))
        for k in range(polygons.shape[0]):
            if _disk(ox, oy, b1x, b1y, b2x, b2y, bounds[k, 0], bounds[k, 1], bounds[k, 2]) >= best:
                continue  # nothing of it can be nearer
            inside = True
            for j in range(polygons[k, 0], polygons[k, 1]):
                s = segments[j]
                if (s[2] - s[0]) * (oy - s[1]) - (s[3] - s[1]) * (ox - s[0]) < 0.0:
                    inside = False
                best = min(best, _segment(ox, oy, b1x, b1y, b2x, b2y, s[0], s[1], s[2], s[3]))
            if inside:
                best = 0.0
        out[i] = max(best, rmin)


class ConeWorld:
    """A static world as the arrays of :func:`cone_ranges` (all in m): convex polygons (each an
    (n, 2) vertex array), free segments ((x1, y1), (x2, y2)) and circles (cx, cy, r)."""

    def __init__(self, polygons=(), segments=(), circles=()):
        rows, ranges, bounds = [], [], []
        for poly in polygons:
            v = np.asarray(poly, dtype=float)
            x, y = v[:, 0], v[:, 1]
            if np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y) < 0:  # clockwise: reverse
                v = v[::-1]
            c = v.mean(axis=0)
            bounds.append((c[0], c[1], float(np.max(np.hypot(*(v - c).T))) * (1 + 1e-12)))
            ranges.append((len(rows), len(rows) + len(v)))
            rows += [(*v[j], *v[(j + 1) % len(v)]) for j in range(len(v))]
        rows += [(*a, *b) for a, b in segments]
        self.segments = np.array(rows, dtype=float).reshape(-1, 4)
        self.polygons = np.array(ranges, dtype=np.int64).reshape(-1, 2)
        self.bounds = np.array(bounds, dtype=float).reshape(-1, 3)
        self.circles = np.array(circles, dtype=float).reshape(-1, 3)

    @classmethod
    def from_space(cls, space: pymunk.Space) -> ConeWorld:
        """The shapes [m] of a pymunk space: polys and segments of radius 0, and circles."""
        polygons, segments, circles = [], [], []
        for s in space.shapes:
            to_world = s.body.local_to_world
            if isinstance(s, pymunk.Circle):
                circles.append((*to_world(s.offset), s.radius))
            elif isinstance(s, pymunk.Poly) and s.radius == 0:
                polygons.append([tuple(to_world(p)) for p in s.get_vertices()])
            elif isinstance(s, pymunk.Segment) and s.radius == 0:
                segments.append((tuple(to_world(s.a)), tuple(to_world(s.b))))
            else:
                raise ValueError(f"the cone model needs radius-0 polys and segments, got {s!r}")
        return cls(polygons, segments, circles)

    def ranges(self, x: float, y: float, heading: float, spec: np.ndarray, out: np.ndarray) -> np.ndarray:
        """The readings [m] into ``out`` for a robot at (x, y) [m], heading [rad]; ``spec`` as in
        :func:`cone_ranges`."""
        cone_ranges(x, y, heading, spec, self.segments, self.polygons, self.bounds, self.circles, out)
        return out

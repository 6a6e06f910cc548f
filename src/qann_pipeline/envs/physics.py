"""Compiled physics of record-equivalent moves and sonar readings, for any number of worlds.

One :class:`WorldBank` holds the static shapes of one or more worlds as flat float64 arrays, each
world with a uniform grid over its shapes, so that a sonar cone or a swept move consults only the
shapes of the grid cells it can reach: its cost does not grow with the number of obstacles.

The move is pymunk's, re-implemented: an action's arc is swept as chords (:mod:`.robot`), each a
segment query of radius r + sagitta, and the first contact is Chipmunk2D's
``cpSpaceSegmentQueryFirst`` over the shapes, computed the way its per-shape queries compute it
(Munk2D, the Chipmunk2D of pymunk 7: ``cpShapeSegmentQuery`` = a point query, a contact at alpha 0
when the start is within the radius, else ``cpPolyShapeSegmentQuery``, ``CircleSegmentQuery`` or
``cpSegmentShapeSegmentQuery``), operation by operation in IEEE double precision, so the alphas
are the same floats; the space keeps only a contact with alpha < 1. A test steps the gymnasium
env (pymunk) and this side by side (tests/test_engine.py).

The sonar cone is :func:`.cone.cone_ranges`' arithmetic over the grid's candidate shapes: the
readings are minima over shapes, so visiting fewer shapes (only those in cells that meet the
cone's bounding box) gives the same floats.

``math.hypot`` is CPython 3.11's algorithm (:func:`py_hypot`): numba's differs from it in the
last bit for about one pair in 160, which would move rewards by an ulp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np
import pymunk

from .cone import ConeWorld, _disk, _segment

DBL_MIN = 2.2250738585072014e-308
NO_HIT = 2.0  # an alpha no query returns: "no contact"
BACKOFF = 1e-6  # [m] the robot stops this far short of the contact point (as .robot)
CULL = 1e-7  # [m] margin of the bounding-disk culls (float errors are ~1e-15 m)
POLY, CIRCLE = 0, 1

jit = numba.njit(cache=True, error_model="numpy")


# -- CPython's math.hypot ---------------------------------------------------------------------


@jit
def _split_mul(x, y):
    """(x * y, its exact rounding error): Dekker's product (CPython's dl_mul with fma)."""
    z = x * y
    c = 134217729.0  # 2**27 + 1, Veltkamp's split
    tx = c * x
    xh = tx - (tx - x)
    xl = x - xh
    ty = c * y
    yh = ty - (ty - y)
    yl = y - yh
    return z, (((xh * yh - z) + xh * yl) + xl * yh) + xl * yl


@jit
def py_hypot(x, y):
    """``math.hypot(x, y)`` bit for bit as CPython 3.11 computes it (vector_norm), finite x, y."""
    ax, ay = abs(x), abs(y)
    mx = ax if ax > ay else ay
    if mx == 0.0:
        return mx
    scale_exp = math.frexp(mx)[1]
    if scale_exp < -1023:
        return DBL_MIN * py_hypot(ax / DBL_MIN, ay / DBL_MIN)
    scale = math.ldexp(1.0, -scale_exp)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for v in (ax, ay):
        v = v * scale
        hi, lo = _split_mul(v, v)
        s = csum + hi
        frac2 += (csum - s) + hi
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _split_mul(-h, h)
    s = csum + hi
    frac2 += (csum - s) + hi
    csum = s
    frac1 += lo
    x2 = csum - 1.0 + (frac1 + frac2)
    h += x2 / (2.0 * h)
    return h / scale


# -- Chipmunk2D's per-shape queries (Munk2D), radius-0 shapes ------------------------------------


@jit
def _closest_on_segment(px, py, ax, ay, bx, by):
    """cpClosetPointOnSegment(p, a, b)."""
    dx, dy = ax - bx, ay - by
    t = (dx * (px - bx) + dy * (py - by)) / (dx * dx + dy * dy)
    m = t if t < 1.0 else 1.0  # cpfclamp01(t) = cpfmax(0, cpfmin(t, 1))
    t = 0.0 if 0.0 > m else m
    return bx + dx * t, by + dy * t


@jit
def _circle_query(cx, cy, r1, ax, ay, bx, by, r2):
    """CircleSegmentQuery: alpha of the first contact of the disk (c, r1) with the segment ab of
    radius r2, or NO_HIT."""
    dax, day = ax - cx, ay - cy
    dbx, dby = bx - cx, by - cy
    rsum = r1 + r2
    aa = dax * dax + day * day
    ab = dax * dbx + day * dby
    qa = aa - 2.0 * ab + (dbx * dbx + dby * dby)
    qb = ab - aa
    det = qb * qb - qa * (aa - rsum * rsum)
    if det >= 0.0:
        t = (-qb - math.sqrt(det)) / qa
        if 0.0 <= t and t <= 1.0:
            return t
    return NO_HIT


@jit
def _poly_distance(px, py, vx, vy, nx, ny, p0, p1):
    """cpPolyShapePointQuery's distance (negative inside) for the planes [p0, p1)."""
    count = p1 - p0
    v0x, v0y = vx[p1 - 1], vy[p1 - 1]
    min_dist = math.inf
    outside = False
    for i in range(count):
        k = p0 + i
        v1x, v1y = vx[k], vy[k]
        outside = outside or (nx[k] * (px - v1x) + ny[k] * (py - v1y) > 0.0)
        cx, cy = _closest_on_segment(px, py, v0x, v0y, v1x, v1y)
        ddx, ddy = px - cx, py - cy
        dist = math.sqrt(ddx * ddx + ddy * ddy)
        if dist < min_dist:
            min_dist = dist
        v0x, v0y = v1x, v1y
    return min_dist if outside else -min_dist


@jit
def _poly_query(vx, vy, nx, ny, p0, p1, ax, ay, bx, by, r2):
    """cpShapeSegmentQuery on a radius-0 poly (planes [p0, p1)): alpha or NO_HIT."""
    if _poly_distance(ax, ay, vx, vy, nx, ny, p0, p1) <= r2:
        return 0.0
    count = p1 - p0
    rsum = 0.0 + r2
    alpha = 1.0
    hit = False
    for i in range(count):
        k = p0 + i
        an = ax * nx[k] + ay * ny[k]
        d = an - (vx[k] * nx[k] + vy[k] * ny[k]) - rsum
        if d < 0.0:
            continue
        bn = bx * nx[k] + by * ny[k]
        if an - bn < 10e-6 and an - bn > -10e-6:
            continue
        t = d / (an - bn)
        if t < 0.0 or 1.0 < t:
            continue
        qx = ax * (1.0 - t) + bx * t
        qy = ay * (1.0 - t) + by * t
        dt = nx[k] * qy - ny[k] * qx
        j = p0 + (i - 1 + count) % count
        dt_min = nx[k] * vy[j] - ny[k] * vx[j]
        dt_max = nx[k] * vy[k] - ny[k] * vx[k]
        if dt_min <= dt and dt <= dt_max:
            alpha = t
            hit = True
    if rsum > 0.0:
        for i in range(count):
            k = p0 + i
            t = _circle_query(vx[k], vy[k], 0.0, ax, ay, bx, by, r2)
            if t != NO_HIT and t < alpha:
                alpha = t
                hit = True
    return alpha if hit else NO_HIT


@jit
def _disk_shape_query(cx, cy, r, ax, ay, bx, by, r2):
    """cpShapeSegmentQuery on a circle shape."""
    dx, dy = ax - cx, ay - cy
    if math.sqrt(dx * dx + dy * dy) - r <= r2:
        return 0.0
    return _circle_query(cx, cy, r, ax, ay, bx, by, r2)


@jit
def _wall_query(s, ax, ay, bx, by, r2):
    """cpShapeSegmentQuery on a radius-0 segment ``s`` = (ax, ay, bx, by, nx, ny)."""
    tax, tay, tbx, tby, nx, ny = s[0], s[1], s[2], s[3], s[4], s[5]
    cx, cy = _closest_on_segment(ax, ay, tax, tay, tbx, tby)
    dx, dy = ax - cx, ay - cy
    if math.sqrt(dx * dx + dy * dy) - 0.0 <= r2:
        return 0.0
    d = (tax - ax) * nx + (tay - ay) * ny
    r = 0.0 + r2
    fnx, fny = (-nx, -ny) if d > 0.0 else (nx, ny)
    ox, oy = fnx * r - ax, fny * r - ay
    sax, say = tax + ox, tay + oy
    sbx, sby = tbx + ox, tby + oy
    ex, ey = bx - ax, by - ay
    if (ex * say - ey * sax) * (ex * sby - ey * sbx) <= 0.0:
        d_offset = d + (-r if d > 0.0 else r)
        ad = -d_offset
        bd = (ex * nx + ey * ny) - d_offset
        if ad * bd < 0.0:
            return ad / (ad - bd)
        return NO_HIT
    if r != 0.0:
        t1 = _circle_query(tax, tay, 0.0, ax, ay, bx, by, r2)
        t2 = _circle_query(tbx, tby, 0.0, ax, ay, bx, by, r2)
        a1 = 1.0 if t1 == NO_HIT else t1
        a2 = 1.0 if t2 == NO_HIT else t2
        if a1 < a2:
            return t1
        return t2
    return NO_HIT


# -- the grid ------------------------------------------------------------------------------------


@jit
def _cells(x0, y0, x1, y1, geo):
    """The cell index range [i0, i1] x [j0, j1] of the box (x0, y0)-(x1, y1) in a world's grid
    ``geo`` = (origin x, origin y, cell size, nx, ny, first cell)."""
    ox, oy, c = geo[0], geo[1], geo[2]
    nx, ny = int(geo[3]), int(geo[4])
    i0 = int(math.floor((x0 - ox) / c))
    i1 = int(math.floor((x1 - ox) / c))
    j0 = int(math.floor((y0 - oy) / c))
    j1 = int(math.floor((y1 - oy) / c))
    return max(i0, 0), min(i1, nx - 1), max(j0, 0), min(j1, ny - 1)


@jit
def _box_misses_wall(s, x0, y0, x1, y1):
    """Whether the wall ``s``'s bounding box misses the box (x0, y0)-(x1, y1)."""
    return min(s[0], s[2]) > x1 or max(s[0], s[2]) < x0 or min(s[1], s[3]) > y1 or max(s[1], s[3]) < y0


@jit
def _bound(sid, n_poly, bounds, circles):
    """The bounding disk (cx, cy, r) of shape ``sid``: a polygon's bound, or the circle itself."""
    if sid < n_poly:
        return bounds[sid, 0], bounds[sid, 1], bounds[sid, 2]
    m = sid - n_poly
    return circles[m, 0], circles[m, 1], circles[m, 2]


@jit
def _capsule_misses(ax, ay, ex, ey, ee, cx, cy, rb, r2):
    """Exact cull: the segment a -> a + e of radius r2 cannot reach the disk (c, rb)."""
    u = ((cx - ax) * ex + (cy - ay) * ey) / ee if ee > 0.0 else 0.0
    u = min(max(u, 0.0), 1.0)
    fx, fy = ax + u * ex - cx, ay + u * ey - cy
    return math.sqrt(fx * fx + fy * fy) > rb + r2 + CULL


@jit
def swept_alpha(w, ax, ay, bx, by, r2, geo, cell_start, items, walls, vx, vy, nx, ny, poly_range, bounds, circles,
                stamps, tick):
    """``space.segment_query_first(a, b, r2)`` of world ``w``: the least alpha < 1 of a contact,
    or NO_HIT. ``stamps`` / ``tick``: marks of the shapes already queried."""
    best = 1.0
    x0, y0, x1, y1 = min(ax, bx) - r2 - CULL, min(ay, by) - r2 - CULL, max(ax, bx) + r2 + CULL, max(ay, by) + r2 + CULL
    for k in range(4):
        s = walls[w, k]
        if _box_misses_wall(s, x0, y0, x1, y1):  # exact cull: farther than r2 from the capsule
            continue
        t = _wall_query(s, ax, ay, bx, by, r2)
        if t < best:
            best = t
    i0, i1, j0, j1 = _cells(min(ax, bx) - r2, min(ay, by) - r2, max(ax, bx) + r2, max(ay, by) + r2, geo)
    first, ncx = int(geo[5]), int(geo[3])
    ex, ey = bx - ax, by - ay
    ee = ex * ex + ey * ey
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            cell = first + j * ncx + i
            for q in range(cell_start[cell], cell_start[cell + 1]):
                s = items[q]
                if stamps[s] == tick:
                    continue
                stamps[s] = tick
                cx, cy, rb = _bound(s, poly_range.shape[0], bounds, circles)
                if _capsule_misses(ax, ay, ex, ey, ee, cx, cy, rb, r2):
                    continue
                if s < poly_range.shape[0]:
                    t = _poly_query(vx, vy, nx, ny, poly_range[s, 0], poly_range[s, 1], ax, ay, bx, by, r2)
                else:
                    t = _disk_shape_query(cx, cy, rb, ax, ay, bx, by, r2)
                if t < best:
                    best = t
    return best if best < 1.0 else NO_HIT


@jit
def segment_candidates(w, ax, ay, bx, by, r2, geo, cell_start, items, walls, bounds, circles, n_poly, stamps, tick,
                       out):
    """The shapes of world ``w`` that the segment a-b of radius ``r2`` can touch: an exact
    superset, by the culls of :func:`swept_alpha` (walls as -1 .. -4, shapes by id), into
    ``out``; returns their number."""
    n = 0
    x0, y0, x1, y1 = min(ax, bx) - r2 - CULL, min(ay, by) - r2 - CULL, max(ax, bx) + r2 + CULL, max(ay, by) + r2 + CULL
    for k in range(4):
        if not _box_misses_wall(walls[w, k], x0, y0, x1, y1):
            out[n] = -(k + 1)
            n += 1
    ex, ey = bx - ax, by - ay
    ee = ex * ex + ey * ey
    i0, i1, j0, j1 = _cells(min(ax, bx) - r2, min(ay, by) - r2, max(ax, bx) + r2, max(ay, by) + r2, geo)
    first, ncx = int(geo[5]), int(geo[3])
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            cell = first + j * ncx + i
            for q in range(cell_start[cell], cell_start[cell + 1]):
                sid = items[q]
                if stamps[sid] == tick:
                    continue
                stamps[sid] = tick
                cx, cy, rb = _bound(sid, n_poly, bounds, circles)
                if not _capsule_misses(ax, ay, ex, ey, ee, cx, cy, rb, r2):
                    out[n] = sid
                    n += 1
    return n


@jit
def cone_ranges_grid(w, x, y, heading, spec, geo, cell_start, items, walls, edges, poly_edges, bounds, circles,  # noqa: C901  (a numba kernel: one compiled loop)
                     stamps, tick0, out):
    """:func:`.cone.cone_ranges` of world ``w`` over its grid's candidate shapes (same floats).
    Uses the ticks tick0 .. tick0 + 7 of ``stamps``."""
    rim, half, rmin, rmax = spec[0], spec[1], spec[2], spec[3]
    ch, sh = math.cos(half), math.sin(half)
    n_poly = poly_edges.shape[0]
    first, ncx = int(geo[5]), int(geo[3])
    for i in range(spec.shape[0] - 4):
        tick = tick0 + i
        a = heading + spec[4 + i]
        ux, uy = math.cos(a), math.sin(a)
        ox, oy = x + rim * ux, y + rim * uy
        b1x, b1y = ux * ch - uy * sh, ux * sh + uy * ch
        b2x, b2y = ux * ch + uy * sh, uy * ch - ux * sh
        best = rmax
        # the sector's bounding box: the apex, the two boundary rays' ends, the axis extremes inside
        x0 = min(ox, min(ox + rmax * b1x, ox + rmax * b2x))
        x1 = max(ox, max(ox + rmax * b1x, ox + rmax * b2x))
        y0 = min(oy, min(oy + rmax * b1y, oy + rmax * b2y))
        y1 = max(oy, max(oy + rmax * b1y, oy + rmax * b2y))
        if -b2y >= 0.0 and b1y >= 0.0:  # +x inside the cone
            x1 = ox + rmax
        if b2y >= 0.0 and -b1y >= 0.0:  # -x
            x0 = ox - rmax
        if b2x >= 0.0 and -b1x >= 0.0:  # +y
            y1 = oy + rmax
        if -b2x >= 0.0 and b1x >= 0.0:  # -y
            y0 = oy - rmax
        x0, y0, x1, y1 = x0 - CULL, y0 - CULL, x1 + CULL, y1 + CULL
        for k in range(4):
            s = walls[w, k]
            if _box_misses_wall(s, x0, y0, x1, y1):  # exact cull: no point of it is in the cone
                continue
            best = min(best, _segment(ox, oy, b1x, b1y, b2x, b2y, s[0], s[1], s[2], s[3]))
        i0, i1, j0, j1 = _cells(x0, y0, x1, y1, geo)
        for jj in range(j0, j1 + 1):
            for ii in range(i0, i1 + 1):
                cell = first + jj * ncx + ii
                for q in range(cell_start[cell], cell_start[cell + 1]):
                    s = items[q]
                    if stamps[s] == tick:
                        continue
                    stamps[s] = tick
                    if s >= n_poly:
                        m = s - n_poly
                        best = min(best, _disk(ox, oy, b1x, b1y, b2x, b2y, circles[m, 0], circles[m, 1],
                                               circles[m, 2]))
                        continue
                    if _disk(ox, oy, b1x, b1y, b2x, b2y, bounds[s, 0], bounds[s, 1], bounds[s, 2]) >= best:
                        continue
                    inside = True
                    for j in range(poly_edges[s, 0], poly_edges[s, 1]):
                        e = edges[j]
                        if (e[2] - e[0]) * (oy - e[1]) - (e[3] - e[1]) * (ox - e[0]) < 0.0:
                            inside = False
                        best = min(best, _segment(ox, oy, b1x, b1y, b2x, b2y, e[0], e[1], e[2], e[3]))
                    if inside:
                        best = 0.0
        out[i] = max(best, rmin)


@jit
def arc_pose(x, y, h, v, omega, t):
    """:func:`.robot.arc_pose`."""
    if abs(omega) < 1e-12:
        return x + v * t * math.cos(h), y + v * t * math.sin(h), h
    h2 = h + omega * t
    rad = v / omega
    return x + rad * (math.sin(h2) - math.sin(h)), y - rad * (math.cos(h2) - math.cos(h)), h2


@jit
def move(w, radius, x, y, h, v, omega, duration, max_chord_angle, geo, cell_start, items, walls, vx, vy, nx, ny,
         poly_range, bounds, circles, stamps, tick0):
    """:func:`.robot.move` on world ``w``: (x, y, heading, fraction, collided). Uses the ticks
    tick0 .. tick0 + n_chords - 1."""
    if v == 0.0:
        return x, y, h + omega * duration, 1.0, False
    turn = abs(omega) * duration
    n = max(1, int(math.ceil(turn / max_chord_angle - 1e-12)))
    dt = duration / n
    sag = 0.0 if omega == 0.0 else abs(v / omega) * (1.0 - math.cos(turn / (2 * n)))
    px, py, ph = x, y, h
    for k in range(n):
        qx, qy, qh = arc_pose(x, y, h, v, omega, (k + 1) * dt)
        alpha = swept_alpha(w, px, py, qx, qy, radius + sag, geo, cell_start, items, walls, vx, vy, nx, ny,
                            poly_range, bounds, circles, stamps, tick0 + k)
        if alpha != NO_HIT:
            length = py_hypot(qx - px, qy - py)
            a = max(0.0, alpha - BACKOFF / length) if length > 0 else 0.0
            return px + a * (qx - px), py + a * (qy - py), ph + a * (qh - ph), (k + a) / n, True
        px, py, ph = qx, qy, qh
    return px, py, ph, 1.0, False


def max_chords(actions, max_chord_angle: float) -> int:
    """The most chords any action's arc is split into (ticks a move uses)."""
    return max(max(1, math.ceil(abs(om) * d / max_chord_angle - 1e-12)) for _, om, d in actions)


# -- the bank of worlds ----------------------------------------------------------------------------


def _normal(ax, ay, bx, by):
    """Chipmunk's cpvnormalize(cpvrperp(b - a)), in the same float operations."""
    px, py = by - ay, -(bx - ax)
    inv = 1.0 / (math.sqrt(px * px + py * py) + DBL_MIN)
    return px * inv, py * inv


@dataclass
class _BankRows:
    """The rows of a :class:`WorldBank`'s arrays, gathered world after world."""

    edges: list = field(default_factory=list)
    poly_edges: list = field(default_factory=list)
    bounds: list = field(default_factory=list)
    circles: list = field(default_factory=list)
    vx: list = field(default_factory=list)
    vy: list = field(default_factory=list)
    nx: list = field(default_factory=list)
    ny: list = field(default_factory=list)
    poly_range: list = field(default_factory=list)
    walls: list = field(default_factory=list)

    def add_cone(self, cone: ConeWorld) -> None:
        """A world's rows of the sonar's arrays: its polygons' edges (their ranges offset into the
        bank's), their bounding disks, its circles."""
        e0 = len(self.edges)
        n_edge = int(cone.polygons[-1, 1]) if len(cone.polygons) else 0
        self.edges.extend(cone.segments[:n_edge].tolist())
        self.poly_edges.extend((cone.polygons + e0).tolist())
        self.bounds.extend(cone.bounds.tolist())
        self.circles.extend(cone.circles.tolist())

    def add_polygons(self, polys) -> list[tuple[float, float, float, float]]:
        """A world's rows of the moves' polygon arrays (vertices, edge normals, vertex ranges);
        returns the polygons' bounding boxes (x0, y0, x1, y1)."""
        boxes = []
        for s in polys:
            verts = [tuple(s.body.local_to_world(p)) for p in s.get_vertices()]
            start = len(self.vx)
            for i, (bx, by) in enumerate(verts):
                ax, ay = verts[i - 1]
                n = _normal(ax, ay, bx, by)
                self.vx.append(bx)
                self.vy.append(by)
                self.nx.append(n[0])
                self.ny.append(n[1])
            self.poly_range.append((start, len(self.vx)))
            xs, ys = [p[0] for p in verts], [p[1] for p in verts]
            boxes.append((min(xs), min(ys), max(xs), max(ys)))
        return boxes


def _split_shapes(space) -> tuple[list, list, list]:
    """A world's pymunk shapes by kind: (polygons, circles, its 4 radius-0 border walls)."""
    polys, circs, segs = [], [], []
    for s in space.shapes:
        if isinstance(s, pymunk.Circle):
            circs.append(s)
        elif isinstance(s, pymunk.Poly):
            polys.append(s)
        elif isinstance(s, pymunk.Segment):
            segs.append(s)
    if len(segs) != 4 or any(s.radius != 0 for s in segs):
        raise ValueError("a world's space needs exactly its 4 radius-0 border walls as segments")
    return polys, circs, segs


def _circle_box(s) -> tuple[float, float, float, float]:
    """A circle's bounding box (x0, y0, x1, y1)."""
    cx, cy = s.body.local_to_world(s.offset)
    return (cx - s.radius, cy - s.radius, cx + s.radius, cy + s.radius)


def _wall_row(s) -> tuple[float, float, float, float, float, float]:
    """A border wall's row of ``walls``: ax, ay, bx, by, nx, ny."""
    a, b = tuple(s.body.local_to_world(s.a)), tuple(s.body.local_to_world(s.b))
    dx, dy = b[0] - a[0], b[1] - a[1]
    inv = 1.0 / (math.sqrt(dx * dx + dy * dy) + DBL_MIN)
    ux, uy = dx * inv, dy * inv
    return (a[0], a[1], b[0], b[1], uy, -ux)  # cpvrperp(cpvnormalize(b - a))


@dataclass(frozen=True)
class _Grid:
    """One world's uniform grid: origin, cell size [m], cells along x and y, and the shape ids
    registered in each cell (row after row)."""

    ox: float
    oy: float
    cell: float
    ncx: int
    ncy: int
    lists: list[list[int]]


def _world_grid(boxes, wall_rows, reach: float, cell: float | None) -> _Grid:
    """The grid over a world's walls and shape boxes ((id, (x0, y0, x1, y1))): cells of ``cell``
    (default a quarter of ``reach``), at least the world's largest side / 256; each shape is
    registered in every cell its box meets."""
    xs = [r[0] for r in wall_rows] + [r[2] for r in wall_rows] + [b[0] for _, b in boxes] + [b[2] for _, b in boxes]
    ys = [r[1] for r in wall_rows] + [r[3] for r in wall_rows] + [b[1] for _, b in boxes] + [b[3] for _, b in boxes]
    ox, oy = min(xs), min(ys)
    side = max(max(xs) - ox, max(ys) - oy, 1e-9)
    c = max(cell or reach / 4.0, side / 256.0)
    ncx = max(1, int(math.floor((max(xs) - ox) / c)) + 1)
    ncy = max(1, int(math.floor((max(ys) - oy) / c)) + 1)
    lists = [[] for _ in range(ncx * ncy)]
    for sid, (x0, y0, x1, y1) in boxes:
        i0, i1 = max(0, int(math.floor((x0 - ox) / c))), min(ncx - 1, int(math.floor((x1 - ox) / c)))
        j0, j1 = max(0, int(math.floor((y0 - oy) / c))), min(ncy - 1, int(math.floor((y1 - oy) / c)))
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                lists[j * ncx + i].append(sid)
    return _Grid(ox, oy, c, ncx, ncy, lists)


def _grids(per_world_shapes, n_polys: int, reach: float, cell: float | None) -> tuple[list, list, list]:
    """Every world's grid, concatenated: (geo rows (ox, oy, cell, ncx, ncy, first cell), the
    cells' starts into the items, the items: shape ids, cell after cell)."""
    p_off = c_off = 0
    geos, starts, items, cell_first = [], [0], [], 0
    for world_polys, world_circles, wall_rows in per_world_shapes:
        boxes = [(p_off + k, b) for k, b in enumerate(world_polys)]
        boxes += [(n_polys + c_off + k, b) for k, b in enumerate(world_circles)]
        p_off += len(world_polys)
        c_off += len(world_circles)
        g = _world_grid(boxes, wall_rows, reach, cell)
        for lst in g.lists:
            items.extend(lst)
            starts.append(len(items))
        geos.append((g.ox, g.oy, g.cell, g.ncx, g.ncy, cell_first))
        cell_first += g.ncx * g.ncy
    return geos, starts, items


class WorldBank:
    """The static shapes of ``spaces`` (pymunk spaces built by :func:`.space.build_space`, one
    per world) as the arrays of the compiled queries, with a uniform grid per world.

    Shape ids: polygons 0 .. P-1, circles P .. P+C-1 (over all worlds); each world's 4 border
    walls apart (``walls[w]``: ax, ay, bx, by, nx, ny). ``cell`` [m] is the grid's cell size
    (default: a quarter of the sonar's reach, at least the world's largest side / 256)."""

    def __init__(self, spaces, reach: float, cell: float | None = None):
        rows = _BankRows()
        per_world_shapes = []  # each world's (polygon boxes, circle boxes, wall rows), for its grid
        poly_shapes, circle_shapes, self.wall_shapes = [], [], []
        for space in spaces:
            cone = ConeWorld.from_space(space)
            polys, circs, segs = _split_shapes(space)
            poly_shapes += polys
            circle_shapes += circs
            self.wall_shapes.append(segs)
            rows.add_cone(cone)
            world_polys = rows.add_polygons(polys)
            world_circles = [_circle_box(s) for s in circs]
            wall_rows = [_wall_row(s) for s in segs]
            rows.walls.append(wall_rows)
            per_world_shapes.append((world_polys, world_circles, wall_rows))
        self.n_polys = len(rows.poly_range)
        self.edges = np.array(rows.edges, dtype=np.float64).reshape(-1, 4)
        self.poly_edges = np.array(rows.poly_edges, dtype=np.int64).reshape(-1, 2)
        self.bounds = np.array(rows.bounds, dtype=np.float64).reshape(-1, 3)
        self.circles = np.array(rows.circles, dtype=np.float64).reshape(-1, 3)
        self.vx, self.vy = np.array(rows.vx, dtype=np.float64), np.array(rows.vy, dtype=np.float64)
        self.nx, self.ny = np.array(rows.nx, dtype=np.float64), np.array(rows.ny, dtype=np.float64)
        self.poly_range = np.array(rows.poly_range, dtype=np.int64).reshape(-1, 2)
        self.walls = np.array(rows.walls, dtype=np.float64).reshape(-1, 4, 6)
        geos, starts, items = _grids(per_world_shapes, self.n_polys, reach, cell)
        self.geo = np.array(geos, dtype=np.float64).reshape(-1, 6)
        self.cell_start = np.array(starts, dtype=np.int64)
        self.items = np.array(items, dtype=np.int64)
        self.n_worlds = len(rows.walls)
        self.stamps = np.full(self.n_polys + len(rows.circles), -1, dtype=np.int64)
        self.tick = 0
        self.shapes = poly_shapes + circle_shapes  # the pymunk shape of each id
        self._out = np.empty(len(self.shapes) + 4, dtype=np.int64)

    @classmethod
    def from_worlds(cls, worlds, reach: float, cell: float | None = None) -> WorldBank:
        from .space import build_space

        return cls([build_space(w) for w in worlds], reach, cell)

    def ticks(self, n: int) -> int:
        """Reserve n stamp ticks; returns the first."""
        t = self.tick
        self.tick += n
        return t

    # one-robot entry points (the gymnasium env's cone and tests)

    def cone(self, w: int, x: float, y: float, heading: float, spec: np.ndarray, out: np.ndarray) -> np.ndarray:
        cone_ranges_grid(w, x, y, heading, spec, self.geo[w], self.cell_start, self.items, self.walls, self.edges,
                         self.poly_edges, self.bounds, self.circles, self.stamps, self.ticks(len(spec) - 4), out)
        return out

    def segment_alpha(self, w: int, a, b, radius: float) -> float:
        """First-contact alpha of the segment a-b of ``radius`` in world ``w``, or NO_HIT."""
        return swept_alpha(w, a[0], a[1], b[0], b[1], radius, self.geo[w], self.cell_start, self.items, self.walls,
                           self.vx, self.vy, self.nx, self.ny, self.poly_range, self.bounds, self.circles,
                           self.stamps, self.ticks(1))

    def segment_shapes(self, w: int, a, b, radius: float) -> list:
        """The pymunk shapes of world ``w`` (walls included) that the segment a-b of ``radius``
        can touch: an exact superset of those a query finds."""
        n = segment_candidates(w, a[0], a[1], b[0], b[1], radius, self.geo[w], self.cell_start, self.items,
                               self.walls, self.bounds, self.circles, self.n_polys, self.stamps, self.ticks(1),
                               self._out)
        walls = self.wall_shapes[w]
        return [walls[-i - 1] if i < 0 else self.shapes[i] for i in self._out[:n].tolist()]

    def candidates(self, w: int, x0: float, y0: float, x1: float, y1: float) -> list[int]:
        """Shape ids registered in the cells that meet the box (x0, y0)-(x1, y1) of world ``w``."""
        i0, i1, j0, j1 = _cells(x0, y0, x1, y1, self.geo[w])
        first, ncx = int(self.geo[w, 5]), int(self.geo[w, 3])
        out = set()
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                c = first + j * ncx + i
                out.update(self.items[self.cell_start[c]:self.cell_start[c + 1]].tolist())
        return sorted(out)

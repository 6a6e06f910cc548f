"""Plane geometry shared by the world validator, the planner and the tests.

Obstacles reduce to two primitives: convex polygons (counter-clockwise ``(m, 2)`` arrays) and
circles. Distances are signed: negative inside the shape.
"""

from __future__ import annotations

import math

import numpy as np

Array = np.ndarray


def rect_vertices(center, size, angle: float) -> Array:
    """Corners of a rectangle of ``size = (width, height)`` [m] rotated by ``angle`` [rad], CCW."""
    cx, cy = center
    hw, hh = size[0] / 2.0, size[1] / 2.0
    local = np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]])
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.array([cx, cy])


def signed_area(vertices: Array) -> float:
    x, y = vertices[:, 0], vertices[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def as_ccw(vertices: Array) -> Array:
    vertices = np.asarray(vertices, dtype=float)
    return vertices[::-1].copy() if signed_area(vertices) < 0 else vertices


def convexity_problem(vertices: Array, tol: float = 1e-12) -> str | None:
    """``None`` when ``vertices`` form a convex polygon with positive area (either orientation;
    collinear vertices allowed), else a short reason."""
    v = np.asarray(vertices, dtype=float)
    if len(v) < 3:
        return f"needs at least 3 vertices, got {len(v)}"
    e = np.roll(v, -1, axis=0) - v
    if np.any(np.hypot(e[:, 0], e[:, 1]) <= tol):
        return "has repeated consecutive vertices"
    scale = max(float(np.max(np.abs(v - v.mean(axis=0)))) ** 2, 1.0)
    cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    if np.any(cross > tol * scale) and np.any(cross < -tol * scale):
        return "is not convex"
    if abs(signed_area(v)) <= 1e-12 * scale:
        return "has zero area"
    # All turns the same way can still wind twice (a pentagram): total turning must be 2*pi.
    angles = np.arctan2(cross, np.sum(e * np.roll(e, -1, axis=0), axis=1))
    if abs(abs(float(np.sum(angles))) - 2 * math.pi) > 1e-6:
        return "is not convex (self-intersecting)"
    return None


def polygon_signed_distance(point, vertices: Array) -> float:
    """Signed distance [m] from ``point`` to a convex CCW polygon (negative inside)."""
    p = np.asarray(point, dtype=float)
    a = vertices
    b = np.roll(vertices, -1, axis=0)
    ab = b - a
    ap = p - a
    t = np.clip(np.sum(ap * ab, axis=1) / np.sum(ab * ab, axis=1), 0.0, 1.0)
    nearest = a + t[:, None] * ab
    dist = float(np.min(np.hypot(*(p - nearest).T)))
    cross = ab[:, 0] * ap[:, 1] - ab[:, 1] * ap[:, 0]
    inside = bool(np.all(cross > 0.0))
    return -dist if inside else dist


def circle_signed_distance(point, center, radius: float) -> float:
    return math.hypot(point[0] - center[0], point[1] - center[1]) - radius


def box_clearance(point, size) -> float:
    """Distance [m] from ``point`` to the nearest border wall (negative outside the world)."""
    x, y = point
    return min(x, y, size[0] - x, size[1] - y)


def _tangent_half_planes(normal_angles: list[float], anchors: list[Array], rho: float):
    """Intersections of consecutive tangent lines: the circumscribed polygon's vertices."""
    lines = []
    for theta, anchor in zip(normal_angles, anchors):
        n = np.array([math.cos(theta), math.sin(theta)])
        lines.append((n, float(n @ anchor) + rho))
    verts = []
    for (n1, c1), (n2, c2) in zip(lines, lines[1:] + lines[:1]):
        det = n1[0] * n2[1] - n1[1] * n2[0]
        if abs(det) < 1e-12:  # parallel consecutive lines: collinear offset edges
            continue
        x = (c1 * n2[1] - c2 * n1[1]) / det
        y = (n1[0] * c2 - n2[0] * c1) / det
        verts.append((x, y))
    return np.array(verts)


def arc_steps(angle: float, rho: float, max_step: float, max_slack: float) -> int:
    """Number of tangent pieces for an arc of ``angle`` [rad] and radius ``rho`` [m] so that each
    piece turns at most ``max_step`` and bulges at most ``max_slack`` [m] beyond the arc."""
    if rho <= 0 or angle <= 1e-12:
        return 1
    # A piece of angle phi bulges rho * (1 / cos(phi / 2) - 1) beyond the arc.
    slack_step = 2.0 * math.acos(1.0 / (1.0 + max_slack / rho))
    step = min(max_step, slack_step)
    return max(1, math.ceil(angle / step - 1e-9))


def inflate_polygon(vertices: Array, rho: float, max_step: float, max_slack: float) -> Array:
    """A convex polygon that contains the Minkowski sum of ``vertices`` (convex, CCW) with a disk
    of radius ``rho``: the offset edges, and each rounded corner replaced by tangent pieces.

    It lies outside the exact rounded shape by at most ``max_slack`` [m], and a path around a
    corner on it is longer than the arc by a factor of at most tan(s/2)/(s/2) for the piece
    angle ``s <= max_step``.
    """
    v = as_ccw(vertices)
    e = np.roll(v, -1, axis=0) - v
    edge_normals = [math.atan2(-ex, ey) for ex, ey in e]  # outward for CCW: (ey, -ex)
    angles: list[float] = []
    anchors: list[Array] = []
    m = len(v)
    for i in range(m):
        # Corner i sits between edge i-1 and edge i; sweep the normal from one to the other.
        n_in = edge_normals[i - 1]
        n_out = edge_normals[i]
        turn = (n_out - n_in) % (2 * math.pi)
        if turn > math.pi + 1e-9:  # collinear or reflex (not for convex input): no corner
            turn = 0.0
        k = arc_steps(turn, rho, max_step, max_slack)
        # j = 0 would repeat edge i-1's offset line, which the previous corner ended on.
        for j in range(1, k + 1):
            angles.append(n_in + turn * j / k)
            anchors.append(v[i])
    # Collinear vertices repeat a line: keep one of each run of equal normals.
    out_a, out_p = [], []
    for a, p in zip(angles, anchors):
        if out_a and abs(math.remainder(a - out_a[-1], 2 * math.pi)) < 1e-12:
            continue
        out_a.append(a)
        out_p.append(p)
    if len(out_a) > 1 and abs(math.remainder(out_a[0] - out_a[-1], 2 * math.pi)) < 1e-12:
        out_a.pop()
        out_p.pop()
    return _tangent_half_planes(out_a, out_p, rho)


def inflate_circle(center, radius: float, max_step: float, max_slack: float) -> Array:
    """A regular polygon circumscribing the circle of ``radius`` [m] (already inflated)."""
    k = max(8, arc_steps(2 * math.pi, radius, max_step, max_slack))
    theta = np.arange(k) * (2 * math.pi / k)
    r = radius / math.cos(math.pi / k)
    # Vertices halfway between tangent points: the polygon's edges touch the circle.
    return np.column_stack(
        [center[0] + r * np.cos(theta + math.pi / k), center[1] + r * np.sin(theta + math.pi / k)]
    )


def half_planes(vertices: Array) -> tuple[Array, Array]:
    """Outward unit normals ``n`` and offsets ``c`` of a CCW convex polygon: inside is n.x < c."""
    e = np.roll(vertices, -1, axis=0) - vertices
    n = np.column_stack([e[:, 1], -e[:, 0]])
    n /= np.hypot(n[:, 0], n[:, 1])[:, None]
    c = np.sum(n * vertices, axis=1)
    return n, c

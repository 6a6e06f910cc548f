"""Planner lengths against cases worked out by hand (robot radius r = 0.25 m)."""

import math

import pytest

from qann_pipeline.planners import MAX_STEP, VisibilityGraphPlanner, shortest_path
from qann_pipeline.worlds import Circle, Polygon, Rect, World

R = 0.25
TOL = 0.02  # the planner's contract: within 2 % of the true geodesic


def test_open_world_is_the_straight_line():
    w = World((10.0, 10.0))
    res = shortest_path(w, (1.0, 1.0), (9.0, 6.0), R)
    assert res.length == pytest.approx(math.hypot(8.0, 5.0), rel=1e-12)


@pytest.mark.parametrize("radius,d", [(1.0, 3.0), (0.5, 2.0), (2.0, 4.0)])
def test_around_a_circle(radius, d):
    # Start and goal at distance d on either side of a circle of radius rho = radius + r:
    # two tangents of length sqrt(d^2 - rho^2) and the arc between the tangent points,
    # pi - 2 acos(rho / d).
    c = (5.0, 5.0)
    w = World((10.0, 10.0), (Circle(c, radius),))
    rho = radius + R
    exact = 2 * math.sqrt(d * d - rho * rho) + rho * (math.pi - 2 * math.acos(rho / d))
    res = shortest_path(w, (c[0] - d, c[1]), (c[0] + d, c[1]), R)
    assert exact <= res.length <= exact * (1 + TOL)
    # The circumscribed approximation is never shorter, and here much closer than 2 %.
    assert res.length / exact - 1 < (math.tan(MAX_STEP / 2) / (MAX_STEP / 2) - 1)


def test_around_a_square():
    # Square of side 2 centred at (5, 5); start (2, 5), goal (8, 5). Inflated by r, its top
    # corners are arcs of radius r around (4, 6) and (6, 6). The path: tangent from the start to
    # the arc at (4, 6), the arc up to the top (normal at 90 deg), 2 m along y = 6.25, and the
    # mirror image. From C = (4, 6), the start lies at angle beta = atan2(-1, -2) and distance
    # sqrt(5); the upper tangent point's normal is at beta - acos(r / sqrt(5)).
    w = World((10.0, 10.0), (Rect((5.0, 5.0), (2.0, 2.0), 0.0),))
    dist = math.sqrt(5.0)
    tangent = math.sqrt(dist**2 - R**2)
    normal = math.atan2(-1.0, -2.0) % (2 * math.pi) - math.acos(R / dist)
    arc = normal - math.pi / 2
    exact = 2 * (tangent + R * arc) + 2.0
    res = shortest_path(w, (2.0, 5.0), (8.0, 5.0), R)
    assert exact <= res.length <= exact * (1 + TOL)


def test_through_a_gap_and_not_through_a_narrow_one():
    # A wall across the room at x = 5 with a 1.0 m gap centred at y = 5: the path goes straight
    # through (1.0 > 2r). With a 0.4 m gap (< 2r = 0.5) the robot cannot pass at all.
    def walls(gap):
        lo = 5.0 - gap / 2
        hi = 5.0 + gap / 2
        return World((10.0, 10.0), (Rect((5.0, lo / 2), (0.2, lo), 0.0),
                                    Rect((5.0, (10.0 + hi) / 2), (0.2, 10.0 - hi), 0.0)))

    res = shortest_path(walls(1.0), (2.0, 5.0), (8.0, 5.0), R)
    assert res.length == pytest.approx(6.0, rel=1e-9)
    res = shortest_path(walls(0.4), (2.0, 5.0), (8.0, 5.0), R)
    assert not res.reachable and res.length == math.inf


def test_wall_with_gap_off_the_line():
    # Gap of 1.0 m at y in [8, 9]; start (2, 5), goal (8, 5). The robot passes the wall's corner
    # at (4.9, 8) and (5.1, 8) inflated by r: approximately two straight legs to (5, 8.25)
    # (bounded below by that, above by going through the gap's centre (5, 8.5)).
    world = World((10.0, 10.0), (Rect((5.0, 4.0), (0.2, 8.0), 0.0), Rect((5.0, 9.5), (0.2, 1.0), 0.0)))
    res = shortest_path(world, (2.0, 5.0), (8.0, 5.0), R)
    lower = 2 * math.hypot(3.0, 3.25)
    upper = 2 * math.hypot(3.0, 3.5)
    assert lower < res.length < upper
    assert any(abs(y - 8.0) < 0.3 for _, y in res.waypoints)


def test_walls_of_the_world_inflate_too():
    # Start and goal near the bottom wall with a block in between that touches the wall.
    w = World((10.0, 4.0), (Rect((5.0, 1.0), (1.0, 2.0), 0.0),))
    res = shortest_path(w, (2.0, 0.5), (8.0, 0.5), R)
    # Must go over the block (top at y = 2, inflated 2.25): at least up and down 1.75 m each.
    assert res.length > 2 * math.hypot(2.5, 1.75)


def test_polygon_obstacle_equals_rect_obstacle():
    rect = Rect((5.0, 5.0), (2.0, 1.0), 0.4)
    poly = Polygon(tuple(map(tuple, rect.vertices().tolist())))
    a = shortest_path(World((10.0, 10.0), (rect,)), (1.0, 4.0), (9.0, 6.0), R)
    b = shortest_path(World((10.0, 10.0), (poly,)), (1.0, 4.0), (9.0, 6.0), R)
    assert a.length == pytest.approx(b.length, rel=1e-9)


def test_planner_is_reusable_and_symmetric(cluttered_world):
    planner = VisibilityGraphPlanner(cluttered_world, R)
    for t in cluttered_world.tasks:
        ab = planner.plan(t.start, t.goal)
        ba = planner.plan(t.goal, t.start)
        assert ab.reachable
        assert ab.length == pytest.approx(ba.length, rel=1e-9)
        assert ab.length >= math.dist(t.start, t.goal)
        # Each leg of the path stays clear of every obstacle (sampled along the leg).
        for p, q in zip(ab.waypoints, ab.waypoints[1:]):
            for s in [i / 20 for i in range(21)]:
                pt = (p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1]))
                assert cluttered_world.clearance(pt) >= R - 1e-6

"""Planner lengths against cases worked out by hand (robot radius r = 0.25 m)."""

import math

import pytest

from qann_pipeline.worlds import Circle, Polygon, Rect, World
from qann_pipeline.worlds.planners import MAX_STEP, VisibilityGraphPlanner, shortest_path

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


# -- the scalable planner against the dense visibility graph it replaced ------------------------

import numpy as np  # noqa: E402

from qann_pipeline.bench import planner_world  # noqa: E402
from reference_planner import VisibilityGraphPlanner as DensePlanner  # noqa: E402


def _random_world(seed: int, n: int, size: float = 12.0) -> World:
    rng = np.random.default_rng(seed)
    obs = []
    for _ in range(n):
        c = tuple(rng.uniform(0.5, size - 0.5, 2).tolist())
        kind = rng.integers(3)
        if kind == 0:
            obs.append(Circle(c, float(rng.uniform(0.2, 0.9))))
        elif kind == 1:
            obs.append(Rect(c, tuple(rng.uniform(0.2, 2.5, 2).tolist()), float(rng.uniform(-3, 3))))
        else:
            k = int(rng.integers(3, 8))
            ang = np.sort(rng.uniform(0, 2 * math.pi, k))
            rad = rng.uniform(0.3, 1.0)
            obs.append(Polygon(tuple((c[0] + rad * math.cos(a), c[1] + rad * math.sin(a)) for a in ang)))
    return World((size, size), tuple(obs))


@pytest.mark.parametrize("seed", range(12))
def test_same_shortest_paths_as_the_dense_graph(seed):
    # Random worlds of every obstacle type (overlaps, touching walls, closed pockets): the lazy A*
    # over the gridded segment tests finds the same length as Dijkstra over the full graph, and the
    # same verdict where no path exists.
    w = _random_world(seed, n=6 + seed)
    new, dense = VisibilityGraphPlanner(w, R), DensePlanner(w, R)
    assert len(new.vertices) == len(dense.vertices)
    rng = np.random.default_rng(100 + seed)
    checked = 0
    for _ in range(40):
        s, g = rng.uniform(R, 12.0 - R, (2, 2))
        if not (dense.point_is_free(s) and dense.point_is_free(g)):
            assert not new.plan(s, g).reachable
            continue
        a, b = new.plan(s, g), dense.plan(s, g)
        assert a.reachable == b.reachable, (s, g)
        if a.reachable:
            assert a.length == pytest.approx(b.length, rel=1e-9, abs=1e-9)
            assert a.waypoints[0] == tuple(s) and a.waypoints[-1] == tuple(g)
            assert sum(math.dist(p, q) for p, q in zip(a.waypoints, a.waypoints[1:])) == pytest.approx(a.length)
        checked += 1
    assert checked >= 10


def test_gridded_segment_test_equals_the_brute_force_one():
    w = _random_world(7, n=25, size=15.0)
    new, dense = VisibilityGraphPlanner(w, R), DensePlanner(w, R)
    rng = np.random.default_rng(0)
    a = rng.uniform(R, 15.0 - R, (3000, 2))
    b = rng.uniform(R, 15.0 - R, (3000, 2))
    b[:500] = a[:500] + rng.normal(0, 0.3, (500, 2))  # short segments, inside one or two cells
    b[500:600, 0] = a[500:600, 0]  # vertical and horizontal ones: the walk's zero steps
    b[600:700, 1] = a[600:700, 1]
    b = np.clip(b, R, 15.0 - R)
    expected = dense._blocked(a, b)
    got = np.array([new._blocked_one(p, q) for p, q in zip(a, b)])
    assert expected.any() and (~expected).any()
    assert np.array_equal(got, expected)


def test_a_goal_walled_off_is_unreachable_by_the_components():
    # A wall across a large world: no path; decided by the free-space components, so the search
    # never runs (the A* kernel is replaced by one that fails if called).
    w = World((60.0, 60.0), (Rect((30.0, 30.0), (0.4, 60.0), 0.0),)
              + tuple(Circle((float(x), float(y)), 0.3) for x in range(3, 58, 4) for y in range(3, 58, 4) if x != 31))
    planner = VisibilityGraphPlanner(w, R)
    assert not planner.connected((5.0, 30.0), (55.0, 30.0))
    assert planner.connected((5.0, 30.0), (5.0, 50.0))
    import qann_pipeline.worlds.planners as mod

    real = mod._astar
    mod._astar = None  # calling it would raise TypeError
    try:
        assert not planner.plan((5.0, 30.0), (55.0, 30.0)).reachable
    finally:
        mod._astar = real
    assert planner.plan((5.0, 30.0), (5.0, 50.0)).reachable


def test_a_large_world_never_admits_a_path_through_an_obstacle():
    w = planner_world(500, size=60.0, seed=3, n_tasks=4)
    planner = VisibilityGraphPlanner(w, R)
    centres = np.array([ob.center for ob in w.obstacles])
    radii = np.array([ob.radius for ob in w.obstacles])
    for t in w.tasks:
        res = planner.plan(t.start, t.goal)
        assert res.reachable
        assert res.length >= math.dist(t.start, t.goal)
        for p, q in zip(res.waypoints, res.waypoints[1:]):
            s = np.linspace(0.0, 1.0, max(2, int(math.dist(p, q) / 0.02)))[:, None]
            pts = np.asarray(p) + s * (np.asarray(q) - np.asarray(p))
            gap = np.hypot(pts[:, None, 0] - centres[None, :, 0], pts[:, None, 1] - centres[None, :, 1]) - radii
            assert gap.min() >= R - 1e-6


def test_a_gap_of_exactly_the_robot_width_is_open_to_every_query():
    # Two walls 0.5 m apart (= 2r, as a 10-pixel gap of a 0.05 m ROS map): the inflated walls touch.
    # The segment test lets the robot pass where they touch, and so must the free-space components,
    # whether or not the straight line is free.
    w = World((10.0, 10.0), (Rect((2.375, 5.0), (4.75, 0.4), 0.0), Rect((7.625, 5.0), (4.75, 0.4), 0.0)))
    new, dense = VisibilityGraphPlanner(w, R), DensePlanner(w, R)
    for s, g in [((5.0, 2.0), (5.0, 8.0)), ((3.0, 2.0), (7.0, 8.0)), ((4.99, 2.0), (5.01, 8.0))]:
        a, b = new.plan(s, g), dense.plan(s, g)
        assert b.reachable and a.length == pytest.approx(b.length, rel=1e-9), (s, g)


def test_far_coordinates_neither_overflow_the_grid_nor_pass_validation():
    from qann_pipeline.worlds import WorldError, world_from_json
    from qann_pipeline.worlds.planners import _cell

    # the cell index is clamped as a float: no integer overflow far outside the grid
    assert (_cell(1e20, 1.0, 10), _cell(-1e20, 1.0, 10), _cell(9.5, 1.0, 10), _cell(10.0, 1.0, 10)) == (9, 0, 9, 9)
    far = Polygon(((4.0, -1e19), (1e19, 0.0), (4.0, 1e19)))
    data = dict(World((10.0, 10.0), (far,)).to_json(), tasks=[{"start": [1.0, 5.0], "goal": [2.0, 8.0]}])
    with pytest.raises(WorldError, match=r"obstacles\[0\]\.vertices\[0\]\[1\]: coordinate -1e\+19 m is beyond "
                                         r"\+-2,000 m \(2 x worlds.limits.max_size\)"):
        world_from_json(data)

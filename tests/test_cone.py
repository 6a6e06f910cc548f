"""The exact sonar cone (envs/cone.py): hand-computed cases, degenerate geometry, the limit of
many rays on random worlds, and the env's choice of sonar model."""

import math

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from qann_pipeline.core.config import ConfigError
from qann_pipeline.envs import ENV_ID, PioneerNavEnv
from qann_pipeline.envs.cone import ConeWorld
from qann_pipeline.envs.config import SonarConfig
from qann_pipeline.envs.sonar import SonarArray
from qann_pipeline.envs.space import QUERY_FILTER, build_space
from qann_pipeline.worlds import (
    Circle,
    GeneratorConfig,
    Rect,
    Task,
    World,
    generate_world,
)

R = 0.25  # [m] robot radius
H = math.radians(15)  # [rad] half-angle of the default 30 deg cone
MAX = 5.0  # [m] max_range
# Sonar #3 (mount +10 deg) with heading -10 deg points along +x from its transducer O.
AXIS = (5.0, 10.0, -math.radians(10))
O = (5.25, 10.0)


def read(obstacles, pose=AXIS, model="cone", rays=1):
    """The 8 noise-free readings [m] for a robot at pose (x, y, heading) among ``obstacles``."""
    space = build_space(World((20.0, 20.0), tuple(obstacles)))
    return SonarArray(SonarConfig(model=model, rays_per_cone=rays), R).read(space, *pose)


def polar(d, deg, origin=O):
    """The point [m] at distance d [m] and angle deg [deg] from ``origin``."""
    return (origin[0] + d * math.cos(math.radians(deg)), origin[1] + d * math.sin(math.radians(deg)))


def wall(d):
    """A thick wall whose face is perpendicular to sonar #3's axis, d [m] ahead of O."""
    return Rect((O[0] + d + 0.5, O[1]), (1.0, 8.0), 0.0)


# -- hand-computed cases ------------------------------------------------------------------------


@pytest.mark.parametrize("d", [0.3, 1.234567, 4.9])
def test_perpendicular_wall_reads_its_distance(d):
    assert read([wall(d)])[3] == pytest.approx(d, abs=1e-12)


def test_grazing_wall_is_seen_at_the_cone_edge():
    # A wall at beta = 5 deg to the axis, 1 m to the left of O: its nearest point (at 85 deg) is
    # outside the cone, so the reading is where the left edge (+15 deg) meets it:
    # t sin(h) = c - t cos(h) tan(beta)  =>  t = c cos(beta) / sin(h + beta).
    c, beta, th = 1.0, math.radians(5), 0.1
    along, normal = (math.cos(beta), -math.sin(beta)), (math.sin(beta), math.cos(beta))
    centre = (O[0] + 3.0 * along[0] + th / 2 * normal[0], O[1] + c + 3.0 * along[1] + th / 2 * normal[1])
    obstacle = Rect(centre, (10.0, th), -beta)
    assert read([obstacle])[3] == pytest.approx(c * math.cos(beta) / math.sin(H + beta), abs=1e-12)
    assert read([obstacle], model="ray")[3] == MAX  # the axis meets it 11.4 m away


@pytest.mark.parametrize("post", [Circle((7.25, 10.0), 0.05), Rect((7.25, 10.0), (0.04, 0.04), 0.0)])
def test_thin_post_between_two_sonar_axes(post):
    # Heading 0: sonars #3 and #4 look at +-10 deg; the post straight ahead is ~11 deg off both.
    pose = (5.0, 10.0, 0.0)
    for i, mount in ((3, 10.0), (4, -10.0)):
        o = polar(R, mount, (5.0, 10.0))
        if isinstance(post, Circle):
            expected = math.dist(o, post.center) - post.radius
        else:  # the rect's corner nearest to o
            expected = math.dist(o, (7.23, 10.02 if mount > 0 else 9.98))
        assert read([post], pose)[i] == pytest.approx(expected, abs=1e-12)
        assert read([post], pose, model="ray")[i] == MAX
    assert read([post], pose)[2] == MAX  # 31 deg off sonar #2's axis


def test_circle_straddling_the_cone_edge():
    # Centre 20 deg off the axis, 2 m away, r = 0.3: it crosses the +15 deg edge, which enters it
    # at t = 2 cos(5 deg) - sqrt(r^2 - (2 sin(5 deg))^2); not at |c - o| - r = 1.7.
    r = 0.3
    expected = 2 * math.cos(math.radians(5)) - math.sqrt(r * r - (2 * math.sin(math.radians(5))) ** 2)
    assert read([Circle(polar(2.0, 20.0), r)])[3] == pytest.approx(expected, abs=1e-12)


def test_rect_corner_just_inside_the_cone():
    # A 0.5 m square whose lower-right corner is 2 m away at 14.5 deg (the square lies up and to
    # the left of it): the nearest point inside is where its lower edge crosses the +15 deg edge.
    x0, y0 = polar(2.0, 14.5)
    square = Rect((x0 - 0.25, y0 + 0.25), (0.5, 0.5), 0.0)
    assert read([square])[3] == pytest.approx((y0 - O[1]) / math.sin(H), abs=1e-12)


def test_obstacles_just_outside_the_cone_are_not_seen():
    x0, y0 = polar(2.0, 15.5)
    square = Rect((x0 - 0.25, y0 + 0.25), (0.5, 0.5), 0.0)  # corner at 15.5 deg, the rest beyond
    disk = Circle(polar(2.0, 20.0), 0.15)  # 2 sin(5 deg) = 0.174 m from the +15 deg edge
    assert read([square])[3] == MAX
    assert read([disk])[3] == MAX
    assert read([Circle(polar(2.0, 20.0), 0.18)])[3] < MAX  # control: a little larger, it is seen


def test_beyond_max_range_reads_max_range():
    assert read([wall(5.2)])[3] == MAX
    assert read([Circle(polar(5.31, 0.0), 0.3)])[3] == MAX
    assert read([Circle(polar(5.29, 0.0), 0.3)])[3] == pytest.approx(4.99, abs=1e-12)


@pytest.mark.parametrize("d", [0.05, 0.0])
def test_nearer_than_min_range_reads_min_range(d):
    assert read([wall(d)])[3] == 0.1


# -- degenerate geometry, on the kernel: apex at the origin, axis +x --------------------------------


def kernel(polygons=(), segments=(), circles=()):
    """One sonar's reading [m], apex (0, 0) (rim 0), axis along +x, 30 deg cone, 0.1-5 m."""
    spec = np.array([0.0, H, 0.1, MAX, 0.0])
    out = ConeWorld(polygons, segments, circles).ranges(0.0, 0.0, 0.0, spec, np.empty(1))
    assert np.isfinite(out).all()
    return float(out[0])


EDGE = (math.cos(H), math.sin(H))  # the left boundary ray


@pytest.mark.parametrize("segment,expected", [
    (((1.0, 0.0), (3.0, 0.0)), 1.0),  # along the axis
    (((3.0, 0.0), (1.0, 0.0)), 1.0),
    (((-1.0, 0.0), (2.0, 0.0)), 0.1),  # through the apex
    (((EDGE[0], EDGE[1]), (3 * EDGE[0], 3 * EDGE[1])), 1.0),  # on the cone's edge
    ((polar(1.0, 16.0, (0, 0)), polar(3.0, 16.0, (0, 0))), MAX),  # along a ray just outside
    (((-5.0, 0.5), (10.0, 0.5)), 0.5 / math.sin(H)),  # parallel to the axis
    (((-1.0, -3.0), (-1.0, 3.0)), MAX),  # behind the apex
    (((2.0, 0.0), (2.0, 0.0)), 2.0),  # zero length, inside
    (((2.0, 1.0), (2.0, 1.0)), MAX),  # zero length, outside (26.6 deg)
    (((0.0, 0.0), (0.0, 0.0)), 0.1),  # zero length, at the apex
])
def test_degenerate_segments(segment, expected):
    assert kernel(segments=[segment]) == pytest.approx(expected, abs=1e-12)


def test_apex_inside_or_on_a_shape_reads_min_range():
    square = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
    assert kernel(polygons=[square]) == 0.1
    assert kernel(polygons=[square[::-1]]) == 0.1  # clockwise
    assert kernel(polygons=[[(0.0, -1.0), (2.0, -1.0), (2.0, 1.0), (0.0, 1.0)]]) == 0.1  # apex on an edge
    assert kernel(circles=[(0.5, 0.0, 1.0)]) == 0.1
    assert kernel(circles=[(-1.0, 0.0, 1.0)]) == 0.1  # on the circle, outside the cone
    assert kernel(circles=[(-2.0, 0.0, 0.5)]) == MAX  # behind
    assert kernel(circles=[(-2 * EDGE[0], -2 * EDGE[1], 0.3)]) == MAX  # behind, on the edge's line
    assert kernel(polygons=[[(p[0] + 3.0, p[1]) for p in square]]) == pytest.approx(2.0, abs=1e-12)


# -- random worlds: the limit of many rays -----------------------------------------------------------


def free_poses(world, rng, n):
    """n random poses (x [m], y [m], heading [rad]) where the robot does not overlap anything."""
    poses = []
    while len(poses) < n:
        p = (float(rng.uniform(0, world.size[0])), float(rng.uniform(0, world.size[1])))
        if world.clearance(p) >= R:
            poses.append((*p, float(rng.uniform(-math.pi, math.pi))))
    return poses


CONE = SonarArray(SonarConfig(), R)
RAYS = {k: SonarArray(SonarConfig(model="ray", rays_per_cone=k), R) for k in (41, 161)}


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1))
def test_cone_is_the_limit_of_many_rays(seed):
    rng = np.random.default_rng(seed)
    world = generate_world(rng, GeneratorConfig(), R, 1, 1)
    space = build_space(world)
    unculled = ConeWorld.from_space(space)
    unculled.bounds[:, 2] = np.inf  # no polygon skipped
    for pose in free_poses(world, rng, 10):
        cone = np.array(CONE.read(space, *pose))
        ray = {k: np.array(rays.read(space, *pose)) for k, rays in RAYS.items()}
        for k in RAYS:
            assert np.all(cone <= ray[k] + 1e-9), (k, pose, cone, ray[k])  # never farther than a ray in the cone
        # 161 rays are 0.19 deg apart: within 5 cm of the exact cone (the largest gap seen is 1.7 cm).
        assert np.all(ray[161] - cone <= 0.05), (pose, cone, ray[161])
        # The bounding-disk cull drops no shape that could be nearer.
        np.testing.assert_array_equal(cone, unculled.ranges(*pose, CONE.spec, np.empty(8)))


# -- the env's sonar model ---------------------------------------------------------------------------


POST_WORLD = World((20.0, 20.0), (Circle((7.25, 10.0), 0.05),), (Task((5.0, 10.0), 0.0, (2.0, 2.0)),))


def test_default_env_uses_the_exact_cone():
    env = gym.make(ENV_ID, world=POST_WORLD)
    obs, _ = env.reset(options={"task": 0})
    assert env.unwrapped.cfg.sonar.model == "cone"
    expected = math.dist(polar(R, 10.0, (5.0, 10.0)), (7.25, 10.0)) - 0.05
    assert env.unwrapped.sonar_ranges[3] == pytest.approx(expected, abs=1e-12)
    assert obs[3] == pytest.approx(expected, abs=1e-6)
    ray = gym.make(ENV_ID, world=POST_WORLD, config={"sonar": {"model": "ray"}})
    obs, _ = ray.reset(options={"task": 0})
    assert obs[3] == MAX


def todays_ray_reading(space, x, y, heading, rays):
    """The ray model as it was before the cone: rays across each cone, nearest first hit [m]."""
    out = []
    offsets = [0.0] if rays == 1 else [-H + 2 * H * j / (rays - 1) for j in range(rays)]
    for mount in (90, 50, 30, 10, -10, -30, -50, -90):
        a = heading + math.radians(mount)
        ox, oy = x + R * math.cos(a), y + R * math.sin(a)
        best = MAX
        for off in offsets:
            b = a + off
            hit = space.segment_query_first((ox, oy), (ox + MAX * math.cos(b), oy + MAX * math.sin(b)), 0.0,
                                            QUERY_FILTER)
            if hit is not None and hit.alpha * MAX < best:
                best = hit.alpha * MAX
        out.append(max(best, 0.1))
    return out


@pytest.mark.parametrize("rays", [1, 3])
def test_ray_model_gives_todays_readings(cluttered_world, rays):
    env = PioneerNavEnv(world=cluttered_world, config={"sonar": {"model": "ray", "rays_per_cone": rays}})
    env.reset(seed=0)
    for a in np.random.default_rng(0).integers(0, 4, 60).tolist():
        assert env.sonar_ranges == todays_ray_reading(env.space, env.x, env.y, env.heading, rays)
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()


def test_unknown_sonar_model_is_rejected(open_world):
    with pytest.raises(ConfigError, match=r"env\.sonar\.model"):
        PioneerNavEnv(world=open_world, config={"sonar": {"model": "cones"}})

"""The structured test worlds (worlds/structured.py): seeded, valid, and structured as promised."""

import bisect
import math

import numpy as np
import pytest

from qann_pipeline.core.config import ConfigError, from_mapping
from qann_pipeline.core.seeds import rng
from qann_pipeline.worlds import CLEARANCE_MARGIN, GenerationError, Rect, world_problems
from qann_pipeline.worlds.planners import VisibilityGraphPlanner
from qann_pipeline.worlds.structured import (
    KINDS,
    STREAM,
    StructuredConfig,
    generate_structured,
    structured_world,
)

R = 0.25  # [m] the robot radius
SMALL = StructuredConfig(n_worlds=8, tasks_per_world=3)  # two worlds of each kind


@pytest.fixture(scope="module")
def worlds():
    return generate_structured(SMALL, 7, R)


def by_kind(worlds, kind):
    out = [w for name, w in worlds if name.startswith(kind + "_")]
    assert out, kind
    return out


def crosses_obstacle(world, a, b, step=0.005):
    """Whether the straight segment a -> b passes through an obstacle (all are axis-aligned rects)."""
    n = max(2, math.ceil(math.dist(a, b) / step))
    pts = np.asarray(a) + np.linspace(0, 1, n)[:, None] * (np.asarray(b) - np.asarray(a))
    lo = np.array([np.subtract(o.center, np.divide(o.size, 2)) for o in world.obstacles])
    hi = np.array([np.add(o.center, np.divide(o.size, 2)) for o in world.obstacles])
    inside = (pts[:, None, :] > lo[None]) & (pts[:, None, :] < hi[None])
    return bool(inside.all(axis=2).any())


def test_same_seed_same_worlds_and_different_seed_different_worlds(worlds):
    again = generate_structured(SMALL, 7, R)
    assert [n for n, _ in again] == [n for n, _ in worlds]
    for (_, a), (_, b) in zip(worlds, again):
        assert a.obstacles == b.obstacles
        assert a.tasks == b.tasks
    other = generate_structured(SMALL, 8, R)
    assert all(a.obstacles != b.obstacles and a.tasks != b.tasks for (_, a), (_, b) in zip(worlds, other))


def test_world_i_comes_from_its_own_stream(worlds):
    name, world = worlds[5]
    kind = SMALL.kinds[5 % len(SMALL.kinds)]
    assert name == f"{kind}_005"
    assert structured_world(rng(7, STREAM, 5), kind, SMALL, R) == world


def test_names_follow_the_kinds_in_turn(worlds):
    assert [n for n, _ in worlds] == [f"{KINDS[i % 4]}_{i:03d}" for i in range(8)]
    only = generate_structured(StructuredConfig(n_worlds=2, tasks_per_world=1, kinds=("wall",)), 0, R)
    assert [n for n, _ in only] == ["wall_000", "wall_001"]


def test_every_kind_yields_valid_worlds(worlds):
    need = R + max(SMALL.start_clearance, CLEARANCE_MARGIN)
    for name, w in worlds:
        assert w.size == SMALL.size
        assert world_problems(w, R) == [], name
        assert len(w.tasks) == SMALL.tasks_per_world
        assert all(isinstance(o, Rect) and o.angle == 0.0 for o in w.obstacles), name
        planner = VisibilityGraphPlanner(w, R)
        for t in w.tasks:
            assert math.dist(t.start, t.goal) >= SMALL.min_start_goal_distance, name
            assert w.clearance(t.start) >= need - 1e-9 and w.clearance(t.goal) >= need - 1e-9, name
            assert -math.pi <= t.heading < math.pi
            plan = planner.plan(t.start, t.goal)
            assert plan.reachable, name
            # No task of these families is solved by driving straight to the goal.
            assert plan.length > math.dist(t.start, t.goal) + 1e-6, name


def lines(world):
    """The x of the vertical and the y of the horizontal wall lines of a rooms world."""
    xs = sorted({round(o.center[0], 6) for o in world.obstacles if o.size[1] > o.size[0]})
    ys = sorted({round(o.center[1], 6) for o in world.obstacles if o.size[0] > o.size[1]})
    return xs, ys


def room(xs, ys, p):
    return bisect.bisect(xs, p[0]), bisect.bisect(ys, p[1])


def test_rooms_start_and_goal_lie_in_rooms_that_are_not_neighbours(worlds):
    for w in by_kind(worlds, "rooms"):
        xs, ys = lines(w)
        assert (len(xs) + 1) * (len(ys) + 1) in (4, 6), (xs, ys)
        for t in w.tasks:
            (a, b), (c, d) = room(xs, ys, t.start), room(xs, ys, t.goal)
            assert abs(a - c) + abs(b - d) >= 2, t
        # Every wall between neighbouring rooms has a door of >= 0.9 m; walls meet without overlap.
        doors = len(xs) * (len(ys) + 1) + len(ys) * (len(xs) + 1)
        length = sum(max(o.size) for o in w.obstacles)
        lines_length = len(xs) * w.size[1] + len(ys) * w.size[0] - len(xs) * len(ys) * SMALL.wall_thickness
        assert length <= lines_length - doors * SMALL.door_width[0] + 1e-6


def test_u_trap_opens_towards_the_start_and_hides_the_goal(worlds):
    for w in by_kind(worlds, "u_trap"):
        walls = [o for o in w.obstacles if math.isclose(min(o.size), SMALL.wall_thickness)]
        assert len(walls) == 3  # the U; its boxes are >= 0.3 m on each side
        tall = [o.size[1] > o.size[0] for o in walls]
        back = walls[[tall.count(v) for v in tall].index(1)]  # the one across the two parallel arms
        arms = [o for o in walls if o is not back]
        k = 0 if back.size[1] > back.size[0] else 1  # the axis across the back wall
        side = np.sign(arms[0].center[k] - back.center[k])
        assert side == np.sign(arms[1].center[k] - back.center[k]) != 0
        lo, hi = sorted(a.center[1 - k] for a in arms)
        for t in w.tasks:
            assert np.sign(t.start[k] - back.center[k]) == side  # on the open side
            assert np.sign(t.goal[k] - back.center[k]) == -side  # behind the closed side
            assert lo < t.start[1 - k] < hi and lo < t.goal[1 - k] < hi  # so the straight line meets the U
            assert crosses_obstacle(w, t.start, t.goal), t


def test_wall_and_corridor_make_long_detours(worlds):
    for kind, least in (("wall", 1.0), ("corridor", 1.5)):
        for w in by_kind(worlds, kind):
            planner = VisibilityGraphPlanner(w, R)
            for t in w.tasks:
                assert planner.plan(t.start, t.goal).length > least * math.dist(t.start, t.goal), (kind, t)
                assert crosses_obstacle(w, t.start, t.goal), (kind, t)


@pytest.mark.parametrize("data, key", [
    ({"n_worlds": 0}, "worlds.structured.n_worlds"),
    ({"tasks_per_world": 0}, "worlds.structured.tasks_per_world"),
    ({"kinds": []}, "worlds.structured.kinds"),
    ({"kinds": ["rooms", "maze"]}, "worlds.structured.kinds[1]"),
    ({"size": [10.0, -1.0]}, "worlds.structured.size"),
    ({"wall_thickness": 0.0}, "worlds.structured.wall_thickness"),
    ({"door_width": [1.4, 0.9]}, "worlds.structured.door_width"),
    ({"door_width": [0.0, 0.9]}, "worlds.structured.door_width"),
    ({"min_start_goal_distance": -1.0}, "worlds.structured.min_start_goal_distance"),
    ({"min_start_goal_distance": 20.0}, "worlds.structured.min_start_goal_distance"),
    ({"start_clearance": -0.1}, "worlds.structured.start_clearance"),
    ({"max_attempts": 0}, "worlds.structured.max_attempts"),
])
def test_config_errors_name_the_key(data, key):
    with pytest.raises(ConfigError) as err:
        from_mapping(StructuredConfig, data, "worlds.structured")
    assert str(err.value).startswith(key + ":")


def test_unknown_kind_names_the_known_ones():
    with pytest.raises(ConfigError, match="known: rooms, corridor, u_trap, wall"):
        StructuredConfig(kinds=("maze",)).check("worlds.structured")
    StructuredConfig().check("worlds.structured")  # the defaults pass


def test_doors_too_narrow_for_the_robot_are_refused():
    with pytest.raises(GenerationError, match=r"door_width \[0.3, 0.4\].*radius 0.25"):
        generate_structured(StructuredConfig(n_worlds=1, door_width=(0.3, 0.4)), 0, R)


def test_an_impossible_world_raises_naming_the_kind_and_settings():
    cfg = StructuredConfig(n_worlds=1, kinds=("u_trap",), size=(6.0, 6.0), min_start_goal_distance=8.0,
                           max_attempts=3)
    with pytest.raises(GenerationError, match=r"u_trap.*3 attempts.*min_start_goal_distance 8.0"):
        generate_structured(cfg, 0, R)


def test_the_pipeline_scores_the_structured_family_beside_the_test_split(debug_pipeline):
    """generate_worlds writes the family (generated kinds and the ROS map), evaluate scores every
    method on it with the same statistics, and every test task of both families gets its
    difficulty."""
    import pandas as pd

    from qann_pipeline.worlds import family_kind, load_world
    from qann_pipeline.worlds.difficulty import METRICS

    cfg, paths, metrics = debug_pipeline
    files = sorted(paths.structured_worlds.glob("*.json"))
    sc = cfg["worlds"]["structured"]
    assert len(files) == sc["n_worlds"] + len(sc["maps"])
    kinds = {family_kind(f.stem) for f in files}
    assert kinds == set(sc["kinds"]) | {"map_office"}
    for f in files:  # each one valid with reachable goals (load_world checks both)
        w = load_world(f, robot_radius=cfg["env"]["robot"]["radius"])
        assert len(w.tasks) == (sc["map_tasks"] if f.stem.startswith("map_") else sc["tasks_per_world"])
    assert metrics["generate_worlds"]["structured"]["worlds"] == len(files)
    ev = metrics["evaluate"]
    fam = ev["families"]["structured"]
    assert fam["worlds"] == len(files) and set(fam["methods"]) == set(ev["methods"])
    ep = pd.read_csv(paths.families / "structured" / "episodes.csv")
    assert set(ep["world"]) == {f.stem for f in files} and set(ep["method"]) == set(ev["methods"])
    # the sensor perturbations on the family too: every nominal episode again under each condition,
    # summarised as the test split's are, and tabled in the report
    from qann_pipeline.reporting.report import family_lines, robustness_table

    pe = pd.read_csv(paths.families / "structured" / "robustness.csv")
    n_conds = len(cfg["evaluate"]["perturbations"])
    assert n_conds > 0 and pe["perturbation"].nunique() == n_conds
    key = ["world", "task", "method", "seed"]
    for _, group in pe.groupby("perturbation"):
        assert sorted(map(tuple, group[key].values.tolist())) == sorted(map(tuple, ep[key].values.tolist()))
    assert list(fam["robustness"]) == ["none", *pe["perturbation"].drop_duplicates()]
    table = robustness_table(fam)
    assert table and all(c in table.splitlines()[0] for c in pe["perturbation"].unique())
    lines = family_lines(None, {"structured": fam}, {}, None, None, paths.figures, paths)
    assert "Robustness on the structured family" in "\n".join(lines) and table in lines
    d = pd.read_csv(paths.families / "difficulty.csv")
    assert set(d["family"]) == {"test", "structured"}
    test_tasks = pd.read_csv(paths.episodes)[["world", "task"]].drop_duplicates()
    assert len(d[d["family"] == "test"]) == len(test_tasks)
    assert len(d[d["family"] == "structured"]) == len(ep[["world", "task"]].drop_duplicates())
    assert (d["tortuosity"] >= 1 - 1e-9).all() and d[list(METRICS)].notna().all().all()
    # the structured worlds are harder than random boxes by construction: every straight line blocked
    assert d[d["family"] == "structured"]["tortuosity"].mean() > d[d["family"] == "test"]["tortuosity"].mean()

"""Hostile world files and robot radii (issue 22): each ends in a one-line error naming the file
and the field or limit, refused from its declared or counted sizes, and nothing non-finite
reaches the planner's compiled kernels."""

import json
import math
import os
import resource
import subprocess
import sys
import threading

import pytest

from qann_pipeline.core.config import ConfigError
from qann_pipeline.core.errors import QannError
from qann_pipeline.envs.render import render_world_png
from qann_pipeline.worlds import (
    Circle,
    Rect,
    Task,
    World,
    WorldError,
    WorldLimits,
    load_world,
    world_from_json,
    world_problems,
)
from qann_pipeline.worlds.planners import VisibilityGraphPlanner, shortest_path

VALID = {
    "schema": "qann-world/1",
    "size": [10.0, 10.0],
    "obstacles": [{"type": "rect", "center": [3.0, 4.0], "size": [1.0, 0.5]},
                  {"type": "circle", "center": [7.0, 2.0], "radius": 0.4}],
    "tasks": [{"start": [1.0, 8.0], "heading": 0.0, "goal": [9.0, 9.0]}],
}
TEXT = json.dumps(VALID)
SMALL = WorldLimits(max_obstacles=10, max_polygon_vertices=4, max_tasks=2)  # budgets: 71 {[, 51 keys, 106 commas


def write(tmp_path, text, name="w.json"):
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return path


def error_of(path, **kw) -> str:
    with pytest.raises(WorldError) as err:
        load_world(path, **kw)
    return str(err.value)


# -- reading: at most the limit + 1 bytes, whatever the file is -------------------------------


def test_pipe_is_read_up_to_the_limit_only(tmp_path):
    fifo = tmp_path / "w.json"
    os.mkfifo(fifo)

    def writer():  # 50 kB of spaces, more than the 1 kB limit; the reader stops early
        try:
            with open(fifo, "wb") as f:
                f.write(b" " * 50_000)
        except BrokenPipeError:
            pass

    thread = threading.Thread(target=writer, daemon=True)
    thread.start()
    msg = error_of(fifo, limits=WorldLimits(max_file_mb=0.001))
    thread.join(5)
    assert msg == f"{fifo}: pipe of more than 0.001 MB, over the limit of 0.001 MB (worlds.limits.max_file_mb)"


def test_folder_is_refused_in_one_line(tmp_path):
    assert error_of(tmp_path) == f"{tmp_path}: is a folder, not a world file"


def _one_gb_address_space():
    resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))


def test_cli_validate_dev_zero_ends_at_the_limit(tmp_path):
    """The issue's case: /dev/zero reports size 0 to stat and used to be read until memory ran
    out (here a 1 GB address-space cap turns that into a MemoryError traceback)."""
    proc = subprocess.run([sys.executable, "-m", "qann_pipeline.cli", "world", "validate", "/dev/zero"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120,
                          preexec_fn=_one_gb_address_space)
    assert proc.returncode == 1
    assert proc.stdout.splitlines() == ["/dev/zero: character device of more than 100 MB, over the limit of "
                                        "100 MB (worlds.limits.max_file_mb)"]
    assert "Traceback" not in proc.stderr


# -- numbers -------------------------------------------------------------------------------------


@pytest.mark.parametrize("number", ["9" * 401, "-" + "9" * 5001])
def test_number_beyond_float_range_names_the_field(tmp_path, number):
    path = write(tmp_path, TEXT.replace("[3.0, 4.0]", f"[{number}, 4.0]"))
    assert error_of(path) == (f"{path}: obstacles[0].center[0]: must be finite, got a number beyond the "
                              "float range (+-1.8e308)")


def test_duplicate_keys_are_refused_with_their_field(tmp_path):
    text = TEXT.replace('"size": [10.0, 10.0]', '"size": [10.0, 10.0], "size": [20.0, 20.0]')
    text = text.replace('"radius": 0.4', '"radius": 0.4, "radius": 9.0')
    path = write(tmp_path, text)
    assert error_of(path).splitlines() == [
        f"{path}: size: duplicate key (JSON readers differ on which value counts)",
        f"{path}: obstacles[1].radius: duplicate key (JSON readers differ on which value counts)",
    ]


# -- the robot radius ----------------------------------------------------------------------------

INSIDE = json.dumps(dict(VALID, tasks=[{"start": [3.0, 4.0], "goal": [9.0, 9.0]}]))  # start inside obstacles[0]
RADII = [(math.nan, "must be a finite number > 0 [m], got nan"), (math.inf, "must be a finite number > 0 [m], got inf"),
         (-1.0, "must be a finite number > 0 [m], got -1"), (0.0, "must be a finite number > 0 [m], got 0"),
         (600.0, "600 m fits in no world within worlds.limits.max_size (1000 m): must be < 500 m")]


@pytest.mark.parametrize("radius,why", RADII)
def test_bad_robot_radius_is_refused_by_the_loaders(tmp_path, radius, why):
    expected = f"env.robot.radius (--robot-radius): {why}"
    path = write(tmp_path, INSIDE)  # -1 used to pass it as "ok" (and to crash the planner if it got there)
    for call in (lambda: load_world(path, robot_radius=radius, check_reachable=False),
                 lambda: world_from_json(json.loads(INSIDE), "w.json", robot_radius=radius, check_reachable=False),
                 lambda: world_problems(World((10.0, 10.0)), radius, check_reachable=False)):
        with pytest.raises(ConfigError) as err:
            call()
        assert str(err.value) == expected


@pytest.mark.parametrize("radius", [math.nan, math.inf, -1.0, 0.0])
def test_bad_robot_radius_is_refused_by_the_planner_and_render(tmp_path, radius):
    world = World((10.0, 10.0), (), (Task((2.0, 2.0), 0.0, (8.0, 8.0)),))
    for call in (lambda: VisibilityGraphPlanner(world, radius),
                 lambda: shortest_path(world, (2.0, 2.0), (8.0, 8.0), radius),
                 lambda: render_world_png(world, tmp_path / "w.png", robot_radius=radius)):
        with pytest.raises(ConfigError, match=r"^env\.robot\.radius \(--robot-radius\): must be a finite number"):
            call()


@pytest.mark.parametrize("world,pattern", [
    (World((math.nan, 10.0)), r"^world size: must be finite and > 0 \[m\], got \[nan, 10\.0\]$"),
    (World((10.0, math.inf)), r"^world size: must be finite and > 0 \[m\], got \[10\.0, inf\]$"),
    (World((10.0, 10.0), (Rect((math.nan, 5.0), (1.0, 1.0)),)),
     r"^world obstacles\[0\]: a number of the rect is not finite$"),
    (World((10.0, 10.0), (Circle((5.0, 5.0), 1.0), Rect((5.0, 5.0), (1.0, 1.0), math.inf))),
     r"^world obstacles\[1\]: a number of the rect is not finite$"),
])
def test_planner_refuses_non_finite_worlds_built_in_python(world, pattern):
    with pytest.raises(QannError, match=pattern):
        VisibilityGraphPlanner(world, 0.25)


def test_obstacles_outside_the_world_cost_the_planner_nothing():
    """A world of max_size with obstacles at the largest coordinates a file allows: the far ones
    are not inflated (each big circle is 700 vertices), and nothing changes for the paths."""
    inner = Rect((500.0, 500.0), (100.0, 800.0))
    far = tuple(Circle((sx * 2000.0, y), 990.0) for sx in (-1, 1) for y in range(-1900, 2000, 100))
    task = Task((100.0, 500.0), 0.0, (900.0, 500.0))
    alone = VisibilityGraphPlanner(World((1000.0, 1000.0), (inner,), (task,)), 0.25)
    crowded = VisibilityGraphPlanner(World((1000.0, 1000.0), (*far, inner), (task,)), 0.25)
    assert len(crowded.polygons) == 1
    assert crowded.plan(task.start, task.goal) == alone.plan(task.start, task.goal)


def test_only_vertices_in_the_box_are_tested_against_the_obstacles(monkeypatch):
    """A big circle that only grazes the world has 600 vertices outside it; testing each against
    the obstacles crowded into the border cells took 30 s for 800 such circles."""
    from qann_pipeline.worlds import planners

    tested = []
    kernel = planners._inside_any
    monkeypatch.setattr(planners, "_inside_any", lambda xs, *rest: (tested.append(len(xs)), kernel(xs, *rest))[1])
    grazing = Circle((1899.0, 500.0), 900.0)
    planner = VisibilityGraphPlanner(World((1000.0, 1000.0), (grazing, Rect((500.0, 500.0), (10.0, 10.0)))), 0.25)
    assert sum(len(p) for p in planner.polygons) > 600
    assert sum(tested) == len(planner.vertices) < 60


# -- hostile structure ---------------------------------------------------------------------------

HOSTILE = {
    "string of 50 kB": (TEXT.replace("[10.0, 10.0]", '"' + "x" * 50_000 + '"'), None,
                        'size: expected a list of 2 numbers, got "' + "x" * 56 + "..."),
    "key with a newline": (TEXT.replace('"tasks"', '"a\\nb": 1, "tasks"'), None,
                           '"a\\nb": unknown key (allowed: obstacles, origin, schema, size, tasks)'),
    "objects bomb": (TEXT.replace("[10.0, 10.0]", "[10.0, 10.0], \"colour\": [" + "{}," * 100 + "{}]"), SMALL,
                     "114 JSON objects and arrays, more than any world within worlds.limits has (71, from "
                     "max_obstacles, max_polygon_vertices and max_tasks)"),
    "keys bomb": (TEXT.replace('"tasks"', "".join(f'"k{i}": 0, ' for i in range(60)) + '"tasks"'), SMALL,
                  "73 keys, more than any world within worlds.limits has (51, from max_obstacles and max_tasks)"),
    "commas bomb": (TEXT.replace("[10.0, 10.0]", "[" + "0, " * 200 + "0]"), SMALL,
                    "215 commas, more than any world within worlds.limits has (106, from max_obstacles, "
                    "max_polygon_vertices and max_tasks)"),
    "rect of 1e-300 m": (TEXT.replace("[1.0, 0.5]", "[1e-300, 1e-300]"), None,
                         "obstacles[0].size: side 1e-300 m is below 4e-09 m, too small to keep the corners apart at "
                         "center [3.0, 4.0]"),
    "not UTF-8": (TEXT.encode().replace(b'"rect"', b'"r\xe9ct"'), None, "not UTF-8 text: byte 0xe9 at offset 74"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_file_ends_in_one_line(tmp_path, case):
    text, limits, expected = HOSTILE[case]
    path = write(tmp_path, text)
    assert error_of(path, limits=limits or WorldLimits()) == f"{path}: {expected}"


def test_value_nested_deeper_than_the_recursion_limit_is_shown_cut():
    """A value's repr in a message is rendered only as far as it is shown (json.dumps recursed
    through all of it and failed with a RecursionError)."""
    deep: list = []
    for _ in range(sys.getrecursionlimit() + 100):
        deep = [deep]
    with pytest.raises(WorldError) as err:
        world_from_json(dict(VALID, size=deep), "w.json")
    assert str(err.value) == "w.json: size: expected a list of 2 numbers, got " + "[" * 57 + "..."


def test_many_problems_show_twenty_and_a_count(tmp_path):
    path = write(tmp_path, TEXT.replace('"tasks"', "".join(f'"k{i:02}": 0, ' for i in range(30)) + '"tasks"'))
    lines = error_of(path).splitlines()
    assert len(lines) == 21
    assert lines[0] == f"{path}: k00: unknown key (allowed: obstacles, origin, schema, size, tasks)"
    assert lines[-1] == f"{path}: 10 more problems not shown"


def test_byte_order_mark_is_skipped(tmp_path):
    path = write(tmp_path, b"\xef\xbb\xbf" + TEXT.encode())
    assert load_world(path) == world_from_json(VALID)

import copy
import json
import math

import numpy as np
import pytest

from qann_pipeline.cli import main as qann
from qann_pipeline.worlds import (
    GenerationError,
    GeneratorConfig,
    WorldError,
    generate_world,
    load_world,
    save_world,
    world_from_json,
)

EXAMPLE = "examples/worlds/office.json"

VALID = {
    "schema": "qann-world/1",
    "size": [10.0, 10.0],
    "obstacles": [
        {"type": "rect", "center": [3.0, 4.0], "size": [1.0, 0.5], "angle": 0.3},
        {"type": "circle", "center": [7.0, 2.0], "radius": 0.4},
        {"type": "polygon", "vertices": [[1, 1], [2, 1], [1.5, 2]]},
    ],
    "tasks": [{"start": [1.0, 8.0], "heading": 0.0, "goal": [9.0, 9.0]}],
}


def write(tmp_path, data, name="w.json"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


def test_design_example_and_hand_written_file_are_valid(tmp_path):
    w = load_world(write(tmp_path, VALID))
    assert [o.type for o in w.obstacles] == ["rect", "circle", "polygon"]
    office = load_world(EXAMPLE)
    assert {o.type for o in office.obstacles} == {"rect", "circle", "polygon"}


def test_save_load_round_trip(tmp_path, cluttered_world):
    path = tmp_path / "rt.json"
    save_world(cluttered_world, path)
    assert load_world(path) == cluttered_world
    assert not list(tmp_path.glob(".*tmp"))  # no temporary left behind


def mutate(fn):
    data = copy.deepcopy(VALID)
    fn(data)
    return data


BAD = {
    "unknown top-level key": (mutate(lambda d: d.update(colour="red")), r"colour: unknown key"),
    "missing size": (mutate(lambda d: d.pop("size")), r"size: missing"),
    "wrong schema": (mutate(lambda d: d.update(schema="qann-world/2")), r"schema: expected"),
    "size wrong type": (mutate(lambda d: d.update(size="10x10")), r"size: expected a list of 2 numbers"),
    "size negative": (mutate(lambda d: d.update(size=[10.0, -1.0])), r"size\[1\]: must be positive"),
    "size zero": (mutate(lambda d: d.update(size=[0, 10.0])), r"size\[0\]: must be positive"),
    "bool as number": (mutate(lambda d: d["obstacles"][1].update(radius=True)), r"obstacles\[1\]\.radius: expected a number"),
    "unknown obstacle key": (mutate(lambda d: d["obstacles"][0].update(colour=1)), r"obstacles\[0\]\.colour: unknown key"),
    "unknown obstacle type": (mutate(lambda d: d["obstacles"][0].update(type="ellipse")), r"obstacles\[0\]\.type: unknown obstacle type"),
    "missing obstacle type": (mutate(lambda d: d["obstacles"][0].pop("type")), r"obstacles\[0\]\.type: missing"),
    "negative radius": (mutate(lambda d: d["obstacles"][1].update(radius=-0.4)), r"obstacles\[1\]\.radius: must be positive"),
    "rect zero size": (mutate(lambda d: d["obstacles"][0].update(size=[1.0, 0.0])), r"obstacles\[0\]\.size\[1\]: must be positive"),
    "polygon two vertices": (mutate(lambda d: d["obstacles"][2].update(vertices=[[1, 1], [2, 1]])), r"obstacles\[2\]\.vertices: polygon needs at least 3"),
    "polygon not convex": (mutate(lambda d: d["obstacles"][2].update(vertices=[[1, 1], [3, 1], [2, 1.5], [3, 3], [1, 3]])), r"obstacles\[2\]\.vertices: polygon is not convex"),
    "polygon self-intersecting": (mutate(lambda d: d["obstacles"][2].update(vertices=[[1, 1], [3, 3], [3, 1], [1, 3]])), r"obstacles\[2\]\.vertices: polygon is not convex"),
    "polygon pentagram": (mutate(lambda d: d["obstacles"][2].update(vertices=[
        [5 + math.cos(math.radians(90 + 144 * k)), 5 + math.sin(math.radians(90 + 144 * k))] for k in range(5)])),
        r"obstacles\[2\]\.vertices: polygon is not convex \(self-intersecting\)"),
    "polygon zero area": (mutate(lambda d: d["obstacles"][2].update(vertices=[[1, 1], [2, 2], [3, 3]])), r"obstacles\[2\]\.vertices: polygon has zero area"),
    "polygon bad vertex": (mutate(lambda d: d["obstacles"][2].update(vertices=[[1, 1], [2], [3, 3]])), r"obstacles\[2\]\.vertices\[1\]: expected a list of 2"),
    "task missing goal": (mutate(lambda d: d["tasks"][0].pop("goal")), r"tasks\[0\]\.goal: missing"),
    "task unknown key": (mutate(lambda d: d["tasks"][0].update(speed=1)), r"tasks\[0\]\.speed: unknown key"),
    "start outside world": (mutate(lambda d: d["tasks"][0].update(start=[11.0, 5.0])), r"tasks\[0\]\.start: \[11.0, 5.0\] lies outside the world"),
    "goal inside obstacle": (mutate(lambda d: d["tasks"][0].update(goal=[7.0, 2.1])), r"tasks\[0\]\.goal: .* lies inside obstacles\[1\]"),
    "start without clearance": (mutate(lambda d: d["tasks"][0].update(start=[7.0, 2.6])), r"tasks\[0\]\.start: .* has clearance 0\.200 m"),
    "start too near the wall": (mutate(lambda d: d["tasks"][0].update(start=[0.1, 5.0])), r"tasks\[0\]\.start: .* has clearance 0\.100 m"),
    "unreachable goal": (mutate(lambda d: d.update(obstacles=[{"type": "rect", "center": [5.0, 5.0], "size": [0.5, 10.0]}])),
                         r"tasks\[0\]\.goal: .* is unreachable"),
    "tasks not a list": (mutate(lambda d: d.update(tasks={"start": [1, 1]})), r"tasks: expected a list"),
    "top level not an object": ([1, 2, 3], r"expected a JSON object"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_world_names_file_and_field(tmp_path, case):
    data, pattern = BAD[case]
    path = write(tmp_path, data)
    with pytest.raises(WorldError, match=pattern) as err:
        load_world(path)
    assert str(path) in str(err.value)


@pytest.mark.parametrize("text,pattern", [
    ("", "empty file"),
    ("   \n", "empty file"),
    (json.dumps(VALID)[:-20], r"invalid JSON \(truncated\?\)"),
    (json.dumps(VALID).replace("0.4", "NaN"), r"obstacles\[1\]\.radius: must be finite"),
    (json.dumps(VALID).replace("0.4", "Infinity"), r"obstacles\[1\]\.radius: must be finite"),
])
def test_broken_files(tmp_path, text, pattern):
    path = write(tmp_path, text)
    with pytest.raises(WorldError, match=pattern):
        load_world(path)


def test_missing_file(tmp_path):
    with pytest.raises(WorldError, match="no such file"):
        load_world(tmp_path / "nope.json")


def test_every_problem_is_reported():
    data = mutate(lambda d: (d.update(colour=1), d["obstacles"][1].update(radius=-1)))
    with pytest.raises(WorldError) as err:
        world_from_json(data, "x.json")
    assert len(err.value.problems) == 2


def test_cli_validate(tmp_path, capsys):
    good = write(tmp_path, VALID, "good.json")
    assert qann(["world", "validate", str(good), EXAMPLE]) == 0
    bad = write(tmp_path, BAD["polygon not convex"][0], "bad.json")
    broken = write(tmp_path, "{", "broken.json")
    capsys.readouterr()
    assert qann(["world", "validate", "-q", str(good), str(bad), str(broken)]) == 1
    out = capsys.readouterr().out.strip().splitlines()
    assert out == [f"{bad}: obstacles[2].vertices: polygon is not convex",
                   f"{broken}: invalid JSON (truncated?): Expecting property name enclosed in double quotes at line 1 column 2"]
    # A folder is searched for *.json.
    assert qann(["world", "validate", "-q", str(tmp_path)]) == 1


def test_cli_generate_and_render(tmp_path):
    out = tmp_path / "g.json"
    assert qann(["world", "generate", "--seed", "4", "--out", str(out)]) == 0
    w = load_world(out)
    assert len(w.tasks) == 5
    again = tmp_path / "g2.json"
    assert qann(["world", "generate", "--seed", "4", "--out", str(again)]) == 0
    assert out.read_bytes() == again.read_bytes()
    png = tmp_path / "g.png"
    assert qann(["world", "render", EXAMPLE, "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_generator_is_seeded_and_valid():
    cfg = GeneratorConfig()
    a = generate_world(np.random.default_rng(11), cfg, 0.25, 1, 10)
    b = generate_world(np.random.default_rng(11), cfg, 0.25, 1, 10)
    c = generate_world(np.random.default_rng(12), cfg, 0.25, 1, 10)
    assert a == b and a != c
    assert len(a.tasks) == 10 and len({t.goal for t in a.tasks}) == 1
    world_from_json(a.to_json())  # passes every check, reachability included
    for t in a.tasks:
        assert math.dist(t.start, t.goal) >= cfg.min_start_goal_distance
        assert cfg.n_obstacles[0] <= len(a.obstacles) <= cfg.n_obstacles[1]


def test_generator_gives_up_with_clear_error():
    cfg = GeneratorConfig(n_obstacles=(60, 60), rect_side=(2.0, 3.0), max_attempts=3)
    with pytest.raises(GenerationError, match="no valid world in 3 attempts"):
        generate_world(np.random.default_rng(0), cfg, 0.25, 1, 10)


def test_generator_config_errors_name_the_key():
    from qann_pipeline.core.config import ConfigError, parse
    from qann_pipeline.worlds import WorldsConfig

    with pytest.raises(ConfigError, match=r"worlds\.generator\.n_obstacles: min 5 exceeds max 2"):
        parse(WorldsConfig, {"generator": {"n_obstacles": [5, 2]}}, "worlds")
    with pytest.raises(ConfigError, match=r"worlds\.train\.n_worlds: must be >= 1"):
        parse(WorldsConfig, {"train": {"n_worlds": 0, "goals_per_world": 1, "starts_per_goal": 1}}, "worlds")
    with pytest.raises(ConfigError, match=r"worlds\.generator\.size\[0\]: expected a number"):
        parse(WorldsConfig, {"generator": {"size": ["ten", 10]}}, "worlds")

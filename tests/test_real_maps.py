"""Real maps at real sizes (issue 13): ROS map import, world limits, a 2,000-obstacle world."""

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from qann_pipeline.bench import planner_world
from qann_pipeline.cli import compose_params
from qann_pipeline.cli import main as qann
from qann_pipeline.evaluation.methods import METHODS
from qann_pipeline.worlds import (
    WorldError,
    WorldLimits,
    load_world,
    save_world,
    world_from_json,
)
from qann_pipeline.worlds.rosmap import import_map, merge_rectangles, read_map_yaml

ROOT = Path(__file__).resolve().parents[1]
OFFICE = ROOT / "examples" / "maps" / "office.yaml"
R = 0.25


def write_map(folder: Path, pixels: np.ndarray, name: str = "m", **meta) -> Path:
    """A map_server map: ``pixels`` (uint8 grey, row 0 at the top) as PGM plus its YAML."""
    h, w = pixels.shape
    (folder / f"{name}.pgm").write_bytes(f"P5\n{w} {h}\n255\n".encode() + pixels.astype(np.uint8).tobytes())
    data = {"image": f"{name}.pgm", "resolution": 0.1, "origin": [0.0, 0.0, 0.0], "negate": 0,
            "occupied_thresh": 0.65, "free_thresh": 0.196}
    data.update(meta)
    path = folder / f"{name}.yaml"
    path.write_text("\n".join(f"{k}: {json.dumps(v)}" for k, v in data.items()) + "\n")
    return path


# -- occupied pixels as rectangles -----------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_rectangles_cover_exactly_the_occupied_pixels(seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((37, 53)) < (0.1 + 0.2 * seed)
    occ[5:20, 10:30] = True  # a block: merged across rows
    rects = merge_rectangles(occ)
    cover = np.zeros(occ.shape, dtype=int)
    for r0, r1, c0, c1 in rects:
        assert r0 < r1 and c0 < c1
        cover[r0:r1, c0:c1] += 1
    assert cover.max() == 1  # no overlap
    assert np.array_equal(cover == 1, occ)
    assert len(rects) < occ.sum()


def test_a_400_pixel_map_of_walls_is_a_handful_of_rectangles():
    occ = np.zeros((400, 400), dtype=bool)
    occ[:3], occ[-3:], occ[:, :3], occ[:, -3:] = True, True, True, True
    occ[200:203, :180] = occ[200:203, 220:] = True  # a wall with a door
    rects = merge_rectangles(occ)
    assert len(rects) <= 8  # not 160,000, nor 400 per wall
    assert sum((r1 - r0) * (c1 - c0) for r0, r1, c0, c1 in rects) == occ.sum()


# -- the map_server format -------------------------------------------------------------------------


def test_pixels_land_where_map_server_puts_them(tmp_path):
    # 4 x 3 pixels of 0.1 m; one occupied pixel in the top right corner (row 0, column 3), one
    # unknown (205) pixel at the bottom left. Origin (-1, 2): the world keeps it.
    px = np.full((3, 4), 254)
    px[0, 3] = 0
    px[2, 0] = 205
    path = write_map(tmp_path, px, origin=[-1.0, 2.0, 0.0])
    world, summary = import_map(path, robot_radius=0.01)
    assert world.size == pytest.approx((0.4, 0.3)) and world.origin == (-1.0, 2.0)
    centres = sorted(ob.center for ob in world.obstacles)
    assert centres == [pytest.approx((0.05, 0.05)), pytest.approx((0.35, 0.25))]  # unknown counts as occupied
    assert summary["rectangles"] == 2
    free, _ = import_map(path, robot_radius=0.01, unknown="free")
    assert [ob.center for ob in free.obstacles] == [pytest.approx((0.35, 0.25))]
    negated = write_map(tmp_path, 255 - px, name="neg", negate=1)  # black is free: the same map
    assert sorted(ob.center for ob in import_map(negated, robot_radius=0.01)[0].obstacles) == centres
    assert json.loads(json.dumps(world.to_json()))["origin"] == [-1.0, 2.0]


def test_tasks_given_in_the_map_frame_are_kept_and_checked(tmp_path):
    px = np.full((60, 80), 254)
    px[:, 38:42] = 0  # a wall across, no door
    path = write_map(tmp_path, px, origin=[10.0, 20.0, 0.0])
    world, _ = import_map(path, given=[(11.0, 23.0, 13.0, 24.0)])
    assert world.tasks[0].start == pytest.approx((1.0, 3.0)) and world.tasks[0].goal == pytest.approx((3.0, 4.0))
    with pytest.raises(WorldError, match=r"tasks\[0\]\.goal: .*unreachable.*origin \[10.0, 20.0\]"):
        import_map(path, given=[(11.0, 23.0, 16.0, 23.0)])


@pytest.mark.parametrize("change,key", [
    ({"resolution": -0.05}, "resolution"),
    ({"resolution": "fine"}, "resolution"),
    ({"origin": [0.0, 0.0]}, "origin"),
    ({"origin": [0.0, 0.0, 0.5]}, "origin"),
    ({"negate": 2}, "negate"),
    ({"occupied_thresh": 1.5}, "occupied_thresh"),
    ({"free_thresh": 0.9}, "free_thresh"),
    ({"image": "nowhere.pgm"}, "image"),
    ({"mode": "raw"}, "mode"),
    ({"colour": "blue"}, "colour"),
])
def test_a_bad_map_yaml_names_the_file_and_the_key(tmp_path, change, key):
    path = write_map(tmp_path, np.full((10, 10), 254), **change)
    with pytest.raises(WorldError) as exc:
        import_map(path)
    line = str(exc.value).splitlines()[0]
    assert line.startswith(f"{path}: {key}: ")


def test_missing_keys_and_broken_files_are_named(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("image: m.pgm\nresolution: 0.05\n")
    with pytest.raises(WorldError, match=r"m\.yaml: origin: missing"):
        read_map_yaml(path)
    path.write_text("image: [unclosed\n")
    with pytest.raises(WorldError, match=r"m\.yaml: invalid YAML"):
        read_map_yaml(path)
    good = write_map(tmp_path, np.full((50, 50), 254), name="t")
    pgm = tmp_path / "t.pgm"
    pgm.write_bytes(pgm.read_bytes()[:200])  # truncated pixels
    with pytest.raises(WorldError, match=r"t\.yaml: image: cannot (decode|read)"):
        import_map(good)
    pgm.write_bytes(b"not an image at all")
    with pytest.raises(WorldError, match=r"t\.yaml: image: cannot read"):
        import_map(good)


def test_a_map_over_the_size_limit_is_refused_before_decoding(tmp_path):
    path = write_map(tmp_path, np.full((20, 30), 254), resolution=50.0)  # 1,500 m wide
    with pytest.raises(WorldError, match=r"image: 1,500 m side, over the limit of 1,000 m \(worlds.limits.max_size\)"):
        import_map(path)
    path = write_map(tmp_path, np.full((20, 30), 254), name="px")
    with pytest.raises(WorldError, match=r"image: 600 pixels, over the limit of 500 \(worlds.limits.max_map_pixels\)"):
        import_map(path, limits=WorldLimits(max_map_pixels=500))


# -- the example office floor -----------------------------------------------------------------------


def test_the_office_example_imports_validates_and_is_reproducible(tmp_path):
    out = tmp_path / "office.json"
    assert qann(["world", "import", str(OFFICE), "--out", str(out), "--tasks", "4", "--seed", "3"]) == 0
    world = load_world(out)  # valid: clearance and reachability of every task
    assert len(world.tasks) == 4 and world.origin == (-2.5, -1.5)
    assert 20 <= len(world.obstacles) <= 100  # merged: the map has 20,000 occupied pixels
    assert all(math.dist(t.start, t.goal) >= 5.0 for t in world.tasks)  # the default: 0.4 x the free space's box
    again = tmp_path / "again.json"
    assert qann(["world", "import", str(OFFICE), "--out", str(again), "--tasks", "4", "--seed", "3"]) == 0
    assert again.read_bytes() == out.read_bytes()
    other = tmp_path / "other.json"
    assert qann(["world", "import", str(OFFICE), "--out", str(other), "--tasks", "4", "--seed", "4"]) == 0
    assert other.read_bytes() != out.read_bytes()
    assert qann(["world", "validate", str(out)]) == 0


@pytest.mark.slow  # about 5 s: qann evaluate end to end, its figures included
def test_qann_evaluate_runs_every_method_on_the_imported_office(debug_pipeline, tmp_path):
    cfg, paths, _ = debug_pipeline
    world = tmp_path / "worlds" / "office.json"
    world.parent.mkdir()
    assert qann(["world", "import", str(OFFICE), "--out", str(world), "--tasks", "3", "--seed", "0"]) == 0
    models = tmp_path / "models"
    models.mkdir()
    for m in METHODS:
        if m.artefact is not None:
            shutil.copy(getattr(paths.seed(0), m.artefact), models / paths.file_name(m.artefact))
    params = tmp_path / "params.yaml"
    params.write_text(compose_params(ROOT / "conf", ["experiment=debug", "evaluate.max_steps=150"]))
    out = tmp_path / "out"
    rc = qann(["evaluate", "--worlds", str(world.parent), "--models", str(models), "--out", str(out),
               "--params", str(params), "-q"])
    assert rc == 0
    ep = pd.read_csv(out / "episodes.csv")
    methods = json.loads((out / "evaluate.json").read_text())["methods"]
    assert set(ep["method"]) == set(methods) and len(methods) >= 5
    assert (ep.groupby("method").size() == 3).all()  # every method ran the 3 tasks
    assert (ep["optimal_length"] > 0).all() and np.isfinite(ep["optimal_length"]).all()


# -- limits and scale -----------------------------------------------------------------------------


def test_a_world_over_a_limit_gets_one_line_naming_the_field_and_the_limit(tmp_path):
    base = planner_world(10, size=20.0, seed=1, n_tasks=1).to_json()
    cases = {
        "obstacles": (dict(base, obstacles=base["obstacles"] * 3), WorldLimits(max_obstacles=20),
                      "obstacles: 30 obstacles, over the limit of 20 (worlds.limits.max_obstacles)"),
        "tasks": (dict(base, tasks=base["tasks"] * 5), WorldLimits(max_tasks=4),
                  "tasks: 5 tasks, over the limit of 4 (worlds.limits.max_tasks)"),
        "size": (dict(base, size=[2000.0, 20.0]), WorldLimits(),
                 "size: 2,000 m side, over the limit of 1,000 m (worlds.limits.max_size)"),
        "vertices": (dict(base, obstacles=[{"type": "polygon", "vertices": [[5 + math.cos(a), 5 + math.sin(a)]
                                                                          for a in np.linspace(0, 6, 300)]}]),
                     WorldLimits(), "obstacles[0].vertices: 300 vertices, over the limit of 256 "
                                    "(worlds.limits.max_polygon_vertices)"),
        "radius": (dict(base, obstacles=[{"type": "circle", "center": [5, 5], "radius": 1e9}]), WorldLimits(),
                   "obstacles[0].radius: 1,000,000,000 m radius, over the limit of 1,000 m (worlds.limits.max_size)"),
    }
    for name, (data, limits, message) in cases.items():
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(data))
        with pytest.raises(WorldError) as exc:
            load_world(path, limits=limits)
        assert str(exc.value) == f"{path}: {message}", name
    big = tmp_path / "file.json"
    big.write_text(json.dumps(base) + " " * 2_000_000)
    with pytest.raises(WorldError, match=r"file\.json: 2(\.0)? MB file, over the limit of 1 MB \(worlds.limits.max_file_mb\)"):
        load_world(big, limits=WorldLimits(max_file_mb=1.0))


def test_the_limits_are_config_checked_before_use():
    from qann_pipeline.core.config import ConfigError
    from qann_pipeline.pipeline.settings import load_config

    params = compose_params(ROOT / "conf", ["worlds.limits.max_obstacles=0"])
    import yaml

    with pytest.raises(ConfigError, match=r"^worlds\.limits\.max_obstacles: must be >= 1"):
        load_config(yaml.safe_load(params))


def test_qann_world_validate_prints_the_limit_line(tmp_path, capsys):
    data = planner_world(10, size=20.0, seed=1, n_tasks=1).to_json()
    data["obstacles"] = data["obstacles"] * 2100  # 21,000 > the default 20,000
    path = tmp_path / "huge.json"
    path.write_text(json.dumps(data))
    assert qann(["world", "validate", str(path)]) == 1
    out = capsys.readouterr().out.strip().splitlines()
    assert out == [f"{path}: obstacles: 21,000 obstacles, over the limit of 20,000 (worlds.limits.max_obstacles)"]


@pytest.mark.slow
def test_a_2000_obstacle_world_validates(tmp_path):
    world = planner_world(2000)
    path = tmp_path / "w2000.json"
    save_world(world, path)
    loaded = load_world(path)  # every task proven reachable by the planner
    assert len(loaded.obstacles) == 2000 and len(loaded.tasks) == 5
    assert world_from_json(world.to_json()).tasks == world.tasks


def test_a_room_in_a_large_unknown_canvas_gets_tasks_of_its_own_size(tmp_path):
    px = np.full((400, 400), 205)  # 40 x 40 m of unknown space
    px[100:200, 100:200] = 254  # a 10 x 10 m room
    path = write_map(tmp_path, px)
    world, _ = import_map(path, tasks=3, seed=0)
    assert len(world.tasks) == 3
    assert all(10.0 <= p[0] <= 20.0 and 20.0 <= p[1] <= 30.0 for t in world.tasks for p in (t.start, t.goal))
    with pytest.raises(WorldError, match=r"start-goal distance of 30.0 m \(set it with --min-distance\)"):
        import_map(path, tasks=1, seed=0, min_distance=30.0, max_attempts=20)
    with pytest.raises(WorldError, match=r"tasks: 11 tasks, over the limit of 10 \(worlds.limits.max_tasks\)"):
        import_map(path, tasks=11, limits=WorldLimits(max_tasks=10))


def test_colour_pixels_are_the_mean_of_their_channels_as_map_server_reads_them(tmp_path):
    from PIL import Image

    rgb = np.full((10, 12, 3), 254, dtype=np.uint8)
    rgb[0, 0] = (0, 255, 0)  # mean 85: p = 0.667 > 0.65, occupied (luma would say 150: unknown)
    rgb[9, 11] = (255, 255, 150)  # mean 220: p = 0.137, free
    Image.fromarray(rgb, "RGB").save(tmp_path / "c.png")
    path = tmp_path / "c.yaml"
    path.write_text("image: c.png\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    world, summary = import_map(path, robot_radius=0.01, unknown="free")
    assert summary["occupied_pixels"] == 1
    assert [ob.center for ob in world.obstacles] == [pytest.approx((0.05, 0.95))]


@pytest.mark.slow
def test_validation_reads_only_nearby_obstacles_and_says_the_same(tmp_path):
    # The clearance checks look only at obstacles whose bounding box lies within the needed
    # clearance of the point: the messages equal those of the check against every obstacle.
    from qann_pipeline.worlds import Circle, Polygon, Rect, Task, World
    from qann_pipeline.worlds.fileformat import world_problems
    from qann_pipeline.worlds.model import CLEARANCE_MARGIN

    def every_obstacle(world, r=0.25):
        out, need = [], r + CLEARANCE_MARGIN
        for i, t in enumerate(world.tasks):
            for name, p in (("start", t.start), ("goal", t.goal)):
                inside = [k for k, ob in enumerate(world.obstacles) if ob.signed_distance(p) < 0]
                if inside:
                    out.append((f"tasks[{i}].{name}", f"{list(p)} lies inside obstacles[{inside[0]}]"))
                elif world.clearance(p) < need:
                    out.append((f"tasks[{i}].{name}", f"{list(p)} has clearance {world.clearance(p):.3f} m; the robot "
                                                      f"needs {need:.3f} m (radius {r} + margin {CLEARANCE_MARGIN})"))
        return out

    rng = np.random.default_rng(0)
    found = 0
    for _ in range(10):
        obs = []
        for _ in range(40):
            c, kind = tuple(rng.uniform(0, 10, 2).tolist()), rng.integers(3)
            if kind == 0:
                obs.append(Circle(c, float(rng.uniform(0.1, 0.8))))
            elif kind == 1:
                obs.append(Rect(c, tuple(rng.uniform(0.2, 2, 2).tolist()), float(rng.uniform(-3, 3))))
            else:
                obs.append(Polygon(tuple((c[0] + 0.5 * math.cos(a), c[1] + 0.5 * math.sin(a))
                                         for a in np.sort(rng.uniform(0, 6.28, 5)))))
        tasks = tuple(Task(tuple(rng.uniform(0.05, 9.95, 2).tolist()), 0.0, tuple(rng.uniform(0.05, 9.95, 2).tolist()))
                      for _ in range(30))
        world = World((10.0, 10.0), tuple(obs), tasks)
        got = world_problems(world, check_reachable=False)
        assert got == every_obstacle(world)
        found += len(got)
    assert found > 50  # many points inside or too near obstacles were checked

"""Hostile ROS maps (issue 22): `qann world import` refuses small files that would take gigabytes or
hang, in one line, from their declared sizes; reads 16-bit images and YAML 1.2 floats as
map_server does; checks its numeric arguments."""

import math
import os
import re
import resource
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest
from PIL import Image

from qann_pipeline.core.errors import QannError
from qann_pipeline.worlds import WorldError, rosmap
from qann_pipeline.worlds.rosmap import import_map, merge_rectangles, read_map_yaml, read_occupancy

KEYS = ("resolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")


def write_yaml(folder, text, name="m.yaml"):
    path = folder / name
    path.write_text(text)
    return path


def write_pgm(folder, pixels, name="m.pgm", maxval=255):
    """``pixels`` (grey values, row 0 at the top; (h, w, 3) for a PPM) as a binary PGM/PPM."""
    h, w = pixels.shape[:2]
    magic = b"P6" if pixels.ndim == 3 else b"P5"
    data = pixels.astype(np.uint8 if maxval < 256 else ">u2").tobytes()
    (folder / name).write_bytes(magic + f"\n# a comment\n{w} {h}\n{maxval}\n".encode() + data)
    return folder / name


def one_line(exc) -> str:
    text = str(exc.value)
    assert "\n" not in text and len(text) < 300, text[:500]
    return text


# -- the YAML ---------------------------------------------------------------------------------------


def alias_bomb(levels: int) -> str:
    """``levels`` nested lists of 9 aliases each: 9 ** levels values from a few hundred bytes."""
    parts = ["&a0 [0,0,0,0,0,0,0,0,0]"] + [f"&a{i} [" + ",".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, levels)]
    return "image: m.pgm\n" + KEYS.replace("origin: [0.0, 0.0, 0.0]", "origin: [" + ", ".join(parts) + "]")


def test_an_alias_bomb_is_refused_while_composing(tmp_path):
    path = write_yaml(tmp_path, alias_bomb(4))  # 59,049 values (the had 9 levels: 3.9 billion)
    with pytest.raises(WorldError) as exc:
        read_map_yaml(path)
    assert re.fullmatch(rf"{re.escape(str(path))}: invalid YAML: alias \*a0: aliases are not supported in a map "
                        r"YAML \(line 3, column \d+\)", one_line(exc))


@pytest.mark.parametrize("text", [
    "image: m.pgm\n" + KEYS.replace("free_thresh: 0.196", "free_thresh: &t 0.196\nfoo: *t"),
    "base: &b {negate: 0}\n<<: *b\nimage: m.pgm\n" + KEYS,  # a merge key is an alias too
])
def test_an_alias_in_any_key_is_refused(tmp_path, text):
    path = write_yaml(tmp_path, text)
    with pytest.raises(WorldError, match=r"m\.yaml: invalid YAML: alias \*[tb]: aliases are not supported"):
        read_map_yaml(path)


@pytest.mark.parametrize("value,message", [
    ("[" + "0, " * 2000 + "0]", r"invalid YAML: over 1,000 values \(a map YAML has about 12\) \(line 2, "),
    ("[" * 5000, r"invalid YAML: nested over 16 levels deep \(a map YAML has 2\) \(line 2, column 24\)"),
    ("9" * 401, r"invalid YAML: an integer of 401 characters \(at most 100\) \(line 2, column 9\)"),
    ("9" * 5001, r"invalid YAML: an integer of 5,001 characters \(at most 100\) \(line 2, column 9\)"),
])
def test_a_yaml_over_a_bound_is_refused_in_one_line(tmp_path, value, message):
    path = write_yaml(tmp_path, "image: m.pgm\norigin: " + value + "\n")
    with pytest.raises(WorldError) as exc:
        read_map_yaml(path)
    assert re.match(re.escape(str(path)) + ": " + message, one_line(exc))


def test_a_map_yaml_over_64_kb_is_refused_before_it_is_parsed(tmp_path):
    path = write_yaml(tmp_path, "image: m.pgm\n" + KEYS + "# " + "x" * 70_000 + "\n")
    with pytest.raises(WorldError) as exc:
        read_map_yaml(path)
    assert one_line(exc) == (f"{path}: 70,107 bytes, over the limit of 65,536 bytes for a map YAML "
                             "(map_server's is a few lines)")


def test_many_unknown_keys_are_a_few_lines(tmp_path):
    path = write_yaml(tmp_path, "image: m.pgm\n" + KEYS + "".join(f"k{i:03}: 1\n" for i in range(200)))
    with pytest.raises(WorldError) as exc:
        read_map_yaml(path)
    lines = str(exc.value).splitlines()
    assert lines[0].startswith(f"{path}: k000: unknown key (map_server keys: image, ")
    assert lines[1:] == [lines[1], lines[2], f"{path}: 197 more unknown keys"]


def refusal(folder, line: str) -> str:
    """The one-line refusal of the map whose key (the start of ``line``) is set by ``line``."""
    key = line.split(":")[0]
    text = "\n".join(ln for ln in ("image: m.pgm\n" + KEYS).splitlines() if not ln.startswith(key + ":"))
    path = write_yaml(folder, text + "\n" + line + "\n")
    with pytest.raises(WorldError) as exc:
        read_map_yaml(path)
    return one_line(exc).removeprefix(f"{path}: ")


def test_yaml_1_2_floats_are_numbers_and_strings_booleans_and_nulls_are_not(tmp_path):
    path = write_yaml(tmp_path, "image: m.pgm\nresolution: 5e-2\norigin: [-1e0, 2E+0, 0e0]\nnegate: 0\n"
                                "occupied_thresh: 6.5E-1\nfree_thresh: .196\n")
    meta = read_map_yaml(path)
    assert (meta["resolution"], meta["origin"], meta["occupied_thresh"], meta["free_thresh"]) == (
        0.05, (-1.0, 2.0), 0.65, 0.196)
    assert refusal(tmp_path, "resolution: '5e-2'") == "resolution: expected a number, got '5e-2'"  # quoted
    assert refusal(tmp_path, "resolution: 5e-2m") == "resolution: expected a number, got '5e-2m'"
    assert refusal(tmp_path, "resolution: yes") == "resolution: expected a number, got True"
    assert refusal(tmp_path, "resolution: ~") == "resolution: expected a number, got None"
    assert refusal(tmp_path, "occupied_thresh: .inf") == "occupied_thresh: expected a number, got inf"


@pytest.mark.parametrize("line,message", [
    ("negate: true", "negate: must be 0 or 1, got True"),
    ('image: "m\\0.pgm"', "image: expected a file name, got 'm\\x00.pgm'"),
])
def test_a_boolean_negate_and_a_nul_in_the_image_name_are_refused_with_the_key(tmp_path, line, message):
    assert refusal(tmp_path, line) == message


# -- the image --------------------------------------------------------------------------------------


GREYS = np.array([0, 51, 102, 153, 204, 255])  # occupancy 1, 0.8, 0.6, 0.4, 0.2, 0: exact at maxval 1000 too


@pytest.mark.parametrize("negate", [0, 1])
def test_a_map_in_8_or_16_bits_is_the_same_map(tmp_path, negate):
    grey = np.random.default_rng(0).choice(GREYS, size=(30, 40))
    images = {
        "8.pgm": lambda: write_pgm(tmp_path, grey, "8.pgm"),
        "16.pgm": lambda: write_pgm(tmp_path, grey * 257, "16.pgm", 65535),
        "1000.pgm": lambda: write_pgm(tmp_path, grey * 1000 // 255, "1000.pgm", 1000),
        "16.ppm": lambda: write_pgm(tmp_path, np.stack([grey * 257] * 3, axis=2), "16.ppm", 65535),
        "16.png": lambda: Image.fromarray((grey * 257).astype(np.uint16)).save(tmp_path / "16.png"),
    }
    grids = {}
    for name, write in images.items():
        write()
        path = write_yaml(tmp_path, f"image: {name}\n" + KEYS.replace("negate: 0", f"negate: {negate}"))
        meta = read_map_yaml(path)
        for unknown in ("occupied", "free"):
            grids[name, unknown] = read_occupancy(meta, str(path), unknown)
    for unknown in ("occupied", "free"):
        assert 0 < grids["8.pgm", unknown].sum() < grey.size
        for name in images:
            assert np.array_equal(grids[name, unknown], grids["8.pgm", unknown]), (name, unknown)
    assert grids["16.pgm", "occupied"].sum() > grids["16.pgm", "free"].sum()  # the unknown band is kept


def refused_with_peak(path):
    """import_map(path)'s WorldError and the peak of Python allocations [bytes] on the way to it."""
    tracemalloc.start()
    try:
        with pytest.raises(WorldError) as exc:
            import_map(path)
        return exc, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_a_pgm_is_checked_against_its_header_before_its_pixels_are_read(tmp_path):
    (tmp_path / "t.pgm").write_bytes(b"P5\n8000 8000\n255\n" + b"\xfe" * 100)
    path = write_yaml(tmp_path, "image: t.pgm\n" + KEYS.replace("0.1", "0.01"))
    exc, peak = refused_with_peak(path)
    assert one_line(exc) == (f"{path}: image: cannot decode {tmp_path / 't.pgm'}: truncated, 100 of the 64,000,000 "
                             "bytes of pixels its header declares (8000 x 8000, maxval 255)")
    assert peak < 5e6  # nothing the size of the declared image
    write_pgm(tmp_path, np.array([[0, 200]]), "t.pgm", maxval=100)
    with pytest.raises(WorldError, match=r"image: cannot decode .*t\.pgm: pixel values outside 0 to maxval 100$"):
        import_map(path)


def test_a_checkerboard_is_refused_from_its_runs_before_any_rectangle_is_built(tmp_path):
    Image.fromarray((np.indices((1000, 1000)).sum(axis=0) % 2 * 254).astype(np.uint8)).save(tmp_path / "c.png")
    path = write_yaml(tmp_path, "image: c.png\n" + KEYS)
    exc, peak = refused_with_peak(path)
    assert re.fullmatch(rf"{re.escape(str(path))}: image: at least [0-9,]+ rectangles, over the limit of 20,000 "
                        r"\(worlds.limits.max_obstacles\) after merging the occupied pixels \(counted to row \d+ of "
                        r"1,000\)", one_line(exc))
    assert peak < 40e6  # 500,000 rectangles as tuples would be ~100 MB


def reference_rectangles(occ):
    """The rectangles as the per-row loop before issue 22 built them."""
    done, active = [], {}
    for i in range(occ.shape[0] + 1):
        runs = set()
        if i < occ.shape[0]:
            edges = np.flatnonzero(np.diff(np.concatenate([[0], occ[i].astype(np.int8), [0]])))
            runs = set(zip(edges[0::2].tolist(), edges[1::2].tolist()))
        for run in list(active):
            if run not in runs:
                done.append((active.pop(run), i, run[0], run[1]))
        for run in runs:
            active.setdefault(run, i)
    return sorted(done)


@pytest.mark.parametrize("seed", range(4))
def test_rectangles_merged_in_strips_are_the_rows_runs_merged(monkeypatch, seed):
    monkeypatch.setattr(rosmap, "STRIP_PIXELS", 7 * (seed + 1))  # strips of a few rows
    rng = np.random.default_rng(seed)
    occ = rng.random((31, 23)) < 0.3 + 0.2 * seed
    occ = np.repeat(occ, rng.integers(1, 4, size=31), axis=0)  # identical rows to merge
    assert merge_rectangles(occ) == reference_rectangles(occ)
    assert merge_rectangles(np.zeros((5, 3), bool)) == [] and merge_rectangles(np.ones((5, 3), bool)) == [(0, 5, 0, 3)]


@pytest.mark.parametrize("seed", range(6))
def test_the_clear_pixels_are_those_of_the_distance_transform(monkeypatch, seed):
    from scipy import ndimage

    monkeypatch.setattr(rosmap, "STRIP_PIXELS", 50 * (seed + 1))
    rng = np.random.default_rng(seed)
    occ = rng.random(tuple(rng.integers(5, 70, size=2))) < 0.03 * seed
    res, need = [0.01, 0.05, 0.037][seed % 3], rng.uniform(0.03, 0.4)
    # What sampling used before issue 22: a float64 transform of the whole image (33 bytes a pixel).
    dist = ndimage.distance_transform_edt(np.pad(~occ, 1, constant_values=False))[1:-1, 1:-1]
    expected = dist * res - math.sqrt(2.0) * res >= need
    t2 = rosmap._least_square_distance(res, need)
    assert np.array_equal(rosmap._clear_pixels(occ, t2), expected)


def test_sampling_tasks_on_a_large_free_map_stays_small(tmp_path):
    write_pgm(tmp_path, np.full((50, 50), 254))
    import_map(write_yaml(tmp_path, "image: m.pgm\n" + KEYS, "small.yaml"), tasks=1)  # the planner loaded
    Image.fromarray(np.full((2000, 2000), 254, np.uint8)).save(tmp_path / "f.png")
    path = write_yaml(tmp_path, "image: f.png\n" + KEYS)
    tracemalloc.start()
    try:
        world, _ = import_map(path, tasks=1, seed=0)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(world.tasks) == 1
    assert peak < 50e6  # 4 M pixels: the distance transform and the list of clear pixels took ~200 MB


# -- arguments --------------------------------------------------------------------------------------


@pytest.mark.parametrize("kwargs,message", [
    ({"seed": -1}, "--seed must be an integer >= 0, got -1"),
    ({"seed": 1.5}, "--seed must be an integer >= 0, got 1.5"),
    ({"tasks": -2}, "--tasks must be an integer >= 0, got -2"),
    ({"tasks": True}, "--tasks must be an integer >= 0, got True"),
    ({"robot_radius": math.nan}, "--robot-radius must be a finite number > 0 [m], got nan"),
    ({"robot_radius": -1.0}, "--robot-radius must be a finite number > 0 [m], got -1.0"),
    ({"robot_radius": math.inf}, "--robot-radius must be a finite number > 0 [m], got inf"),
    ({"min_distance": math.nan}, "--min-distance must be a finite number >= 0 [m], got nan"),
    ({"min_distance": -1.0}, "--min-distance must be a finite number >= 0 [m], got -1.0"),
    ({"given": [(0.5, 0.5, math.inf, 0.5)]}, "--task 1: expected SX SY GX GY [HEADING] (4 or 5 finite numbers "
                                             "[m, rad]), got (0.5, 0.5, inf, 0.5)"),
    ({"given": [(0.5, 0.5, 0.7)]}, "--task 1: expected SX SY GX GY [HEADING] (4 or 5 finite numbers [m, rad]), "
                                   "got (0.5, 0.5, 0.7)"),
    ({"clearance": math.nan}, "worlds.generator.start_clearance must be a finite number >= 0 [m], got nan"),
    ({"max_attempts": 0}, "worlds.generator.max_attempts must be an integer >= 1, got 0"),
    ({"unknown": "maybe"}, "--unknown must be occupied or free, got 'maybe'"),
])
def test_import_arguments_are_checked_in_one_line(tmp_path, kwargs, message):
    write_pgm(tmp_path, np.full((10, 10), 254))
    path = write_yaml(tmp_path, "image: m.pgm\n" + KEYS)
    with pytest.raises(QannError) as exc:
        import_map(path, **kwargs)
    assert one_line(exc) == message


# -- the command ------------------------------------------------------------------------------------


def _limited():
    resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))  # the code before issue 22 took gigabytes


@pytest.mark.parametrize("case", ["yaml /dev/zero", "yaml FIFO", "image FIFO", "image /dev/zero", "alias bomb"])
def test_qann_world_import_refuses_hostile_files_in_one_line(tmp_path, case):
    write_pgm(tmp_path, np.full((10, 10), 254))
    what, kind = case.split(" ", 1)
    target = "/dev/zero" if kind == "/dev/zero" else str(tmp_path / "fifo")
    if kind == "FIFO":
        os.mkfifo(target)  # opening it would wait for a writer forever
    if what == "yaml":
        path, expected = target, f"{target}: cannot read: a {'device' if kind == '/dev/zero' else 'FIFO'}, not a"
    elif what == "image":
        path = write_yaml(tmp_path, f"image: {target}\n" + KEYS)
        expected = f"{path}: image: cannot read {target}: a {'device' if kind == '/dev/zero' else 'FIFO'}, not a"
    else:
        path = write_yaml(tmp_path, alias_bomb(9))  # 3.9 billion values from 459 bytes
        expected = f"{path}: invalid YAML: alias *a0: aliases are not supported"
    r = subprocess.run([sys.executable, "-m", "qann_pipeline.cli", "world", "import", str(path),
                        "--out", str(tmp_path / "w.json")], capture_output=True, text=True, timeout=60,
                       preexec_fn=_limited)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert len(r.stderr.splitlines()) == 1 and r.stderr.startswith(expected), r.stderr[-2000:]
    assert not (tmp_path / "w.json").exists()

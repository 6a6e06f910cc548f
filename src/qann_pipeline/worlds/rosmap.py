"""ROS occupancy-grid maps (the map_server format) as worlds: ``qann world import``.

A map is a YAML file::

    image: office.pgm        # PGM or PNG (read through Pillow), relative to the YAML's folder
    resolution: 0.05         # [m] per pixel
    origin: [-2.0, -1.0, 0.0]  # [m, m, rad] the lower-left pixel's corner in the map frame
    negate: 0                # 0: white is free; 1: black is free
    occupied_thresh: 0.65    # a pixel with occupancy p > this is an obstacle
    free_thresh: 0.196       # ... p < this is free; in between is unknown
    mode: trinary            # optional; only trinary (and scale, read as trinary) are supported

with occupancy ``p = (255 - v) / 255`` for a pixel of grey value v (``v / 255`` when negated),
as map_server reads it (a colour pixel's v is the mean of its channels, alpha included). Unknown pixels count as occupied by default (``--unknown free`` to treat
them as free): a planner must not route through space nobody has seen.

The world covers the image (``width x height`` pixels times the resolution) with its walls on
the image's border; its ``origin`` field keeps the map's origin, so a world point (x, y) is
the map point (x + origin_x, y + origin_y), and tasks given on the command line are in the map
frame. Occupied pixels become axis-aligned rectangles: runs of occupied pixels in each row,
merged with the identical runs of the rows below (a wall of 400 pixels is one rectangle, not
400). A map's yaw must be 0: the world is axis-aligned.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .fileformat import DEFAULT_LIMITS, WorldError, WorldLimits, _over, world_from_json
from .model import CLEARANCE_MARGIN, Rect, Task, World

REQUIRED = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
OPTIONAL = ("mode",)


def _num(data: dict, key: str, problems: list) -> float | None:
    v = data.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        problems.append((key, f"expected a number, got {v!r}"))
        return None
    return float(v)


def read_map_yaml(path: str | Path) -> dict:
    """The map's YAML, checked key by key; errors name the file and the key."""
    import yaml

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise WorldError(str(path), [("", "no such file")]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise WorldError(str(path), [("", f"cannot read: {exc}")]) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise WorldError(str(path), [("", f"invalid YAML: {str(exc).splitlines()[0]}")]) from None
    if not isinstance(data, dict):
        raise WorldError(str(path), [("", f"expected a mapping of map_server keys, got {type(data).__name__}")])
    problems: list[tuple[str, str]] = []
    for key in sorted(set(map(str, data)) - set(REQUIRED) - set(OPTIONAL)):
        problems.append((key, f"unknown key (map_server keys: {', '.join(REQUIRED + OPTIONAL)})"))
    for key in REQUIRED:
        if key not in data:
            problems.append((key, "missing"))
    if problems:
        raise WorldError(str(path), problems)
    out: dict[str, Any] = {}
    if not isinstance(data["image"], str) or not data["image"]:
        problems.append(("image", f"expected a file name, got {data['image']!r}"))
    else:
        image = Path(data["image"])
        out["image"] = image if image.is_absolute() else path.parent / image
    res = _num(data, "resolution", problems)
    if res is not None and res <= 0:
        problems.append(("resolution", f"must be > 0 m per pixel, got {res}"))
    out["resolution"] = res
    origin = data["origin"]
    if (not isinstance(origin, list) or len(origin) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in origin)):
        problems.append(("origin", f"expected [x, y, yaw] (3 numbers), got {origin!r}"))
    elif abs(origin[2]) > 1e-9:
        problems.append(("origin", f"yaw {origin[2]} rad is not supported: the world is axis-aligned (yaw 0)"))
    else:
        out["origin"] = (float(origin[0]), float(origin[1]))
    negate = data["negate"]
    if negate not in (0, 1) or isinstance(negate, float):
        problems.append(("negate", f"must be 0 or 1, got {negate!r}"))
    out["negate"] = negate == 1
    occ = _num(data, "occupied_thresh", problems)
    free = _num(data, "free_thresh", problems)
    for key, v in (("occupied_thresh", occ), ("free_thresh", free)):
        if v is not None and not 0.0 <= v <= 1.0:
            problems.append((key, f"must be in [0, 1], got {v}"))
    if occ is not None and free is not None and free > occ:
        problems.append(("free_thresh", f"must be <= occupied_thresh ({occ}), got {free}"))
    out["occupied_thresh"], out["free_thresh"] = occ, free
    mode = data.get("mode", "trinary")
    if mode not in ("trinary", "scale"):
        problems.append(("mode", f"must be trinary or scale (read as trinary), got {mode!r}"))
    if problems:
        raise WorldError(str(path), problems)
    return out


def _grey(img) -> np.ndarray:
    """The pixels' grey values as map_server reads them: the mean of the channels (alpha
    included, as in its trinary mode); palette and 1-bit images through RGB(A) or L."""
    if img.mode in ("1", "I;16", "I", "F"):
        img = img.convert("L")
    elif img.mode == "P":
        img = img.convert("RGBA" if "transparency" in img.info else "RGB")
    elif img.mode not in ("L", "LA", "RGB", "RGBA"):
        img = img.convert("RGB")
    a = np.asarray(img, dtype=float)
    return a if a.ndim == 2 else a.mean(axis=2)


def read_occupancy(meta: dict, source: str, unknown: str = "occupied",
                   limits: WorldLimits = DEFAULT_LIMITS) -> np.ndarray:
    """The map's image as a boolean grid (True: obstacle), row 0 at the top as in the image."""
    from PIL import Image, UnidentifiedImageError

    image = meta["image"]
    try:
        img = Image.open(image)
    except FileNotFoundError:
        raise WorldError(source, [("image", f"no such file {image}")]) from None
    except (UnidentifiedImageError, OSError, Image.DecompressionBombError) as exc:
        raise WorldError(source, [("image", f"cannot read {image} as PGM or PNG: {exc}")]) from None
    with img:
        w_px, h_px = img.size
        if w_px * h_px > limits.max_map_pixels:
            raise WorldError(source, [("image", _over("pixels", w_px * h_px, limits.max_map_pixels, "max_map_pixels")
                                       + f" ({w_px} x {h_px})")])
        res = meta["resolution"]
        side = max(w_px, h_px) * res
        if side > limits.max_size:  # checked on the header, before the pixels are decoded
            raise WorldError(source, [("image", _over("side", round(side, 3), limits.max_size, "max_size", " m")
                                       + f" ({w_px} x {h_px} pixels at {res} m)")])
        try:
            grey = _grey(img)
        except (OSError, ValueError) as exc:
            raise WorldError(source, [("image", f"cannot decode {image} (truncated?): {exc}")]) from None
    p = grey / 255.0 if meta["negate"] else (255.0 - grey) / 255.0
    occupied = p > meta["occupied_thresh"]
    if unknown == "occupied":
        occupied |= ~(p < meta["free_thresh"])
    elif unknown != "free":
        raise ValueError(f"unknown must be 'occupied' or 'free', got {unknown!r}")
    return occupied


def merge_rectangles(occupied: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Occupied pixels as rectangles ``(row0, row1, col0, col1)`` (half-open): each row's runs,
    merged downwards with identical runs. Covers exactly the occupied pixels, without overlap."""
    occ = np.asarray(occupied, dtype=bool)
    done: list[tuple[int, int, int, int]] = []
    active: dict[tuple[int, int], int] = {}  # run (col0, col1) -> the row it started on
    for i in range(occ.shape[0] + 1):
        runs: set[tuple[int, int]] = set()
        if i < occ.shape[0]:
            row = np.concatenate([[False], occ[i], [False]]).astype(np.int8)
            edges = np.flatnonzero(np.diff(row))
            runs = set(zip(edges[0::2].tolist(), edges[1::2].tolist()))
        for run in list(active):
            if run not in runs:
                done.append((active.pop(run), i, run[0], run[1]))
        for run in runs:
            active.setdefault(run, i)
    return sorted(done)


def _sample_tasks(world: World, occupied: np.ndarray, res: float, n: int, seed: int, robot_radius: float,
                  min_distance: float | None, clearance: float, max_attempts: int) -> list[Task]:
    """``n`` tasks in free space: start and goal at least ``min_distance`` apart (None: 0.4 x the
    diagonal of the box round the pixels clear enough for a task, so that a room in a large
    canvas of unknown space gets tasks of its own size), each clear by the robot radius + the
    margin + ``clearance``, the goal reachable (planner)."""
    from scipy import ndimage

    from ..planners import VisibilityGraphPlanner

    need = robot_radius + CLEARANCE_MARGIN + clearance
    # Distance between pixel centres to the nearest occupied pixel (or the border), less a pixel's
    # diagonal (half for the occupied pixel's extent, half for the point's place in its own):
    # a lower bound on the clearance anywhere in the pixel. The exact check follows.
    padded = np.pad(~occupied, 1, constant_values=False)
    dist = ndimage.distance_transform_edt(padded)[1:-1, 1:-1] * res - math.sqrt(2.0) * res
    rows, cols = np.nonzero(dist >= need)
    if len(rows) == 0:
        raise WorldError("tasks", [("", f"no free space with clearance {need:.3f} m for a task")])
    if min_distance is None:
        extent = ((cols.max() - cols.min() + 1) * res, (rows.max() - rows.min() + 1) * res)
        min_distance = round(0.4 * math.hypot(*extent), 2)
    rng = np.random.default_rng(seed)
    planner = VisibilityGraphPlanner(world, robot_radius)
    h_px = occupied.shape[0]
    tasks: list[Task] = []
    attempts = 0
    while len(tasks) < n:
        attempts += 1
        if attempts > max_attempts * n:
            raise WorldError("tasks", [("", f"found {len(tasks)} of {n} tasks in {attempts - 1} tries: the free space "
                                            f"is too small or too fragmented for a start-goal distance of "
                                            f"{min_distance} m (set it with --min-distance)")])
        k = rng.integers(len(rows), size=2)
        pts = [((cols[j] + rng.uniform()) * res, (h_px - rows[j] - rng.uniform()) * res) for j in k]
        if math.dist(*pts) < min_distance or min(world.clearance(p) for p in pts) < need:
            continue
        if planner.plan(pts[0], pts[1]).reachable:
            tasks.append(Task(pts[0], float(rng.uniform(-math.pi, math.pi)), pts[1]))
    return tasks


def import_map(yaml_path: str | Path, *, tasks: int = 0, seed: int = 0, given: list[tuple] = (),
               robot_radius: float = 0.25, unknown: str = "occupied", min_distance: float | None = None,
               clearance: float = 0.15, max_attempts: int = 200,
               limits: WorldLimits = DEFAULT_LIMITS) -> tuple[World, dict]:
    """The map as a validated world, and a summary. ``given``: tasks ``(sx, sy, gx, gy[, heading])``
    in the map frame; ``tasks``: how many more to sample from ``seed``."""
    source = str(yaml_path)
    meta = read_map_yaml(yaml_path)
    occupied = read_occupancy(meta, source, unknown, limits)
    res = meta["resolution"]
    h_px, w_px = occupied.shape
    size = (w_px * res, h_px * res)
    rects = merge_rectangles(occupied)
    if len(rects) > limits.max_obstacles:
        raise WorldError(source, [("image", _over("rectangles", len(rects), limits.max_obstacles, "max_obstacles")
                                   + " after merging the occupied pixels")])
    obstacles = tuple(
        Rect((((c0 + c1) / 2) * res, (h_px - (r0 + r1) / 2) * res), ((c1 - c0) * res, (r1 - r0) * res), 0.0)
        for r0, r1, c0, c1 in rects
    )
    ox, oy = meta["origin"]
    world = World(size, obstacles, (), (ox, oy))
    task_list = []
    for t in given:
        sx, sy, gx, gy = (float(v) for v in t[:4])
        heading = float(t[4]) if len(t) > 4 else math.atan2(gy - sy, gx - sx)
        task_list.append(Task((sx - ox, sy - oy), heading, (gx - ox, gy - oy)))
    if len(given) + tasks > limits.max_tasks:
        raise WorldError(source, [("tasks", _over("tasks", len(given) + tasks, limits.max_tasks, "max_tasks"))])
    if tasks:
        try:
            task_list += _sample_tasks(world, occupied, res, tasks, seed, robot_radius, min_distance, clearance,
                                       max_attempts)
        except WorldError as exc:
            raise WorldError(source, [("tasks", exc.problems[0][1])]) from None
    world = World(size, obstacles, tuple(task_list), (ox, oy))
    # The same validation as any world file: the given tasks' clearance and reachability too.
    try:
        world = world_from_json(world.to_json(), source, robot_radius, True, limits)
    except WorldError as exc:
        if (ox, oy) == (0.0, 0.0):
            raise
        raise WorldError(source, [(f, f"{m} (world frame: the map frame less the origin [{ox}, {oy}])")
                                  for f, m in exc.problems]) from None
    summary = {"pixels": [w_px, h_px], "occupied_pixels": int(occupied.sum()), "rectangles": len(rects),
               "size_m": list(size), "origin": [ox, oy], "tasks": len(task_list)}
    return world, summary

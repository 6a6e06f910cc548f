"""ROS occupancy-grid maps (the map_server format) as worlds: ``qann world import``.

A map is a YAML file::

    image: office.pgm        # PGM or PNG, relative to the YAML's folder
    resolution: 0.05         # [m] per pixel
    origin: [-2.0, -1.0, 0.0]  # [m, m, rad] the lower-left pixel's corner in the map frame
    negate: 0                # 0: white is free; 1: black is free
    occupied_thresh: 0.65    # a pixel with occupancy p > this is an obstacle
    free_thresh: 0.196       # ... p < this is free; in between is unknown
    mode: trinary            # optional; only trinary (and scale, read as trinary) are supported

with occupancy ``p = (maxval - v) / maxval`` for a pixel of grey value v (``v / maxval`` when
negated), as map_server reads it: maxval is 255 for 8-bit images, 65535 for 16-bit PNGs and the
header's maxval for a PGM (so a map saved in 8 or 16 bits is the same map), and a colour pixel's v
is the mean of its channels, alpha included. Unknown pixels count as occupied by default
(``--unknown free`` to treat them as free): a planner must not route through space nobody has seen.

The world covers the image (``width x height`` pixels times the resolution) with its walls on
the image's border; its ``origin`` field keeps the map's origin, so a world point (x, y) is
the map point (x + origin_x, y + origin_y), and tasks given on the command line are in the map
frame. Occupied pixels become axis-aligned rectangles: runs of occupied pixels in each row,
merged with the identical runs of the rows below (a wall of 400 pixels is one rectangle, not
400). A map's yaw must be 0: the world is axis-aligned.

A map is read within fixed bounds whatever its files claim, so that a small hostile file is
refused in one line instead of exhausting time or memory: the YAML is at most
:data:`MAX_YAML_BYTES` and :data:`MAX_YAML_NODES` values without aliases (an alias bomb of a few
hundred bytes expands to billions of values); the image's size is checked on its header against
``worlds.limits`` before its pixels are decoded, and the rectangles are counted from the rows'
runs before any is built; images are decoded, classified and merged in strips of rows, so the
temporaries stay small next to the image itself.
"""

from __future__ import annotations

import math
import os
import re
import stat
from collections.abc import Iterator
from numbers import Integral, Real
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import yaml

from ..core.errors import QannError
from .fileformat import DEFAULT_LIMITS, WorldError, WorldLimits, _over, world_from_json
from .model import CLEARANCE_MARGIN, Rect, Task, World

REQUIRED = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
OPTIONAL = ("mode",)

MAX_YAML_BYTES = 65_536  # [bytes] a map YAML's size: map_server's is a few lines (PyYAML parses ~150 kB/s)
MAX_YAML_NODES = 1_000  # values (keys, scalars, lists) in a map YAML: map_server's has about 12
MAX_YAML_DEPTH = 16  # nesting of lists and mappings in a map YAML: map_server's has 2
MAX_INT_DIGITS = 100  # characters of one integer in a map YAML (no map value is near 1e100)
STRIP_PIXELS = 1 << 18  # pixels decoded, classified or merged at a time: bounds the temporaries
_MAX_PNM_HEADER = 65_536  # [bytes] a PGM's header: magic, width, height, maxval and comments


class MapArgumentError(QannError, ValueError):
    """An argument of :func:`import_map` (a ``qann world import`` option) is out of range."""


class _TooManyRectangles(Exception):
    """At least ``count`` rectangles, counted to image row ``row``: over the limit."""

    def __init__(self, count: int, row: int):
        super().__init__(count, row)
        self.count, self.row = count, row


class _ImageProblem(Exception):
    """A problem with the map's image; the message is the field's text (the caller names the file)."""


def _short(value: Any, n: int = 60) -> str:
    """``repr(value)``, cut to ``n`` characters: messages never embed a whole user value."""
    text = repr(value)
    return text if len(text) <= n else text[: n - 3] + "..."


def _name(text: Any, n: int = 120) -> str:
    """A key or a path for a one-line message: as it is if printable (else its repr), cut at
    its start to ``n`` characters (a file's name is at the end)."""
    text = str(text)
    text = text if text.isprintable() else repr(text)
    return text if len(text) <= n else "..." + text[3 - n:]


# -- the YAML ---------------------------------------------------------------------------------------


class _MapLoader(yaml.SafeLoader):
    """PyYAML's safe loader with bounds checked while composing, before any value is built:
    no aliases (a map YAML never needs them), at most :data:`MAX_YAML_NODES` values nested
    at most :data:`MAX_YAML_DEPTH` deep (the composer recurses), integers of at most
    :data:`MAX_INT_DIGITS` characters; and YAML 1.2 floats (``5e-2``, ``1E3``), which
    map_server's yaml-cpp reads as numbers and YAML 1.1 as strings."""

    def __init__(self, stream: str):
        super().__init__(stream)
        self._nodes = 0
        self._depth = 0

    def compose_node(self, parent, index):
        event = self.peek_event()
        problem = None
        if isinstance(event, yaml.AliasEvent):
            problem = f"alias *{event.anchor[:40]}: aliases are not supported in a map YAML"
        elif self._nodes >= MAX_YAML_NODES:
            problem = f"over {MAX_YAML_NODES:,} values (a map YAML has about 12)"
        elif self._depth >= MAX_YAML_DEPTH:
            problem = f"nested over {MAX_YAML_DEPTH} levels deep (a map YAML has 2)"
        if problem:
            raise yaml.composer.ComposerError(None, None, problem, event.start_mark)
        self._nodes += 1
        self._depth += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_yaml_int(self, node):
        if len(node.value) > MAX_INT_DIGITS:
            raise yaml.constructor.ConstructorError(
                None, None, f"an integer of {len(node.value):,} characters (at most {MAX_INT_DIGITS})",
                node.start_mark)
        return super().construct_yaml_int(node)


_MapLoader.add_constructor("tag:yaml.org,2002:int", _MapLoader.construct_yaml_int)
# YAML 1.2 floats with an exponent; the YAML 1.1 resolver (tried first) has the others.
_MapLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)[eE][-+]?[0-9]+$"),
    list("-+.0123456789"))


def _yaml_problem(exc: yaml.YAMLError) -> str:
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    mark = getattr(exc, "problem_mark", None)
    where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
    return f"invalid YAML: {problem[:120]}{where}"


def _open_regular(path: str | Path, source: str, fld: str) -> BinaryIO:
    """``path`` opened for reading, refused in one line (``source: fld: ...``) unless it is a
    regular file: a FIFO would block the open, a device such as /dev/zero never ends."""
    name = f" {_name(path)}" if fld else ""  # the source names the file itself
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # O_NONBLOCK: a FIFO opens at once
    except FileNotFoundError:
        raise WorldError(source, [(fld, f"no such file{name}")]) from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the name
        raise WorldError(source, [(fld, f"cannot read{name}: {getattr(exc, 'strerror', None) or exc}")]) from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        kind = ("a directory" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode)
                else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "not a plain file")
        raise WorldError(source, [(fld, f"cannot read{name}: {kind}, not a regular file")])
    return os.fdopen(fd, "rb")


def _read_yaml(path: Path) -> Any:
    source = str(path)
    with _open_regular(path, source, "") as f:
        size = os.fstat(f.fileno()).st_size
        raw = f.read(MAX_YAML_BYTES + 1)
    if max(size, len(raw)) > MAX_YAML_BYTES:
        raise WorldError(source, [("", f"{max(size, len(raw)):,} bytes, over the limit of {MAX_YAML_BYTES:,} bytes "
                                       "for a map YAML (map_server's is a few lines)")])
    try:
        return yaml.load(raw.decode("utf-8"), Loader=_MapLoader)
    except UnicodeDecodeError as exc:
        raise WorldError(source, [("", f"cannot read: not UTF-8 text (byte {exc.start})")]) from None
    except yaml.YAMLError as exc:
        raise WorldError(source, [("", _yaml_problem(exc))]) from None


def _num(data: dict, key: str, problems: list) -> float | None:
    v = data.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        problems.append((key, f"expected a number, got {_short(v)}"))
        return None
    return float(v)


def _unknown_keys(data: dict) -> list[tuple[str, str]]:
    keys = sorted(set(map(str, data)) - set(REQUIRED) - set(OPTIONAL))
    known = f"map_server keys: {', '.join(REQUIRED + OPTIONAL)}"
    problems = [(_name(k, 40), f"unknown key ({known})") for k in keys[:3]]
    if len(keys) > 3:
        problems.append(("", f"{len(keys) - 3:,} more unknown keys"))
    return problems


def _map_image(image: Any, path: Path, problems: list) -> Path | None:
    """The ``image`` key: a file name, relative to the YAML's folder unless absolute."""
    if not isinstance(image, str) or not image or "\0" in image:
        problems.append(("image", f"expected a file name, got {_short(image)}"))
        return None
    return Path(image) if Path(image).is_absolute() else path.parent / image


def _map_resolution(data: dict, problems: list) -> float | None:
    """The ``resolution`` key: a number > 0 [m per pixel]."""
    res = _num(data, "resolution", problems)
    if res is not None and res <= 0:
        problems.append(("resolution", f"must be > 0 m per pixel, got {res}"))
    return res


def _map_origin(origin: Any, problems: list) -> tuple[float, float] | None:
    """The ``origin`` key: [x, y, yaw] of finite numbers with yaw 0 (the world is axis-aligned)."""
    if (not isinstance(origin, list) or len(origin) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in origin)):
        problems.append(("origin", f"expected [x, y, yaw] (3 numbers), got {_short(origin)}"))
        return None
    if abs(origin[2]) > 1e-9:
        problems.append(("origin", f"yaw {origin[2]} rad is not supported: the world is axis-aligned (yaw 0)"))
        return None
    return (float(origin[0]), float(origin[1]))


def _map_negate(negate: Any, problems: list) -> bool:
    """The ``negate`` key: 0 or 1 (True when black is free)."""
    if isinstance(negate, (bool, float)) or negate not in (0, 1):
        problems.append(("negate", f"must be 0 or 1, got {_short(negate)}"))
    return negate == 1


def _map_thresholds(data: dict, problems: list) -> tuple[float | None, float | None]:
    """The ``occupied_thresh`` and ``free_thresh`` keys: each in [0, 1], free <= occupied."""
    occ = _num(data, "occupied_thresh", problems)
    free = _num(data, "free_thresh", problems)
    for key, v in (("occupied_thresh", occ), ("free_thresh", free)):
        if v is not None and not 0.0 <= v <= 1.0:
            problems.append((key, f"must be in [0, 1], got {v}"))
    if occ is not None and free is not None and free > occ:
        problems.append(("free_thresh", f"must be <= occupied_thresh ({occ}), got {free}"))
    return occ, free


def read_map_yaml(path: str | Path) -> dict:
    """The map's YAML, checked key by key; errors name the file and the key."""
    path = Path(path)
    data = _read_yaml(path)
    if not isinstance(data, dict):
        raise WorldError(str(path), [("", f"expected a mapping of map_server keys, got {type(data).__name__}")])
    problems = _unknown_keys(data)
    for key in REQUIRED:
        if key not in data:
            problems.append((key, "missing"))
    if problems:
        raise WorldError(str(path), problems)
    out: dict[str, Any] = {}
    image = _map_image(data["image"], path, problems)
    if image is not None:
        out["image"] = image
    out["resolution"] = _map_resolution(data, problems)
    origin = _map_origin(data["origin"], problems)
    if origin is not None:
        out["origin"] = origin
    out["negate"] = _map_negate(data["negate"], problems)
    out["occupied_thresh"], out["free_thresh"] = _map_thresholds(data, problems)
    mode = data.get("mode", "trinary")
    if not isinstance(mode, str) or mode not in ("trinary", "scale"):
        problems.append(("mode", f"must be trinary or scale (read as trinary), got {_short(mode)}"))
    if problems:
        raise WorldError(str(path), problems)
    return out


# -- the image --------------------------------------------------------------------------------------

# A binary PGM (P5) or PPM (P6) header: magic, width, height, maxval, separated by whitespace and
# comments (# to the end of the line), then one whitespace byte before the pixels.
_PNM_HEADER = re.compile(rb"P([56])(?:\s|#[^\r\n]*[\r\n])+([0-9]{1,10})(?:\s|#[^\r\n]*[\r\n])+([0-9]{1,10})"
                         rb"(?:\s|#[^\r\n]*[\r\n])+([0-9]{1,10})\s")


def _check_size(w_px: int, h_px: int, res: float, limits: WorldLimits) -> None:
    """The image's declared size against ``worlds.limits``, before its pixels are read."""
    if w_px < 1 or h_px < 1:
        raise _ImageProblem(f"an empty image ({w_px} x {h_px} pixels)")
    if w_px * h_px > limits.max_map_pixels:
        raise _ImageProblem(_over("pixels", w_px * h_px, limits.max_map_pixels, "max_map_pixels")
                            + f" ({w_px} x {h_px})")
    side = max(w_px, h_px) * res
    if side > limits.max_size:
        raise _ImageProblem(_over("side", round(side, 3), limits.max_size, "max_size", " m")
                            + f" ({w_px} x {h_px} pixels at {res} m)")


def _strip_rows(width: int) -> int:
    return max(1, STRIP_PIXELS // width)


def _pnm_strips(f: BinaryIO, name: str, res: float,
                limits: WorldLimits) -> tuple[int, int, int, int, Iterator[np.ndarray]]:
    """A binary PGM/PPM read here rather than through Pillow, which clips 16-bit pixels when
    converting and decodes a maxval other than 255 or 65535 pixel by pixel in Python: width,
    height, maxval, channels and the pixels in strips of rows (uint8 or uint16), the file's
    length checked against its header first."""
    head = f.read(_MAX_PNM_HEADER)
    m = _PNM_HEADER.match(head)
    if not m:
        raise _ImageProblem(f"cannot read {name}: a PGM/PPM header is P5 or P6, width, height, maxval")
    channels = 1 if m[1] == b"5" else 3
    w_px, h_px, maxval = int(m[2]), int(m[3]), int(m[4])
    if not 1 <= maxval <= 65535:
        raise _ImageProblem(f"cannot read {name}: maxval must be 1 to 65535, got {maxval}")
    _check_size(w_px, h_px, res, limits)
    dtype = np.dtype(np.uint8 if maxval < 256 else ">u2")
    row_bytes = w_px * channels * dtype.itemsize
    held = os.fstat(f.fileno()).st_size - m.end()
    if held < h_px * row_bytes:
        raise _ImageProblem(f"cannot decode {name}: truncated, {max(held, 0):,} of the {h_px * row_bytes:,} bytes "
                            f"of pixels its header declares ({w_px} x {h_px}, maxval {maxval})")

    def strips() -> Iterator[np.ndarray]:
        f.seek(m.end())
        step = _strip_rows(w_px * channels)
        for r0 in range(0, h_px, step):
            rows = min(step, h_px - r0)
            buf = f.read(rows * row_bytes)
            if len(buf) < rows * row_bytes:
                raise _ImageProblem(f"cannot decode {name}: truncated (it shrank while read)")
            a = np.frombuffer(buf, dtype=dtype).reshape(rows, w_px, channels)
            yield a[:, :, 0] if channels == 1 else a

    return w_px, h_px, maxval, channels, strips()


def _pillow_strips(img, res: float, limits: WorldLimits) -> tuple[int, int, int, int, Iterator[np.ndarray]]:
    """A PNG (or a plain PNM) through Pillow, as :func:`_pnm_strips` gives it: 16-bit grey
    ("I;16", and Pillow's "I") at maxval 65535; palette and 1-bit images through RGB(A) or L."""
    from PIL import Image

    w_px, h_px = img.size
    mode = img.mode
    _check_size(w_px, h_px, res, limits)
    if mode == "F":
        raise _ImageProblem("32-bit float pixels are not supported: save the map as an 8- or 16-bit PGM or PNG")
    if mode.startswith("I"):
        target, maxval = None, 65535
    elif mode in ("L", "LA", "RGB", "RGBA"):
        target, maxval = None, 255
    else:
        target, maxval = ("L" if mode == "1" else "RGBA" if mode == "P" and "transparency" in img.info
                          else "RGB"), 255
    channels = Image.getmodebands(target or mode)

    def strips() -> Iterator[np.ndarray]:
        img.load()
        step = _strip_rows(w_px * channels)
        for r0 in range(0, h_px, step):
            part = img.crop((0, r0, w_px, min(h_px, r0 + step)))
            yield np.asarray(part.convert(target) if target else part)

    return w_px, h_px, maxval, channels, strips()


def _occupied_of_sum(meta: dict, maxval: int, channels: int, unknown: str) -> np.ndarray:
    """Whether a pixel is an obstacle, for every sum of its channels (0 to channels x maxval):
    its grey value v is the channels' mean, its occupancy ``p = (maxval - v) / maxval``
    (``v / maxval`` negated); occupied when p > occupied_thresh, and unknown (neither that nor
    p < free_thresh) counts as occupied unless ``unknown`` is "free"."""
    grey = np.arange(channels * maxval + 1, dtype=float) / channels
    p = grey / maxval if meta["negate"] else (maxval - grey) / maxval
    occupied = p > meta["occupied_thresh"]
    if unknown == "occupied":
        occupied |= ~(p < meta["free_thresh"])
    return occupied


def read_occupancy(meta: dict, source: str, unknown: str = "occupied",
                   limits: WorldLimits = DEFAULT_LIMITS) -> np.ndarray:
    """The map's image as a boolean grid (True: obstacle), row 0 at the top as in the image."""
    from PIL import Image, UnidentifiedImageError

    if unknown not in ("occupied", "free"):
        raise MapArgumentError(f"--unknown must be occupied or free, got {_short(unknown)}")
    name = _name(meta["image"])
    with _open_regular(meta["image"], source, "image") as f:
        try:
            if f.read(2) in (b"P5", b"P6"):
                f.seek(0)
                w_px, h_px, maxval, channels, strips = _pnm_strips(f, name, meta["resolution"], limits)
            else:
                f.seek(0)
                img = Image.open(f, formats=("PNG", "PPM"))
                w_px, h_px, maxval, channels, strips = _pillow_strips(img, meta["resolution"], limits)
            lut = _occupied_of_sum(meta, maxval, channels, unknown)
            occupied = np.empty((h_px, w_px), dtype=bool)
            r0 = 0
            for block in strips:
                if block.ndim == 3:
                    block = block.sum(axis=2, dtype=np.uint32)
                if block.min() < 0 or block.max() >= len(lut):
                    raise _ImageProblem(f"cannot decode {name}: pixel values outside 0 to maxval {maxval}")
                occupied[r0:r0 + len(block)] = lut[block]
                r0 += len(block)
        except _ImageProblem as exc:
            raise WorldError(source, [("image", str(exc))]) from None
        except UnidentifiedImageError:
            raise WorldError(source, [("image", f"cannot read {name} as PGM or PNG")]) from None
        except Image.DecompressionBombError as exc:
            raise WorldError(source, [("image", f"cannot read {name}: {_short(str(exc), 100)}")]) from None
        except (OSError, ValueError, EOFError, SyntaxError) as exc:
            raise WorldError(source, [("image", f"cannot decode {name} (truncated?): {_short(str(exc), 100)}")]
                             ) from None
    return occupied


# -- rectangles -------------------------------------------------------------------------------------


def _runs(rows: np.ndarray, labels: np.ndarray, limit: int | None) -> np.ndarray:
    """The runs of occupied pixels in ``rows`` as columns ``(label, col0, col1)`` (half-open;
    a row's label from ``labels``), in row order. A row of more than ``limit`` runs is over the
    limit before its runs are listed (each run of a row is a rectangle of its own)."""
    edges = np.diff(rows, axis=1, prepend=False, append=False)  # True where a run starts or ends
    if limit is not None:
        per_row = np.count_nonzero(edges, axis=1) // 2
        if per_row.max(initial=0) > limit:
            raise _TooManyRectangles(int(per_row.max()), int(labels[per_row.argmax()]))
    k, cols = np.nonzero(edges)
    return np.stack([labels[k[0::2]], cols[0::2], cols[1::2]])


def _unmatched(runs: np.ndarray, others: np.ndarray, width: int) -> np.ndarray:
    """The runs (columns of :func:`_runs`) without an identical run of the same label in ``others``."""
    key, other_key = runs[0] * (width + 1) + runs[1], others[0] * (width + 1) + others[1]  # sorted
    j = np.minimum(np.searchsorted(other_key, key), max(len(other_key) - 1, 0))
    same = (other_key[j] == key) & (others[2, j] == runs[2]) if len(other_key) else np.zeros(len(key), bool)
    return runs[:, ~same]


def merge_rectangles(occupied: np.ndarray, limit: int | None = None) -> list[tuple[int, int, int, int]]:
    """Occupied pixels as rectangles ``(row0, row1, col0, col1)`` (half-open): each row's runs,
    merged downwards with identical runs. Covers exactly the occupied pixels, without overlap.

    Vectorised in strips of rows: where row r differs from row r - 1, the runs of row r that
    row r - 1 lacks start rectangles at r, and those of row r - 1 that row r lacks end them at
    r (identical rows start and end nothing); the k-th start and the k-th end of the same
    columns are one rectangle. Over ``limit`` rectangles raises ``_TooManyRectangles`` as soon as
    the count passes it, before any rectangle is built."""
    occ = np.asarray(occupied, dtype=bool)
    h, w = occ.shape
    if not occ.size:
        return []
    tops = [_runs(occ[:1], np.array([0]), limit)]
    bottoms = [_runs(occ[-1:], np.array([h]), limit)]
    count = tops[0].shape[1]
    step = _strip_rows(w)
    for r0 in range(1, h, step):
        r1 = min(h, r0 + step)
        changed = r0 + np.flatnonzero((occ[r0:r1] != occ[r0 - 1:r1 - 1]).any(axis=1))
        upper, lower = _runs(occ[changed - 1], changed, limit), _runs(occ[changed], changed, limit)
        tops.append(_unmatched(lower, upper, w))
        bottoms.append(_unmatched(upper, lower, w))
        count += tops[-1].shape[1]
        if limit is not None and count > limit:
            raise _TooManyRectangles(count, r1 - 1)
    top, bottom = np.concatenate(tops, axis=1), np.concatenate(bottoms, axis=1)
    top = top[:, np.lexsort((top[0], top[2], top[1]))]  # by columns, then row: the chains in order
    bottom = bottom[:, np.lexsort((bottom[0], bottom[2], bottom[1]))]
    rects = np.stack([top[0], bottom[0], top[1], top[2]])
    rects = rects[:, np.lexsort(rects[::-1])]
    return [tuple(r) for r in rects.T.tolist()]


# -- tasks ------------------------------------------------------------------------------------------


def _least_square_distance(res: float, need: float) -> int:
    """The least squared distance D2 [pixels^2] from a pixel's centre to the nearest occupied
    pixel's centre at which ``sqrt(D2) * res - sqrt(2) * res >= need``: the clearance test of a
    pixel (less a pixel's diagonal: half for the occupied pixel's extent, half for the point's
    place in its own), a lower bound on the clearance anywhere in it, evaluated as it is written."""
    lo, hi = 0, max(1, math.ceil(need / res + 2.0)) ** 2
    while lo < hi:  # the test is monotone in D2
        mid = (lo + hi) // 2
        if math.sqrt(mid) * res - math.sqrt(2.0) * res >= need:
            hi = mid
        else:
            lo = mid + 1
    return lo


def _clear_pixels(occupied: np.ndarray, t2: int) -> np.ndarray:
    """Pixels whose centre lies at least ``sqrt(t2)`` pixels from every occupied pixel's centre
    and from the border (the pixels just outside the image), exactly as a Euclidean distance
    transform would say, in strips: the distance g to the nearest occupied pixel in each column
    (capped where it no longer matters), then a pixel is clear unless some pixel q of its row
    has ``(j - q)^2 + g(q)^2 < t2``, i.e. j lies within q's reach ``isqrt(t2 - 1 - g(q)^2)``
    (prefix maxima of ``reach + q`` and ``reach - q`` decide that for a whole row at once)."""
    h, w = occupied.shape
    edge = math.isqrt(t2 - 1)  # the reach of an occupied pixel (g = 0), and the largest g that has one
    cap = np.min_scalar_type(edge + 1)
    up = np.empty((h, w), dtype=cap)  # g from above, at most edge + 1
    ints = np.int32 if 2 * (h + w + edge) + 4 < 2**31 else np.int64
    none = -2 * (w + edge) - 2  # the reach of a pixel that blocks nothing
    reach = np.array([math.isqrt(t2 - 1 - g * g) for g in range(edge + 1)] + [none], dtype=ints)
    step = _strip_rows(w)
    last = np.full(w, -1, ints)  # the row of the nearest occupied pixel above (the border: -1)
    for r0 in range(0, h, step):
        rows = np.arange(r0, min(h, r0 + step), dtype=ints)[:, None]
        seen = np.maximum(np.maximum.accumulate(np.where(occupied[r0:r0 + step], rows, -1), axis=0), last)
        up[r0:r0 + step] = np.minimum(rows - seen, edge + 1)
        last = seen[-1]
    clear = np.empty((h, w), dtype=bool)
    nxt = np.full(w, h, ints)  # the row of the nearest occupied pixel below (the border: h)
    col = np.arange(w, dtype=ints)
    for r1 in range(h, 0, -step):
        r0 = max(0, r1 - step)
        rows = np.arange(r0, r1, dtype=ints)[:, None]
        below = np.minimum(np.minimum.accumulate(np.where(occupied[r0:r1], rows, h)[::-1], axis=0)[::-1], nxt)
        nxt = below[0]
        g = np.minimum(up[r0:r1], np.minimum(below - rows, edge + 1).astype(cap))
        if g.min() > edge:  # nothing in these rows blocks a pixel
            clear[r0:r1] = True
            continue
        r = reach[g]
        left = np.maximum.accumulate(r + col, axis=1) - col  # the farthest reach from the left, less the distance
        right = np.maximum.accumulate((r - col)[:, ::-1], axis=1)[:, ::-1] + col
        clear[r0:r1] = (left < 0) & (right < 0)
    clear[:, :edge] = False  # within the reach of the border columns
    clear[:, max(0, w - edge):] = False
    return clear


def _sample_tasks(world: World, occupied: np.ndarray, res: float, n: int, seed: int, robot_radius: float,
                  min_distance: float | None, clearance: float, max_attempts: int) -> list[Task]:
    """``n`` tasks in free space: start and goal at least ``min_distance`` apart (None: 0.4 x the
    diagonal of the box round the pixels clear enough for a task, so that a room in a large
    canvas of unknown space gets tasks of its own size), each clear by the robot radius + the
    margin + ``clearance``, the goal reachable (planner)."""
    from .planners import VisibilityGraphPlanner

    need = robot_radius + CLEARANCE_MARGIN + clearance
    h_px, w_px = occupied.shape
    t2 = _least_square_distance(res, need)
    # No pixel is farther than half the image's shorter side from the border.
    clear = _clear_pixels(occupied, t2) if ((min(h_px, w_px) + 1) // 2) ** 2 >= t2 else np.zeros((0, 0), bool)
    per_row = np.cumsum(np.count_nonzero(clear, axis=1))
    if not per_row.size or per_row[-1] == 0:
        raise WorldError("tasks", [("", f"no free space with clearance {need:.3f} m for a task")])
    if min_distance is None:
        rows, cols = np.flatnonzero(np.diff(per_row, prepend=0)), np.flatnonzero(clear.any(axis=0))
        extent = ((cols.max() - cols.min() + 1) * res, (rows.max() - rows.min() + 1) * res)
        min_distance = round(0.4 * math.hypot(*extent), 2)

    def pixel(k: int) -> tuple[int, int]:  # the k-th clear pixel in row-major order
        r = int(np.searchsorted(per_row, k, side="right"))
        return r, int(np.flatnonzero(clear[r])[k - (per_row[r - 1] if r else 0)])

    rng = np.random.default_rng(seed)
    planner = VisibilityGraphPlanner(world, robot_radius)
    tasks: list[Task] = []
    attempts = 0
    while len(tasks) < n:
        attempts += 1
        if attempts > max_attempts * n:
            raise WorldError("tasks", [("", f"found {len(tasks)} of {n} tasks in {attempts - 1} tries: the free space "
                                            f"is too small or too fragmented for a start-goal distance of "
                                            f"{min_distance} m (set it with --min-distance)")])
        k = rng.integers(per_row[-1], size=2)
        pts = [((c + rng.uniform()) * res, (h_px - r - rng.uniform()) * res) for r, c in map(pixel, k)]
        if math.dist(*pts) < min_distance or min(world.clearance(p) for p in pts) < need:
            continue
        if planner.plan(pts[0], pts[1]).reachable:
            tasks.append(Task(pts[0], float(rng.uniform(-math.pi, math.pi)), pts[1]))
    return tasks


# -- import -----------------------------------------------------------------------------------------


def _is_int(v: Any) -> bool:
    return isinstance(v, Integral) and not isinstance(v, bool)


def _is_finite(v: Any) -> bool:
    return isinstance(v, Real) and not isinstance(v, bool) and math.isfinite(v)


def _check_arguments(tasks: Any, seed: Any, given: Any, robot_radius: Any, min_distance: Any, clearance: Any,
                     max_attempts: Any) -> None:
    """:func:`import_map`'s numbers, checked before any work, each in one line naming the
    ``qann world import`` option (or the config key) it comes from."""
    checks = [
        (_is_int(tasks) and tasks >= 0, "--tasks must be an integer >= 0", tasks),
        (_is_int(seed) and seed >= 0, "--seed must be an integer >= 0", seed),
        (_is_finite(robot_radius) and robot_radius > 0, "--robot-radius must be a finite number > 0 [m]",
         robot_radius),
        (min_distance is None or _is_finite(min_distance) and min_distance >= 0,
         "--min-distance must be a finite number >= 0 [m]", min_distance),
        (_is_finite(clearance) and clearance >= 0,
         "worlds.generator.start_clearance must be a finite number >= 0 [m]", clearance),
        (_is_int(max_attempts) and max_attempts >= 1, "worlds.generator.max_attempts must be an integer >= 1",
         max_attempts),
    ]
    for ok, what, value in checks:
        if not ok:
            raise MapArgumentError(f"{what}, got {_short(value)}")
    for k, t in enumerate(given):
        if not (isinstance(t, (list, tuple, np.ndarray)) and len(t) in (4, 5) and all(map(_is_finite, t))):
            raise MapArgumentError(f"--task {k + 1}: expected SX SY GX GY [HEADING] (4 or 5 finite numbers [m, rad]), "
                                   f"got {_short(t)}")


def import_map(yaml_path: str | Path, *, tasks: int = 0, seed: int = 0, given: list[tuple] = (),
               robot_radius: float = 0.25, unknown: str = "occupied", min_distance: float | None = None,
               clearance: float = 0.15, max_attempts: int = 200,
               limits: WorldLimits = DEFAULT_LIMITS) -> tuple[World, dict]:
    """The map as a validated world, and a summary. ``given``: tasks ``(sx, sy, gx, gy[, heading])``
    in the map frame; ``tasks``: how many more to sample from ``seed``. A bad argument raises
    :class:`MapArgumentError`, a bad map :class:`WorldError`; both before any large allocation."""
    source = str(yaml_path)
    _check_arguments(tasks, seed, given, robot_radius, min_distance, clearance, max_attempts)
    if len(given) + tasks > limits.max_tasks:
        raise WorldError(source, [("tasks", _over("tasks", len(given) + tasks, limits.max_tasks, "max_tasks"))])
    meta = read_map_yaml(yaml_path)
    occupied = read_occupancy(meta, source, unknown, limits)
    res = meta["resolution"]
    h_px, w_px = occupied.shape
    size = (w_px * res, h_px * res)
    try:
        rects = merge_rectangles(occupied, limits.max_obstacles)
    except _TooManyRectangles as exc:
        raise WorldError(source, [("image", "at least " + _over("rectangles", exc.count, limits.max_obstacles,
                                                                 "max_obstacles")
                                   + f" after merging the occupied pixels (counted to row {exc.row:,} of {h_px:,})")]
                         ) from None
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
    summary = {"pixels": [w_px, h_px], "occupied_pixels": int(np.count_nonzero(occupied)), "rectangles": len(rects),
               "size_m": list(size), "origin": [ox, oy], "tasks": len(task_list)}
    return world, summary

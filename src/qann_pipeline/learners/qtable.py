"""The Q-table and its file: Q(s, m) for the 4 motion actions, the visit counts, the quantization
that defines s, and the observations of the last training episodes (the ANN's data).

The file is an npz of plain arrays, written with fixed zip timestamps, so the same table gives the
same bytes. It is read member by member: each ``.npy`` header's declared shape and dtype are
checked against the shapes its quantization implies before its array is read, and nothing is
ever unpickled.

The bounds every model file is held to live here too (:func:`open_model_zip`): the three model
files are zips (numpy's npz, torch's .pt, SB3's zip), and a small zip can declare a directory of
millions of entries or members that inflate to gigabytes, so the declared sizes are checked
before anything is read.
"""

from __future__ import annotations

import math
import tokenize
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.config import ConfigError, parse
from ..core.errors import MissingInputError, QannError
from ..core.io import atomic_save_npz
from ..core.safezip import ZIP_ERRORS, ZipLimits, check_member, open_model_zip, reason, short
from ..envs.config import N_MOTION_ACTIONS
from .quantize import MAX_STATES, QuantizationConfig, Quantizer

KEYS = ("q", "visits", "recent_obs", "recent_meta", "recent_labels", "obs_sum", "obs_count", "sonar_edges", "goal_distance_edges", "bearing_edges",
        "bearing_signed", "quantization_name")

# -- the Q-table file -----------------------------------------------------------------------------

MAX_RECENT = 2_000_000  # recorded observations (record_last 300 x max_steps 5000 at most: 1.5 M)
MAX_EDGES = 64  # edges per quantized variable
MAX_NAME = 64  # [characters] the quantization's name
NPY_HEADER = 1 << 16  # [bytes] room for a .npy header beside its data (numpy writes 128 bytes)
SMALL_MEMBER = NPY_HEADER + 8 * max(MAX_EDGES, MAX_NAME)  # [bytes] an edges array, the flag, the name
QTABLE_LIMITS = ZipLimits(
    members=64, member=NPY_HEADER + MAX_RECENT * 10 * 8,
    total=len(KEYS) * NPY_HEADER + MAX_STATES * (4 + 4 + 10 + 1) * 8 + MAX_RECENT * (10 + 3 + 1) * 8 + 4 * SMALL_MEMBER,
    why=f" (the largest array of a Q-table: {MAX_RECENT:,} recorded observations)")


class QTableError(QannError, ValueError):
    """A Q-table file is truncated, altered or of another format; the message names the file."""


@dataclass
class QTable:
    q: np.ndarray  # (n_states, 4) Q values
    visits: np.ndarray  # (n_states, 4) update counts
    quantization: QuantizationConfig
    recent_obs: np.ndarray  # (n, 10) observations of the last training episodes
    recent_meta: np.ndarray  # (n, 3) world, task, 1 if the obs is a success's final one
    recent_labels: np.ndarray  # (n,) the live table's greedy action when the obs was acted on (stop: final)
    obs_sum: np.ndarray  # (n_states, 10) sum of the observations acted on in each state, all episodes
    obs_count: np.ndarray  # (n_states,) how many: obs_sum / obs_count is the state's mean observation

    def mean_observations(self) -> np.ndarray:
        """(n_states, 10): the mean observation acted on in each state (NaN where never seen)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.obs_sum / self.obs_count[:, None]

    def save(self, path: str | Path) -> None:
        qc = self.quantization
        atomic_save_npz(
            path, q=self.q, visits=self.visits, recent_obs=self.recent_obs, recent_meta=self.recent_meta,
            recent_labels=self.recent_labels, obs_sum=self.obs_sum, obs_count=self.obs_count,
            sonar_edges=np.array(qc.sonar_edges, float), goal_distance_edges=np.array(qc.goal_distance_edges, float),
            bearing_edges=np.array(qc.bearing_edges, float), bearing_signed=np.array(qc.bearing_signed),
            quantization_name=np.array(qc.name),
        )


def load_qtable(path: str | Path) -> QTable:
    """Read a Q-table file (never unpickling anything): the zip's declared sizes within
    :data:`QTABLE_LIMITS`, then the small arrays of the quantization, then each array's header
    against the shape that quantization implies, and only then the arrays; any problem is a
    :class:`QTableError` naming the file."""
    path = Path(path)
    if not path.is_file():
        raise MissingInputError(path, "no such Q-table file")
    try:
        with open_model_zip(path, str(path), QTABLE_LIMITS, QTableError) as zf:
            names = set(zf.namelist())
            missing = [k for k in KEYS if f"{k}.npy" not in names]
            if missing:
                raise QTableError(f"{path}: not a Q-table file (missing {', '.join(missing)})")
            npz = _Members(zf, path)
            qcfg = _quantization(npz)
            n = Quantizer(qcfg).n_states
            for k, shape, kinds in (("q", (n, N_MOTION_ACTIONS), "iuf"), ("visits", (n, N_MOTION_ACTIONS), "iu"),
                                    ("obs_sum", (n, 10), "iuf"), ("obs_count", (n,), "iu")):
                got = npz.header(k, NPY_HEADER + math.prod(shape) * 8, kinds, why=f" for shape {shape}")
                if got != shape:
                    raise QTableError(f"{path}: {k} has shape {got}, expected {shape} for quantization "
                                      f"{short(qcfg.name)}")
            _check_recent(npz)
            d = {k: npz.array(k) for k in KEYS}
    except ZIP_ERRORS as exc:
        raise QTableError(f"{path}: unreadable Q-table file, truncated or altered ({reason(exc)})") from None
    if not np.all(np.isfinite(d["q"])):
        raise QTableError(f"{path}: q holds non-finite values")
    return QTable(d["q"], d["visits"], qcfg, d["recent_obs"], d["recent_meta"], d["recent_labels"], d["obs_sum"],
                  d["obs_count"])


class _Members:
    """The ``.npy`` members of an npz: each header read and checked before its array."""

    def __init__(self, zf: zipfile.ZipFile, path: Path):
        self.zf, self.path = zf, path

    def header(self, key: str, limit: int, kinds: str, max_itemsize: int = 8, why: str = "") -> tuple[int, ...]:
        """The shape that ``key``'s header declares, once its member declares at most ``limit``
        bytes (``why``: the limit's origin) and its dtype is of one of numpy's ``kinds``, at most
        ``max_itemsize`` bytes an element: what reading the array allocates is then known."""
        name = f"{key}.npy"
        check_member(self.zf, name, limit, str(self.path), QTableError, why)
        with self.zf.open(name) as fh:
            try:
                version = np.lib.format.read_magic(fh)
                if version not in ((1, 0), (2, 0)):
                    raise ValueError(f".npy format version {version} is not supported")
                read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
                shape, _, dtype = read(fh)
            except NPY_HEADER_ERRORS as exc:
                raise QTableError(f"{self.path}: {name}: not a .npy array ({reason(exc)})") from None
        if dtype.hasobject:
            raise QTableError(f"{self.path}: not a Q-table saved by this project: {key} holds pickled objects, which "
                              "are never unpickled")
        if dtype.kind not in kinds or dtype.itemsize > max_itemsize:
            raise QTableError(f"{self.path}: {key} has dtype {str(dtype)[:60]}, expected "
                              f"{' or '.join(KIND_NAMES[k] for k in kinds)} of at most {max_itemsize} bytes")
        return shape

    def array(self, key: str) -> np.ndarray:
        """``key``'s array (its header checked by :meth:`header` first)."""
        with self.zf.open(f"{key}.npy") as fh:
            try:
                return np.lib.format.read_array(fh, allow_pickle=False)
            except ValueError as exc:  # shorter than its header says
                raise QTableError(f"{self.path}: {key}.npy: unreadable, truncated or altered ({reason(exc)})") from None


# What numpy's header parser raises on a malformed header (it evaluates a Python literal, and
# tokenizes headers of old numpy versions)
NPY_HEADER_ERRORS = (ValueError, TypeError, SyntaxError, RecursionError, tokenize.TokenError)
KIND_NAMES = {"i": "signed integers", "u": "unsigned integers", "f": "floats", "b": "booleans", "U": "a string"}


def _quantization(npz: _Members) -> QuantizationConfig:
    """The file's quantization, from its small arrays, with at most :data:`MAX_STATES` states."""
    path = npz.path
    edges = {}
    for k in ("sonar_edges", "goal_distance_edges", "bearing_edges"):
        shape = npz.header(k, SMALL_MEMBER, "iuf")
        if len(shape) != 1 or not 0 <= shape[0] <= MAX_EDGES:
            raise QTableError(f"{path}: {k} has shape {shape}, expected (n,) with n <= {MAX_EDGES}")
        edges[k] = npz.array(k).tolist()
    for k, kinds, size in (("bearing_signed", "b", 1), ("quantization_name", "U", 4 * MAX_NAME)):
        if npz.header(k, SMALL_MEMBER, kinds, size) != ():
            raise QTableError(f"{path}: {k} must be a single value")
    name = str(npz.array("quantization_name"))
    n_states = math.prod(len(edges[k]) + 1 for k in ["sonar_edges"] * 8 + ["goal_distance_edges", "bearing_edges"])
    if n_states > MAX_STATES:
        raise QTableError(f"{path}: quantization {short(name)} has {n_states:,} states, over the limit of "
                          f"{MAX_STATES:,}")
    try:
        return parse(QuantizationConfig, {"name": name, **edges, "bearing_signed": bool(npz.array("bearing_signed"))},
                     "quantization")
    except ConfigError as exc:
        raise QTableError(f"{path}: its quantization is invalid: {exc}") from None


def _check_recent(npz: _Members) -> None:
    """The recorded observations: (n, 10), (n, 3) and (n,) arrays with n <= :data:`MAX_RECENT`."""
    path = npz.path
    ro = npz.header("recent_obs", NPY_HEADER + MAX_RECENT * 10 * 8, "iuf", why=f" for {MAX_RECENT:,} rows")
    if len(ro) != 2 or ro[1] != 10 or not 0 <= ro[0] <= MAX_RECENT:
        raise QTableError(f"{path}: recent_obs has shape {ro}, expected (n, 10) with n <= {MAX_RECENT:,}")
    n = ro[0]
    rm = npz.header("recent_meta", NPY_HEADER + n * 3 * 8, "iu", why=f" for shape {(n, 3)}")
    if rm != (n, 3):
        raise QTableError(f"{path}: recent_obs {ro} / recent_meta {rm} should be (n, 10) / (n, 3)")
    rl = npz.header("recent_labels", NPY_HEADER + n * 8, "iu", why=f" for shape {(n,)}")
    if rl != (n,):
        raise QTableError(f"{path}: recent_labels {rl} should be ({n},)")

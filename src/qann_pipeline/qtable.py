"""The Q-table and its file: Q(s, m) for the 4 motion actions, the visit counts, the quantization
that defines s, and the observations of the last training episodes (the ANN's data).

The file is an npz of plain arrays (``numpy.load(allow_pickle=False)`` reads it); written with
fixed zip timestamps, so the same table gives the same bytes.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config import ConfigError, parse
from .envs.config import N_MOTION_ACTIONS
from .errors import MissingInputError, QannError
from .io import atomic_save_npz
from .quantize import QuantizationConfig, Quantizer

KEYS = ("q", "visits", "recent_obs", "recent_meta", "recent_labels", "obs_sum", "obs_count", "sonar_edges", "goal_distance_edges", "bearing_edges",
        "bearing_signed", "quantization_name")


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
    """Read a Q-table file (never unpickling anything) and check its shapes against its
    quantization; any problem is a :class:`QTableError` naming the file."""
    path = Path(path)
    if not path.is_file():
        raise MissingInputError(path, "no such Q-table file")
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in KEYS if k not in z.files]
            if missing:
                raise QTableError(f"{path}: not a Q-table file (missing {', '.join(missing)})")
            d = {k: z[k] for k in KEYS}
    except AttributeError:  # np.load returned a plain array: an .npy file, not an npz
        raise QTableError(f"{path}: not a Q-table file (an .npy array, not an npz archive)") from None
    except ValueError as exc:
        if "pickle" in str(exc):
            raise QTableError(f"{path}: not a Q-table saved by this project: it holds pickled data, which is "
                              "never unpickled") from None
        raise QTableError(f"{path}: unreadable Q-table file ({exc})") from None
    except (OSError, EOFError, zipfile.BadZipFile) as exc:
        raise QTableError(f"{path}: unreadable Q-table file, truncated or altered ({type(exc).__name__}: {exc})") from None
    try:
        qcfg = parse(QuantizationConfig, {
            "name": str(d["quantization_name"]), "sonar_edges": d["sonar_edges"].tolist(),
            "goal_distance_edges": d["goal_distance_edges"].tolist(), "bearing_edges": d["bearing_edges"].tolist(),
            "bearing_signed": bool(d["bearing_signed"]),
        }, "quantization")
    except ConfigError as exc:
        raise QTableError(f"{path}: its quantization is invalid: {exc}") from None
    n = Quantizer(qcfg).n_states
    for k in ("q", "visits"):
        if d[k].shape != (n, N_MOTION_ACTIONS):
            raise QTableError(f"{path}: {k} has shape {d[k].shape}, expected ({n}, {N_MOTION_ACTIONS}) "
                              f"for quantization {qcfg.name!r}")
    if not np.all(np.isfinite(d["q"])):
        raise QTableError(f"{path}: q holds non-finite values")
    ro, rm = d["recent_obs"], d["recent_meta"]
    if ro.ndim != 2 or ro.shape[1] != 10 or rm.shape != (len(ro), 3):
        raise QTableError(f"{path}: recent_obs {ro.shape} / recent_meta {rm.shape} should be (n, 10) / (n, 3)")
    if d["recent_labels"].shape != (len(ro),):
        raise QTableError(f"{path}: recent_labels {d['recent_labels'].shape} should be ({len(ro)},)")
    if d["obs_sum"].shape != (n, 10) or d["obs_count"].shape != (n,):
        raise QTableError(f"{path}: obs_sum {d['obs_sum'].shape} / obs_count {d['obs_count'].shape} should be "
                          f"({n}, 10) / ({n},)")
    return QTable(d["q"], d["visits"], qcfg, ro, rm, d["recent_labels"], d["obs_sum"], d["obs_count"])

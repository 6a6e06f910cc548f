"""The Q-ANN's training set, in the readings of docs/design.md section 2, and DAgger's aggregation (its
rollouts and labels are export's :func:`~qann_pipeline.learners.export.rollout_observations` and
:func:`~qann_pipeline.learners.export.label_observations`).

``ann.samples``:

- ``observations``: the continuous observations recorded on the training worlds (greedy rollouts
  of the kept table and the last training episodes), one row each. ``ann.labels: kept`` labels
  every row by the kept table; ``recorded`` by the table the row was recorded under (the live
  table of its training episode; the kept table for its greedy rollouts).
- ``states``: "input the state-action pairs in the Q table": one row per table state updated at
  least ``ann.min_visits`` times (and at least once), its input the mean of the observations
  acted on in it during Q-learning, its label the greedy action (eq. 3), weighted by its visits
  (the weights' mean is 1). The stop rows (observations where the stop rule holds) are added
  with weight 1.

``ann.targets``: ``greedy`` (one-hot label) or ``q_values`` ("use values of Q table as the
training data"): the row's state's four Q values min-max scaled to [0, 1], stop 0
(:func:`qann_pipeline.learners.ann.soft_targets`); a stop row's target is one-hot stop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..core.config import ConfigError
from ..envs.config import STOP
from .ann import N_OUTPUTS, ANNConfig, soft_targets
from .export import OBS_COLUMNS
from .qlearning import MOTION_NAMES

Q_COLUMNS = [f"q_{m}" for m in MOTION_NAMES]
MEAN_COLUMNS = [f"mean_{c}" for c in OBS_COLUMNS]


@dataclass
class TrainingSet:
    x: np.ndarray  # (n, 10) observations
    y: np.ndarray  # (n,) labels 0..4
    state_ids: np.ndarray  # (n,)
    weights: np.ndarray | None  # (n,) or None: all 1
    targets: np.ndarray | None  # (n, 5) soft targets or None: one-hot y
    source: str  # a line saying what it is

    def __len__(self) -> int:
        return len(self.y)

    def extended(self, x: np.ndarray, y: np.ndarray, state_ids: np.ndarray, q: np.ndarray | None) -> "TrainingSet":
        """This set plus rows (x, y) of weight 1 (DAgger's aggregation); ``q`` (n, 4) their
        states' Q values when the set has soft targets."""
        weights = None if self.weights is None else np.concatenate([self.weights, np.ones(len(y), np.float32)])
        targets = None if self.targets is None else np.concatenate([self.targets, _targets(q, y)])
        return TrainingSet(np.concatenate([self.x, x.astype(np.float32)]), np.concatenate([self.y, y]),
                           np.concatenate([self.state_ids, state_ids]), weights, targets, self.source)


def read_samples(path) -> pd.DataFrame:
    """A samples or tables parquet file of ``export_qtable``, or a :class:`MissingInputError` naming it."""
    from pathlib import Path

    from ..core.errors import MissingInputError

    if not Path(path).is_file():
        raise MissingInputError(path, "no samples")
    return pd.read_parquet(path)


def _targets(q: np.ndarray, y: np.ndarray) -> np.ndarray:
    t = soft_targets(q)
    t[y == STOP] = np.eye(N_OUTPUTS, dtype=np.float32)[STOP]
    return t


def training_set(samples: pd.DataFrame, tables: pd.DataFrame, cfg: ANNConfig, where: str = "samples") -> TrainingSet:
    """The rows the supervised Q-ANN learns from (module docstring). ``samples`` and ``tables``
    are export_qtable's frames; ``where`` names them in errors."""
    if cfg.samples == "observations":
        df = samples[samples["visits"] >= cfg.min_visits]
        if df.empty:
            raise ConfigError(f"ann.min_visits: {cfg.min_visits} leaves no samples in {where}")
        y = df["label" if cfg.labels == "kept" else "label_recorded"].to_numpy().astype(np.int64)
        ids = df["state_id"].to_numpy()
        targets = _targets(tables[Q_COLUMNS].to_numpy()[ids], y) if cfg.targets == "q_values" else None
        return TrainingSet(df[OBS_COLUMNS].to_numpy(np.float32), y, ids, None, targets,
                           f"{len(df)} observations, labels of the {cfg.labels} table")
    t = tables[(tables["visits"] >= max(cfg.min_visits, 1)) & (tables["obs_count"] > 0)]
    if t.empty:
        raise ConfigError(f"ann.min_visits: {cfg.min_visits} leaves no visited states in {where}")
    stop = samples[samples["label"] == STOP]
    x = np.concatenate([t[MEAN_COLUMNS].to_numpy(np.float32), stop[OBS_COLUMNS].to_numpy(np.float32)])
    y = np.concatenate([t["greedy_action"].cat.codes.to_numpy().astype(np.int64),
                        np.full(len(stop), STOP, np.int64)])
    visits = t["visits"].to_numpy(np.float64)
    weights = np.concatenate([visits / visits.mean(), np.ones(len(stop))]).astype(np.float32)
    ids = np.concatenate([t["state_id"].to_numpy(), stop["state_id"].to_numpy()])
    q = np.concatenate([t[Q_COLUMNS].to_numpy(), tables[Q_COLUMNS].to_numpy()[stop["state_id"].to_numpy()]])
    targets = _targets(q, y) if cfg.targets == "q_values" else None
    return TrainingSet(x, y, ids, weights, targets,
                       f"{len(t)} visited states (mean observations, visit-weighted) + {len(stop)} stop rows")

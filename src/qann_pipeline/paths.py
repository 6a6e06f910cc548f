"""Where each artefact lives: the ``paths`` section of the config (``conf/paths/default.yaml``).

conf/ is the only place that names a file: dvc.yaml reads the same keys (``${paths.qtable}``)
and the code reads them through :class:`Paths`, resolved against a root folder (the repository,
or a sweep job's folder). The section has no defaults in code, so a name cannot drift apart.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from .config import from_mapping

# The pipeline's stages in run order; dvc.yaml lists them in this order (a test checks it).
STAGES = ("generate_worlds", "qlearn", "export_qtable", "train_ann", "retrain_ann", "train_dqn", "evaluate", "report")


@dataclass(frozen=True)
class PathsConfig:
    """Relative paths; folders first, then the files inside them (see conf/paths/default.yaml)."""

    train_worlds: str  # folder of the training worlds (qann-world/1 files)
    unseen_worlds: str  # folder of the unseen (test) worlds
    qtable_dir: str  # Q-table and its export
    models: str  # torch state_dicts (weights only) and the DQN zip
    reports: str  # report.md and figures/ (committed)
    metrics: str  # one JSON per stage (committed)
    headline: str  # one small JSON per method: what `dvc metrics show` shows
    timings: str  # one JSON of wall times per stage (the only outputs that differ between reruns)
    plots: str  # CSV curves (committed)
    eval: str  # per-episode results and trajectories (committed)
    figures: str  # the report's PNG figures
    qtable: str  # the Q-table (npz, no pickle)
    tables: str  # the four lookup tables (parquet)
    samples: str  # the ANN's training samples (parquet)
    qann: str  # the supervised Q-ANN
    qann_retrained: str  # the retrained Q-ANN
    dqn: str  # SB3's DQN zip
    episodes: str  # evaluation: one row per episode (CSV)
    trajectories: str  # evaluation: (x, y) per step on the first worlds (CSV)
    robustness: str  # evaluation: one row per episode under each sensor perturbation (CSV)
    report: str  # the generated report (markdown)
    qlearn_curve: str  # Q-learning: one row per training episode
    qlearn_greedy: str  # Q-learning: one row per greedy evaluation
    train_ann_curve: str  # supervised ANN training: one row per epoch
    retrain_ann_curve: str  # retraining: one row per episode
    retrain_ann_evals: str  # retraining: one row per greedy evaluation
    train_dqn_curve: str  # DQN: one row per EvalCallback evaluation


FOLDERS = ("train_worlds", "unseen_worlds", "qtable_dir", "models", "reports", "metrics", "headline", "timings",
           "plots", "eval", "figures")


class Paths:
    """``paths`` from a config mapping, every entry resolved against ``root``."""

    def __init__(self, cfg: dict[str, Any], root: str | Path = "."):
        data = cfg.get("paths") if isinstance(cfg, dict) else cfg
        self.cfg: PathsConfig = data if isinstance(data, PathsConfig) else from_mapping(PathsConfig, data, "paths")
        self.root = Path(root)
        for f in fields(PathsConfig):
            setattr(self, f.name, self.root / getattr(self.cfg, f.name))

    def metrics_file(self, stage: str) -> Path:
        """The stage's metrics (``metrics``/<stage>.json)."""
        return self.metrics / f"{stage}.json"

    def timings_file(self, stage: str) -> Path:
        """The stage's wall times (``timings``/<stage>.json)."""
        return self.timings / f"{stage}.json"

    def headline_file(self, method: str) -> Path:
        return self.headline / f"{method}.json"

    def file_name(self, key: str) -> str:
        """The bare file name of an artefact, e.g. for a user's folder of models."""
        return Path(getattr(self.cfg, key)).name

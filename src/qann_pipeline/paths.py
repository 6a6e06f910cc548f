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
STAGES = ("check_config", "generate_worlds", "qlearn", "export_qtable", "train_ann", "retrain_ann", "ann_only",
          "train_dqn", "evaluate", "report")
# The artefacts of one training seed: each in its folder's seed_<s>/
PER_SEED = ("qtable", "tables", "samples", "validation_samples", "qann", "qann_retrained", "ann_only", "dqn")


@dataclass(frozen=True)
class PathsConfig:
    """Relative paths; folders first, then the files inside them (see conf/paths/default.yaml)."""

    train_worlds: str  # folder of the training worlds (qann-world/1 files)
    test_worlds: str  # folder of the unseen (test) worlds: read by evaluate and report only
    validation_worlds: str  # folder of the validation worlds: every selection is made on them
    qtable_dir: str  # qlearn: the Q-tables, one seed_<s>/ each
    export_dir: str  # export_qtable: the lookup tables and the ANN's samples
    qann_dir: str  # train_ann: the supervised Q-ANNs (torch state_dicts, weights only)
    qann_retrained_dir: str  # retrain_ann: the retrained Q-ANNs
    ann_only_dir: str  # ann_only: the ANN-only arm
    dqn_dir: str  # train_dqn: SB3's DQN zips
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
    validation_samples: str  # the table's labels on the validation worlds: the ANN's early stopping
    qann: str  # the supervised Q-ANN
    qann_retrained: str  # the retrained Q-ANN
    ann_only: str  # the ANN-only arm (the Q-ANN's network trained by the reward rule alone)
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
    train_dqn_curve: str  # DQN: one row per validation evaluation (on the rollout engine)
    ann_only_evals: str  # ANN-only: one row per validation evaluation
    learning_speed: str  # every learner's validation success against env steps, per seed




class Paths:
    """``paths`` from a config mapping, every entry resolved against ``root``."""

    def __init__(self, cfg: dict[str, Any], root: str | Path = "."):
        data = cfg.get("paths") if isinstance(cfg, dict) else cfg
        self.cfg: PathsConfig = data if isinstance(data, PathsConfig) else from_mapping(PathsConfig, data, "paths")
        self.root = Path(root)
        for f in fields(PathsConfig):
            setattr(self, f.name, self.root / getattr(self.cfg, f.name))

    def seed(self, s: int) -> "Paths":
        """The same paths with every per-seed artefact in its folder's ``seed_<s>/``."""
        out = Paths({"paths": self.cfg}, self.root)
        for key in PER_SEED:
            p = Path(getattr(self.cfg, key))
            setattr(out, key, self.root / p.parent / f"seed_{s}" / p.name)
        return out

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

"""Where each artefact lives: the ``paths`` section of the config (``conf/paths/default.yaml``).

conf/ is the only place that names a file: dvc.yaml reads the same keys (``${paths.qtable}``)
and the code reads them through :class:`Paths`, resolved against a root folder (the repository,
or a sweep job's folder). The section has no defaults in code, so a name cannot drift apart.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from .config import ConfigError, from_mapping

# The pipeline's stages in run order; dvc.yaml lists them in this order (a test checks it).
STAGES = ("check_config", "generate_worlds", "qlearn", "export_qtable", "train_ann", "retrain_ann", "ann_only",
          "train_dqn", "train_baseline", "evaluate", "report")
# The artefacts of one training seed: each in its folder's seed_<s>/
PER_SEED = ("qtable", "tables", "samples", "validation_samples", "qann", "qann_retrained", "ann_only", "dqn")
# The stages trained once per arm (qann_pipeline.core.arms; dvc.yaml's foreach stages), and what each
# arm keeps in its own folders: the data under ``arms``/<arm>/ (the same layout as under the data
# folder), its stages' metrics and curves under ``arm_reports``/<arm>/, its timings under
# ``timings``/arms/<arm>/
ARM_STAGES = ("qlearn", "export_qtable", "train_ann", "retrain_ann", "ann_only")
ARM_DATA = ("qtable_dir", "export_dir", "qann_dir", "qann_retrained_dir", "ann_only_dir", "qtable", "tables", "samples",
            "validation_samples", "qann", "qann_retrained", "ann_only")
ARM_FOLDERS = ("metrics", "summaries", "plots")
ARM_PLOTS = ("qlearn_curve", "qlearn_windows", "qlearn_greedy", "train_ann_curve", "retrain_ann_curve", "retrain_ann_evals",
             "ann_only_evals")


@dataclass(frozen=True)
class PathsConfig:
    """Relative paths; folders first, then the files inside them (see conf/paths/default.yaml)."""

    train_worlds: str  # folder of the training worlds (qann-world/1 files)
    test_worlds: str  # folder of the unseen (test) worlds: read by evaluate and report only
    validation_worlds: str  # folder of the validation worlds: every selection is made on them
    structured_worlds: str  # folder of the structured test family (rooms, corridors, U-traps, walls, ROS maps)
    qtable_dir: str  # qlearn: the Q-tables, one seed_<s>/ each
    export_dir: str  # export_qtable: the lookup tables and the ANN's samples
    qann_dir: str  # train_ann: the supervised Q-ANNs (torch state_dicts, weights only)
    qann_retrained_dir: str  # retrain_ann: the retrained Q-ANNs
    ann_only_dir: str  # ann_only: the ANN-only arm
    dqn_dir: str  # train_dqn: SB3's DQN zips
    models: str  # the folder of dqn_dir and of every further baseline's (<name>/seed_<s>/<name>.zip)
    arms: str  # each arm's Q-ANN chain (<arm>/ holds what the data folder holds for one chain)
    arm_reports: str  # each arm's stage metrics and curves (<arm>/metrics, <arm>/plots)
    baseline_reports: str  # each further baseline's metrics and curve (<name>/metrics, <name>/plots)
    reports: str  # report.md and figures/ (committed)
    metrics: str  # one JSON per stage (committed)
    summaries: str  # per learner stage, a few means over its seeds (dvc.yaml's stage metrics)
    headline: str  # one small JSON per method: what `dvc metrics show` shows
    timings: str  # one JSON of wall times per stage: local logs, not DVC outputs (they differ between reruns)
    plots: str  # CSV curves (committed)
    eval: str  # per-episode results and trajectories (committed)
    families: str  # evaluation on the other test families (<family>/episodes.csv) and every test task's difficulty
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
    qlearn_windows: str  # the same as means over windows of episodes (what `dvc plots` draws)
    qlearn_greedy: str  # Q-learning: one row per greedy evaluation
    train_ann_curve: str  # supervised ANN training: one row per epoch
    retrain_ann_curve: str  # retraining: one row per episode
    retrain_ann_evals: str  # retraining: one row per greedy evaluation
    train_dqn_curve: str  # DQN: one row per validation evaluation (on the rollout engine)
    train_baseline_curve: str  # a further baseline: one row per validation evaluation (in its own plots folder)
    ann_only_evals: str  # ANN-only: one row per validation evaluation
    learning_speed: str  # every learner's validation success against env steps, per seed




class Paths:
    """``paths`` from a config mapping, every entry resolved against ``root``."""

    def __init__(self, cfg: dict[str, Any], root: str | Path = "."):
        data = cfg.get("paths") if isinstance(cfg, dict) else cfg
        self.cfg: PathsConfig = data if isinstance(data, PathsConfig) else from_mapping(PathsConfig, data, "paths")
        self.root = Path(root)
        self.arm_name: str | None = None
        self.seed_number: int | None = None
        for f in fields(PathsConfig):
            setattr(self, f.name, self.root / getattr(self.cfg, f.name))

    def _copy(self) -> "Paths":
        out = Paths({"paths": self.cfg}, self.root)
        out.__dict__.update(self.__dict__)
        return out

    def seed(self, s: int) -> "Paths":
        """The same paths with every per-seed artefact in its folder's ``seed_<s>/``."""
        out = self._copy()
        for key in PER_SEED:
            p = getattr(self, key)
            setattr(out, key, p.parent / f"seed_{s}" / p.name)
        out.seed_number = s
        return out

    def baseline(self, name: str) -> "Paths":
        """The paths of the further baseline ``name`` (conf/baseline/): its stage's metrics and
        curve under ``baseline_reports``/<name>/, its timings under ``timings``/baselines/<name>/;
        its models in :meth:`baseline_file`."""
        out = self._copy()
        reports = self.root / self.cfg.baseline_reports / name
        for key in ARM_FOLDERS:
            setattr(out, key, reports / Path(getattr(self.cfg, key)).name)
        out.timings = self.timings / "baselines" / name
        out.train_baseline_curve = out.plots / Path(self.cfg.train_baseline_curve).relative_to(self.cfg.plots)
        return out

    def baseline_file(self, name: str, seed: int | None = None) -> Path:
        """The baseline ``name``'s model of a training seed: ``models``/<name>/seed_<s>/<name>.zip
        (``seed`` defaults to the one of :meth:`seed`)."""
        s = self.seed_number if seed is None else seed
        if s is None:
            raise ValueError("baseline_file needs a seed: call it on paths.seed(s) or pass one")
        return self.models / name / f"seed_{s}" / f"{name}.zip"

    def arm(self, name: str) -> "Paths":
        """The paths of arm ``name``'s chain: its data under ``arms``/<name>/ (``data/qtable``
        -> ``data/arms/<name>/qtable``), its stages' metrics and curves under
        ``arm_reports``/<name>/ (``reports/arms/<name>/metrics/qlearn.json``), its timings under
        ``timings``/arms/<name>/; the worlds, DQN,
        the evaluation and the report stay shared."""
        if self.arm_name is not None:
            raise ValueError(f"these paths are arm {self.arm_name!r}'s already")
        out = self._copy()
        out.arm_name = name
        arms = Path(self.cfg.arms)
        for key in ARM_DATA:
            p = Path(getattr(self.cfg, key))
            try:
                rel = p.relative_to(arms.parent)
            except ValueError:
                raise ConfigError(f"paths.{key}: {p} is not under {arms.parent}/, the folder of paths.arms "
                                  f"({arms}), so an arm has no place for it") from None
            setattr(out, key, self.root / arms / name / rel)
        reports = self.root / self.cfg.arm_reports / name
        for key in ARM_FOLDERS:
            setattr(out, key, reports / Path(getattr(self.cfg, key)).name)
        out.timings = self.timings / "arms" / name
        plots = Path(self.cfg.plots)
        for key in ARM_PLOTS:
            p = Path(getattr(self.cfg, key))
            try:
                rel = p.relative_to(plots)
            except ValueError:
                raise ConfigError(f"paths.{key}: {p} is not under paths.plots ({plots})") from None
            setattr(out, key, out.plots / rel)
        return out

    def metrics_file(self, stage: str) -> Path:
        """The stage's metrics (``metrics``/<stage>.json)."""
        return self.metrics / f"{stage}.json"

    def summary_file(self, stage: str) -> Path:
        """The stage's summary over its seeds (``summaries``/<stage>.json): what `dvc metrics` and
        `dvc exp show` read of it."""
        return self.summaries / f"{stage}.json"

    def timings_file(self, stage: str) -> Path:
        """The stage's wall times (``timings``/<stage>.json)."""
        return self.timings / f"{stage}.json"

    def file_name(self, key: str) -> str:
        """The bare file name of an artefact, e.g. for a user's folder of models."""
        return Path(getattr(self.cfg, key)).name

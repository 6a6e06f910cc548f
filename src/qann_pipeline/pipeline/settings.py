"""The whole configuration as one typed object, validated before any work starts.

:class:`PipelineConfig` has one field per section of ``conf/`` (``paths``, ``env``, ``reward``,
``worlds``, ``quantization``, ``qlearning``, ``ann``, ``retrain``, ``dqn``, ``evaluate``, and
``sweep``, which only a Hydra multirun job reads). Each
section is the frozen dataclass of the module that uses it; its defaults equal conf/'s (a test
compares every section), so ``gymnasium.make`` or a library call without a config behaves like
the pipeline. :func:`load_config` builds it from a composed mapping (params.yaml, a Hydra job's
config) and raises :class:`~qann_pipeline.core.config.ConfigError` naming the dotted key of the first
bad value, whichever stage would have read it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

from ..core.config import ConfigError, from_mapping
from ..core.paths import PathsConfig
from ..core.seeds import jobs_of, seeds_of
from ..envs.config import EnvConfig
from ..envs.reward import RewardConfig
from ..evaluation.evaluation import EvaluateConfig
from ..learners.ann import ANNConfig
from ..learners.baselines import check_baselines
from ..learners.dqn import DQNConfig
from ..learners.qlearning import QLearningConfig
from ..learners.quantize import QuantizationConfig
from ..learners.retrain import RetrainConfig
from ..worlds import WorldsConfig

OBJECTIVE_METRICS = ("success_rate", "spl", "collision_rate", "path_ratio")


@dataclass(frozen=True)
class SweepConfig:
    """A Hydra multirun job's settings; no stage reads them (``dvc repro`` ignores them)."""

    name: str | None = None  # the study (conf/study/<name>.yaml) the job belongs to, for its page
    objective: str = "q_ann_retrained.spl"  # <method>.<metric> a job returns to the sweeper (the best point of a page)
    cache: str | None = None  # the stage cache folder (relative: to where `qann sweep` ran); null: none
    warm_start: Any = None  # tuning studies: Optuna's first trial, tuned key -> its default (qann_pipeline.sweeps.tuning)

    def check(self, prefix: str) -> None:
        from ..evaluation.methods import METHOD_NAMES

        if self.warm_start is not None and not isinstance(self.warm_start, dict):
            raise ConfigError(f"{prefix}.warm_start: expected a mapping of tuned key -> value, got {self.warm_start!r}")
        method, _, metric = self.objective.rpartition(".")
        if method not in METHOD_NAMES or metric not in OBJECTIVE_METRICS:
            raise ConfigError(f"{prefix}.objective: must be <method>.<metric> with a method of "
                              f"{', '.join(METHOD_NAMES)} and a metric of {', '.join(OBJECTIVE_METRICS)}, "
                              f"got {self.objective!r}")


@dataclass(frozen=True)
class PipelineConfig:
    paths: PathsConfig
    env: EnvConfig = EnvConfig()
    reward: RewardConfig = RewardConfig()
    worlds: WorldsConfig = WorldsConfig()
    quantization: QuantizationConfig = QuantizationConfig()
    qlearning: QLearningConfig = QLearningConfig()
    ann: ANNConfig = ANNConfig()
    retrain: RetrainConfig = RetrainConfig()
    dqn: DQNConfig = DQNConfig()
    evaluate: EvaluateConfig = EvaluateConfig()
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)  # training seeds: every learner once per seed
    jobs: int = 2  # seeds trained in parallel within a stage (joblib processes)
    sweep: SweepConfig = SweepConfig()  # a Hydra multirun job's settings (no stage reads them)
    # the paper's arms (conf/arm/, qann_pipeline.core.arms): name -> overlay of the Q-ANN family's
    # sections; dvc repro trains the Q-ANN chain once per arm. {}: one chain on the sections above
    arms: dict[str, Any] = field(default_factory=dict)
    primary_arm: str = "faithful"  # the arm whose claims the report's headline judges
    # the power analysis's pilot (conf/power/, written by `qann power`): the variance components and
    # seeds needed of each claim figure, which the report prints beside the verdicts. {}: none
    power: dict[str, Any] = field(default_factory=dict)
    # further SB3 baselines (conf/baseline/, qann_pipeline.learners.baselines): name -> algo, budget,
    # hyperparameters; each trained per seed (dvc.yaml's train_baseline@<name>) and evaluated as a method
    baselines: dict[str, Any] = field(default_factory=dict)

    def check(self, prefix: str) -> None:
        from ..core.arms import _merge, check_arms
        from ..core.config import from_mapping, to_dict

        seeds_of(self)
        jobs_of(self)
        check_arms(self.arms, self.primary_arm)
        classes = section_classes()
        for name, over in self.arms.items():
            for sec, value in (over or {}).items():
                from_mapping(classes[sec], _merge(to_dict(getattr(self, sec)), value), f"arms.{name}.{sec}")
        check_baselines(self.baselines, taken_names())
        method = self.sweep.objective.rpartition(".")[0]
        if method not in self.evaluate.methods:
            raise ConfigError(f"sweep.objective: {self.sweep.objective!r} names {method}, which is not in "
                              f"evaluate.methods ({', '.join(self.evaluate.methods)})")


SECTIONS = tuple(f.name for f in fields(PipelineConfig))


def taken_names() -> set[str]:
    """Names a baseline may not take: every built-in method's and every model file's."""
    from ..core.paths import PER_SEED
    from ..evaluation.methods import BY_NAME

    return set(BY_NAME) | set(PER_SEED)


def section_classes() -> dict[str, type]:
    """The dataclass of every section that is one (``ann`` -> ANNConfig, ...)."""
    import dataclasses
    import typing

    hints = typing.get_type_hints(PipelineConfig)
    return {f.name: hints[f.name] for f in fields(PipelineConfig) if dataclasses.is_dataclass(hints[f.name])}


def load_config(data: Any) -> PipelineConfig:
    """``data`` (a mapping of every section, or a PipelineConfig) as a validated PipelineConfig."""
    if isinstance(data, PipelineConfig):
        return data
    return from_mapping(PipelineConfig, data, "")

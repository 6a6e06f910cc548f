"""What every stage shares: the resolved paths, reading params.yaml, a timer."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import from_mapping


@dataclass(frozen=True)
class PathsConfig:
    train_worlds: str = "data/worlds/train"  # generated training worlds (qann-world/1 files)
    unseen_worlds: str = "data/worlds/unseen"  # generated evaluation worlds
    qtable: str = "data/qtable"  # Q-table (npz) and its parquet export
    models: str = "data/models"  # torch state_dicts (weights_only) and the DQN
    reports: str = "reports"  # report.md and figures/, committed
    metrics: str = "reports/metrics"  # small JSON metrics, committed
    plots: str = "reports/plots"  # small CSV curves, committed
    eval: str = "reports/eval"  # per-episode results and trajectories, committed


class Paths:
    """``paths`` from the config, resolved against a root folder (the repo, or a sweep job's dir)."""

    def __init__(self, cfg: dict[str, Any], root: str | Path = "."):
        self.cfg = from_mapping(PathsConfig, cfg.get("paths"), "paths")
        self.root = Path(root)

    def __getattr__(self, name: str) -> Path:
        if name in PathsConfig.__dataclass_fields__:
            return self.root / getattr(self.cfg, name)
        raise AttributeError(name)

    def metrics_file(self, stage: str) -> Path:
        return self.metrics / f"{stage}.json"


def load_split(folder: Path, robot_radius: float) -> list:
    """The worlds of a generated split, in file order; a clear error when there are none."""
    from ..worlds import load_world, world_files

    files = world_files([folder])
    if not files:
        raise FileNotFoundError(f"{folder}: no world files (run `dvc repro generate_worlds`)")
    from ..worlds import WorldError

    worlds = [load_world(f, robot_radius=robot_radius) for f in files]
    for f, w in zip(files, worlds):
        if not w.tasks:
            raise WorldError(str(f), [("tasks", "a pipeline world needs at least one task")])
    return worlds


def write_csv(path: Path, rows: list[dict]) -> None:
    import pandas as pd

    from ..io import atomic_write_text

    atomic_write_text(path, pd.DataFrame(rows).to_csv(index=False, float_format="%.6g"))


def _stage_errors() -> tuple[type[BaseException], ...]:
    """The errors a stage reports in one line (bad input, missing upstream output); anything
    else is a bug and keeps its traceback."""
    from ..ann import ModelFileError
    from ..config import ConfigError
    from ..dqn import DQNFileError
    from ..evaluation import EvaluationError
    from ..qlearning import QTableError
    from ..report import ReportError
    from ..worlds import GenerationError, WorldError

    return (ConfigError, FileNotFoundError, WorldError, GenerationError, QTableError, ModelFileError, DQNFileError,
            EvaluationError, ReportError)


def stage_main(run: Callable[..., dict], describe: Callable[[dict], str]) -> Callable[[], int]:
    """The DVC entry of a stage: read params.yaml, ``run`` it, print ``describe(metrics)``;
    exit 2 with a one-line error on bad input."""

    def main() -> int:
        from ..config import load_params

        errors = _stage_errors()
        try:
            cfg = load_params()
            metrics = run(cfg, Paths(cfg))
        except errors as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        print(describe(metrics))
        return 0

    return main


class Timer:
    def __enter__(self):
        self.start = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self.start

"""The pipeline's world splits: how many worlds and tasks each has, from which seed stream.

World i of a split is generated from the split's named stream (``worlds.train``, ``worlds.validation``,
``worlds.test``: :func:`qann_pipeline.core.seeds.rng`), so the streams of two splits never meet.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.config import require
from ..core.errors import MissingInputError
from ..core.progress import progress_iter
from ..core.seeds import rng
from .fileformat import WorldError, WorldLimits, load_world, world_files
from .generator import GeneratorConfig, generate_world
from .model import World
from .structured import StructuredConfig


@dataclass(frozen=True)
class SplitConfig:
    n_worlds: int  # worlds in this split
    goals_per_world: int  # distinct goals in each world
    starts_per_goal: int  # start points per goal: tasks = goals x starts

    def check(self, prefix: str) -> None:
        for k in ("n_worlds", "goals_per_world", "starts_per_goal"):
            require(getattr(self, k) >= 1, f"{prefix}.{k}", f"must be >= 1, got {getattr(self, k)}")


@dataclass(frozen=True)
class WorldsConfig:
    """The ``worlds`` section: the seed, the two splits and the generator."""

    seed: int = 0  # base seed; world i of a split draws from the stream worlds.<split>, key i
    train: SplitConfig = SplitConfig(5, 1, 10)
    test: SplitConfig = SplitConfig(100, 5, 1)  # the unseen worlds: read by evaluate and report only
    validation: SplitConfig = SplitConfig(20, 5, 1)  # every selection: kept tables, early stopping, checkpoints
    generator: GeneratorConfig = GeneratorConfig()
    # the structured test family (rooms, corridors, U-traps, walls; ROS maps): scored beside the test
    # split, never trained or selected on; its own seed stream (worlds.structured)
    structured: StructuredConfig = StructuredConfig()
    limits: WorldLimits = WorldLimits()  # the largest world file accepted (qann world validate, evaluate --worlds)

    def check(self, prefix: str) -> None:
        require(self.seed >= 0, f"{prefix}.seed", "must be >= 0")


SPLITS = ("train", "test", "validation")  # their streams' tags 0, 1, 2 (core/seeds.py STREAMS)
FAMILIES = ("test", "structured")  # the test families: the random-box test split, the structured worlds


def family_kind(name: str) -> str:
    """The kind of a world from its file name: ``rooms_003`` -> ``rooms``, ``map_office`` ->
    ``map_office``, ``world_012`` -> ``random boxes``."""
    import re

    if re.fullmatch(r"world_\d+", name):
        return "random boxes"
    return re.sub(r"_\d+$", "", name)


def split_rng(seed: int, split: str, index: int) -> np.random.Generator:
    """The generator of world ``index`` of ``split``: streams of the two splits never meet."""
    return rng(seed, f"worlds.{split}", index)


def generate_split(cfg: WorldsConfig, split: str, robot_radius: float, progress: bool = False) -> list[World]:
    spl: SplitConfig = getattr(cfg, split)
    it = progress_iter(progress, range(spl.n_worlds), desc=f"{split} worlds", unit="world")
    return [
        generate_world(split_rng(cfg.seed, split, i), cfg.generator, robot_radius, spl.goals_per_world,
                       spl.starts_per_goal)
        for i in it
    ]


def load_split(folder: str | Path, robot_radius: float) -> list[World]:
    """The worlds of a generated split, in file order; every one needs a task."""
    files = world_files([folder])
    if not files:
        raise MissingInputError(folder, "no world files")
    worlds = [load_world(f, robot_radius=robot_radius) for f in files]
    for f, w in zip(files, worlds):
        if not w.tasks:
            raise WorldError(str(f), [("tasks", "a pipeline world needs at least one task")])
    return worlds


def split_summary(worlds: list[World], robot_radius: float) -> dict:
    """Counts and the planner's optimal lengths of a split's tasks."""
    import math

    from .planners import VisibilityGraphPlanner

    lengths, detours = [], []
    for w in worlds:
        planner = VisibilityGraphPlanner(w, robot_radius)
        for t in w.tasks:
            length = planner.plan(t.start, t.goal).length
            lengths.append(length)
            detours.append(length / math.dist(t.start, t.goal))
    return {
        "worlds": len(worlds),
        "tasks": sum(len(w.tasks) for w in worlds),
        "obstacles_mean": float(np.mean([len(w.obstacles) for w in worlds])),
        "optimal_length_mean": float(np.mean(lengths)),
        "optimal_length_max": float(np.max(lengths)),
        # optimal / straight-line length; > 1.01 means the straight line is blocked
        "detour_ratio_mean": float(np.mean(detours)),
        "blocked_share": float(np.mean(np.array(detours) > 1.01)),
    }

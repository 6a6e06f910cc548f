"""DVC stage ``generate_worlds``: the training and the unseen worlds, from disjoint seeds.

Reads ``worlds.*`` and ``env.robot.radius`` (clearance and reachability depend on it); writes
``paths.train_worlds``/``world_NNN.json``, ``paths.unseen_worlds``/``world_NNN.json`` and
``paths.metrics``/generate_worlds.json.
"""

from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np

from ..envs.config import env_config
from ..io import atomic_write_dir, atomic_write_json
from ..planners import VisibilityGraphPlanner
from ..worlds import SPLITS, World, generate_split, save_world, worlds_config
from .common import Paths, Timer, stage_main


def _write(worlds: list[World]):
    def fill(tmp):
        for i, w in enumerate(worlds):
            save_world(w, tmp / f"world_{i:03d}.json")

    return fill


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    wcfg = worlds_config(cfg.get("worlds"))
    radius = env_config(cfg.get("env")).robot.radius
    metrics: dict[str, Any] = {"seed": wcfg.seed}
    with Timer() as total:
        generated = {split: generate_split(wcfg, split, radius, progress=progress) for split in SPLITS}
        for split, worlds in generated.items():  # written only once both splits exist
            atomic_write_dir(getattr(paths, f"{split}_worlds"), _write(worlds))
            lengths, detours = [], []
            for w in worlds:
                planner = VisibilityGraphPlanner(w, radius)
                for t in w.tasks:
                    length = planner.plan(t.start, t.goal).length
                    lengths.append(length)
                    detours.append(length / math.dist(t.start, t.goal))
            metrics[split] = {
                "worlds": len(worlds),
                "tasks": sum(len(w.tasks) for w in worlds),
                "obstacles_mean": float(np.mean([len(w.obstacles) for w in worlds])),
                "optimal_length_mean": float(np.mean(lengths)),
                "optimal_length_max": float(np.max(lengths)),
                # optimal / straight-line length; > 1.01 means the straight line is blocked
                "detour_ratio_mean": float(np.mean(detours)),
                "blocked_share": float(np.mean(np.array(detours) > 1.01)),
            }
    metrics["wall_time_s"] = round(total.seconds, 3)
    atomic_write_json(paths.metrics_file("generate_worlds"), metrics)
    return metrics


def describe(m: dict) -> str:
    return "\n".join(f"{split}: {m[split]['worlds']} worlds, {m[split]['tasks']} tasks, optimal path "
                     f"{m[split]['optimal_length_mean']:.2f} m mean" for split in SPLITS)

main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

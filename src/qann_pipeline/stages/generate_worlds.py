"""DVC stage ``generate_worlds``: the training and the unseen worlds, from disjoint seeds.

Reads ``worlds.*`` and ``env.robot.radius`` (clearance and reachability depend on it); writes
``paths.train_worlds``/``world_NNN.json``, ``paths.test_worlds``/``world_NNN.json`` and
``paths.metrics``/generate_worlds.json.
"""

from __future__ import annotations

import sys
from typing import Any

from ..config import section
from ..envs.config import EnvConfig
from ..io import atomic_write_dir, atomic_write_json
from ..paths import Paths
from ..worlds import SPLITS, WorldsConfig, generate_split, save_world, split_summary
from .common import Timer, stage_main, write_timings


def _write(worlds):
    def fill(tmp):
        for i, w in enumerate(worlds):
            save_world(w, tmp / f"world_{i:03d}.json")

    return fill


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    wcfg = section(cfg, "worlds", WorldsConfig)
    radius = env.robot.radius
    with Timer() as total:
        generated = {split: generate_split(wcfg, split, radius, progress=progress) for split in SPLITS}
        metrics: dict[str, Any] = {"seed": wcfg.seed}
        metrics.update({split: split_summary(worlds, radius) for split, worlds in generated.items()})
        for split, worlds in generated.items():  # written only once both splits exist
            atomic_write_dir(getattr(paths, f"{split}_worlds"), _write(worlds))
    atomic_write_json(paths.metrics_file("generate_worlds"), metrics)
    write_timings(paths, "generate_worlds", total.seconds)
    return metrics


def describe(m: dict) -> str:
    return "\n".join(f"{split}: {m[split]['worlds']} worlds, {m[split]['tasks']} tasks, optimal path "
                     f"{m[split]['optimal_length_mean']:.2f} m mean" for split in SPLITS)


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

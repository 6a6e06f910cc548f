"""DVC stage ``generate_worlds``: the training and the unseen worlds, from disjoint seeds.

Reads ``worlds.*`` and ``env.robot.radius`` (clearance and reachability depend on it); writes
``paths.train_worlds``/``world_NNN.json``, ``paths.test_worlds``/``world_NNN.json``,
``paths.validation_worlds``/``world_NNN.json``, the structured test family
``paths.structured_worlds``/``<kind>_NNN.json`` (:mod:`qann_pipeline.worlds.structured`) with each
ROS map of ``worlds.structured.maps`` as ``map_<name>.json`` (tasks sampled from the family's own
seed stream), and ``paths.metrics``/generate_worlds.json.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from ..core.config import ConfigError, section
from ..core.io import atomic_write_dir, atomic_write_json
from ..core.paths import Paths
from ..core.seeds import int_seed
from ..envs.config import EnvConfig
from ..worlds import SPLITS, WorldsConfig, family_kind, generate_split, save_world, split_summary
from .common import Timer, stage_main, write_timings


def _write(worlds):
    def fill(tmp):
        for i, w in enumerate(worlds):
            save_world(w, tmp / f"world_{i:03d}.json")

    return fill


def _write_named(named):
    def fill(tmp):
        for name, w in named:
            save_world(w, tmp / f"{name}.json")

    return fill


def structured_family(wcfg: WorldsConfig, radius: float, progress: bool = False) -> list[tuple[str, object]]:
    """The structured test family: the generated worlds, then each ROS map of
    ``wcfg.structured.maps`` (a path relative to the working folder) with
    ``wcfg.structured.map_tasks`` tasks sampled from the stream ``worlds.map_tasks`` (key: the map's index)."""
    from ..worlds.rosmap import import_map
    from ..worlds.structured import generate_structured

    sc = wcfg.structured
    named = list(generate_structured(sc, wcfg.seed, radius, progress=progress))
    for j, m in enumerate(sc.maps):
        if not Path(m).is_file():
            raise ConfigError(f"worlds.structured.maps[{j}]: {m}: no such file (a relative path is read from the "
                              f"working folder, {Path.cwd()})")
        seed = int_seed(wcfg.seed, "worlds.map_tasks", j)
        world, _ = import_map(m, tasks=sc.map_tasks, seed=seed, robot_radius=radius,
                              min_distance=sc.min_start_goal_distance, clearance=sc.start_clearance,
                              max_attempts=sc.max_attempts, limits=wcfg.limits)
        named.append((f"map_{Path(m).stem}", world))
    return named


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    wcfg = section(cfg, "worlds", WorldsConfig)
    radius = env.robot.radius
    with Timer() as total:
        generated = {split: generate_split(wcfg, split, radius, progress=progress) for split in SPLITS}
        structured = structured_family(wcfg, radius, progress=progress)
        metrics: dict[str, Any] = {"seed": wcfg.seed}
        metrics.update({split: split_summary(worlds, radius) for split, worlds in generated.items()})
        metrics["structured"] = {**split_summary([w for _, w in structured], radius),
                                 "kinds": sorted({family_kind(n) for n, _ in structured})}
        for split, worlds in generated.items():  # written only once every split exists
            atomic_write_dir(getattr(paths, f"{split}_worlds"), _write(worlds))
        atomic_write_dir(paths.structured_worlds, _write_named(structured))
    atomic_write_json(paths.metrics_file("generate_worlds"), metrics)
    write_timings(paths, "generate_worlds", total.seconds)
    return metrics


def describe(m: dict) -> str:
    return "\n".join(f"{split}: {m[split]['worlds']} worlds, {m[split]['tasks']} tasks, optimal path "
                     f"{m[split]['optimal_length_mean']:.2f} m mean" for split in (*SPLITS, "structured") if split in m)


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

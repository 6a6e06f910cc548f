"""DVC stage ``evaluate``: every method on the unseen worlds.

Reads the unseen worlds, ``paths.qtable``/qtable.npz, ``paths.models``/{qann, qann_retrained}.pt
and dqn.zip, ``env``, ``reward``, ``evaluate``; writes ``paths.eval``/episodes.csv,
``paths.eval``/trajectories.csv and ``paths.metrics``/evaluate.json.
"""

from __future__ import annotations

import sys
from typing import Any

from ..config import ConfigError, load_params
from ..envs.config import env_config
from ..evaluation import (
    EvaluationError,
    ModelFiles,
    evaluate_config,
    evaluate_worlds,
    load_controllers,
    load_worlds_for_eval,
    summarize,
    write_results,
)
from ..reward import reward_config
from .common import Paths, Timer


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env_cfg = env_config(cfg.get("env"))
    reward_cfg = reward_config(cfg.get("reward"))
    e_cfg = evaluate_config(cfg.get("evaluate"))
    worlds, bad = load_worlds_for_eval([paths.unseen_worlds], env_cfg.robot.radius, "refuse")
    controllers = load_controllers(e_cfg.methods, ModelFiles.in_dir(paths.models, paths.qtable), env_cfg, e_cfg)
    with Timer() as t:
        episodes, traj = evaluate_worlds(worlds, controllers, env_cfg, reward_cfg, e_cfg, progress=progress)
    summary = summarize(episodes, e_cfg)
    summary["worlds"] = len(worlds)
    summary["wall_time_s"] = round(t.seconds, 3)
    write_results(paths.eval, episodes, traj, summary, json_path=paths.metrics_file("evaluate"))
    return summary


def main() -> int:
    try:
        cfg = load_params()
        s = run(cfg, Paths(cfg))
    except (ConfigError, FileNotFoundError, EvaluationError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for m, v in s["methods"].items():
        print(f"{m:18s} success {v['success_rate']['value']:.2f}  SPL {v['spl']['value']:.2f}  "
              f"path ratio {v['path_ratio']['value'] if v['path_ratio']['value'] is None else round(v['path_ratio']['value'], 3)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

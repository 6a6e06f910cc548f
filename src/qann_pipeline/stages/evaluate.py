"""DVC stage ``evaluate``: every method on the unseen worlds.

Reads the unseen worlds, ``paths.qtable``/qtable.npz, ``paths.models``/{qann, qann_retrained}.pt
and dqn.zip, ``env``, ``reward``, ``evaluate``; writes ``paths.eval``/episodes.csv,
``paths.eval``/trajectories.csv and ``paths.metrics``/evaluate.json.
"""

from __future__ import annotations

import sys
from typing import Any

from ..envs.config import env_config
from ..evaluation import (
    ModelFiles,
    evaluate_config,
    load_worlds_for_eval,
    run_evaluation,
)
from ..reward import reward_config
from .common import Paths, stage_main


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env_cfg = env_config(cfg.get("env"))
    e_cfg = evaluate_config(cfg.get("evaluate"))
    worlds, _ = load_worlds_for_eval([paths.unseen_worlds], env_cfg.robot.radius, "refuse")
    return run_evaluation(worlds, ModelFiles.in_dir(paths.models, paths.qtable), env_cfg, reward_config(cfg.get("reward")),
                          e_cfg, paths.eval, json_path=paths.metrics_file("evaluate"), progress=progress)


def describe(m: dict) -> str:
    lines = []
    for name, v in m["methods"].items():
        pr = v["path_ratio"]["value"]
        lines.append(f"{name:18s} success {v['success_rate']['value']:.2f}  SPL {v['spl']['value']:.2f}  "
                     f"path ratio {'n/a' if pr is None else f'{pr:.3f}'}")
    return "\n".join(lines)

main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

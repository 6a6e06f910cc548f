"""DVC stage ``train_dqn``: the SB3 DQN baseline on the training worlds' tasks.

Reads the training worlds, ``env``, ``reward``, ``dqn``; writes ``paths.models``/dqn.zip,
``paths.metrics``/train_dqn.json and ``paths.plots``/train_dqn_curve.csv.
"""

from __future__ import annotations

import math
import sys
from typing import Any

from ..ann import input_bounds
from ..dqn import dqn_config, net_arch, save_dqn, train_dqn
from ..envs.config import env_config
from ..io import atomic_write_json
from ..reward import reward_config
from .common import Paths, load_split, stage_main, write_csv


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env_cfg = env_config(cfg.get("env"))
    reward_cfg = reward_config(cfg.get("reward"))
    d_cfg = dqn_config(cfg.get("dqn"))
    worlds = load_split(paths.train_worlds, env_cfg.robot.radius)
    model, curve, wall = train_dqn(worlds, env_cfg, reward_cfg, d_cfg, progress=progress)
    low, high = input_bounds((env_cfg.sonar.min_range, env_cfg.sonar.max_range), max(math.hypot(*w.size) for w in worlds))
    save_dqn(model, paths.models / "dqn.zip", low, high, net_arch(d_cfg))
    write_csv(paths.plots / "train_dqn_curve.csv", curve or [{"timestep": 0, "mean_reward": None, "mean_length": None,
                                                               "success_rate": None}])
    final = curve[-1] if curve else {}
    metrics = {
        "total_timesteps": d_cfg.total_timesteps,
        "wall_time_s": round(wall, 3),
        "steps_per_s": d_cfg.total_timesteps / wall,
        "evaluations": len(curve),
        "final_eval_success_rate": final.get("success_rate"),
        "final_eval_mean_reward": final.get("mean_reward"),
        "best_eval_success_rate": max((c["success_rate"] or 0.0 for c in curve), default=None),
        "net_arch": net_arch(d_cfg),
    }
    atomic_write_json(paths.metrics_file("train_dqn"), metrics)
    return metrics


def describe(m: dict) -> str:
    return (f"train_dqn: {m['total_timesteps']} steps in {m['wall_time_s']:.0f} s ({m['steps_per_s']:.0f}/s); "
            f"final EvalCallback success {m['final_eval_success_rate']}")

main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

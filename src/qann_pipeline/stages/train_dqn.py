"""DVC stage ``train_dqn``: the SB3 DQN baseline on the training worlds' tasks.

Reads the training worlds, ``env``, ``reward``, ``dqn``; writes ``paths.dqn``,
``paths.metrics``/train_dqn.json and ``paths.train_dqn_curve``.
"""

from __future__ import annotations

import sys
from typing import Any

from ..config import section
from ..dqn import DQNConfig, net_arch, save_dqn, train_dqn
from ..envs.config import EnvConfig
from ..io import atomic_write_csv, atomic_write_json
from ..observation import obs_bounds
from ..paths import Paths
from ..reward import RewardConfig
from ..worlds import load_split
from .common import stage_main, write_timings

EMPTY_CURVE = [{"timestep": 0, "mean_reward": None, "mean_length": None, "success_rate": None}]


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    reward = section(cfg, "reward", RewardConfig)
    dqn = section(cfg, "dqn", DQNConfig)
    d_cfg = dqn
    worlds = load_split(paths.train_worlds, env.robot.radius)
    model, curve, wall = train_dqn(worlds, env, reward, d_cfg, progress=progress)
    low, high = obs_bounds(env.sonar, worlds)
    save_dqn(model, paths.dqn, low, high, net_arch(d_cfg))
    atomic_write_csv(paths.train_dqn_curve, curve or EMPTY_CURVE)
    final = curve[-1] if curve else {}
    metrics = {
        "total_timesteps": d_cfg.total_timesteps,
        "evaluations": len(curve),
        "final_eval_success_rate": final.get("success_rate"),
        "final_eval_mean_reward": final.get("mean_reward"),
        "best_eval_success_rate": max((c["success_rate"] or 0.0 for c in curve), default=None),
        "net_arch": net_arch(d_cfg),
    }
    atomic_write_json(paths.metrics_file("train_dqn"), metrics)
    write_timings(paths, "train_dqn", wall, steps_per_s=d_cfg.total_timesteps / wall)
    return metrics


def describe(m: dict) -> str:
    return (f"train_dqn: {m['total_timesteps']} steps, {m['evaluations']} evaluations; "
            f"final EvalCallback success {m['final_eval_success_rate']}")


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

"""DVC stage ``train_dqn``: the SB3 DQN baseline on the training worlds' tasks, once per seed.

Reads the training and validation worlds, ``env``, ``reward``, ``dqn``, ``seeds``; writes
``paths.dqn`` per seed (the policy of the best validation evaluation), ``paths.metrics``/
train_dqn.json and ``paths.train_dqn_curve``.
"""

from __future__ import annotations

import sys
from typing import Any

from ..core.config import section
from ..core.paths import Paths
from ..envs.config import EnvConfig
from ..envs.observation import obs_bounds
from ..envs.reward import RewardConfig
from ..learners.dqn import DQNConfig, net_arch, save_dqn, train_dqn
from ..worlds import load_split
from .common import SB3_SUMMARY, inline_progress, run_seeds, seed_label, stage_main, with_seed

EMPTY_CURVE = [{"timestep": 0, "mean_reward": None, "mean_length": None, "success_rate": None}]


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    reward = section(cfg, "reward", RewardConfig)
    d_cfg = section(cfg, "dqn", DQNConfig)
    bars = inline_progress(cfg, progress)
    worlds = load_split(paths.train_worlds, env.robot.radius)
    validation = load_split(paths.validation_worlds, env.robot.radius)
    low, high = obs_bounds(env.sonar, worlds)

    def one(seed: int):
        model, curve, kept_step, wall = train_dqn(worlds, env, reward, d_cfg, progress=bars, validation=validation,
                                                  seed=seed, label=seed_label("train_dqn", None, seed, progress and not bars))
        save_dqn(model, paths.seed(seed).dqn, low, high, net_arch(d_cfg))
        final = curve[-1] if curve else {}
        best = max((c["success_rate"] for c in curve if c["success_rate"] is not None), default=None)
        m = {"total_timesteps": d_cfg.total_timesteps, "evaluations": len(curve), "kept_timestep": kept_step,
             "kept_eval_success_rate": best, "final_eval_success_rate": final.get("success_rate"),
             "net_arch": net_arch(d_cfg)}
        return m, with_seed(seed, curve or EMPTY_CURVE), {"wall_time_s": wall, "steps_per_s": d_cfg.total_timesteps / wall}

    return run_seeds("train_dqn", cfg, paths, one, progress, curves=(paths.train_dqn_curve,), timing=2,
                     summary=SB3_SUMMARY)


def describe(m: dict) -> str:
    return "\n".join(f"train_dqn seed {s}: {v['total_timesteps']} steps; kept step {v['kept_timestep']} (validation "
                     f"success {v['kept_eval_success_rate']})" for s, v in m["seeds"].items())


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

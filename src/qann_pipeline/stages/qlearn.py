"""DVC stage ``qlearn``: tabular Q-learning on the training worlds (eq. 2-5).

Reads ``env``, ``reward``, ``quantization``, ``qlearning`` (all but ``qlearning.export``) and the
training worlds; writes ``paths.qtable``/qtable.npz, ``paths.metrics``/qlearn.json and the curves
``paths.plots``/qlearn_curve.csv (per episode) and qlearn_greedy.csv (per greedy evaluation).
"""

from __future__ import annotations

import sys
from typing import Any

from ..envs.config import env_config
from ..io import atomic_write_json
from ..qlearning import qlearning_config, summary, train
from ..quantize import quantization_config
from ..reward import reward_config
from .common import Paths, load_split, stage_main, write_csv


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env_cfg = env_config(cfg.get("env"))
    reward_cfg = reward_config(cfg.get("reward"))
    q_cfg = qlearning_config(cfg.get("qlearning"))
    quant_cfg = quantization_config(cfg.get("quantization"))
    worlds = load_split(paths.train_worlds, env_cfg.robot.radius)
    result = train(worlds, env_cfg, reward_cfg, q_cfg, quant_cfg, progress=progress)
    result.save(paths.qtable / "qtable.npz")
    metrics = summary(result)
    metrics["training_tasks"] = sum(len(w.tasks) for w in worlds)
    write_csv(paths.plots / "qlearn_curve.csv", result.curve)
    write_csv(paths.plots / "qlearn_greedy.csv", result.greedy_curve)
    atomic_write_json(paths.metrics_file("qlearn"), metrics)
    return metrics


def describe(m: dict) -> str:
    return (f"qlearn [{m['quantization']}, {m['n_states']} states]: {m['episodes_run']} episodes, "
            f"{m['steps']} steps in {m['wall_time_s']:.1f} s; converged at {m['converged_at']}; "
            f"{m['states_visited']} states visited ({m['states_visited_share']:.1%}); greedy on the training "
            f"tasks (table of episode {m['kept_episode']}): success {m['greedy_success_rate']:.0%}, collision "
            f"{m['greedy_collision_rate']:.0%}, time-out {m['greedy_timeout_rate']:.0%}")

main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

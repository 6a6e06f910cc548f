"""DVC stage ``qlearn``: tabular Q-learning on the training worlds (eq. 2-5).

Reads ``env``, ``reward``, ``quantization``, ``qlearning`` (all but ``qlearning.export``) and the
training worlds; writes ``paths.qtable``, ``paths.metrics``/qlearn.json and the curves
``paths.qlearn_curve`` (per episode) and ``paths.qlearn_greedy`` (per greedy evaluation).
"""

from __future__ import annotations

import sys
from typing import Any

from ..config import section
from ..envs.config import EnvConfig
from ..io import atomic_write_csv, atomic_write_json
from ..paths import Paths
from ..qlearning import QLearningConfig, summary, timings, train
from ..quantize import QuantizationConfig
from ..reward import RewardConfig
from ..worlds import load_split
from .common import stage_main, write_timings


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    reward = section(cfg, "reward", RewardConfig)
    qlearning = section(cfg, "qlearning", QLearningConfig)
    quantization = section(cfg, "quantization", QuantizationConfig)
    worlds = load_split(paths.train_worlds, env.robot.radius)
    result = train(worlds, env, reward, qlearning, quantization, progress=progress)
    result.table.save(paths.qtable)
    metrics = summary(result)
    metrics["training_tasks"] = sum(len(w.tasks) for w in worlds)
    atomic_write_csv(paths.qlearn_curve, result.curve)
    atomic_write_csv(paths.qlearn_greedy, result.greedy_curve)
    atomic_write_json(paths.metrics_file("qlearn"), metrics)
    t = timings(result)
    write_timings(paths, "qlearn", t.pop("wall_time_s"), **t)
    return metrics


def describe(m: dict) -> str:
    return (f"qlearn [{m['quantization']}, {m['n_states']} states]: {m['episodes_run']} episodes, "
            f"{m['steps']} steps; converged at {m['converged_at']}; "
            f"{m['states_visited']} states visited ({m['states_visited_share']:.1%}); greedy on the training "
            f"tasks (table of episode {m['kept_episode']}): success {m['greedy_success_rate']:.0%}, collision "
            f"{m['greedy_collision_rate']:.0%}, time-out {m['greedy_timeout_rate']:.0%}")


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

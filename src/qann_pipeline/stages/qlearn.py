"""DVC stage ``qlearn``: tabular Q-learning on the training worlds (eq. 2-5), once per seed.

Reads ``env``, ``reward``, ``quantization``, ``qlearning`` (all but ``qlearning.export``),
``seeds``, the training and validation worlds; writes ``paths.qtable`` per seed,
``paths.metrics``/qlearn.json and the curves ``paths.qlearn_curve`` (per episode) and
``paths.qlearn_greedy`` (per greedy evaluation on the validation tasks), with a ``seed`` column.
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
from ..seeds import jobs_of, per_seed, seeds_of
from ..worlds import load_split
from .common import Timer, stage_main, with_seed, write_timings


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    reward = section(cfg, "reward", RewardConfig)
    qlearning = section(cfg, "qlearning", QLearningConfig)
    quantization = section(cfg, "quantization", QuantizationConfig)
    seeds, jobs = seeds_of(cfg), jobs_of(cfg)
    worlds = load_split(paths.train_worlds, env.robot.radius)
    validation = load_split(paths.validation_worlds, env.robot.radius)

    def one(seed: int):
        result = train(worlds, env, reward, qlearning, quantization, progress=progress and jobs == 1,
                       validation=validation, seed=seed)
        result.table.save(paths.seed(seed).qtable)
        m = summary(result)
        m["training_tasks"] = sum(len(w.tasks) for w in worlds)
        m["validation_tasks"] = sum(len(w.tasks) for w in validation)
        return m, with_seed(seed, result.curve), with_seed(seed, result.greedy_curve), timings(result)

    with Timer() as t:
        results = per_seed(one, seeds, jobs, "qlearn", progress)
    metrics = {"seeds": {str(s): r[0] for s, r in zip(seeds, results)}}
    atomic_write_csv(paths.qlearn_curve, [row for r in results for row in r[1]])
    atomic_write_csv(paths.qlearn_greedy, [row for r in results for row in r[2]])
    atomic_write_json(paths.metrics_file("qlearn"), metrics)
    write_timings(paths, "qlearn", t.seconds, seeds={str(s): r[3] for s, r in zip(seeds, results)})
    return metrics


def describe(m: dict) -> str:
    return "\n".join(
        f"qlearn seed {s} [{v['quantization']}, {v['n_states']} states]: {v['episodes_run']} episodes, {v['steps']} "
        f"steps; {v['states_visited_share']:.1%} of states visited; kept table (episode {v['kept_episode']}): "
        f"validation success {v['greedy_success_rate']:.0%}, training {v['train_greedy_success_rate']:.0%}"
        for s, v in m["seeds"].items())


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

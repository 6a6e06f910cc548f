"""DVC stage ``qlearn``: tabular Q-learning on the training worlds (eq. 2-5), once per seed.

Reads ``env``, ``reward``, ``quantization``, ``qlearning`` (all but ``qlearning.export``),
``seeds``, the training and validation worlds; writes ``paths.qtable`` per seed,
``paths.metrics``/qlearn.json and the curves ``paths.qlearn_curve`` (per episode),
``paths.qlearn_windows`` (its means over 100-episode windows: the curve ``dvc plots`` draws, a
few hundred rows where the per-episode one has tens of thousands) and ``paths.qlearn_greedy``
(per greedy evaluation on the validation tasks), with a ``seed`` column.
"""

from __future__ import annotations

import sys
from typing import Any

from ..core.config import section
from ..core.paths import Paths
from ..envs.config import EnvConfig
from ..envs.reward import RewardConfig
from ..learners.qlearning import QLearningConfig, summary, timings, train
from ..learners.quantize import QuantizationConfig
from ..worlds import load_split
from .common import inline_progress, run_seeds, stage_main, windows, with_seed

WINDOW = 100  # training episodes per row of paths.qlearn_windows
WINDOW_FIELDS = ("return", "steps", "success", "collision", "epsilon")  # their means over the window


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    reward = section(cfg, "reward", RewardConfig)
    qlearning = section(cfg, "qlearning", QLearningConfig)
    quantization = section(cfg, "quantization", QuantizationConfig)
    bars = inline_progress(cfg, progress)
    worlds = load_split(paths.train_worlds, env.robot.radius)
    validation = load_split(paths.validation_worlds, env.robot.radius)

    def one(seed: int):
        result = train(worlds, env, reward, qlearning, quantization, progress=bars,
                       validation=validation, seed=seed)
        result.table.save(paths.seed(seed).qtable)
        m = summary(result)
        m["training_tasks"] = sum(len(w.tasks) for w in worlds)
        m["validation_tasks"] = sum(len(w.tasks) for w in validation)
        return (m, with_seed(seed, result.curve), with_seed(seed, windows(result.curve, "episode", WINDOW, WINDOW_FIELDS)),
                with_seed(seed, result.greedy_curve), timings(result))

    return run_seeds("qlearn", cfg, paths, one, progress,
                     curves=(paths.qlearn_curve, paths.qlearn_windows, paths.qlearn_greedy), timing=4,
                     summary={"val_success": "greedy_success_rate", "kept_episode": "kept_episode",
                              "visited_share": "states_visited_share"})


def describe(m: dict) -> str:
    return "\n".join(
        f"qlearn seed {s} [{v['quantization']}, {v['n_states']} states]: {v['episodes_run']} episodes, {v['steps']} "
        f"steps; {v['states_visited_share']:.1%} of states visited; kept table (episode {v['kept_episode']}): "
        f"validation success {v['greedy_success_rate']:.0%}, training {v['train_greedy_success_rate']:.0%}"
        for s, v in m["seeds"].items())


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

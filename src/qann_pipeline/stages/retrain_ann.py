"""DVC stage ``retrain_ann``: each seed's Q-ANN retrained from the reward in the training worlds.

Reads ``paths.qann`` per seed (and ``paths.qtable`` for ``retrain.signal: td``, the table as
critic, with ``qlearning.gamma``), the training and validation worlds, ``env``, ``reward``,
``retrain``, ``seeds``; writes ``paths.qann_retrained`` per seed (the weights of the best
validation evaluation), ``paths.metrics``/retrain_ann.json, ``paths.retrain_ann_curve`` and
``paths.retrain_ann_evals``.
"""

from __future__ import annotations

import sys
from typing import Any

from ..core.config import section, to_dict
from ..core.paths import Paths
from ..envs.config import EnvConfig
from ..envs.reward import RewardConfig
from ..learners.ann import load_model, save_model
from ..learners.qlearning import QLearningConfig
from ..learners.retrain import RetrainConfig, TableCritic, retrain
from ..worlds import load_split
from .common import inline_progress, run_seeds, stage_main, with_seed


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    reward = section(cfg, "reward", RewardConfig)
    r_cfg = section(cfg, "retrain", RetrainConfig)
    gamma = section(cfg, "qlearning", QLearningConfig).gamma
    bars = inline_progress(cfg, progress)
    worlds = load_split(paths.train_worlds, env.robot.radius)
    validation = load_split(paths.validation_worlds, env.robot.radius)

    def one(seed: int):
        p = paths.seed(seed)
        model, meta = load_model(p.qann)
        critic = None
        if r_cfg.signal == "td":
            from ..learners.export import quantizer_for
            from ..learners.qtable import load_qtable

            table = load_qtable(p.qtable)
            critic = TableCritic(table.q, quantizer_for(table, env, worlds), gamma)
        res = retrain(model, worlds, env, reward, r_cfg, progress=bars, validation=validation,
                      seed=seed, critic=critic)
        save_model(model, p.qann_retrained, extra={**meta, "retrain": to_dict(r_cfg)})
        m = {"episodes": res.episodes, "steps": res.steps, "updates": res.updates, "kept_episode": res.kept_episode,
             "before": res.before, "after": res.after}
        if res.non_finite_evaluations:
            m["non_finite_evaluations"] = res.non_finite_evaluations
        return m, with_seed(seed, res.curve), with_seed(seed, res.evals)

    return run_seeds("retrain_ann", cfg, paths, one, progress, curves=(paths.retrain_ann_curve, paths.retrain_ann_evals),
                     summary={"val_success": "after.success_rate", "kept_episode": "kept_episode"})


def describe(m: dict) -> str:
    return "\n".join(f"retrain_ann seed {s}: {v['episodes']} episodes; validation success "
                     f"{v['before']['success_rate']:.0%} -> {v['after']['success_rate']:.0%} (kept episode "
                     f"{v['kept_episode']})" for s, v in m["seeds"].items())


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

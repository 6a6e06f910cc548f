"""DVC stage ``retrain_ann``: each seed's Q-ANN retrained from the reward in the training worlds.

Reads ``paths.qann`` per seed, the training and validation worlds, ``env``, ``reward``,
``retrain``, ``seeds``; writes ``paths.qann_retrained`` per seed (the weights of the best
validation evaluation), ``paths.metrics``/retrain_ann.json, ``paths.retrain_ann_curve`` and
``paths.retrain_ann_evals``.
"""

from __future__ import annotations

import sys
from typing import Any

from ..ann import load_model, save_model
from ..config import section, to_dict
from ..envs.config import EnvConfig
from ..io import atomic_write_csv, atomic_write_json
from ..paths import Paths
from ..retrain import RetrainConfig, retrain
from ..reward import RewardConfig
from ..seeds import jobs_of, per_seed, seeds_of
from ..worlds import load_split
from .common import Timer, stage_main, with_seed, write_timings


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    reward = section(cfg, "reward", RewardConfig)
    r_cfg = section(cfg, "retrain", RetrainConfig)
    seeds, jobs = seeds_of(cfg), jobs_of(cfg)
    worlds = load_split(paths.train_worlds, env.robot.radius)
    validation = load_split(paths.validation_worlds, env.robot.radius)

    def one(seed: int):
        p = paths.seed(seed)
        model, meta = load_model(p.qann)
        res = retrain(model, worlds, env, reward, r_cfg, progress=progress and jobs == 1, validation=validation,
                      seed=seed)
        save_model(model, p.qann_retrained, extra={**meta, "retrain": to_dict(r_cfg)})
        m = {k: res[k] for k in ("episodes", "steps", "updates", "kept_episode", "before", "after")}
        return m, with_seed(seed, res["curve"]), with_seed(seed, res["evals"])

    with Timer() as t:
        results = per_seed(one, seeds, jobs, "retrain_ann", progress)
    metrics = {"seeds": {str(s): r[0] for s, r in zip(seeds, results)}}
    atomic_write_csv(paths.retrain_ann_curve, [row for r in results for row in r[1]])
    atomic_write_csv(paths.retrain_ann_evals, [row for r in results for row in r[2]])
    atomic_write_json(paths.metrics_file("retrain_ann"), metrics)
    write_timings(paths, "retrain_ann", t.seconds)
    return metrics


def describe(m: dict) -> str:
    return "\n".join(f"retrain_ann seed {s}: {v['episodes']} episodes; validation success "
                     f"{v['before']['success_rate']:.0%} -> {v['after']['success_rate']:.0%} (kept episode "
                     f"{v['kept_episode']})" for s, v in m["seeds"].items())


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

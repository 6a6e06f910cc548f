"""DVC stage ``retrain_ann``: the Q-ANN retrained from the reward in the training worlds.

Reads ``paths.qann``, the training worlds, ``env``, ``reward``, ``retrain``; writes
``paths.qann_retrained``, ``paths.metrics``/retrain_ann.json and ``paths.retrain_ann_curve``,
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
from ..worlds import load_split
from .common import Timer, stage_main, write_timings


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    reward = section(cfg, "reward", RewardConfig)
    r_cfg = section(cfg, "retrain", RetrainConfig)
    model, meta = load_model(paths.qann)
    worlds = load_split(paths.train_worlds, env.robot.radius)
    with Timer() as t:
        res = retrain(model, worlds, env, reward, r_cfg, progress=progress)
    save_model(model, paths.qann_retrained, extra={**meta, "retrain": to_dict(r_cfg)})
    atomic_write_csv(paths.retrain_ann_curve, res["curve"])
    atomic_write_csv(paths.retrain_ann_evals, res["evals"])
    metrics = {"episodes": res["episodes"], "updates": res["updates"], "before": res["before"], "after": res["after"]}
    atomic_write_json(paths.metrics_file("retrain_ann"), metrics)
    write_timings(paths, "retrain_ann", t.seconds)
    return metrics


def describe(m: dict) -> str:
    b, a = m["before"], m["after"]

    def length(x):
        return "n/a" if x["mean_path_length"] is None else f"{x['mean_path_length']:.2f} m"

    return (f"retrain_ann: {m['episodes']} episodes, {m['updates']} updates; on the training tasks success "
            f"{b['success_rate']:.0%} -> {a['success_rate']:.0%}, collisions {b['collision_rate']:.0%} -> "
            f"{a['collision_rate']:.0%}, mean successful path {length(b)} -> {length(a)}")


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

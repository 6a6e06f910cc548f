"""DVC stage ``retrain_ann``: the Q-ANN retrained from the reward in the training worlds.

Reads ``paths.models``/qann.pt, the training worlds, ``env``, ``reward``, ``retrain``; writes
``paths.models``/qann_retrained.pt, ``paths.metrics``/retrain_ann.json and
``paths.plots``/retrain_ann_curve.csv, retrain_ann_evals.csv.
"""

from __future__ import annotations

import sys
from typing import Any

from ..ann import load_model, save_model
from ..config import to_dict
from ..envs.config import env_config
from ..io import atomic_write_json
from ..retrain import retrain, retrain_config
from ..reward import reward_config
from .common import Paths, load_split, stage_main, write_csv


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env_cfg = env_config(cfg.get("env"))
    reward_cfg = reward_config(cfg.get("reward"))
    r_cfg = retrain_config(cfg.get("retrain"))
    model, meta = load_model(paths.models / "qann.pt")
    worlds = load_split(paths.train_worlds, env_cfg.robot.radius)
    res = retrain(model, worlds, env_cfg, reward_cfg, r_cfg, progress=progress)
    save_model(model, paths.models / "qann_retrained.pt", extra={**meta, "retrain": to_dict(r_cfg)})
    write_csv(paths.plots / "retrain_ann_curve.csv", res["curve"])
    write_csv(paths.plots / "retrain_ann_evals.csv", res["evals"])
    metrics = {"episodes": res["episodes"], "updates": res["updates"], "before": res["before"],
               "after": res["after"], "wall_time_s": round(res["wall_time_s"], 3)}
    atomic_write_json(paths.metrics_file("retrain_ann"), metrics)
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

"""DVC stage ``train_ann``: the Q-ANN trained on the Q-table's samples (eq. 1, 6, 7).

Reads ``paths.qtable``/samples.parquet, the training worlds (their size bounds d_rg at the input),
``env.sonar``, ``ann``; writes ``paths.models``/qann.pt, ``paths.metrics``/train_ann.json and
``paths.plots``/train_ann_curve.csv.
"""

from __future__ import annotations

import math
import sys
from typing import Any

import pandas as pd

from ..ann import ann_config, hidden_size, input_bounds, save_model, train_ann
from ..config import ConfigError, to_dict
from ..envs.config import ACTION_NAMES, env_config
from ..export import OBS_COLUMNS
from ..io import atomic_write_json
from .common import Paths, Timer, load_split, stage_main, write_csv


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env_cfg = env_config(cfg.get("env"))
    a_cfg = ann_config(cfg.get("ann"))
    samples_path = paths.qtable / "samples.parquet"
    if not samples_path.is_file():
        raise FileNotFoundError(f"{samples_path}: no samples (run `dvc repro export_qtable`)")
    df = pd.read_parquet(samples_path)
    df = df[df["visits"] >= a_cfg.min_visits]
    if df.empty:
        raise ConfigError(f"ann.min_visits: {a_cfg.min_visits} leaves no samples in {samples_path}")
    worlds = load_split(paths.train_worlds, env_cfg.robot.radius)
    max_d = max(math.hypot(*w.size) for w in worlds)
    low, high = input_bounds((env_cfg.sonar.min_range, env_cfg.sonar.max_range), max_d)
    with Timer() as t:
        res = train_ann(df[OBS_COLUMNS].to_numpy(), df["label"].to_numpy(), df["state_id"].to_numpy(), a_cfg,
                        low, high, action_names=ACTION_NAMES, progress=progress)
    save_model(res.model, paths.models / "qann.pt", extra={"ann": to_dict(a_cfg)})
    write_csv(paths.plots / "train_ann_curve.csv", res.curve)
    metrics = {
        "trainer": a_cfg.trainer,
        "a": a_cfg.a,
        "hidden_size": hidden_size(a_cfg.a),
        "epochs_run": len(res.curve),
        "best_epoch": res.best_epoch,
        "train_accuracy": res.train_accuracy,
        "val_accuracy": res.val_accuracy,
        "val_per_action_recall": res.per_action_recall,
        "n_train": res.n_train,
        "n_val": res.n_val,
        "wall_time_s": round(t.seconds, 3),
    }
    atomic_write_json(paths.metrics_file("train_ann"), metrics)
    return metrics


def describe(m: dict) -> str:
    va = "n/a" if m["val_accuracy"] is None else f"{m['val_accuracy']:.3f}"
    return (f"train_ann [{m['trainer']}, n = {m['hidden_size']}]: {m['epochs_run']} epochs (best {m['best_epoch']}); "
            f"accuracy train {m['train_accuracy']:.3f}, held-out states {va}")

main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

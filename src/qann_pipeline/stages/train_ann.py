"""DVC stage ``train_ann``: the Q-ANN trained on the Q-table's samples (eq. 1, 6, 7).

Reads ``paths.samples``, the training worlds (their size bounds d_rg at the input),
``env.sonar``, ``ann``; writes ``paths.qann``, ``paths.metrics``/train_ann.json and
``paths.train_ann_curve``.
"""

from __future__ import annotations

import sys
from typing import Any

import pandas as pd

from ..ann import ANNConfig, hidden_size, save_model, train_ann
from ..config import ConfigError, section, to_dict
from ..envs.config import ACTION_NAMES, EnvConfig
from ..errors import MissingInputError
from ..export import OBS_COLUMNS
from ..io import atomic_write_csv, atomic_write_json
from ..observation import obs_bounds
from ..paths import Paths
from ..worlds import load_split
from .common import Timer, stage_main, write_timings


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    ann = section(cfg, "ann", ANNConfig)
    a_cfg = ann
    if not paths.samples.is_file():
        raise MissingInputError(paths.samples, "no samples")
    df = pd.read_parquet(paths.samples)
    df = df[df["visits"] >= a_cfg.min_visits]
    if df.empty:
        raise ConfigError(f"ann.min_visits: {a_cfg.min_visits} leaves no samples in {paths.samples}")
    worlds = load_split(paths.train_worlds, env.robot.radius)
    low, high = obs_bounds(env.sonar, worlds)
    with Timer() as t:
        res = train_ann(df[OBS_COLUMNS].to_numpy(), df["label"].to_numpy(), df["state_id"].to_numpy(), a_cfg,
                        low, high, action_names=ACTION_NAMES, progress=progress)
    save_model(res.model, paths.qann, extra={"ann": to_dict(a_cfg)})
    atomic_write_csv(paths.train_ann_curve, res.curve)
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
    }
    atomic_write_json(paths.metrics_file("train_ann"), metrics)
    write_timings(paths, "train_ann", t.seconds)
    return metrics


def describe(m: dict) -> str:
    va = "n/a" if m["val_accuracy"] is None else f"{m['val_accuracy']:.3f}"
    return (f"train_ann [{m['trainer']}, n = {m['hidden_size']}]: {m['epochs_run']} epochs (best {m['best_epoch']}); "
            f"accuracy train {m['train_accuracy']:.3f}, held-out states {va}")


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

"""DVC stage ``train_ann``: the Q-ANN trained on each seed's samples (eq. 1, 6, 7).

Reads ``paths.samples`` and ``paths.validation_samples`` per seed, the training worlds (their size
bounds d_rg at the input), ``env.sonar``, ``ann``, ``seeds``; writes ``paths.qann`` per seed,
``paths.metrics``/train_ann.json and ``paths.train_ann_curve``. Early stopping reads the
accuracy on the validation samples (the teacher's labels on the validation worlds).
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
from ..observation import obs_bounds
from ..paths import Paths
from ..worlds import load_split
from .common import inline_progress, run_seeds, stage_main, with_seed


def _read(path) -> pd.DataFrame:
    if not path.is_file():
        raise MissingInputError(path, "no samples")
    return pd.read_parquet(path)


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    a_cfg = section(cfg, "ann", ANNConfig)
    bars = inline_progress(cfg, progress)
    worlds = load_split(paths.train_worlds, env.robot.radius)
    low, high = obs_bounds(env.sonar, worlds)

    def one(seed: int):
        p = paths.seed(seed)
        df = _read(p.samples)
        df = df[df["visits"] >= a_cfg.min_visits]
        if df.empty:
            raise ConfigError(f"ann.min_visits: {a_cfg.min_visits} leaves no samples in {p.samples}")
        val = _read(p.validation_samples)
        validation = (val[OBS_COLUMNS].to_numpy(), val["label"].to_numpy()) if len(val) else None
        res = train_ann(df[OBS_COLUMNS].to_numpy(), df["label"].to_numpy(), df["state_id"].to_numpy(), a_cfg, low,
                        high, action_names=ACTION_NAMES, progress=bars, validation=validation,
                        seed=seed)
        save_model(res.model, p.qann, extra={"ann": to_dict(a_cfg), "seed": seed})
        return {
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
        }, with_seed(seed, res.curve)

    return run_seeds("train_ann", cfg, paths, one, progress, curves=(paths.train_ann_curve,))


def describe(m: dict) -> str:
    def acc(v):
        return "n/a" if v is None else f"{v:.3f}"

    return "\n".join(f"train_ann seed {s} [{v['trainer']}, n = {v['hidden_size']}]: {v['epochs_run']} epochs (best "
                     f"{v['best_epoch']}); accuracy train {acc(v['train_accuracy'])}, validation {acc(v['val_accuracy'])}"
                     for s, v in m["seeds"].items())


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

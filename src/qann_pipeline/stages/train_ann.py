"""DVC stage ``train_ann``: the Q-ANN trained on each seed's samples (eq. 1, 6, 7).

Reads ``paths.samples``, ``paths.tables`` and ``paths.validation_samples`` per seed (and
``paths.qtable`` for DAgger's relabelling), the training worlds (their size bounds d_rg at the
input), ``env``, ``ann``, ``qlearning.export``, ``seeds``; writes ``paths.qann`` per seed,
``paths.metrics``/train_ann.json and ``paths.train_ann_curve``. Early stopping reads the
accuracy on the validation samples (the teacher's labels on the validation worlds).
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

from ..core.config import section, to_dict
from ..core.paths import Paths
from ..envs.config import ACTION_NAMES, EnvConfig
from ..envs.observation import obs_bounds
from ..learners.ann import ANNConfig, hidden_size, save_model, train_ann
from ..learners.ann_data import read_samples as _read
from ..learners.ann_data import training_set
from ..learners.controllers import ANNController
from ..learners.export import (
    OBS_COLUMNS,
    label_observations,
    quantizer_for,
    rollout_observations,
)
from ..learners.qlearning import QLearningConfig
from ..learners.qtable import load_qtable
from ..worlds import load_split
from .common import inline_progress, run_seeds, stage_main, with_seed


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    a_cfg = section(cfg, "ann", ANNConfig)
    export = section(cfg, "qlearning", QLearningConfig).export
    bars = inline_progress(cfg, progress)
    worlds = load_split(paths.train_worlds, env.robot.radius)
    low, high = obs_bounds(env.sonar, worlds)

    def one(seed: int):
        p = paths.seed(seed)
        data = training_set(_read(p.samples), _read(p.tables), a_cfg, where=f"{p.samples}, {p.tables}")
        val = _read(p.validation_samples)
        validation = (val[OBS_COLUMNS].to_numpy(), val["label"].to_numpy()) if len(val) else None
        res = train_ann(data.x, data.y, data.state_ids, a_cfg, low, high, action_names=ACTION_NAMES,
                        progress=bars, validation=validation, seed=seed, weights=data.weights,
                        targets=data.targets)
        curve = [{"round": 0, **c} for c in res.curve]
        rounds = [{"round": 0, "rows": len(data), "val_accuracy": res.val_accuracy}]
        if a_cfg.dagger.rounds:
            table = load_qtable(p.qtable)
            quantizer = quantizer_for(table, env, worlds)
            for r in range(1, a_cfg.dagger.rounds + 1):
                obs, _ = rollout_observations(ANNController(res.model, env.goal_radius), worlds, env,
                                              a_cfg.dagger.max_steps, export.max_state_repeats, quantizer)
                ids, y = label_observations(obs, table.q, quantizer, env.goal_radius)
                data = data.extended(obs, y, ids, table.q[ids])
                res = train_ann(data.x, data.y, data.state_ids, a_cfg, low, high, action_names=ACTION_NAMES,
                                progress=bars, validation=validation, seed=seed, weights=data.weights,
                                targets=data.targets, init_model=res.model, epochs=a_cfg.dagger.epochs,
                                dagger_round=r)
                curve += [{"round": r, **c} for c in res.curve]
                rounds.append({"round": r, "rows": len(data), "rows_added": int(len(y)),
                               "labels_added": {n: int(np.sum(y == k)) for k, n in enumerate(ACTION_NAMES)},
                               "val_accuracy": res.val_accuracy})
        save_model(res.model, p.qann, extra={"ann": to_dict(a_cfg), "seed": seed})
        return {
            "trainer": a_cfg.trainer,
            "a": a_cfg.a,
            "hidden_size": hidden_size(a_cfg.a),
            "training_set": data.source,
            "epochs_run": len(res.curve),
            "best_epoch": res.best_epoch,
            "train_accuracy": res.train_accuracy,
            "val_accuracy": res.val_accuracy,
            "val_per_action_recall": res.per_action_recall,
            "n_train": res.n_train,
            "n_val": res.n_val,
            "dagger_rounds": rounds,
        }, with_seed(seed, curve)

    return run_seeds("train_ann", cfg, paths, one, progress, curves=(paths.train_ann_curve,),
                     summary={"copy_accuracy": "val_accuracy", "best_epoch": "best_epoch"})


def describe(m: dict) -> str:
    def acc(v):
        return "n/a" if v is None else f"{v:.3f}"

    return "\n".join(f"train_ann seed {s} [{v['trainer']}, n = {v['hidden_size']}; {v['training_set']}]: "
                     f"{v['epochs_run']} epochs (best {v['best_epoch']}); accuracy train {acc(v['train_accuracy'])}, "
                     f"validation {acc(v['val_accuracy'])}" for s, v in m["seeds"].items())


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

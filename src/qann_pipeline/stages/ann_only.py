"""DVC stage ``ann_only``: the ANN-only arm (DESIGN.md section 2), once per seed.

The Q-ANN's 10-n-5 network from random weights, trained by the reward-driven retraining rule
alone, with as many env steps as that seed's Q-learning and retraining used together. Reads the
training and validation worlds, ``paths.metrics``/qlearn.json and retrain_ann.json (the step
budgets), ``env``, ``reward``, ``ann``, ``retrain``, ``seeds``; writes ``paths.ann_only`` per
seed, ``paths.metrics``/ann_only.json and ``paths.ann_only_evals``.
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from typing import Any

from ..ann import ANNConfig, hidden_size, save_model
from ..config import section, to_dict
from ..envs.config import EnvConfig
from ..errors import MissingInputError
from ..observation import obs_bounds
from ..paths import Paths
from ..retrain import RetrainConfig, ann_only
from ..reward import RewardConfig
from ..seeds import seeds_of
from ..worlds import load_split
from .common import inline_progress, run_seeds, stage_main, with_seed


def step_budgets(paths: Paths, seeds) -> dict[int, int]:
    """Per seed: the env steps of its Q-learning plus its retraining."""
    out = {}
    per_stage = {}
    for stage in ("qlearn", "retrain_ann"):
        f = paths.metrics_file(stage)
        if not f.is_file():
            raise MissingInputError(f, "no metrics (the ANN-only budget needs its step count)")
        per_stage[stage] = json.loads(f.read_text())["seeds"]
    for s in seeds:
        if str(s) not in per_stage["qlearn"] or str(s) not in per_stage["retrain_ann"]:
            raise MissingInputError(paths.metrics_file("qlearn"), f"no figures for seed {s}")
        out[s] = int(per_stage["qlearn"][str(s)]["steps"]) + int(per_stage["retrain_ann"][str(s)]["steps"])
    return out


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    reward = section(cfg, "reward", RewardConfig)
    a_cfg = section(cfg, "ann", ANNConfig)
    r_cfg = section(cfg, "retrain", RetrainConfig)
    seeds, bars = seeds_of(cfg), inline_progress(cfg, progress)
    worlds = load_split(paths.train_worlds, env.robot.radius)
    validation = load_split(paths.validation_worlds, env.robot.radius)
    low, high = obs_bounds(env.sonar, worlds)
    budgets = step_budgets(paths, seeds)

    # No Q-table exists in this arm: the td signal (the table as critic) falls back to r_t, and
    # a standardised input (which needs the table's samples) to the min-max map.
    arm = replace(r_cfg, signal="r") if r_cfg.signal == "td" else r_cfg
    scaling = "minmax" if a_cfg.input_scaling == "standard" else a_cfg.input_scaling

    def one(seed: int):
        model, res = ann_only(worlds, env, reward, arm, hidden_size(a_cfg.a), low, high, a_cfg.score_scale,
                              budgets[seed], seed=seed, validation=validation, progress=bars,
                              input_scaling=scaling)
        save_model(model, paths.seed(seed).ann_only, extra={"ann_only": to_dict(r_cfg), "seed": seed})
        m = {k: res[k] for k in ("episodes", "steps", "updates", "kept_episode", "before", "after")}
        m["step_budget"] = budgets[seed]
        m["signal"], m["input_scaling"] = arm.signal, scaling
        return m, with_seed(seed, res["evals"])

    return run_seeds("ann_only", cfg, paths, one, progress, curves=(paths.ann_only_evals,))


def describe(m: dict) -> str:
    return "\n".join(f"ann_only seed {s}: {v['steps']} steps ({v['episodes']} episodes); validation success "
                     f"{v['before']['success_rate']:.0%} -> {v['after']['success_rate']:.0%}"
                     for s, v in m["seeds"].items())


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

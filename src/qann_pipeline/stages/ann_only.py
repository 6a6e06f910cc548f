"""DVC stage ``ann_only``: the ANN-only arm (docs/design.md section 2), once per seed, and its status.

The Q-ANN's 10-n-5 network from random weights, trained by reward alone with both layers adapting
(:func:`..retrain.ann_only_config`), with as many env steps as that seed's Q-learning and
retraining used together; the weights of its best validation evaluation are kept.

Its **status**: ``learned`` when the kept network's validation success lies above that of every
policy that needs no learning (each motion action held for every step, and uniform random
actions) with the 95 % interval of the margin (its success minus the best reference's, paired
by task, two-level bootstrap over the validation worlds and their tasks) wholly above 0; else
``degenerate`` (a comparator that never learned does not test C1: :mod:`..claims` then reads its
half of C1 as untestable). Per seed, and over the seeds pooled (per task, the mean over seeds):
the overall status. The evidence beside it: the kept network's share of each motion action
over all steps of the validation episodes, and its validation curve (``paths.ann_only_evals``).

Reads the training and validation worlds, ``paths.metrics``/qlearn.json and retrain_ann.json
(the step budgets), ``env``, ``reward``, ``ann``, ``retrain``, ``seeds``; writes ``paths.ann_only``
per seed, ``paths.metrics``/ann_only.json (``seeds``: per seed its figures and status;
``overall``: the pooled status) and ``paths.ann_only_evals``.
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any

import numpy as np

from ..core.config import section, to_dict
from ..core.errors import MissingInputError
from ..core.io import atomic_write_json
from ..core.paths import Paths
from ..core.seeds import seed_sequence, seeds_of
from ..envs.config import EnvConfig
from ..envs.observation import obs_bounds
from ..envs.reward import RewardConfig
from ..learners.ann import ANNConfig, hidden_size, load_model, save_model
from ..learners.controllers import ANNController
from ..learners.retrain import RetrainConfig, StatusTasks, action_share, ann_only, ann_only_config, status_test
from ..worlds import load_split
from .common import inline_progress, run_seeds, stage_main, with_seed, write_timings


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
    start = time.perf_counter()
    env = section(cfg, "env", EnvConfig)
    reward = section(cfg, "reward", RewardConfig)
    a_cfg = section(cfg, "ann", ANNConfig)
    r_cfg = section(cfg, "retrain", RetrainConfig)
    seeds, bars = seeds_of(cfg), inline_progress(cfg, progress)
    worlds = load_split(paths.train_worlds, env.robot.radius)
    validation = load_split(paths.validation_worlds, env.robot.radius)
    low, high = obs_bounds(env.sonar, worlds)
    budgets = step_budgets(paths, seeds)

    # The arm's own rule (both layers adapt; no Q-table here, so td falls back to r_t), and a
    # standardised input (which needs the table's samples) falls back to the min-max map.
    arm = ann_only_config(r_cfg)
    scaling = "minmax" if a_cfg.input_scaling == "standard" else a_cfg.input_scaling

    def one(seed: int):
        model, res = ann_only(worlds, env, reward, r_cfg, hidden_size(a_cfg.a), low, high, a_cfg.score_scale,
                              budgets[seed], seed=seed, validation=validation, progress=bars,
                              input_scaling=scaling)
        save_model(model, paths.seed(seed).ann_only, extra={"ann_only": to_dict(arm), "seed": seed})
        m = {"episodes": res.episodes, "steps": res.steps, "updates": res.updates, "kept_episode": res.kept_episode,
             "before": res.before, "after": res.after}
        m["step_budget"] = budgets[seed]
        m["signal"], m["input_scaling"] = arm.signal, scaling
        m["rule"] = {"hidden": arm.hidden, "lr": arm.lr, "lr_hidden": arm.lr_hidden, "epsilon": arm.epsilon,
                     "start": arm.ann_only_start}
        return m, with_seed(seed, res.evals)

    metrics = run_seeds("ann_only", cfg, paths, one, progress, curves=(paths.ann_only_evals,),
                        summary={"val_success": "after.success_rate", "kept_episode": "kept_episode"})
    learned = time.perf_counter()
    metrics = with_status(metrics, validation, env, reward, r_cfg, seeds, paths)
    atomic_write_json(paths.metrics_file("ann_only"), metrics)
    end = time.perf_counter()
    write_timings(paths, "ann_only", end - start, learning_s=round(learned - start, 3),
                  status_s=round(end - learned, 3))
    return metrics


def with_status(metrics: dict, validation, env, reward, r_cfg: RetrainConfig, seeds, paths: Paths) -> dict:
    """``metrics`` with each seed's status and the pooled one (``overall``): the kept networks
    (read back from ``paths.ann_only``) and the no-learning references on the validation tasks."""
    tasks = StatusTasks(validation, env, reward, r_cfg)
    curve = _relative(paths, paths.ann_only_evals)
    n_boot = r_cfg.ann_only_bootstrap
    learner, refs, counts = [], [], []
    out = {**metrics, "seeds": {}}
    for s in seeds:
        model, _ = load_model(paths.seed(s).ann_only)
        success, c = tasks.run(ANNController(model, env.goal_radius), s)
        ref = tasks.references(s)
        learner.append(success)
        refs.append(ref)
        counts.append(c)
        st = status_test(success, ref, tasks.world_of, n_boot, seed=seed_sequence(s, "bootstrap.ann_only_status"))
        st["action_share"], st["validation_steps"] = action_share(c), int(c.sum())
        st["curve"] = curve
        out["seeds"][str(s)] = {**metrics["seeds"][str(s)], "status": st}
    pooled = status_test(np.array(learner), {n: np.array([r[n] for r in refs]) for n in refs[0]}, tasks.world_of,
                         n_boot, seed=seed_sequence(seeds[0], "bootstrap.ann_only_status", len(seeds), *seeds))
    total = np.sum(counts, axis=0)
    pooled["action_share"], pooled["validation_steps"] = action_share(total), int(total.sum())
    pooled["seeds"] = {str(s): out["seeds"][str(s)]["status"]["status"] for s in seeds}
    pooled["curve"] = curve
    out["status"], out["status_text"], out["overall"] = pooled["status"], status_text(pooled), pooled
    return out


def status_text(st: dict) -> str:
    """A status block's evidence in words (the report and C1's text quote it)."""
    lo, hi = st["margin"]["ci95"]
    best = st["best_reference"]
    share = st["action_share"]
    top = max(share, key=share.get)
    verb = "clear above" if st["status"] == "learned" else "not clear above"
    return (f"kept validation success {100 * st['validation_success']:.1f} %, {verb} the best policy that needs no "
            f"learning ({best['name']}, {100 * best['success_rate']:.1f} %): margin {100 * st['margin']['value']:+.1f} "
            f"points, 95 % interval [{100 * lo:+.1f}, {100 * hi:+.1f}]; {100 * share[top]:.0f} % of its validation "
            f"steps are {top}")


def _relative(paths: Paths, p) -> str:
    """``p`` as the config names it (relative to the project root), so that the metrics do not
    depend on where the project lies."""
    try:
        return p.relative_to(paths.root).as_posix()
    except ValueError:
        return str(p)


def describe(m: dict) -> str:
    lines = []
    for s, v in m["seeds"].items():
        st = v.get("status", {})
        tail = "" if not st else (f"; {st['status']} against {st['best_reference']['name']} "
                                  f"({st['best_reference']['success_rate']:.0%})")
        lines.append(f"ann_only seed {s}: {v['steps']} steps ({v['episodes']} episodes); validation success "
                     f"{v['before']['success_rate']:.0%} -> {v['after']['success_rate']:.0%}{tail}")
    if "overall" in m:
        o = m["overall"]
        lo, hi = o["margin"]["ci95"]
        lines.append(f"ann_only overall: {o['status']} (validation success {o['validation_success']:.1%} against "
                     f"{o['best_reference']['name']}'s {o['best_reference']['success_rate']:.1%}, margin "
                     f"{100 * o['margin']['value']:+.1f} points [{100 * lo:+.1f}, {100 * hi:+.1f}])")
    return "\n".join(lines)


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

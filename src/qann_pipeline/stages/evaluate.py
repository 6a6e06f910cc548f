"""DVC stage ``evaluate``: every method on the unseen worlds.

Reads the test worlds (the only stage besides ``report`` that does), every learned method's file
per seed (``paths.qtable``, ``paths.qann``, ``paths.qann_retrained``, ``paths.ann_only``,
``paths.dqn``), ``env``, ``reward``, ``evaluate``, ``seeds``; writes ``paths.episodes``,
``paths.trajectories``, ``paths.robustness`` and ``paths.metrics``/evaluate.json (with its
``split``).

``evaluate.split: validation`` reads the validation worlds instead: for studies that choose
between variants (``conf/study/``), so that the test worlds stay unseen until the choice is made.
dvc.yaml names the test worlds only (the report is about them): under ``dvc repro`` keep the
default ``test``; sweeps (``qann sweep``) skip the report when the split is not ``test``.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from typing import Any

from ..core.arms import arm_names, primary_arm
from ..core.config import section
from ..core.paths import Paths
from ..core.seeds import jobs_of, seeds_of
from ..envs.config import EnvConfig
from ..envs.reward import RewardConfig
from ..evaluation.evaluation import (
    EvalOutputs,
    EvaluateConfig,
    evaluate_all,
    load_worlds_for_eval,
    model_files,
    run_evaluation,
)
from .common import Timer, stage_main, write_timings


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    reward = section(cfg, "reward", RewardConfig)
    evaluate = with_baselines(section(cfg, "evaluate", EvaluateConfig), cfg)
    folder = paths.validation_worlds if evaluate.split == "validation" else paths.test_worlds
    worlds, _ = load_worlds_for_eval([folder], env.robot.radius, "refuse")
    # the other test families (the structured worlds): on the test split only
    families = {f: load_worlds_for_eval([getattr(paths, f"{f}_worlds")], env.robot.radius, "refuse")[0]
                for f in evaluate.families} if evaluate.split == "test" else {}
    outputs = EvalOutputs(paths.episodes, paths.trajectories, paths.robustness, paths.metrics_file("evaluate"))
    arms = arm_names(cfg)
    with Timer() as t:
        files = {s: model_files(paths.seed(s)) for s in seeds_of(cfg)}
        # the paper's arms: each arm's chain from its own folders (qann_pipeline.core.arms)
        arm_files = {a: {s: model_files(paths.arm(a).seed(s)) for s in seeds_of(cfg)} for a in arms} or None
        primary = primary_arm(cfg) if arms else None
        fam = replace(evaluate, trajectory_worlds=0)  # the same sensor perturbations as the test split
        fam_results = {f: evaluate_all(ws, files, env, reward, fam, progress=progress, jobs=jobs_of(cfg),
                                       arm_files=arm_files, primary_arm=primary) for f, ws in families.items()}
        difficulty = difficulty_table({evaluate.split: worlds, **families}, env.robot.radius, env.sonar.max_range,
                                      progress) if families else None
        extra = {"split": evaluate.split}
        if families:
            extra["families"] = {f: {**r[0], "split": f} for f, r in fam_results.items()}
        summary = run_evaluation(worlds, files, env, reward, evaluate, outputs, progress=progress, jobs=jobs_of(cfg),
                                 extra=extra, arm_files=arm_files, primary_arm=primary,
                                 before_write=(lambda: write_families(paths, fam_results, difficulty))
                                 if families else None)
    write_timings(paths, "evaluate", t.seconds)
    return summary


def with_baselines(evaluate: EvaluateConfig, cfg: dict[str, Any]) -> EvaluateConfig:
    """``evaluate`` with the config's further baselines (``baselines``, conf/baseline/) registered
    as methods and appended to its methods (each once)."""
    from ..evaluation.methods import register_baselines
    from ..learners.baselines import baselines_section, check_baselines

    names = register_baselines({n: b.algo for n, b in check_baselines(baselines_section(cfg), ()).items()})
    return replace(evaluate, methods=(*evaluate.methods, *[n for n in names if n not in evaluate.methods]))


def difficulty_table(families: dict[str, list], radius: float, max_range: float, progress: bool = False):
    """Every test task's difficulty (BARN metrics, :mod:`qann_pipeline.worlds.difficulty`), one row
    per (family, world, task), with the world's kind."""
    import pandas as pd

    from ..worlds import family_kind
    from ..worlds.difficulty import world_difficulty

    rows = []
    for fam, worlds in families.items():
        for name, w in worlds:
            for t, d in enumerate(world_difficulty(w, radius, max_range=max_range)):
                rows.append({"family": fam, "world": name, "task": t, "kind": family_kind(name), **d})
        if progress:
            print(f"difficulty: {len(worlds)} {fam} worlds done", flush=True)
    return pd.DataFrame(rows)


def write_families(paths: Paths, results: dict, difficulty) -> None:
    """The families' episodes (``<family>/episodes.csv``), their perturbed episodes
    (``<family>/robustness.csv``, as ``paths.robustness`` for the test split) and the difficulty
    table, in one folder written whole or not at all."""
    from ..core.io import atomic_write_dir

    def fill(tmp):
        for f, (_summary, episodes, _traj, perturbed) in results.items():
            (tmp / f).mkdir()
            episodes.to_csv(tmp / f / "episodes.csv", index=False)
            perturbed.to_csv(tmp / f / "robustness.csv", index=False)
        difficulty.to_csv(tmp / "difficulty.csv", index=False)

    atomic_write_dir(paths.families, fill)


def describe(m: dict) -> str:
    lines = [f"on the {m.get('split', 'test')} worlds:"]
    for arm, ev in (m["arms"].items() if "arms" in m else [(None, m)]):
        if arm is not None:
            lines.append(f"arm {arm}{' (primary)' if arm == m.get('primary_arm') else ''}:")
        lines += _methods(ev)
    return "\n".join(lines)


def _methods(m: dict) -> list[str]:
    lines = []
    for name, v in m["methods"].items():
        pr = v["path_ratio"]["value"]
        lines.append(f"{name:18s} success {v['success_rate']['value']:.2f}  SPL {v['spl']['value']:.2f}  "
                     f"path ratio {'n/a' if pr is None else f'{pr:.3f}'}")
    return lines


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

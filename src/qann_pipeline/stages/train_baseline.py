"""DVC stage ``train_baseline@<name>``: a further SB3 baseline (``baselines.<name>``, conf/baseline/), once per seed.

Reads the training and validation worlds, ``env``, ``reward``, ``baselines.<name>``, ``seeds``;
writes the model of every seed (``paths.models``/<name>/seed_<s>/<name>.zip, the policy of the
best validation evaluation) and, under ``paths.baseline_reports``/<name>/, its metrics
(train_baseline.json), timings and validation curve. dvc.yaml runs it once per entry of
``baselines`` (none by default); ``evaluate`` then scores each as the method ``<name>``.
"""

from __future__ import annotations

import sys
from typing import Any

from ..core.config import ConfigError, section
from ..core.paths import Paths
from ..envs.config import EnvConfig
from ..envs.observation import obs_bounds
from ..envs.reward import RewardConfig
from ..learners.baselines import n_quantiles, net_arch, save_baseline, train_baseline
from ..worlds import load_split
from .common import SB3_SUMMARY, inline_progress, run_seeds, seed_label, stage_main, with_seed

STAGE = "train_baseline"
EMPTY_CURVE = [{"timestep": 0, "mean_reward": None, "mean_length": None, "success_rate": None}]


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True, name: str | None = None) -> dict[str, Any]:
    """Train baseline ``name``; without a name, every configured baseline in turn (a sweep job,
    which runs the stages in-process): ``{"baselines": {name: its metrics}}``."""
    from ..learners.baselines import baselines_section, check_baselines

    baselines = check_baselines(baselines_section(cfg), ())  # (their names: check_config's)
    if name is None:
        return {"baselines": {n: run(cfg, paths, progress, n) for n in baselines}}
    if name not in baselines:
        raise ConfigError(f"baselines.{name}: no such baseline (configured: {', '.join(baselines) or 'none'})")
    b = baselines[name]
    env = section(cfg, "env", EnvConfig)
    reward = section(cfg, "reward", RewardConfig)
    bars = inline_progress(cfg, progress)
    worlds = load_split(paths.train_worlds, env.robot.radius)
    validation = load_split(paths.validation_worlds, env.robot.radius)
    low, high = obs_bounds(env.sonar, worlds)
    own = paths.baseline(name)

    def one(seed: int):
        model, curve, kept_step, wall = train_baseline(worlds, env, reward, b, validation=validation, seed=seed,
                                                       progress=bars, label=seed_label(STAGE, name, seed, progress and not bars))
        save_baseline(model, paths.baseline_file(name, seed), b.algo, low, high, n_quantiles(b))
        final = curve[-1] if curve else {}
        best = max((c["success_rate"] for c in curve if c["success_rate"] is not None), default=None)
        m = {"algo": b.algo, "total_timesteps": b.total_timesteps, "evaluations": len(curve),
             "kept_timestep": kept_step, "kept_eval_success_rate": best,
             "final_eval_success_rate": final.get("success_rate"), "net_arch": net_arch(b)}
        return m, with_seed(seed, curve or EMPTY_CURVE), {"wall_time_s": wall, "steps_per_s": b.total_timesteps / wall}

    metrics = run_seeds(STAGE, cfg, own, one, progress, curves=(own.train_baseline_curve,), timing=2,
                        summary=SB3_SUMMARY)
    return {"name": name, **metrics}


def describe(m: dict) -> str:
    if "baselines" in m:
        return "\n".join(describe(v) for v in m["baselines"].values()) or f"{STAGE}: no baselines configured"
    return "\n".join(f"{STAGE}@{m['name']} seed {s}: {v['algo']}, {v['total_timesteps']} steps; kept step "
                     f"{v['kept_timestep']} (validation success {v['kept_eval_success_rate']})"
                     for s, v in m["seeds"].items())


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2 or args[0] != "--baseline":
        print(f"config error: stage arguments: expected --baseline NAME, got {' '.join(args) or 'nothing'}",
              file=sys.stderr)
        return 2
    name = args[1]
    return stage_main(lambda cfg, paths, progress=True: run(cfg, paths, progress, name), describe)([])


if __name__ == "__main__":
    sys.exit(main())

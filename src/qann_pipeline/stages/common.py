"""What every DVC stage entry shares: read params.yaml, run the stage, report user errors in one
line, and write the stage's wall times to their own file (the only output that differs between
two runs of the same config)."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any

from ..core.errors import MissingInputError, QannError
from ..core.io import atomic_write_csv, atomic_write_json
from ..core.paths import Paths
from ..core.seeds import jobs_of, per_seed, seeds_of


def stage_main(run: Callable[..., dict], describe: Callable[[dict], str]) -> Callable[[], int]:
    """The DVC entry of a stage: read params.yaml, ``run`` it, print ``describe(metrics)``;
    exit 2 with a one-line error on bad input (a bug keeps its traceback; so does bad input
    with ``HYDRA_FULL_ERROR=1``, as in ``qann`` and Hydra)."""

    def main(argv: list[str] | None = None) -> int:
        from ..core.config import ConfigError, load_params

        try:
            cfg = load_params()
            arm = arm_argument(sys.argv[1:] if argv is None else argv)
            paths = Paths(cfg)
            if arm is not None:  # one arm's chain (qann_pipeline.core.arms): its overlay applied, its folders
                from ..core.arms import apply_arm

                cfg, paths = apply_arm(cfg, arm), paths.arm(arm)
            metrics = run(cfg, paths)
        except QannError as exc:
            if full_error():
                raise
            kind = "config error" if isinstance(exc, ConfigError) else "error"
            print(f"{kind}: {exc}", file=sys.stderr)
            if isinstance(exc, MissingInputError):
                print("hint: an upstream stage's output is missing: `dvc repro` rebuilds it", file=sys.stderr)
            return 2
        print(describe(metrics))
        return 0

    return main


def arm_argument(argv: list[str]) -> str | None:
    """``--arm NAME`` (dvc.yaml's foreach stages), or None."""
    from ..core.config import ConfigError

    if not argv:
        return None
    if len(argv) == 2 and argv[0] == "--arm":
        return argv[1]
    raise ConfigError(f"stage arguments: expected nothing or --arm NAME, got {' '.join(argv)}")


def full_error() -> bool:
    """``HYDRA_FULL_ERROR=1``: user errors raise with their traceback instead of one line."""
    import os

    return os.environ.get("HYDRA_FULL_ERROR") == "1"


class Timer:
    def __enter__(self):
        self.start = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self.start


def run_seeds(stage: str, cfg: Any, paths: Paths, one: Callable[[int], tuple], progress: bool, curves=(),
              timing: int | None = None, summary: dict[str, str] | None = None) -> dict:
    """A learner's stage: ``one(seed)`` for every training seed, on ``jobs`` processes. ``one``
    returns (the seed's metrics, then one list of curve rows per path of ``curves``, then
    optionally a timings dict at index ``timing``). Writes ``metrics``/<stage>.json as
    ``{"seeds": {seed: metrics}}``, every curve (all seeds in one CSV), the stage's timings and,
    with ``summary``, ``summaries``/<stage>.json (:func:`seed_summary`)."""
    seeds, jobs = seeds_of(cfg), jobs_of(cfg)
    with Timer() as t:
        results = per_seed(one, seeds, jobs, stage, progress)
    metrics = {"seeds": {str(s): r[0] for s, r in zip(seeds, results)}}
    for k, path in enumerate(curves, start=1):
        atomic_write_csv(path, [row for r in results for row in r[k]])
    atomic_write_json(paths.metrics_file(stage), metrics)
    if summary:
        atomic_write_json(paths.summary_file(stage), seed_summary(metrics["seeds"], summary))
    extra = {} if timing is None else {"seeds": {str(s): r[timing] for s, r in zip(seeds, results)}}
    write_timings(paths, stage, t.seconds, **extra)
    return metrics


SB3_SUMMARY = {"val_success": "kept_eval_success_rate", "kept_step": "kept_timestep"}  # DQN's and the baselines'


def seed_summary(per_seed: dict[str, dict], fields: dict[str, str]) -> dict:
    """A stage's figures that matter, as means over its seeds: ``fields`` maps a short name (a
    column of `dvc exp show`) to a dotted key of each seed's metrics (``after.success_rate``);
    a figure no seed has is left out, one some seed lacks is an error."""
    out: dict[str, Any] = {"seeds": len(per_seed)}
    for name, key in fields.items():
        values = []
        for seed, m in per_seed.items():
            v: Any = m
            for part in key.split("."):
                v = v.get(part) if isinstance(v, dict) else None
            values.append((seed, v))
        present = [v for _, v in values if v is not None]
        if not present:
            continue
        if len(present) < len(values):
            raise ValueError(f"seed_summary: {key} missing for seeds {[s for s, v in values if v is None]}")
        out[name] = round(sum(float(v) for v in present) / len(present), 4)
    return out


def inline_progress(cfg: Any, progress: bool) -> bool:
    """Progress bars inside a seed's run only when the seeds run in this process and stderr is a
    terminal (elsewhere a seed reports in lines: :func:`seed_label`)."""
    from ..core.progress import is_terminal

    return progress and jobs_of(cfg) == 1 and is_terminal()


def seed_label(stage: str, name: str | None, seed: int, progress: bool) -> str | None:
    """The label of a seed's progress lines (``train_dqn seed 2``), or None without ``progress``
    (pass ``progress and not bars``: where the learner draws its own bar (``inline_progress``),
    the bar; in a worker process, where bars are off, a line per event)."""
    if not progress:
        return None
    return f"{stage}{'' if name is None else '@' + name} seed {seed}"


def windows(rows: list[dict], x: str, width: int, fields: tuple[str, ...]) -> list[dict]:
    """A per-episode curve thinned for plotting: the mean of each of ``fields`` over consecutive
    windows of ``width`` values of ``x`` (``x`` // ``width``); each row carries the window's last
    and first ``x`` and its row count."""
    groups: dict[int, list[dict]] = {}
    for r in rows:
        groups.setdefault(int(r[x]) // width, []).append(r)
    out = []
    for k in sorted(groups):
        g = groups[k]
        row = {x: int(g[-1][x]), f"first_{x}": int(g[0][x]), "rows": len(g)}
        row.update({c: sum(float(r[c]) for r in g) / len(g) for c in fields})
        out.append(row)
    return out


def with_seed(seed: int, rows: list[dict]) -> list[dict]:
    """Curve rows tagged with their training seed (the curves of all seeds share one CSV)."""
    return [{"seed": seed, **r} for r in rows]


def write_timings(paths: Paths, stage: str, seconds: float, **extra: Any) -> None:
    """``timings``/<stage>.json: the wall time [s] and any rates derived from it."""
    atomic_write_json(paths.timings_file(stage), {"wall_time_s": round(seconds, 3), **extra})

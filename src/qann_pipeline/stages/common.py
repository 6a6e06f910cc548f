"""What every DVC stage entry shares: read params.yaml, run the stage, report user errors in one
line, and write the stage's wall times to their own file (the only output that differs between
two runs of the same config)."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any

from ..errors import MissingInputError, QannError
from ..io import atomic_write_json
from ..paths import Paths


def stage_main(run: Callable[..., dict], describe: Callable[[dict], str]) -> Callable[[], int]:
    """The DVC entry of a stage: read params.yaml, ``run`` it, print ``describe(metrics)``;
    exit 2 with a one-line error on bad input (a bug keeps its traceback)."""

    def main() -> int:
        from ..config import load_params

        try:
            cfg = load_params()
            metrics = run(cfg, Paths(cfg))
        except QannError as exc:
            print(f"error: {exc}", file=sys.stderr)
            if isinstance(exc, MissingInputError):
                print("hint: an upstream stage's output is missing: `dvc repro` rebuilds it", file=sys.stderr)
            return 2
        print(describe(metrics))
        return 0

    return main


class Timer:
    def __enter__(self):
        self.start = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self.start


def with_seed(seed: int, rows: list[dict]) -> list[dict]:
    """Curve rows tagged with their training seed (the curves of all seeds share one CSV)."""
    return [{"seed": seed, **r} for r in rows]


def write_timings(paths: Paths, stage: str, seconds: float, **extra: Any) -> None:
    """``timings``/<stage>.json: the wall time [s] and any rates derived from it."""
    atomic_write_json(paths.timings_file(stage), {"wall_time_s": round(seconds, 3), **extra})

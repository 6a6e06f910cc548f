"""DVC stage ``report``: ``paths.report``, ``paths.figures``, ``paths.learning_speed`` and the
headline metrics (``paths.headline``/<method>.json) from the metrics, curves and trajectories of
the other stages."""

from __future__ import annotations

import sys
from typing import Any

from ..core.paths import Paths
from ..reporting.report import build_report
from .common import Timer, stage_main, write_timings


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    from ..evaluation.methods import register_baselines
    from ..learners.baselines import baselines_section, check_baselines

    with Timer() as t:  # the further baselines' labels and colours
        register_baselines({n: b.algo for n, b in check_baselines(baselines_section(cfg), ()).items()})
        out = build_report(cfg, paths)
    write_timings(paths, "report", t.seconds)
    return out


def describe(m: dict) -> str:
    return f"report: {m['report']}; the paper's claims: " + ", ".join(f"{k} {v}" for k, v in m["claims"].items())


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

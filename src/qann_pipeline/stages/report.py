"""DVC stage ``report``: ``paths.reports``/report.md and ``paths.reports``/figures/*.png from the
metrics, curves and trajectories of the other stages."""

from __future__ import annotations

import sys
from typing import Any

from ..report import build_report
from .common import Paths, stage_main


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    return build_report(cfg, paths)


def describe(m: dict) -> str:
    return f"report: reports/report.md; verdict on the paper's claim (retrained Q-ANN): {m['verdict']}"

main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

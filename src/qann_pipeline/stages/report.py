"""DVC stage ``report``: ``paths.reports``/report.md and ``paths.reports``/figures/*.png from the
metrics, curves and trajectories of the other stages."""

from __future__ import annotations

import sys
from typing import Any

from ..config import ConfigError, load_params
from ..report import build_report
from .common import Paths


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    return build_report(cfg, paths)


def main() -> int:
    try:
        cfg = load_params()
        out = run(cfg, Paths(cfg))
    except (ConfigError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"report: reports/report.md; verdict on the paper's claim (retrained Q-ANN): {out['verdict']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""DVC stage ``check_config``: the whole composed config, validated before any other stage runs.

``dvc repro`` (and ``dvc exp run -S key=value``) runs the stages in order, and a stage reads only
its own sections: without this stage a value out of range in a late stage's section (``ann.a=20``)
would fail only after the worlds were generated and the Q-tables trained. This stage reads every
section (dvc.yaml lists them all) and checks them all with the same rules as every entry
(:func:`qann_pipeline.pipeline.settings.load_config`); a bad value stops the pipeline here with one line
naming the key and its allowed range (``HYDRA_FULL_ERROR=1`` shows the traceback).

It writes ``paths.metrics``/check_config.json, the same bytes for every valid config, and
``generate_worlds`` reads it, so every stage runs after the check and none reruns because of it.
Sweeps (``qann sweep``) validate the whole config of each job before its first stage and skip this one.
"""

from __future__ import annotations

from typing import Any

from ..core.io import atomic_write_json
from ..core.paths import Paths
from ..pipeline.settings import load_config
from .common import stage_main


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    load_config(cfg)  # ConfigError naming the dotted key of the first bad value
    metrics = {"config": "valid"}
    atomic_write_json(paths.metrics_file("check_config"), metrics)
    return metrics


def describe(m: dict) -> str:
    return "config: every section valid"


main = stage_main(run, describe)

if __name__ == "__main__":
    raise SystemExit(main())

"""DVC stage ``export_qtable``: each seed's Q-table as four lookup tables and the ANN's samples.

Reads ``paths.qtable`` per seed, the training and validation worlds, ``env``,
``qlearning.export``, ``seeds``; writes ``paths.tables``, ``paths.samples`` (training worlds) and
``paths.validation_samples`` (the table's labels on the validation worlds) per seed, and
``paths.metrics``/export_qtable.json.
"""

from __future__ import annotations

import sys
from typing import Any

from ..core.config import section
from ..core.io import atomic_path
from ..core.paths import Paths
from ..envs.config import EnvConfig
from ..learners.export import (
    gather_samples,
    quantizer_for,
    samples_summary,
    tables_frame,
    validation_samples,
)
from ..learners.qlearning import QLearningConfig
from ..learners.qtable import load_qtable
from ..worlds import load_split
from .common import run_seeds, stage_main


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    export = section(cfg, "qlearning", QLearningConfig).export
    worlds = load_split(paths.train_worlds, env.robot.radius)
    validation = load_split(paths.validation_worlds, env.robot.radius)

    def one(seed: int) -> tuple[dict]:
        p = paths.seed(seed)
        table = load_qtable(p.qtable)
        quantizer = quantizer_for(table, env, worlds)
        tables = tables_frame(table, quantizer)
        frames = ((p.tables, tables), (p.samples, gather_samples(table, worlds, env, export, quantizer)),
                  (p.validation_samples, validation_samples(table, validation, env, export, quantizer)))
        for path, df in frames:
            with atomic_path(path) as tmp:
                df.to_parquet(tmp, index=False)
        visited = tables["visits"] > 0
        return ({
            "quantization": table.quantization.name,
            "states": int(len(tables)),
            "states_visited": int(visited.sum()),
            "greedy_action_counts_visited": {
                str(k): int(v) for k, v in tables.loc[visited, "greedy_action"].value_counts().sort_index().items()
            },
            "samples": samples_summary(frames[1][1]),
            "validation_samples": samples_summary(frames[2][1]),
        },)

    return run_seeds("export_qtable", cfg, paths, one, progress)


def describe(m: dict) -> str:
    return "\n".join(f"export_qtable seed {s}: {v['states_visited']} of {v['states']} states visited; "
                     f"{v['samples']['rows']} training samples, {v['validation_samples']['rows']} validation samples"
                     for s, v in m["seeds"].items())


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

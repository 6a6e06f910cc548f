"""DVC stage ``export_qtable``: the Q-table as four lookup tables and the ANN's training set.

Reads ``paths.qtable``, the training worlds, ``env`` and ``qlearning.export``; writes
``paths.tables``, ``paths.samples`` and ``paths.metrics``/export_qtable.json.
"""

from __future__ import annotations

import sys
from typing import Any

from ..config import section
from ..envs.config import EnvConfig
from ..export import gather_samples, quantizer_for, samples_summary, tables_frame
from ..io import atomic_path, atomic_write_json
from ..paths import Paths
from ..qlearning import QLearningConfig
from ..qtable import load_qtable
from ..worlds import load_split
from .common import Timer, stage_main, write_timings


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env = section(cfg, "env", EnvConfig)
    qlearning = section(cfg, "qlearning", QLearningConfig)
    with Timer() as timer:
        table = load_qtable(paths.qtable)
        worlds = load_split(paths.train_worlds, env.robot.radius)
        quantizer = quantizer_for(table, env, worlds)
        tables = tables_frame(table, quantizer)
        samples = gather_samples(table, worlds, env, qlearning.export, quantizer)
    for path, df in ((paths.tables, tables), (paths.samples, samples)):
        with atomic_path(path) as tmp:
            df.to_parquet(tmp, index=False)
    visited = tables["visits"] > 0
    metrics = {
        "quantization": table.quantization.name,
        "states": int(len(tables)),
        "states_visited": int(visited.sum()),
        "greedy_action_counts_visited": {
            str(k): int(v) for k, v in tables.loc[visited, "greedy_action"].value_counts().sort_index().items()
        },
        "samples": samples_summary(samples),
    }
    atomic_write_json(paths.metrics_file("export_qtable"), metrics)
    write_timings(paths, "export_qtable", timer.seconds)
    return metrics


def describe(m: dict) -> str:
    s = m["samples"]
    return (f"export_qtable [{m['quantization']}]: {m['states']} states ({m['states_visited']} visited); "
            f"{s['rows']} samples over {s['states_covered']} states; labels {s['label_counts']}")


main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

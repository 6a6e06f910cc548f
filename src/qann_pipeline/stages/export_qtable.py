"""DVC stage ``export_qtable``: the Q-table as four lookup tables and the ANN's training set.

Reads ``paths.qtable``/qtable.npz, the training worlds, ``env`` and ``qlearning.export``; writes
``paths.qtable``/tables.parquet, ``paths.qtable``/samples.parquet and
``paths.metrics``/export_qtable.json.
"""

from __future__ import annotations

import sys
from typing import Any

from ..envs.config import env_config
from ..export import gather_samples, quantizer_for, samples_summary, tables_frame
from ..io import atomic_path, atomic_write_json
from ..qlearning import load_qtable, qlearning_config
from .common import Paths, Timer, load_split, stage_main


def run(cfg: dict[str, Any], paths: Paths, progress: bool = True) -> dict[str, Any]:
    env_cfg = env_config(cfg.get("env"))
    export_cfg = qlearning_config(cfg.get("qlearning")).export
    with Timer() as timer:
        table = load_qtable(paths.qtable / "qtable.npz")
        worlds = load_split(paths.train_worlds, env_cfg.robot.radius)
        quantizer = quantizer_for(table, env_cfg, worlds)
        tables = tables_frame(table, quantizer)
        samples = gather_samples(table, worlds, env_cfg, export_cfg, quantizer)
    for name, df in (("tables", tables), ("samples", samples)):
        with atomic_path(paths.qtable / f"{name}.parquet") as tmp:
            df.to_parquet(tmp, index=False)
    metrics = {
        "quantization": table.quantization.name,
        "states": int(len(tables)),
        "states_visited": int((tables["visits"] > 0).sum()),
        "greedy_action_counts_visited": {
            str(k): int(v) for k, v in tables.loc[tables["visits"] > 0, "greedy_action"].value_counts().sort_index().items()
        },
        "samples": samples_summary(samples),
    }
    metrics["wall_time_s"] = round(timer.seconds, 3)
    atomic_write_json(paths.metrics_file("export_qtable"), metrics)
    return metrics


def describe(m: dict) -> str:
    s = m["samples"]
    return (f"export_qtable [{m['quantization']}]: {m['states']} states ({m['states_visited']} visited); "
            f"{s['rows']} samples over {s['states_covered']} states; labels {s['label_counts']}")

main = stage_main(run, describe)


if __name__ == "__main__":
    sys.exit(main())

"""Study: the supervised trainer's readings of eq. (6)-(7), judged by their COPY ACCURACY.

The copy accuracy of a trained network is its agreement with the Q-table's labels on the
validation samples (``seed_<s>/validation_samples.parquet``: the kept table's labels on the
validation worlds, the samples ``train_ann`` early-stops on). Each reading is a set of
:class:`~qann_pipeline.learners.ann.ANNConfig` overrides on the ``ann`` section of params.yaml:

- the paper trainer, ``output_rule`` in {winner, target_row, lvq1, eq6} x ``steps`` in {batch,
  sample} x ``input_scaling`` in {minmax, standard}; ``batch`` at today's rates (eq. 6:
  ``lr_hidden`` 1.0 on the batch-mean MSE; eq. 7: ``lr_kohonen`` 0.01), ``sample`` at the paper's
  0.01 for both ("suppose the value is 0.01"), and, with ``--tune``, at one rate alpha for both
  chosen on the first seed's validation accuracy from :data:`TUNE_GRID` (``tune_epochs`` epochs a
  try);
- the ``modern`` trainer (cross-entropy, Adam at 0.01; beyond the paper), minmax and standard.

For each reading and seed: the validation copy accuracy, the train accuracy, the share of the
validation samples predicted as each action, the epochs run and the best one. Two bounds from
the same data: a lookup on the quantized state (each state's majority training label; the global
majority for states the training set lacks) and the majority class. ``winner`` is eq. (7) as
printed (the faithful arm's rule); ``target_row`` and ``eq6`` are other row rules, small departures
(the beyond arm's column, docs/arms.md); ``lvq1`` (LVQ1's signed step) and ``modern`` are further
beyond.

The data and the training are the ``train_ann`` stage's (:func:`qann_pipeline.learners.ann_data.training_set`,
:func:`qann_pipeline.learners.ann.train_ann`, the input bounds of the training worlds). Outputs, written
atomically: ``readings.csv`` (one row per reading x seed), ``tuning.csv`` (with ``--tune``) and
``readings.md`` (means with 95 % t-intervals over the seeds, the bounds, an independent audit's
figures). Run as ``python -m qann_pipeline.evaluation.readings --export data/export --seeds 0-4 --out
reports/studies/readings --params params.yaml``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..core.config import ConfigError, load_params, section
from ..core.io import atomic_write_csv, atomic_write_text
from ..envs.config import ACTION_NAMES, EnvConfig
from ..envs.observation import obs_bounds
from ..learners.ann import ANNConfig, train_ann
from ..learners.ann_data import read_samples as _read
from ..learners.ann_data import training_set
from ..learners.export import OBS_COLUMNS
from ..worlds import load_split
from .metrics import t_half_width

RULES = ("winner", "target_row", "lvq1", "eq6")
AS_PRINTED = ("winner",)  # eq. (7) as printed: the faithful arm's output rule
OTHER_ROW_RULES = ("target_row", "eq6")  # small departures from eq. (7): another row moves, or eq. (6) moves the rows
SCALINGS = ("minmax", "standard")
PAPER_RATE = 0.01  # "A is a learning rate, suppose the value is 0.01" (section V.A), per sample
BATCH_RATES = {"lr_hidden": 1.0, "lr_kohonen": 0.01}  # today's batch-mean rates (conf/ann/default.yaml)
MODERN_RATE = 0.01  # Adam's (conf/variant/modern.yaml)
TUNE_GRID = (0.003, 0.01, 0.03, 0.1, 0.3)  # alpha for both eq. (6) and eq. (7), steps: sample
# An independent audit's copy accuracies on the same kind of data (for comparison only)
AUDIT = (
    ("literal winner-only eq. (7)", 0.54, "winner"),
    ("eq. (6) + LVQ1", 0.61, "lvq1"),
    ("eq. (6) on every weight", 0.68, "eq6"),
    ("the project's trainer", 0.57, "lvq1 batch minmax"),
    ("cross-entropy + Adam", 0.69, "modern"),
    ("state lookup", 0.98, "bound: state lookup"),
    ("linear on the 13 level indicators", 0.76, "(not run here)"),
    ("every continuous-input learner", 0.70, "(near)"),
)


@dataclass(frozen=True)
class Reading:
    name: str
    group: str  # "as printed", "another row rule" or "beyond the paper"
    overrides: dict

    def config(self, base: ANNConfig, epochs: int | None) -> ANNConfig:
        cfg = replace(base, **self.overrides)
        return cfg if epochs is None else replace(cfg, epochs=min(cfg.epochs, epochs))


def _rate(a: float) -> str:
    return f"{a:g}"


def paper_reading(rule: str, steps: str, scaling: str, alpha: float | None = None, tuned: bool = False) -> Reading:
    """The paper trainer's reading; ``alpha``: the one rate of eq. (6) and (7) for ``steps: sample``."""
    group = "as printed" if rule in AS_PRINTED else "another row rule" if rule in OTHER_ROW_RULES else "beyond the paper"
    if steps == "batch":
        return Reading(f"{rule} batch {scaling}", group, {"trainer": "paper", "output_rule": rule, "steps": "batch",
                                                         "input_scaling": scaling, **BATCH_RATES})
    a = PAPER_RATE if alpha is None else alpha
    label = f"tuned {_rate(a)}" if tuned else _rate(a)
    return Reading(f"{rule} sample({label}) {scaling}", group,
                   {"trainer": "paper", "output_rule": rule, "steps": "sample", "input_scaling": scaling,
                    "lr_hidden": a, "lr_kohonen": a})


def modern_reading(scaling: str) -> Reading:
    return Reading(f"modern {scaling}", "beyond the paper",
                   {"trainer": "modern", "steps": "batch", "input_scaling": scaling, "lr_hidden": MODERN_RATE})


def all_readings(tuned: dict | None = None) -> list[Reading]:
    """Every rule x steps x scaling at the fixed rates (each ``sample`` reading followed by its
    tuned one where ``tuned[(rule, scaling)]`` differs from the paper's rate), then the modern
    trainer."""
    out = []
    for rule in RULES:
        for steps in ("batch", "sample"):
            for sc in SCALINGS:
                out.append(paper_reading(rule, steps, sc))
                a = (tuned or {}).get((rule, sc))
                if steps == "sample" and a is not None and a != PAPER_RATE:
                    out.append(paper_reading(rule, steps, sc, a, tuned=True))
    return out + [modern_reading(sc) for sc in SCALINGS]


def _selected(name: str, only: list[str] | None) -> bool:
    return not only or any(k in name for k in only)


# -- data ------------------------------------------------------------------------------------------


@dataclass
class SeedData:
    seed: int
    data: object  # ann_data.TrainingSet
    validation: tuple[np.ndarray, np.ndarray]
    val_states: np.ndarray


def load_seed(export: Path, seed: int, cfg: ANNConfig, names: dict[str, str]) -> SeedData:
    """One seed's training set and validation samples, read as the ``train_ann`` stage reads them."""
    folder = export / f"seed_{seed}"
    samples = _read(folder / names["samples"])
    tables_path = folder / names["tables"]
    tables = _read(tables_path) if tables_path.is_file() else pd.DataFrame()
    if tables.empty and (cfg.samples == "states" or cfg.targets == "q_values"):
        raise ConfigError(f"ann: samples {cfg.samples} / targets {cfg.targets} need {tables_path}")
    data = training_set(samples, tables, cfg, where=f"{folder / names['samples']}, {tables_path}")
    val = _read(folder / names["validation_samples"])
    if val.empty:
        raise ConfigError(f"{folder / names['validation_samples']}: no validation samples to judge the copy on")
    return SeedData(seed, data, (val[OBS_COLUMNS].to_numpy(np.float32, copy=True),
                                 val["label"].to_numpy().astype(np.int64)), val["state_id"].to_numpy())


def bounds(sd: SeedData) -> dict[str, float]:
    """(a) the state lookup: each quantized state's majority training label (ties to the lowest
    action), the global majority for states without training samples, on the validation samples;
    (b) the majority class: the training set's most common label, on the validation samples."""
    y, ids = np.asarray(sd.data.y), np.asarray(sd.data.state_ids)
    yv = sd.validation[1]
    majority = int(np.bincount(y, minlength=len(ACTION_NAMES)).argmax())
    counts = pd.crosstab(ids, y)
    lookup = dict(zip(counts.index.to_numpy(), counts.columns.to_numpy()[counts.to_numpy().argmax(axis=1)]))
    pred = np.array([lookup.get(s, majority) for s in sd.val_states], dtype=np.int64)
    return {"lookup_accuracy": float(np.mean(pred == yv)),
            "lookup_unseen_share": float(np.mean(~np.isin(sd.val_states, ids))),
            "majority_accuracy": float(np.mean(yv == majority)), "majority_action": ACTION_NAMES[majority]}


def run_one(reading: Reading, sd: SeedData, base: ANNConfig, low, high, epochs: int | None) -> dict:
    """Train ``reading`` on one seed (as the ``train_ann`` stage does) and measure its copy."""
    cfg = reading.config(base, epochs)
    cfg.check("ann")
    t0 = time.perf_counter()
    res = train_ann(sd.data.x, sd.data.y, sd.data.state_ids, cfg, low, high, action_names=ACTION_NAMES,
                    validation=sd.validation, seed=sd.seed, weights=sd.data.weights, targets=sd.data.targets)
    seconds = time.perf_counter() - t0
    pred = res.model.predict(sd.validation[0])
    share = np.bincount(pred, minlength=len(ACTION_NAMES)) / max(len(pred), 1)
    row = {"reading": reading.name, "group": reading.group, "trainer": cfg.trainer,
           "output_rule": cfg.output_rule if cfg.trainer == "paper" else "", "steps": cfg.steps,
           "input_scaling": cfg.input_scaling, "lr_hidden": cfg.lr_hidden,
           "lr_kohonen": cfg.lr_kohonen if cfg.trainer == "paper" and cfg.output_rule != "eq6" else math.nan,
           "epochs_cap": cfg.epochs, "seed": sd.seed, "val_accuracy": res.val_accuracy,
           "train_accuracy": res.train_accuracy}
    row.update({f"pred_{n}": float(v) for n, v in zip(ACTION_NAMES, share)})
    row.update({"epochs_run": len(res.curve), "best_epoch": res.best_epoch, "seconds": round(seconds, 2),
                "n_train": res.n_train, "n_val": res.n_val})
    return row


# -- the tables --------------------------------------------------------------------------------------


def _interval(vals) -> str:
    x = [float(v) for v in vals]
    mean = sum(x) / len(x)
    half = t_half_width(x)
    return f"{mean:.3f}" if half is None else f"{mean:.3f} [{mean - half:.3f}, {mean + half:.3f}]"


def summary(rows: pd.DataFrame) -> pd.DataFrame:
    """One line per reading, in run order: means over the seeds."""
    out = []
    for name, g in rows.groupby("reading", sort=False):
        out.append({"reading": name, "group": g["group"].iloc[0], "n": len(g),
                    "val_accuracy": g["val_accuracy"].mean(), "copy": _interval(g["val_accuracy"]),
                    "train_accuracy": g["train_accuracy"].mean(), "pred_forward": g["pred_forward"].mean(),
                    "epochs_run": g["epochs_run"].mean(), "best_epoch": g["best_epoch"].mean(),
                    "seconds": g["seconds"].sum()})
    return pd.DataFrame(out)


def markdown(rows: pd.DataFrame, bound_rows: pd.DataFrame, tuning: pd.DataFrame | None, meta: dict) -> str:
    s = summary(rows)
    lines = ["# Copy accuracy of the Q-ANN trainer's readings", "",
             f"Copy accuracy: agreement of the trained network with the Q-table's labels on the validation samples "
             f"(mean over seeds {meta['seeds']} with the 95 % t-interval over them). Epochs: at most "
             f"{meta['epochs']}, early stopping after {meta['patience']} epochs without a better validation "
             f"accuracy. Bounds from the same data in the last rows. Made by `{meta['command']}` "
             f"in {meta['wall']}.", "",
             "| reading | group | copy accuracy [95 % t] | train accuracy | share predicted forward | epochs run (best) |",
             "|---|---|---|---|---|---|"]
    for _, r in s.iterrows():
        lines.append(f"| {r['reading']} | {r['group']} | {r['copy']} | {r['train_accuracy']:.3f} | "
                     f"{r['pred_forward']:.3f} | {r['epochs_run']:.0f} ({r['best_epoch']:.0f}) |")
    majority = ", ".join(sorted(set(bound_rows["majority_action"])))
    lines.append(f"| bound: state lookup | quantized state | {_interval(bound_rows['lookup_accuracy'])} | | | |")
    lines.append(f"| bound: majority class ({majority}) | constant | {_interval(bound_rows['majority_accuracy'])} "
                 "| | | |")
    lines += ["", f"Share of forward among the validation labels: {bound_rows['label_forward'].mean():.3f}; "
              "share of the validation samples whose state has no training sample (the lookup falls back to the "
              f"majority there): {bound_rows['lookup_unseen_share'].mean():.3f}.", ""]
    for group, what in (("as printed", "with eq. (7) as printed"), ("another row rule", "with another row rule")):
        best = s[s["group"] == group].sort_values("val_accuracy", ascending=False).head(1)
        if len(best):
            lines += [f"Best {what}: **{best['reading'].iloc[0]}**, {best['copy'].iloc[0]}.", ""]
    lines += ["## An independent audit, for comparison", "",
              "| audit reading | its copy accuracy | nearest reading here | here (mean) |", "|---|---|---|---|"]
    for label, value, here in AUDIT:
        match = s[s["reading"].str.startswith(here)] if not here.startswith("(") else s.iloc[0:0]
        if here == "bound: state lookup":
            ours = f"{bound_rows['lookup_accuracy'].mean():.3f}"
        elif len(match):
            ours = f"{match['val_accuracy'].max():.3f} (best of {len(match)})" if len(match) > 1 else \
                f"{match['val_accuracy'].iloc[0]:.3f}"
        else:
            ours = ""
        lines.append(f"| {label} | {value:.2f} | {here} | {ours} |")
    if tuning is not None and len(tuning):
        lines += ["", f"## Tuning alpha for steps: sample (seed {meta['tune_seed']}, {meta['tune_epochs']} epochs a try)",
                  "", "| output rule | input scaling | " + " | ".join(f"alpha {_rate(a)}" for a in TUNE_GRID) +
                  " | chosen |", "|---|---|" + "---|" * (len(TUNE_GRID) + 1)]
        for (rule, sc), g in tuning.groupby(["output_rule", "input_scaling"], sort=False):
            by = dict(zip(g["alpha"], g["val_accuracy"]))
            chosen = g.loc[g["val_accuracy"].idxmax(), "alpha"]
            lines.append(f"| {rule} | {sc} | " + " | ".join(f"{by.get(a, math.nan):.3f}" for a in TUNE_GRID) +
                         f" | {_rate(chosen)} |")
    return "\n".join(lines) + "\n"


# -- the command --------------------------------------------------------------------------------------


def parse_seeds(text: str) -> list[int]:
    """``0-4``, ``0,2,5`` or ``0-2,7`` as a list of seeds."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            lo, _, hi = part.strip().partition("-")
            seeds += list(range(int(lo), int(hi) + 1)) if hi else [int(lo)]
    except ValueError:
        raise ConfigError(f"--seeds: expected e.g. 0-4 or 0,2,5, got {text!r}") from None
    if not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise ConfigError(f"--seeds: need distinct seeds >= 0, got {text!r}")
    return seeds


def _args(argv):
    p = argparse.ArgumentParser(prog="python -m qann_pipeline.evaluation.readings", description=__doc__.split("\n\n")[0])
    p.add_argument("--export", type=Path, required=True, help="folder of seed_<s>/samples.parquet, ...")
    p.add_argument("--seeds", default="0-4")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--params", type=Path, default=Path("params.yaml"))
    p.add_argument("--worlds", type=Path, default=None,
                   help="the training worlds (the input bounds); default: params' paths.train_worlds")
    p.add_argument("--epochs", type=int, default=None, help="cap on every reading's epochs (default: ann.epochs)")
    p.add_argument("--tune", action=argparse.BooleanOptionalAction, default=True,
                   help="also a tuned alpha for steps: sample (on the first seed)")
    p.add_argument("--tune-epochs", type=int, default=30)
    p.add_argument("--only", default=None, help="comma-separated substrings: run only the readings whose name holds one")
    return p.parse_args(argv)


def _bound_table(data: list[SeedData]) -> pd.DataFrame:
    """Each seed's bounds (:func:`bounds`) and forward share of its validation labels, printed as they come."""
    bound_rows = []
    for sd in data:
        b = bounds(sd)
        b.update({"seed": sd.seed, "label_forward": float(np.mean(sd.validation[1] == 0))})
        bound_rows.append(b)
        print(f"seed {sd.seed}: {len(sd.data)} training rows, {len(sd.validation[1])} validation samples; "
              f"state lookup {b['lookup_accuracy']:.3f}, majority ({b['majority_action']}) {b['majority_accuracy']:.3f}",
              flush=True)
    return pd.DataFrame(bound_rows)


def _tune(sd0: SeedData, base: ANNConfig, low, high, tune_epochs: int,
          only: list[str] | None) -> tuple[pd.DataFrame, dict]:
    """``--tune``: per (rule, scaling) of ``steps: sample``, every alpha of :data:`TUNE_GRID` on the
    first seed; returns the tuning rows and the chosen alpha per (rule, scaling)."""
    tune_rows, tuned = [], {}
    for rule in RULES:
        for sc in SCALINGS:
            if not _selected(paper_reading(rule, "sample", sc).name, only):
                continue
            g = []
            for a in TUNE_GRID:
                row = run_one(paper_reading(rule, "sample", sc, a), sd0, base, low, high, tune_epochs)
                g.append({"output_rule": rule, "input_scaling": sc, "alpha": a, "seed": sd0.seed,
                          "epochs_cap": row["epochs_cap"], "val_accuracy": row["val_accuracy"],
                          "best_epoch": row["best_epoch"], "seconds": row["seconds"]})
            best = max(g, key=lambda r: r["val_accuracy"])  # ties: the smaller alpha (the grid's order)
            tuned[(rule, sc)] = best["alpha"]
            tune_rows += g
            print(f"tune {rule} sample {sc} (seed {sd0.seed}, {tune_epochs} epochs): "
                  + ", ".join(f"{_rate(r['alpha'])} {r['val_accuracy']:.3f}" for r in g)
                  + f" -> {_rate(best['alpha'])}", flush=True)
    return pd.DataFrame(tune_rows), tuned


def _run_readings(readings: list[Reading], data: list[SeedData], bound_df: pd.DataFrame, base: ANNConfig,
                  low, high, epochs: int | None, seeds_text: str) -> list[dict]:
    """Every reading on every seed (:func:`run_one`), each row with its seed's bounds; one progress
    line per reading."""
    rows = []
    for i, reading in enumerate(readings, 1):
        accs = []
        for sd in data:
            row = run_one(reading, sd, base, low, high, epochs)
            row.update({k: v for k, v in bound_df[bound_df["seed"] == sd.seed].iloc[0].items()
                        if k in ("lookup_accuracy", "majority_accuracy")})
            rows.append(row)
            accs.append(row["val_accuracy"])
        took = sum(r["seconds"] for r in rows[-len(data):])
        print(f"[{i}/{len(readings)}] {reading.name}: copy {_interval(accs)} over seeds {seeds_text} "
              f"({', '.join(f'{a:.3f}' for a in accs)}); {took:.0f} s", flush=True)
    return rows


def _write_outputs(out: Path, df: pd.DataFrame, bound_df: pd.DataFrame, tuning: pd.DataFrame | None,
                   meta: dict) -> None:
    """readings.csv, bounds.csv, tuning.csv (with ``--tune``) and readings.md, each written atomically."""
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_csv(out / "readings.csv", df)
    atomic_write_csv(out / "bounds.csv", bound_df)
    if tuning is not None:
        atomic_write_csv(out / "tuning.csv", tuning)
    atomic_write_text(out / "readings.md", markdown(df, bound_df, tuning, meta))


def main(argv=None) -> int:
    """Run the selected readings on every seed and write the study's tables (the module's docstring)."""
    args = _args(sys.argv[1:] if argv is None else argv)
    t_start = time.perf_counter()
    params = load_params(args.params)
    base = section(params, "ann", ANNConfig)
    env = section(params, "env", EnvConfig)
    seeds = parse_seeds(args.seeds)
    paths = params.get("paths", {})
    names = {k: Path(paths.get(k, f"data/export/{k}.parquet")).name for k in ("samples", "tables", "validation_samples")}
    worlds_dir = args.worlds or (args.params.parent / paths.get("train_worlds", "data/worlds/train"))
    worlds = load_split(worlds_dir, env.robot.radius)
    low, high = obs_bounds(env.sonar, worlds)
    if args.epochs is not None and args.epochs < 1:
        raise ConfigError("--epochs: must be >= 1")
    data = [load_seed(args.export, s, base, names) for s in seeds]
    bound_df = _bound_table(data)
    only = [k.strip() for k in args.only.split(",") if k.strip()] if args.only else None
    tuning, tuned = _tune(data[0], base, low, high, args.tune_epochs, only) if args.tune else (None, {})
    readings = [r for r in all_readings(tuned) if _selected(r.name, only)]
    df = pd.DataFrame(_run_readings(readings, data, bound_df, base, low, high, args.epochs, args.seeds))
    wall = time.perf_counter() - t_start
    command = "python -m qann_pipeline.evaluation.readings " + " ".join(sys.argv[1:] if argv is None else argv)
    meta = {"seeds": args.seeds, "epochs": args.epochs or base.epochs, "patience": base.patience, "command": command,
            "wall": f"{wall / 60:.1f} min", "tune_seed": seeds[0], "tune_epochs": args.tune_epochs}
    _write_outputs(args.out, df, bound_df, tuning, meta)
    print(f"wrote {args.out / 'readings.csv'} and {args.out / 'readings.md'} in {wall:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

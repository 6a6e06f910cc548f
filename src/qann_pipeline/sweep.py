"""Sweeps: the whole pipeline per Hydra multirun job, and the table that gathers the jobs.

``qann sweep -m key=v1,v2 ...`` is a Hydra multirun over ``conf/``: each job runs every stage
in-process (:func:`run_pipeline`) inside its own output folder (``multirun/<date>/<n>/``): the
resolved config (Hydra's ``.hydra/``), the worlds, models, metrics and a ``summary.json``. The
launcher is joblib unless an override picks another (``hydra/launcher=submitit_local``,
``submitit_slurm``, ``ray``).

A job runs only the stages someone reads (:func:`skipped_stages`): a study's job
(``study=qann``: three seeds, three methods, the validation worlds) trains neither the ANN-only
arm nor the DQN and writes no report.

``qann sweep-report DIR`` reads every job of a multirun folder into one pandas table
(``sweep.csv``), aggregates over seeds (mean, 95 % t-interval, n; a row of one job keeps the
job's own intervals over its training seeds) into ``sweep_summary.csv`` and ``sweep.md`` (which
says on which worlds the methods ran and on how many seeds; ``sort`` orders its rows), and draws
figures of the headline metrics against each swept key (a key of strings, such as ``variant``:
one tick per value, in the order of the table).
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import pandas as pd

from .errors import QannError
from .io import atomic_write_json, atomic_write_text
from .methods import BASELINE, LEARNED, MAIN, METHOD_NAMES, color, label
from .paths import STAGES, Paths
from .settings import load_config


def skipped_stages(cfg) -> dict[str, str]:
    """The stages that nobody reads in a run of ``cfg`` (a PipelineConfig), each with its reason:
    ``ann_only`` and ``train_dqn`` when their method is not in ``evaluate.methods`` (only the
    evaluation and the report read their outputs, and the report does without them), ``report``
    when ``evaluate.split`` is not ``test`` (the report is about the unseen test worlds)."""
    e = cfg.evaluate
    out = {}
    if "ann_only" not in e.methods:
        out["ann_only"] = "ann_only is not in evaluate.methods"
    if "dqn" not in e.methods:
        out["train_dqn"] = "dqn is not in evaluate.methods"
    if e.split != "test":
        out["report"] = f"evaluate.split is {e.split}: the report is about the test worlds"
    return out


def run_pipeline(cfg: dict[str, Any], root: Path, progress: bool = False, stages=STAGES) -> dict[str, Any]:
    """Every stage in order on ``cfg`` (a resolved config dict) with outputs under ``root``, but
    those of :func:`skipped_stages` (each named on stdout). The whole config is validated first:
    a bad value fails before any stage runs."""
    import importlib

    cfg = load_config(cfg)
    paths = Paths({"paths": cfg.paths}, root)
    skip = skipped_stages(cfg)
    metrics: dict[str, Any] = {}
    times: dict[str, float] = {}
    for name in stages:
        if name in skip:
            print(f"[{root}] {name} skipped: {skip[name]}", flush=True)
            continue
        module = importlib.import_module(f"qann_pipeline.stages.{name}")
        t0 = time.perf_counter()
        print(f"[{root}] {name} ...", flush=True)
        metrics[name] = module.run(cfg, paths, progress=progress)
        times[name] = round(time.perf_counter() - t0, 3)
    summary = job_summary(metrics)
    atomic_write_json(Path(root) / "summary.json", summary)
    atomic_write_json(Path(root) / "timings.json", times)  # apart: summary.json is the same on a rerun
    return summary


def _seed_values(stage: dict, *keys: str) -> list[float]:
    """A stage's per-seed figure (``keys`` into each seed's metrics), of the seeds that have it."""
    vals = []
    for m in (stage.get("seeds") or {}).values():
        for k in keys:
            m = m.get(k) if isinstance(m, dict) else None
        if isinstance(m, (int, float)) and not isinstance(m, bool):
            vals.append(float(m))
    return vals


def _seed_mean(stage: dict, *keys: str) -> float | None:
    """The mean over seeds of a stage's per-seed figure (``keys`` into each seed's metrics)."""
    vals = _seed_values(stage, *keys)
    return sum(vals) / len(vals) if vals else None


def t_half_width(vals) -> float | None:
    """The half-width of the 95 % t-interval of the mean of ``vals``; None below two values."""
    from scipy import stats

    x = [float(v) for v in vals if v is not None and math.isfinite(v)]
    if len(x) < 2:
        return None
    mean = sum(x) / len(x)
    sd = math.sqrt(sum((v - mean) ** 2 for v in x) / (len(x) - 1))
    return float(stats.t.ppf(0.975, len(x) - 1) * sd / math.sqrt(len(x)))


# the per-seed training figures of a job: summary key, stage, keys into each seed's metrics
TRAINING = (
    ("qlearn.validation_success", "qlearn", ("greedy_success_rate",)),
    ("qlearn.states_visited_share", "qlearn", ("states_visited_share",)),
    ("qlearn.n_states", "qlearn", ("n_states",)),
    ("ann.hidden_size", "train_ann", ("hidden_size",)),
    ("ann.val_accuracy", "train_ann", ("val_accuracy",)),  # the copy: accuracy on the teacher's labels
    ("retrain.success_before", "retrain_ann", ("before", "success_rate")),
    ("retrain.success_after", "retrain_ann", ("after", "success_rate")),
)


def job_summary(metrics: dict[str, Any]) -> dict[str, Any]:
    """The headline figures of one pipeline run, flat.

    Training figures (:data:`TRAINING`): the mean over training seeds, ``_ci95`` the half-width of
    its 95 % t-interval over them (None with one seed) and ``_n`` the seeds. Per evaluated method:
    success, collision rate, SPL and path ratio, each the mean over seeds of the per-seed figure
    (evaluate's ``value``); ``success_rate_lo/_hi`` and ``spl_lo/_hi``, evaluate's two-level
    bootstrap interval (seeds x worlds); ``success_rate_seed_ci95`` and ``spl_seed_ci95``, the
    t-interval over seeds of evaluate's per-seed figures; ``n_seeds``. ``evaluate.split``: the
    worlds the methods ran on. Then the paired comparisons and the report's verdicts."""
    out: dict[str, Any] = {}
    for key, stage, path in TRAINING:
        vals = _seed_values(metrics.get(stage, {}), *path)
        out[key] = sum(vals) / len(vals) if vals else None
        out[f"{key}_ci95"] = t_half_width(vals)
        out[f"{key}_n"] = len(vals)
    ev = metrics.get("evaluate", {})
    out["seeds"] = len(ev.get("seeds", []))
    out["evaluate.split"] = ev.get("split")
    for m, v in ev.get("methods", {}).items():
        for k in ("success_rate", "collision_rate", "spl", "path_ratio"):
            out[f"{m}.{k}"] = v[k]["value"]
        for k in ("success_rate", "spl"):
            out[f"{m}.{k}_lo"], out[f"{m}.{k}_hi"] = v[k]["ci95"]
            out[f"{m}.{k}_seed_ci95"] = t_half_width((v[k].get("per_seed") or {}).values())
        out[f"{m}.n_seeds"] = v.get("n_seeds")
    for k, p in ev.get("paired", {}).items():
        for fig in ("success_rate_diff", "spl_diff", "path_length_ratio"):
            out[f"{k}.{fig}"] = p[fig]["value"]
            out[f"{k}.{fig}_lo"], out[f"{k}.{fig}_hi"] = p[fig]["ci95"]
        out[f"{k}.both_solved"] = p["both_solved"]
    for claim, v in (metrics.get("report", {}).get("claims") or {}).items():
        out[f"verdict.{claim}"] = v
    return out


# -- the Hydra entry ----------------------------------------------------------------------------


def hydra_sweep(argv: list[str], config_dir: str | Path = "conf") -> int:
    """``qann sweep`` : run Hydra on ``conf/`` with ``argv`` (``-m`` and overrides)."""
    import hydra
    from omegaconf import OmegaConf

    config_dir = Path(config_dir).resolve()
    if not (config_dir / "config.yaml").is_file():
        print(f"error: {config_dir}/config.yaml not found (run from the repository root or pass --config-dir)",
              file=sys.stderr)
        return 2
    args = list(argv)
    if not any(a.startswith("hydra/launcher=") for a in args) and ("-m" in args or "--multirun" in args):
        args.append("hydra/launcher=joblib")

    @hydra.main(version_base=None, config_path=str(config_dir), config_name="config")
    def _job(cfg) -> float | None:
        from hydra.core.hydra_config import HydraConfig

        out = Path(HydraConfig.get().runtime.output_dir)
        data = OmegaConf.to_container(cfg, resolve=True)
        summary = run_pipeline(data, out, progress=False)
        shown = {k: v for k, v in summary.items() if k.startswith("verdict.")} or {
            f"{MAIN}.success_rate": summary.get(f"{MAIN}.success_rate"), "evaluate.split": summary.get("evaluate.split")}
        print(f"[{out}] done: " + ", ".join(f"{k} {v}" for k, v in shown.items()), flush=True)
        return summary.get(f"{MAIN}.success_rate")

    saved = sys.argv
    sys.argv = ["qann-sweep"] + args
    try:
        _job()
    finally:
        sys.argv = saved
    return 0


# -- gathering a multirun ------------------------------------------------------------------------


def _overrides(job: Path) -> dict[str, str]:
    import yaml

    f = job / ".hydra" / "overrides.yaml"
    items = yaml.safe_load(f.read_text()) if f.is_file() else []
    out = {}
    for item in items or []:
        if "=" in item and not item.startswith("hydra"):
            k, v = item.split("=", 1)
            out[k.lstrip("+~")] = v
    return out


def _maybe_number(s: str):
    try:
        f = float(s)
        return int(f) if f.is_integer() and "." not in s else f
    except (TypeError, ValueError):
        return s


def collect(sweep_dir: Path) -> tuple[pd.DataFrame, list[str]]:
    """One row per job folder holding a summary.json: its overrides, then its figures; and the
    swept keys (the union of the jobs' overrides)."""
    rows = []
    keys: dict[str, None] = {}
    for summary in sorted(Path(sweep_dir).glob("**/summary.json")):
        job = summary.parent
        row = {"job": str(job.relative_to(sweep_dir))}
        ov = _overrides(job)
        keys.update(dict.fromkeys(ov))
        row.update({k: _maybe_number(v) for k, v in ov.items()})
        data = json.loads(summary.read_text())
        row.update({k: v for k, v in data.items() if not isinstance(v, dict)})
        rows.append(row)
    if not rows:
        raise FileNotFoundError(f"{sweep_dir}: no job folders with a summary.json (is it a `qann sweep -m` folder?)")
    return pd.DataFrame(rows), list(keys)


class SweepReportError(QannError, ValueError):
    """A sweep report cannot be made as asked (e.g. ``--sort`` names no column of the table)."""


def _is_seed(key: str) -> bool:
    """A key whose values replicate the same setting: the rows aggregate over it."""
    return key in ("seed", "seeds") or key.endswith(".seed")


# A job's own interval columns, by suffix (longest first): the half-width of a t-interval over
# its training seeds, an interval's bounds, the seeds behind a figure. They belong to the column
# without the suffix and are carried into the summary only where a row is one job (n == 1).
OWN_SUFFIXES = ("_seed_ci95", "_ci95", "_lo", "_hi", "_n")


def _own_interval(col: str, cols) -> bool:
    return any(col.endswith(suf) and col[: -len(suf)] in cols for suf in OWN_SUFFIXES)


def _numeric(x: pd.Series) -> bool:
    """Numbers or nothing (a figure that is None in some or all jobs), not strings nor booleans."""
    if pd.api.types.is_bool_dtype(x):
        return False
    if pd.api.types.is_numeric_dtype(x):
        return True
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in x.dropna())


def aggregate(df: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """Per combination of the other keys: the mean, the 95 % t-interval half-width (``_ci95``) and
    n over the jobs of the swept seeds. Where a combination is one job (n == 1, the seeds inside
    the job), its own intervals (:data:`OWN_SUFFIXES`) are kept instead: ``<figure>_ci95`` is then
    the job's t-interval over its training seeds, ``_lo/_hi`` its bootstrap bounds."""
    from scipy import stats

    group = [k for k in keys if not _is_seed(k)]
    cols = [c for c in df.columns if c not in keys and c != "job" and _numeric(df[c])]
    own = [c for c in cols if _own_interval(c, cols)]
    metric_cols = [c for c in cols if c not in own]
    df = df.assign(**{c: pd.to_numeric(df[c], errors="coerce") for c in cols})
    if not group:
        df = df.assign(_all="all")
        group = ["_all"]
    out = []
    for vals, g in df.groupby(group, dropna=False, sort=True):
        vals = vals if isinstance(vals, tuple) else (vals,)
        row = dict(zip(group, vals))
        row["n"] = len(g)
        for c in metric_cols:
            x = g[c].dropna().to_numpy(float)
            row[c] = float(x.mean()) if len(x) else math.nan
            row[f"{c}_ci95"] = float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x))) if len(x) > 1 else math.nan
        for c in own:  # one job: its own interval; several: the t-interval over them stays
            if len(g) == 1:
                row[c] = float(g[c].iloc[0])
            else:
                row.setdefault(c, math.nan)
        out.append(row)
    return pd.DataFrame(out).drop(columns=["_all"], errors="ignore")


# the table's figures, where the jobs have them: the learned methods' success and SPL, the path
# ratios of the paper's claim C2, the supervised copy's accuracy and the table's own success
TABLE = (*(f"{m}.success_rate" for m in LEARNED), *(f"{m}.spl" for m in LEARNED), f"{BASELINE}.path_ratio",
         f"{MAIN}.path_ratio", f"{MAIN}_vs_{BASELINE}.path_length_ratio", "ann.val_accuracy",
         "qlearn.validation_success")
# each swept key's figure: these panels, every method on each
PANELS = ("success_rate", "spl", "path_ratio")


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _cell(row, c: str) -> str:
    """``mean ± ci95`` (over swept seeds, or the job's own t-interval over its training seeds),
    or ``value [lo, hi]`` where the row is one job with the bounds of evaluate's bootstrap."""
    v = row.get(c)
    if not _finite(v):
        return "n/a"
    lo, hi, ci = row.get(f"{c}_lo"), row.get(f"{c}_hi"), row.get(f"{c}_ci95")
    if row.get("n") == 1 and _finite(lo) and _finite(hi):
        return f"{v:.3f} [{lo:.2f}, {hi:.2f}]"
    return f"{v:.3f}" + (f" ± {ci:.3f}" if _finite(ci) else "")


def _yerr(g: pd.DataFrame, c: str):
    """Error bars below and above each row's ``c``: its [lo, hi] where the row is one job with
    bounds, else ± its ``_ci95``; none where neither is known."""
    import numpy as np

    v = g[c].to_numpy(float)
    nan = np.full(len(g), np.nan)
    ci = g[f"{c}_ci95"].to_numpy(float) if f"{c}_ci95" in g else nan
    lo = g[f"{c}_lo"].to_numpy(float) if f"{c}_lo" in g else nan
    hi = g[f"{c}_hi"].to_numpy(float) if f"{c}_hi" in g else nan
    own = (g["n"].to_numpy() == 1) & np.isfinite(lo) & np.isfinite(hi)
    err = np.array([np.where(own, v - lo, ci), np.where(own, hi - v, ci)])
    return np.clip(np.nan_to_num(err, nan=0.0), 0.0, None)


def _save_figure(fig, f: Path) -> Path:
    from .io import atomic_path

    fig.tight_layout()
    with atomic_path(f) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    return f


def _categorical_figures(agg: pd.DataFrame, key: str, others: list[str], methods: list[str], where: str,
                         out: Path) -> list[Path]:
    """``key``'s values as categories, in the order of the table: one tick each (rotated labels),
    every method's success, SPL and path ratio stacked; the copy's accuracy in its own figure."""
    import numpy as np
    from matplotlib.figure import Figure

    order = list(dict.fromkeys(agg[key].astype(str)))
    pos = {v: i for i, v in enumerate(order)}
    combos = list(agg.groupby(others, sort=False)) if others else [((), agg)]
    markers = ("o", "s", "^", "D", "v", "P", "X", "*")
    width = max(7.0, 0.6 * len(order) + 4.0)

    def draw(ax, series: list[tuple[str, str]]):
        # series: (column, colour method); each (series, combination) a little apart on its tick
        k, total = 0, len(series) * len(combos)
        for (c, m) in series:
            for j, (lbl, g) in enumerate(combos):
                k += 1
                if c not in g or g[c].isna().all():
                    continue
                lbl = ", ".join(map(str, lbl if isinstance(lbl, tuple) else (lbl,)))
                x = np.array([pos[v] for v in g[key].astype(str)]) + (k - (total + 1) / 2) * min(0.12, 0.7 / total)
                ax.errorbar(x, g[c].to_numpy(float), yerr=_yerr(g, c), marker=markers[j % len(markers)],
                            linestyle="none", capsize=3, color=color(m),
                            label=label(m) + (f" ({lbl})" if others else ""))
        ax.grid(axis="y", alpha=0.3)

    files = []
    fig = Figure(figsize=(width, 7.5))
    axes = fig.subplots(len(PANELS), 1, sharex=True)
    for ax, metric in zip(axes, PANELS):
        draw(ax, [(f"{m}.{metric}", m) for m in methods])
        ax.set_ylabel(metric)
    axes[0].set_title(f"every method on the {where} worlds, per {key} (mean and 95 % interval)", fontsize=10)
    axes[0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    axes[-1].set_xticks(range(len(order)), order, rotation=40, ha="right", rotation_mode="anchor", fontsize=8)
    axes[-1].set_xlabel(key)
    files.append(_save_figure(fig, out / "figures" / f"sweep_{key.replace('/', '_')}.png"))
    if "ann.val_accuracy" in agg.columns and agg["ann.val_accuracy"].notna().any():
        fig = Figure(figsize=(width, 3.6))
        ax = fig.add_subplot()
        draw(ax, [("ann.val_accuracy", "q_ann")])
        ax.set(ylabel="copy accuracy", xlabel=key)
        ax.set_title(f"supervised Q-ANN: accuracy on the table's labels (validation samples), per {key}", fontsize=9)
        ax.set_xticks(range(len(order)), order, rotation=40, ha="right", rotation_mode="anchor", fontsize=8)
        files.append(_save_figure(fig, out / "figures" / f"sweep_{key.replace('/', '_')}_copy_accuracy.png"))
    return files


def _splits(df: pd.DataFrame) -> list[str]:
    """The worlds the jobs' methods ran on (``evaluate.split``); [] for jobs that predate it."""
    return sorted(df["evaluate.split"].dropna().unique()) if "evaluate.split" in df else []


def _split_text(splits: list[str]) -> str:
    if not splits:
        return "the test worlds (the jobs do not record `evaluate.split`: they predate it)"
    if len(splits) == 1:
        return f"the **{splits[0]}** worlds (`evaluate.split`)"
    return "the " + " or ".join(f"**{s}**" for s in splits) + " worlds, per job (`evaluate.split`)"


def _seeds_text(df: pd.DataFrame) -> str:
    n = sorted({int(x) for x in df["seeds"].dropna()}) if "seeds" in df else []
    if not n:
        return "no evaluated training seeds"
    k = str(n[0]) if len(n) == 1 else f"{n[0]}-{n[-1]}"
    return f"{k} training seed{'' if n == [1] else 's'} per job"


def sweep_report(sweep_dir: str | Path, out_dir: str | Path | None = None, sort: str | None = None) -> dict:
    """sweep.csv, sweep_summary.csv, sweep.md and figures/ in ``out_dir`` (default: the sweep
    folder); the rows in descending order of the column ``sort`` when given (NaN last)."""
    from matplotlib.figure import Figure

    sweep_dir = Path(sweep_dir)
    out = Path(out_dir) if out_dir else sweep_dir
    df, keys = collect(sweep_dir)
    agg = aggregate(df, keys)
    group = [k for k in keys if not _is_seed(k)]
    if sort is not None:
        if sort not in agg.columns:
            raise SweepReportError(f"--sort {sort}: not a column of the sweep's table (columns: "
                                   f"{', '.join(c for c in agg.columns if not c.endswith('_ci95'))})")
        agg = agg.sort_values(sort, ascending=False, na_position="last", kind="stable").reset_index(drop=True)
    atomic_write_text(out / "sweep.csv", df.to_csv(index=False, float_format="%.6g"))
    atomic_write_text(out / "sweep_summary.csv", agg.to_csv(index=False, float_format="%.6g"))
    # the keys that vary make the rows; those the same in every job are said once above the table
    shown = [k for k in group if agg[k].nunique(dropna=False) > 1] or group
    same = ", ".join(f"{k}={agg[k].iloc[0]}" for k in group if k not in shown)
    cols = shown + ["n"] + [c for c in TABLE if c in agg.columns]
    if sort is not None and sort not in cols:
        cols.append(sort)

    def cell(row, c):
        return str(row[c]) if c in group or c == "n" else _cell(row, c)

    splits = _splits(df)
    where = "/".join(splits) or "test"
    md = [f"# Sweep {sweep_dir}", "",
          f"{len(df)} jobs; swept: {', '.join(keys) or 'nothing'}" + (f" (the same in every job: {same})" if same else "")
          + f". The methods were evaluated on {_split_text(splits)}, {_seeds_text(df)}.", "",
          "Rows of several jobs (n > 1, a seed swept): the mean over the jobs ± the 95 % t-interval over them. "
          "Rows of one job (n = 1, the training seeds inside it): the methods' figures with the job's 95 % "
          "interval `[lo, hi]` (two-level bootstrap over its training seeds and worlds), the training figures "
          "(`ann.val_accuracy`: the supervised copy's accuracy on the table's labels; "
          "`qlearn.validation_success`) ± the 95 % t-interval over its training seeds."
          + (f" Rows in descending order of `{sort}`." if sort else ""), "",
          "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, row in agg.iterrows():
        md.append("| " + " | ".join(cell(row, c) for c in cols) + " |")
    for col in [c for c in df.columns if c.startswith("verdict.")]:
        md += ["", f"Verdicts on {col.removeprefix('verdict.')} (per job): " +
               ", ".join(f"{k}: {v}" for k, v in df[col].value_counts().items())]
    figures = []
    methods = [m for m in METHOD_NAMES if f"{m}.success_rate" in agg.columns]
    varying = [k for k in group if agg[k].nunique() > 1]
    for key in varying:
        others = [k for k in varying if k != key]
        if not pd.api.types.is_numeric_dtype(agg[key]):
            figures += _categorical_figures(agg, key, others, methods, where, out)
            continue
        fig = Figure(figsize=(10, 3.8))
        axes = fig.subplots(1, 2)
        for ax, metric in zip(axes, ("success_rate", "path_ratio")):
            # one colour per method, one line style per combination of the other swept keys
            for style, (lbl, g) in zip(("-", "--", ":", "-."), agg.groupby(others) if others else [((), agg)]):
                g = g.sort_values(key)
                lbl = ", ".join(map(str, lbl if isinstance(lbl, tuple) else (lbl,)))
                for m in methods:
                    c = f"{m}.{metric}"
                    if c not in g:
                        continue
                    ax.errorbar(g[key], g[c], yerr=_yerr(g, c), marker="o", capsize=3, linestyle=style,
                                color=color(m), label=label(m) + (f" ({lbl})" if others else ""))
            ax.set(xlabel=key, ylabel=metric, title=f"{metric} vs {key} ({where} worlds)")
        axes[0].legend(fontsize=6)
        figures.append(_save_figure(fig, out / "figures" / f"sweep_{key.replace('/', '_')}.png"))
    if len(varying) == 2 and f"{MAIN}.success_rate" in agg.columns:
        k1, k2 = varying
        piv = agg.pivot_table(index=k1, columns=k2, values=f"{MAIN}.success_rate")
        fig = Figure(figsize=(5.5, 4.2))
        ax = fig.add_subplot()
        im = ax.imshow(piv.to_numpy(float), cmap="viridis", vmin=0, vmax=1, aspect="auto")
        ax.set_xticks(range(len(piv.columns)), [str(c) for c in piv.columns], rotation=40, ha="right",
                      rotation_mode="anchor")
        ax.set_yticks(range(len(piv.index)), [str(i) for i in piv.index])
        ax.set(xlabel=k2, ylabel=k1, title=f"retrained Q-ANN success on the {where} worlds")
        for i in range(piv.shape[0]):
            for j in range(piv.shape[1]):
                ax.text(j, i, f"{piv.iat[i, j]:.2f}", ha="center", va="center", color="white", fontsize=8)
        fig.colorbar(im)
        figures.append(_save_figure(fig, out / "figures" / "sweep_heatmap.png"))
    md += ["", *[f"![{f.stem}](figures/{f.name})" for f in figures], ""]
    atomic_write_text(out / "sweep.md", "\n".join(md))
    return {"jobs": len(df), "keys": keys, "figures": [str(f) for f in figures], "table": agg, "markdown": "\n".join(md)}

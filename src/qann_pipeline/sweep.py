"""Sweeps: the whole pipeline per Hydra multirun job, and the table that gathers the jobs.

``qann sweep -m key=v1,v2 ...`` is a Hydra multirun over ``conf/``: each job runs every stage
in-process (:func:`run_pipeline`) inside its own output folder (``multirun/<date>/<n>/``): the
resolved config (Hydra's ``.hydra/``), the worlds, models, metrics and a ``summary.json``. The
launcher is joblib unless an override picks another (``hydra/launcher=submitit_local``,
``submitit_slurm``, ``ray``).

``qann sweep-report DIR`` reads every job of a multirun folder into one pandas table
(``sweep.csv``), aggregates over seeds (mean, 95 % t-interval, n) into ``sweep_summary.csv`` and
``sweep.md``, and draws figures of the headline metrics against each swept key.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import pandas as pd

from .io import atomic_write_json, atomic_write_text
from .methods import BASELINE, LEARNED, MAIN, METHOD_NAMES, color, label
from .paths import STAGES, Paths
from .settings import load_config


def run_pipeline(cfg: dict[str, Any], root: Path, progress: bool = False, stages=STAGES) -> dict[str, Any]:
    """Every stage in order on ``cfg`` (a resolved config dict) with outputs under ``root``. The
    whole config is validated first: a bad value fails before any stage runs."""
    import importlib

    cfg = load_config(cfg)
    paths = Paths({"paths": cfg.paths}, root)
    metrics: dict[str, Any] = {}
    times: dict[str, float] = {}
    for name in stages:
        module = importlib.import_module(f"qann_pipeline.stages.{name}")
        t0 = time.perf_counter()
        print(f"[{root}] {name} ...", flush=True)
        metrics[name] = module.run(cfg, paths, progress=progress)
        times[name] = round(time.perf_counter() - t0, 3)
    summary = job_summary(metrics)
    atomic_write_json(Path(root) / "summary.json", summary)
    atomic_write_json(Path(root) / "timings.json", times)  # apart: summary.json is the same on a rerun
    return summary


def _seed_mean(stage: dict, *keys: str) -> float | None:
    """The mean over seeds of a stage's per-seed figure (``keys`` into each seed's metrics)."""
    vals = []
    for m in (stage.get("seeds") or {}).values():
        for k in keys:
            m = m.get(k) if isinstance(m, dict) else None
        if isinstance(m, (int, float)):
            vals.append(float(m))
    return sum(vals) / len(vals) if vals else None


def job_summary(metrics: dict[str, Any]) -> dict[str, Any]:
    """The headline figures of one pipeline run, flat (training figures: means over seeds)."""
    out: dict[str, Any] = {}
    q = metrics.get("qlearn", {})
    out["qlearn.validation_success"] = _seed_mean(q, "greedy_success_rate")
    out["qlearn.states_visited_share"] = _seed_mean(q, "states_visited_share")
    out["qlearn.n_states"] = _seed_mean(q, "n_states")
    a = metrics.get("train_ann", {})
    out["ann.hidden_size"] = _seed_mean(a, "hidden_size")
    out["ann.val_accuracy"] = _seed_mean(a, "val_accuracy")
    r = metrics.get("retrain_ann", {})
    out["retrain.success_before"] = _seed_mean(r, "before", "success_rate")
    out["retrain.success_after"] = _seed_mean(r, "after", "success_rate")
    ev = metrics.get("evaluate", {})
    out["seeds"] = len(ev.get("seeds", []))
    for m, v in ev.get("methods", {}).items():
        for k in ("success_rate", "collision_rate", "spl", "path_ratio"):
            out[f"{m}.{k}"] = v[k]["value"]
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
        print(f"[{out}] done: " + ", ".join(f"{k} {v}" for k, v in summary.items() if k.startswith("verdict.")),
              flush=True)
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


def _is_seed(key: str) -> bool:
    return key == "seed" or key.endswith(".seed")


def aggregate(df: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """Mean, 95 % t-interval half-width and n over seeds, per combination of the other keys."""
    from scipy import stats

    group = [k for k in keys if not _is_seed(k)]
    metric_cols = [c for c in df.columns if c not in keys and c != "job" and pd.api.types.is_numeric_dtype(df[c])]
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
        out.append(row)
    return pd.DataFrame(out).drop(columns=["_all"], errors="ignore")


HEADLINE = (*(f"{m}.success_rate" for m in LEARNED), f"{BASELINE}.path_ratio", f"{MAIN}.path_ratio",
            f"{MAIN}_vs_{BASELINE}.path_length_ratio")


def sweep_report(sweep_dir: str | Path, out_dir: str | Path | None = None) -> dict:
    """sweep.csv, sweep_summary.csv, sweep.md and figures/ in ``out_dir`` (default: the sweep folder)."""
    from matplotlib.figure import Figure

    from .io import atomic_path

    sweep_dir = Path(sweep_dir)
    out = Path(out_dir) if out_dir else sweep_dir
    df, keys = collect(sweep_dir)
    agg = aggregate(df, keys)
    atomic_write_text(out / "sweep.csv", df.to_csv(index=False, float_format="%.6g"))
    atomic_write_text(out / "sweep_summary.csv", agg.to_csv(index=False, float_format="%.6g"))
    group = [k for k in keys if not _is_seed(k)]
    cols = group + ["n"] + [c for c in HEADLINE if c in agg.columns]

    def cell(row, c):
        v = row[c]
        if c in group or c == "n":
            return str(v)
        ci = row.get(f"{c}_ci95", math.nan)
        if v is None or (isinstance(v, float) and math.isnan(v)):
            return "n/a"
        return f"{v:.3f}" + ("" if ci is None or math.isnan(ci) else f" ± {ci:.3f}")

    md = [f"# Sweep {sweep_dir}", "", f"{len(df)} jobs; swept: {', '.join(keys) or 'nothing'}; "
          "mean ± 95 % t-interval over seeds where a seed was swept (n per row).", "",
          "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, row in agg.iterrows():
        md.append("| " + " | ".join(cell(row, c) for c in cols) + " |")
    for col in [c for c in df.columns if c.startswith("verdict.")]:
        md += ["", f"Verdicts on {col.removeprefix('verdict.')} (per job): " +
               ", ".join(f"{k}: {v}" for k, v in df[col].value_counts().items())]
    figures = []
    methods = [m for m in METHOD_NAMES if f"{m}.success_rate" in agg.columns]
    for key in [k for k in group if agg[k].nunique() > 1]:
        others = [k for k in group if k != key and agg[k].nunique() > 1]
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
                    x = g[key].astype(str) if not pd.api.types.is_numeric_dtype(g[key]) else g[key]
                    ax.errorbar(x, g[c], yerr=g.get(f"{c}_ci95"), marker="o", capsize=3, linestyle=style,
                                color=color(m), label=label(m) + (f" ({lbl})" if others else ""))
            ax.set(xlabel=key, ylabel=metric, title=f"{metric} vs {key}")
        axes[0].legend(fontsize=6)
        fig.tight_layout()
        f = out / "figures" / f"sweep_{key.replace('/', '_')}.png"
        with atomic_path(f) as tmp:
            fig.savefig(tmp, format="png", dpi=100)
        figures.append(f)
    varying = [k for k in group if agg[k].nunique() > 1]
    if len(varying) == 2 and f"{MAIN}.success_rate" in agg.columns:
        k1, k2 = varying
        piv = agg.pivot_table(index=k1, columns=k2, values=f"{MAIN}.success_rate")
        fig = Figure(figsize=(5.5, 4.2))
        ax = fig.add_subplot()
        im = ax.imshow(piv.to_numpy(float), cmap="viridis", vmin=0, vmax=1, aspect="auto")
        ax.set_xticks(range(len(piv.columns)), [str(c) for c in piv.columns])
        ax.set_yticks(range(len(piv.index)), [str(i) for i in piv.index])
        ax.set(xlabel=k2, ylabel=k1, title="retrained Q-ANN success on unseen worlds")
        for i in range(piv.shape[0]):
            for j in range(piv.shape[1]):
                ax.text(j, i, f"{piv.iat[i, j]:.2f}", ha="center", va="center", color="white", fontsize=8)
        fig.colorbar(im)
        fig.tight_layout()
        f = out / "figures" / "sweep_heatmap.png"
        with atomic_path(f) as tmp:
            fig.savefig(tmp, format="png", dpi=100)
        figures.append(f)
    md += ["", *[f"![{f.stem}](figures/{f.name})" for f in figures], ""]
    atomic_write_text(out / "sweep.md", "\n".join(md))
    return {"jobs": len(df), "keys": keys, "figures": [str(f) for f in figures], "table": agg, "markdown": "\n".join(md)}

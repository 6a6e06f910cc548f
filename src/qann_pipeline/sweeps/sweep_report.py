"""``qann sweep-report DIR``: a multirun's jobs as one table, its summary over seeds, a page and
figures (the study pages under reports/studies/).

:func:`collect` reads every job of a multirun folder into one pandas table (``sweep.csv``);
:func:`aggregate` averages over swept seeds (mean, 95 % t-interval, n; a row of one job keeps the
job's own intervals over its training seeds) into ``sweep_summary.csv``; :func:`sweep_report`
writes ``sweep.md`` (on which worlds the methods ran and on how many seeds; ``sort`` orders its
rows) and figures of the headline metrics against each swept key (a key of strings, such as
``variant``: one tick per value, in the order of the table).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import pandas as pd

from ..core.errors import QannError
from ..core.io import atomic_write_text
from ..evaluation.claims import PILOT_FIGURES
from ..evaluation.methods import BASELINE, LEARNED, MAIN, color, label, ordered

# -- gathering a multirun ------------------------------------------------------------------------


def _overrides(job: Path) -> dict[str, str]:
    import yaml

    f = job / ".hydra" / "overrides.yaml"
    items = yaml.safe_load(f.read_text()) if f.is_file() else []
    out = {}
    for item in items or []:
        if "=" in item and not item.lstrip("+~").startswith(("hydra", "sweep.")):
            k, v = item.split("=", 1)
            out[k.lstrip("+~")] = v
    return out


def _maybe_number(s: str):
    try:
        f = float(s)
        return int(f) if f.is_integer() and "." not in s else f
    except (TypeError, ValueError):
        return s


def flatten(node, prefix: str = "") -> dict[str, object]:
    """A nested config as dotted leaves; list items by index (``quantization.sonar_edges.0``)."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else None
    if items is None:
        return {prefix: node}
    out: dict[str, object] = {}
    for k, v in items:
        out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


# config leaves that say where or how a job ran, not what it computed
NOT_SETTINGS = ("hydra", "paths", "sweep", "jobs")


def job_config(job: Path) -> dict:
    """The job's resolved config (Hydra's ``.hydra/config.yaml``); {} for a folder without one.
    Read once per file version: a page asks for it for the dimensions, the objective and the name."""
    f = Path(job) / ".hydra" / "config.yaml"
    return _read_config(str(f), f.stat().st_mtime_ns) if f.is_file() else {}


@lru_cache(maxsize=4096)
def _read_config(path: str, mtime_ns: int) -> dict:
    import yaml

    return yaml.safe_load(Path(path).read_text()) or {}


def job_settings(job: Path) -> dict[str, object]:
    """:func:`job_config` flattened, without :data:`NOT_SETTINGS`."""
    return {k: v for k, v in flatten(job_config(job)).items() if k.split(".")[0] not in NOT_SETTINGS}


def log_axis(x) -> bool:
    """A numeric axis over decades (every value > 0, max / min >= 20): rates, drawn on a log scale."""
    import numpy as np

    x = np.asarray(x, float)
    return len(x) > 1 and bool((x > 0).all()) and x.max() / x.min() >= 20


def _job_dirs(sweep_dir: Path) -> list[Path]:
    return [f.parent for f in sorted(Path(sweep_dir).glob("**/summary.json"), key=lambda f: _natural(str(f)))]


def _natural(s: str):
    import re

    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", s)]


def collect(sweep_dir: Path) -> tuple[pd.DataFrame, list[str]]:
    """One row per job folder holding a summary.json: its overrides, then its figures; and the
    swept keys (the union of the jobs' overrides)."""
    rows = []
    keys: dict[str, None] = {}
    for summary in (job / "summary.json" for job in _job_dirs(sweep_dir)):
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
    from ..evaluation.metrics import t_half_width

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
            half = t_half_width(x)  # the jobs' figures are finite: summary.json holds no NaN nor infinity
            row[f"{c}_ci95"] = math.nan if half is None else half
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


def _value(v) -> str:
    """A swept key's value as the table shows it: floats to 4 significant digits (Optuna's draws)."""
    return f"{v:.4g}" if isinstance(v, float) and not float(v).is_integer() else str(v)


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
    from ..core.io import atomic_path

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


def _span(keys: list[str]) -> str:
    """Changed leaves as one name: ``reward.w.0``..``reward.w.7`` read ``reward.w.0-7``."""
    import re

    groups: dict[str, list[int]] = {}
    rest = []
    for k in keys:
        m = re.fullmatch(r"(.*)\.(\d+)", k)
        if m:
            groups.setdefault(m.group(1), []).append(int(m.group(2)))
        else:
            rest.append(k)
    parts = rest + [f"{p}.{min(ix)}-{max(ix)}" if len(ix) > 1 else f"{p}.{ix[0]}" for p, ix in groups.items()]
    return ", ".join(sorted(parts))


def point_dimensions(sweep_dir: Path, df: pd.DataFrame, keys: list[str]) -> dict[str, dict]:
    """A study of named points (a swept key ``point/<study>``, conf/point/<study>/): the points
    grouped by what they change from the ``base`` point's resolved config, points whose changed
    leaves overlap in one group (alpha's constant schedule with or without another value), each
    group one dimension: {name: {"key": the leaf plotted, "rows": {point: x value}, "base": the
    base's x, "pure": whether every point changes all of the group's leaves and nothing else, so
    that the base is a point of the same line}}. Points that change ``<section>.name`` (presets)
    group by that leaf. Empty when the sweep has no such key or no ``base`` point."""
    pkeys = [k for k in keys if k.startswith("point/")]
    if len(pkeys) != 1 or "base" not in set(df[pkeys[0]].astype(str)):
        return {}
    key = pkeys[0]
    settings = {str(r[key]): job_settings(Path(sweep_dir) / r["job"]) for _, r in df.iterrows()}
    base = settings.get("base") or {}
    if not base:
        return {}
    changed: dict[str, frozenset] = {}
    for point, cfg in settings.items():
        diff = frozenset(k for k in set(cfg) | set(base) if cfg.get(k) != base.get(k))
        if point != "base" and diff:
            names = [k for k in diff if k.endswith(".name")]
            changed[point] = frozenset(names[:1]) if names else diff
    groups: list[tuple[set, list[str]]] = []  # (leaves, points): merged while they overlap
    for point, leaves in changed.items():
        hit = [g for g in groups if g[0] & leaves]
        merged = (set(leaves).union(*(g[0] for g in hit)), [p for g in hit for p in g[1]] + [point])
        groups = [g for g in groups if not any(g is h for h in hit)] + [merged]
    dims: dict[str, dict] = {}
    for leaves, points in groups:
        ordered = sorted(leaves, key=_natural)
        values = {k: {settings[p].get(k) for p in points} for k in ordered}
        numeric = [k for k in ordered if len(values[k]) > 1 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in values[k])]
        names = [k for k in ordered if k.endswith(".name")]
        leaf = names[0] if names else (numeric[0] if numeric else ordered[0])
        dim = leaf if names else _span(ordered)
        dims[dim] = {"key": leaf, "rows": {p: settings[p].get(leaf) for p in points}, "base": base.get(leaf),
                     "pure": all(changed[p] == frozenset(leaves) for p in points)}
    return dims


def best_row(agg: pd.DataFrame, objective: str):
    """The row of the highest ``objective`` (the first of ties), or None when no row has it."""
    if objective not in agg.columns or agg[objective].isna().all():
        return None
    return agg.loc[agg[objective].astype(float).idxmax()]


def _sweep_setting(sweep_dir: Path, df: pd.DataFrame, key: str) -> set:
    """The values of ``sweep.<key>`` in the jobs' resolved configs."""
    found = {(job_config(Path(sweep_dir) / job).get("sweep") or {}).get(key) for job in df["job"]}
    found.discard(None)
    return found


def _study_name(sweep_dir: Path, df: pd.DataFrame) -> str | None:
    names = _sweep_setting(sweep_dir, df, "name")
    return next(iter(names)) if len(names) == 1 else None


def _objective(sweep_dir: Path, df: pd.DataFrame, default: str) -> str:
    """The jobs' ``sweep.objective`` where they agree on one and it is a column, else ``default``."""
    found = _sweep_setting(sweep_dir, df, "objective")
    if len(found) == 1 and next(iter(found)) in df.columns:
        return next(iter(found))
    return default


def _dimension_figures(agg: pd.DataFrame, key: str, dims: dict[str, dict], methods: list[str], where: str,
                       best, objective: str, out: Path) -> list[Path]:
    """One figure per dimension of a point study: success, SPL and path ratio of every method
    against the changed value (numbers on a numeric axis, else one tick per value), the base
    point hollow, the best point (by ``objective``) starred."""
    import numpy as np
    from matplotlib.figure import Figure

    files = []
    by_point = {str(r[key]): r for _, r in agg.iterrows()}
    for dim, d in dims.items():
        xs_all = [d["base"], *d["rows"].values()]
        numeric = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in xs_all if x is not None)
        with_base = d["pure"] or not numeric
        pts = (["base"] if with_base else []) + list(d["rows"])
        xs = ([d["base"]] if with_base else []) + list(d["rows"].values())
        rows = [by_point[p] for p in pts if p in by_point]
        order = sorted(range(len(rows)), key=lambda i: xs[i]) if numeric else list(range(len(rows)))
        g = pd.DataFrame([rows[i] for i in order]).reset_index(drop=True)
        x = np.array([xs[i] for i in order], float) if numeric else np.arange(len(order))
        names = [pts[i] for i in order]
        base_at = names.index("base") if "base" in names else None
        base_row = by_point.get("base")
        fig = Figure(figsize=(11, 3.6))
        axes = fig.subplots(1, len(PANELS))
        for ax, metric in zip(axes, PANELS):
            for m in methods:
                c = f"{m}.{metric}"
                if c not in g or g[c].isna().all():
                    continue
                y = g[c].to_numpy(float)
                ax.errorbar(x, y, yerr=_yerr(g, c), marker="o", capsize=3, color=color(m), label=label(m))
                if base_at is not None:
                    ax.plot([x[base_at]], [y[base_at]], marker="o", markersize=11, markerfacecolor="none",
                            markeredgecolor="black", linestyle="none")
                elif base_row is not None and _finite(base_row.get(c)):  # the defaults lie on another axis
                    ax.axhline(float(base_row[c]), color=color(m), linestyle="--", linewidth=1)
                if best is not None and c == objective and str(best[key]) in names:
                    at = names.index(str(best[key]))
                    ax.plot([x[at]], [y[at]], marker="*", markersize=15, color="gold", markeredgecolor="black",
                            linestyle="none", label="best point")
            ax.set(xlabel=d["key"], ylabel=metric)
            if numeric and log_axis(x):
                ax.set_xscale("log")
            if not numeric:
                ax.set_xticks(x, [str(xs[i]) for i in order], rotation=30, ha="right", fontsize=8)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=6)
        ref = "black ring: the defaults" if base_at is not None else "dashed: the defaults (off this axis)"
        fig.suptitle(f"{dim} ({where} worlds; {ref}; mean and 95 % interval)", fontsize=10)
        files.append(_save_figure(fig, out / "figures" / f"dim_{dim.replace('/', '_').replace(', ', '+')}.png"))
    return files


def _trial_figures(df: pd.DataFrame, keys: list[str], objective: str, where: str, out: Path) -> list[Path]:
    """A tuning study (Optuna): the objective of each trial in trial order with the best so far,
    and the objective against each tuned key (a dot per trial, error bars: the trial's 95 %
    bootstrap interval over its seeds and worlds), the best trial starred."""
    import numpy as np
    from matplotlib.figure import Figure

    if objective not in df.columns:
        return []
    order = sorted(range(len(df)), key=lambda i: _natural(str(df["job"].iloc[i])))
    d = df.iloc[order].reset_index(drop=True)
    y = d[objective].to_numpy(float)
    best = int(np.nanargmax(y)) if np.isfinite(y).any() else None
    files = []
    fig = Figure(figsize=(7, 3.4))
    ax = fig.add_subplot()
    ax.plot(np.arange(len(y)), y, "o", label="trial")
    ax.plot(np.arange(len(y)), np.fmax.accumulate(np.nan_to_num(y, nan=-np.inf)), "-", label="best so far")
    ax.set(xlabel="trial (job number)", ylabel=objective, title=f"{objective} per trial ({where} worlds)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    files.append(_save_figure(fig, out / "figures" / "trials.png"))
    lo, hi = d.get(f"{objective}_lo"), d.get(f"{objective}_hi")  # the trial's bootstrap interval (seeds x worlds)
    yerr = None if lo is None or hi is None else np.clip(np.nan_to_num(
        np.array([y - lo.to_numpy(float), hi.to_numpy(float) - y]), nan=0.0), 0.0, None)
    cols = min(3, max(1, len(keys)))
    rows = max(1, math.ceil(len(keys) / cols))
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows))
    for k, key in enumerate(keys):
        ax = fig.add_subplot(rows, cols, k + 1)
        x = d[key]
        numeric = pd.api.types.is_numeric_dtype(x)
        cats = list(dict.fromkeys(x.astype(str))) if not numeric else None
        xv = x.to_numpy(float) if numeric else np.array([cats.index(v) for v in x.astype(str)], float)
        ax.errorbar(xv, y, yerr=yerr, fmt="o", capsize=2, color="tab:blue")
        if best is not None:
            ax.plot([xv[best]], [y[best]], marker="*", markersize=15, color="gold", markeredgecolor="black")
        if numeric and log_axis(xv):
            ax.set_xscale("log")
        if cats is not None:
            ax.set_xticks(range(len(cats)), cats, rotation=30, ha="right", fontsize=7)
        ax.set_xlabel(key, fontsize=8)
        ax.set_ylabel(objective, fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{objective} against each tuned key (one dot per trial; star: the best)", fontsize=10)
    files.append(_save_figure(fig, out / "figures" / "trials_by_key.png"))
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


def sweep_report(sweep_dir: str | Path, out_dir: str | Path | None = None, sort: str | None = None,
                 best: str | None = None) -> dict:
    """sweep.csv, sweep_summary.csv, sweep.md and figures/ in ``out_dir`` (default: the sweep
    folder); the rows in descending order of the column ``sort`` when given (NaN last). The best
    point is the row of the highest ``best`` (default: the jobs' ``sweep.objective``, else the
    retrained Q-ANN's SPL), marked in the table and the figures. A study of named points
    (``point/<study>``) gets one figure per dimension it varies (:func:`point_dimensions`)."""
    sweep_dir = Path(sweep_dir)
    out = Path(out_dir) if out_dir else sweep_dir
    t = _read_sweep(sweep_dir, sort, best)
    _write_tables(out, t.df, t.agg)
    md = _page_lines(sweep_dir, t)
    splits = _splits(t.df)
    where = "/".join(splits) or "test"
    methods = ordered(sorted(c[: -len(".success_rate")] for c in t.agg.columns if str(c).endswith(".success_rate")))
    tuning = (sweep_dir / "optimization_results.yaml").is_file()
    figures = _swept_figures(t, methods, tuning, where, out)
    dims = {} if tuning else point_dimensions(sweep_dir, t.df, t.keys)  # trials vary every key at once
    if dims:
        pkey = next(k for k in t.keys if k.startswith("point/"))
        figures += _dimension_figures(t.agg, pkey, dims, methods, where, t.top, t.objective, out)
        md += ["", "Dimensions (what each point changes from `base`, from the jobs' resolved configs): "
               + "; ".join(f"{dim}: " + ", ".join(f"{p} ({v})" for p, v in d["rows"].items())
                           for dim, d in dims.items())]
    md += ["", *[f"![{f.stem}](figures/{f.name})" for f in figures], ""]
    atomic_write_text(out / "sweep.md", "\n".join(md))
    return {"jobs": len(t.df), "keys": t.keys, "figures": [str(f) for f in figures], "table": t.agg,
            "markdown": "\n".join(md), "objective": t.objective,
            "best": None if t.top is None else {k: t.top[k] for k in [*t.group, t.objective]}, "dimensions": dims}


@dataclass(frozen=True)
class _Sweep:
    """A multirun as its page reads it: the jobs (``df``) and the swept keys, the summary in the
    page's row order (``agg``), the keys its rows group by (the swept ones but the seeds), the
    objective, the best row (None where none is marked), the sort column and whether the jobs ran
    on the test worlds only."""

    df: pd.DataFrame
    keys: list[str]
    agg: pd.DataFrame
    group: list[str]
    objective: str
    top: pd.Series | None
    sort: str | None
    on_test: bool


def _read_sweep(sweep_dir: Path, sort: str | None, best: str | None) -> _Sweep:
    """The jobs and their summary, the objective and the best point (none on the test worlds unless
    ``best`` asks: every selection is made on the validation worlds), the rows sorted by ``sort``
    (by default the objective for a tuning study)."""
    df, keys = collect(sweep_dir)
    agg = aggregate(df, keys)
    group = [k for k in keys if not _is_seed(k)]
    objective = best or _objective(sweep_dir, df, f"{MAIN}.spl")
    if best is not None and best not in agg.columns:
        raise SweepReportError(f"--best {best}: not a column of the sweep's table")
    # no best point on the test worlds unless asked: every selection is made on the validation worlds
    on_test = _splits(df) == ["test"]
    top = None if on_test and best is None else best_row(agg, objective)
    if sort is None and (sweep_dir / "optimization_results.yaml").is_file() and objective in agg.columns:
        sort = objective  # a tuning study: the trials from the best down
    if sort is not None:
        if sort not in agg.columns:
            raise SweepReportError(f"--sort {sort}: not a column of the sweep's table (columns: "
                                   f"{', '.join(c for c in agg.columns if not c.endswith('_ci95'))})")
        agg = agg.sort_values(sort, ascending=False, na_position="last", kind="stable").reset_index(drop=True)
    return _Sweep(df, keys, agg, group, objective, top, sort, on_test)


def _write_tables(out: Path, df: pd.DataFrame, agg: pd.DataFrame) -> None:
    """sweep.csv and sweep_summary.csv, after removing this page's figures of an earlier run."""
    for old in (out / "figures").glob("*.png") if (out / "figures").is_dir() else []:
        if old.name.startswith(("sweep_", "dim_", "trials")):  # this page's figures of an earlier run
            old.unlink()
    atomic_write_text(out / "sweep.csv", df.to_csv(index=False, float_format="%.6g"))
    atomic_write_text(out / "sweep_summary.csv", agg.to_csv(index=False, float_format="%.6g"))


def _page_lines(sweep_dir: Path, t: _Sweep) -> list[str]:
    """sweep.md up to its dimensions and figures: what was swept and where the methods ran, how a
    cell reads, the failed jobs, the best point, the table and the jobs' verdicts."""
    # the keys that vary make the rows; those the same in every job are said once above the table
    shown = [k for k in t.group if t.agg[k].nunique(dropna=False) > 1] or t.group
    same = ", ".join(f"{k}={t.agg[k].iloc[0]}" for k in t.group if k not in shown)
    cols = shown + ["n"] + [c for c in TABLE if c in t.agg.columns]
    for c in (t.sort, t.objective):
        if c is not None and c in t.agg.columns and c not in cols:
            cols.append(c)
    splits = _splits(t.df)
    where = "/".join(splits) or "test"
    md = _intro_lines(sweep_dir, t, same, splits) + _failed_lines(sweep_dir)
    if t.on_test and t.top is None:
        md += ["No best point is marked: these are the test worlds, and every choice is made on the validation "
               "worlds (`--best COLUMN` marks one anyway).", ""]
    if t.top is not None:
        md += [f"**Best point** by `{t.objective}` on the {where} worlds: "
               + ", ".join(f"{k}={_value(t.top[k])}" for k in shown) + f": {_cell(t.top, t.objective)}.", ""]
    md += _table_lines(t, shown, cols)
    for col in [c for c in t.df.columns if c.startswith("verdict.")]:
        md += ["", f"Verdicts on {col.removeprefix('verdict.')} (per job): " +
               ", ".join(f"{k}: {v}" for k, v in t.df[col].value_counts().items())]
    return md


def _intro_lines(sweep_dir: Path, t: _Sweep, same: str, splits: list[str]) -> list[str]:
    """The page's title, what was swept (and what is the same in every job), where and on how many
    seeds the methods ran, and how the table's cells read."""
    name = _study_name(sweep_dir, t.df)
    return [f"# Study `{name}` ({sweep_dir})" if name else f"# Sweep {sweep_dir}", "",
            f"{len(t.df)} jobs; swept: {', '.join(t.keys) or 'nothing'}" + (f" (the same in every job: {same})" if same else "")
            + f". The methods were evaluated on {_split_text(splits)}, {_seeds_text(t.df)}.", "",
            "Rows of several jobs (n > 1, a seed swept): the mean over the jobs ± the 95 % t-interval over them. "
            "Rows of one job (n = 1, the training seeds inside it): the methods' figures with the job's 95 % "
            "interval `[lo, hi]` (crossed bootstrap over its training seeds and worlds), the training figures "
            "(`ann.val_accuracy`: the supervised copy's accuracy on the table's labels; "
            "`qlearn.validation_success`) ± the 95 % t-interval over its training seeds."
            + (f" Rows in descending order of `{t.sort}`." if t.sort else ""), ""]


def _failed_lines(sweep_dir: Path) -> list[str]:
    """The jobs that failed (a failed.json and no summary.json), each with its overrides and error."""
    failed = [f for f in sorted(sweep_dir.glob("**/failed.json"), key=lambda f: _natural(str(f)))
              if not (f.parent / "summary.json").is_file()]
    if not failed:
        return []
    return [f"{len(failed)} job(s) failed and are not in the table: " + "; ".join(
        f"{f.parent.relative_to(sweep_dir)} ({' '.join(json.loads(f.read_text()).get('overrides', []))}): "
        f"{json.loads(f.read_text()).get('error')}" for f in failed), ""]


def _table_lines(t: _Sweep, shown: list[str], cols: list[str]) -> list[str]:
    """The summary as a Markdown table, one row per row of ``t.agg``, the best point marked."""
    def cell(row, c):
        if c in t.group or c == "n":
            mark = " **(best)**" if t.top is not None and c == shown[0] and all(row[k] == t.top[k] for k in t.group) else ""
            return _value(row[c]) + mark
        return _cell(row, c)

    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, row in t.agg.iterrows():
        lines.append("| " + " | ".join(cell(row, c) for c in cols) + " |")
    return lines


def _swept_figures(t: _Sweep, methods: list[str], tuning: bool, where: str, out: Path) -> list[Path]:
    """The figures of the swept keys: a tuning study's trials, or one figure per varying key (its
    values as categories, or a numeric axis), and the heatmap of the objective over two keys."""
    figures = []
    varying = [k for k in t.group if t.agg[k].nunique() > 1]
    if tuning:  # Optuna's trials: each a point of its own, no grid to draw lines along
        figures += _trial_figures(t.df, varying, t.objective, where, out)
        varying = []
    for key in varying:
        others = [k for k in varying if k != key]
        if not pd.api.types.is_numeric_dtype(t.agg[key]):
            figures += _categorical_figures(t.agg, key, others, methods, where, out)
            continue
        figures.append(_numeric_figure(t, key, others, methods, where, out))
    heat = t.objective if t.objective in t.agg.columns else f"{MAIN}.success_rate"
    if len(varying) == 2 and heat in t.agg.columns:
        figures.append(_heatmap_figure(t.agg, varying, heat, where, out))
    return figures


def _numeric_figure(t: _Sweep, key: str, others: list[str], methods: list[str], where: str, out: Path) -> Path:
    """A numeric key's figure: each panel's metric against ``key``, one colour per method, one line
    style per combination of the other swept keys, the best point starred."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(13, 3.8))
    axes = fig.subplots(1, len(PANELS))
    for ax, metric in zip(axes, PANELS):
        # one colour per method, one line style per combination of the other swept keys
        for style, (lbl, g) in zip(("-", "--", ":", "-."), t.agg.groupby(others) if others else [((), t.agg)]):
            g = g.sort_values(key)
            lbl = ", ".join(map(str, lbl if isinstance(lbl, tuple) else (lbl,)))
            for m in methods:
                c = f"{m}.{metric}"
                if c not in g:
                    continue
                ax.errorbar(g[key], g[c], yerr=_yerr(g, c), marker="o", capsize=3, linestyle=style,
                            color=color(m), label=label(m) + (f" ({lbl})" if others else ""))
        if t.top is not None and t.objective.endswith(f".{metric}"):
            ax.plot([t.top[key]], [t.top[t.objective]], marker="*", markersize=15, color="gold",
                    markeredgecolor="black", linestyle="none", label=f"best ({t.objective})")
        ax.set(xlabel=key, ylabel=metric, title=f"{metric} vs {key} ({where} worlds)")
    axes[0].legend(fontsize=6)
    return _save_figure(fig, out / "figures" / f"sweep_{key.replace('/', '_')}.png")


def _heatmap_figure(agg: pd.DataFrame, varying: list[str], heat: str, where: str, out: Path) -> Path:
    """The column ``heat`` over the two varying keys, as a heatmap with its values written in."""
    from matplotlib.figure import Figure

    k1, k2 = varying
    piv = agg.pivot_table(index=k1, columns=k2, values=heat)
    fig = Figure(figsize=(5.5, 4.2))
    ax = fig.add_subplot()
    im = ax.imshow(piv.to_numpy(float), cmap="viridis", vmin=0, vmax=1, aspect="auto")
    ax.set_xticks(range(len(piv.columns)), [str(c) for c in piv.columns], rotation=40, ha="right",
                  rotation_mode="anchor")
    ax.set_yticks(range(len(piv.index)), [str(i) for i in piv.index])
    ax.set(xlabel=k2, ylabel=k1, title=f"{heat} on the {where} worlds")
    for i in range(piv.shape[0]):
        for j in range(piv.shape[1]):
            ax.text(j, i, f"{piv.iat[i, j]:.2f}", ha="center", va="center", color="white", fontsize=8)
    fig.colorbar(im)
    return _save_figure(fig, out / "figures" / "sweep_heatmap.png")


# -- the best point as a config file -----------------------------------------------------------


def best_overrides(sweep_dir: str | Path, objective: str | None = None) -> tuple[list[str], str, float]:
    """The overrides of a sweep's best point, the objective and its value: Optuna's
    ``optimization_results.yaml`` where the sweep was a tuning study, else the job of the highest
    ``objective`` (default: the jobs' ``sweep.objective``)."""
    import yaml

    sweep_dir = Path(sweep_dir)
    res = sweep_dir / "optimization_results.yaml"
    if res.is_file() and objective is None:
        data = yaml.safe_load(res.read_text())
        df, _ = collect(sweep_dir)
        obj = _objective(sweep_dir, df, f"{MAIN}.spl")
        return [f"{k}={v}" for k, v in data["best_params"].items()], obj, float(data["best_value"])
    df, _ = collect(sweep_dir)
    obj = objective or _objective(sweep_dir, df, f"{MAIN}.spl")
    if obj not in df.columns or df[obj].isna().all():
        raise SweepReportError(f"{sweep_dir}: no job has {obj}")
    row = df.loc[df[obj].astype(float).idxmax()]
    f = sweep_dir / row["job"] / ".hydra" / "overrides.yaml"
    items = yaml.safe_load(f.read_text()) or []
    keep = [i for i in items if "=" in i and not i.lstrip("+~").startswith(("hydra", "sweep.", "study="))]
    return keep, obj, float(row[obj])


def write_point(overrides: list[str], out: str | Path, comment: str) -> Path:
    """A config file (``# @package _global_``) that applies ``overrides``: group choices
    (``+point/net=128x128``) as defaults entries, keys (``ann.a=3``) as nested values."""
    import yaml

    defaults, values = [], {}
    for item in overrides:
        key, value = item.split("=", 1)
        key = key.lstrip("+~")
        parsed = yaml.safe_load(value)
        if "/" in key:
            defaults.append({f"/{key}": value})
            continue
        node = values
        *parents, leaf = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = parsed
    text = "# @package _global_\n" + "".join(f"# {line}\n" for line in comment.splitlines())
    if defaults:
        text += yaml.safe_dump({"defaults": [*defaults, "_self_"]}, sort_keys=False)
    if values:
        text += yaml.safe_dump(values, sort_keys=False)
    atomic_write_text(Path(out), text)
    return Path(out)


# -- the power analysis's pilot (``qann power``) -------------------------------------------------

PILOT_STAGES = ("qlearn", "export_qtable", "train_ann", "retrain_ann", "ann_only")  # the chain's per-seed cost


def _paired_rows(ep: pd.DataFrame, a: str, b: str, figure: str) -> pd.DataFrame | None:
    """The per-task paired difference of ``figure`` (a - b), joined on seed, world and task."""
    from ..evaluation.metrics import _spl_or_zero

    da, db = ep[ep["method"] == a], ep[ep["method"] == b]
    if da.empty or db.empty:
        return None
    j = da.merge(db, on=["seed", "world", "task"], suffixes=("_a", "_b"), how="inner")
    if figure == "success_rate_diff":
        v = j["success_a"].astype(float) - j["success_b"].astype(float)
    else:
        v = (_spl_or_zero(j["success_a"], j["path_length_a"], j["optimal_length_a"])
             - _spl_or_zero(j["success_b"], j["path_length_b"], j["optimal_length_b"]))
    return pd.DataFrame({"seed": j["seed"], "world": j["world"], "value": v})


def power_analysis(job: str | Path, test_worlds: int, level: float = 0.95, power: float = 0.8) -> dict:
    """The pilot run in folder ``job`` (a finished `qann sweep -m study=pilot` job): per figure of
    :data:`PILOT_FIGURES`, the variance components (:func:`~qann_pipeline.evaluation.metrics.variance_components`),
    the per-seed variance and the between-world floor of a mean over seeds on ``test_worlds`` worlds,
    the seeds that decide it against the claims' band at ``power`` (:func:`~qann_pipeline.evaluation.claims.plan`),
    the pilot's own crossed bootstrap se beside the one the components predict for it
    (:func:`~qann_pipeline.evaluation.metrics.bootstrap_se`), and the chain's wall time per seed on this machine
    (its stages' timings)."""
    job = Path(job)
    ep_file, ep = _pilot_episodes(job)
    seeds = sorted(int(s) for s in ep["seed"].unique() if s >= 0)
    figures = {}
    for key, claim, a, b, fig in PILOT_FIGURES:
        rows = _paired_rows(ep, a, b, fig)
        if rows is None:
            continue
        figures[key] = _pilot_figure(rows, f"{ep_file}: {key}", claim, a, b, fig, test_worlds, level, power)
    times = _stage_times(job)
    per_seed_s = sum(times.values()) / max(1, len(seeds))
    return {"job": str(job), "seeds": seeds, "worlds": int(ep["world"].nunique()), "test_worlds": int(test_worlds),
            "level": level, "power": power, "figures": figures, "stage_wall_s": times,
            "wall_s_per_seed": round(per_seed_s, 2)}


def _pilot_episodes(job: Path) -> tuple[Path, pd.DataFrame]:
    """The pilot job's evaluated episodes (its file and its rows), of one chain."""
    ep_file = job / "reports" / "eval" / "episodes.csv"
    if not ep_file.is_file():
        raise SweepReportError(f"{job}: no reports/eval/episodes.csv: run `qann sweep -m study=pilot` first")
    ep = pd.read_csv(ep_file)
    if "arm" in ep and ep["arm"].nunique() > 1:
        raise SweepReportError(f"{ep_file}: episodes of several arms ({', '.join(map(str, ep['arm'].unique()))}): "
                               "a pilot runs one chain")
    return ep_file, ep


def _pilot_figure(rows: pd.DataFrame, where: str, claim: str, a: str, b: str, fig: str, test_worlds: int,
                  level: float, power: float) -> dict:
    """One paired figure of the pilot (``rows``: its per-task differences): its variance components,
    the planning variances on ``test_worlds`` worlds and the seeds (and worlds) that decide it;
    ``where`` names it in an error."""
    from ..evaluation.claims import DELTA, max_se, plan
    from ..evaluation.metrics import bootstrap_se, seed_world_bootstrap, variance_components

    try:
        comp = variance_components(rows, rows["value"].to_numpy())
    except ValueError as exc:
        raise SweepReportError(f"{where}: {exc}") from None
    delta = DELTA[fig]
    # every seed is scored on the same test worlds: the worlds' share var_world / W stays
    # whatever the number of seeds; the seed and residual shares shrink with the seeds
    per_seed_var = comp["var_seed"] + comp["var_resid"] / test_worlds
    floor = comp["var_world"] / test_worlds
    target = max_se(delta, level, power) ** 2
    boot = seed_world_bootstrap(rows, rows["value"].to_numpy(), n_boot=2000, seed=0)
    s_pilot = comp["n_seeds"]
    min_worlds = math.ceil(comp["var_world"] / target) if comp["var_world"] > 0 else 1
    w2 = max(2 * min_worlds, test_worlds)
    return {
        "claim": claim, "pair": f"{a}_vs_{b}", "figure": fig, "delta": delta, **comp,
        "pilot_boot_se": boot["boot_se"],
        # the pilot's own crossed bootstrap, predicted from the components (it sees (S - 1) / S
        # of the seeds' variance, (W - 1) / W of the worlds' and the residual about three times)
        "predicted_pilot_se": bootstrap_se(comp, s_pilot, comp["n_worlds"]),
        "per_seed_var_test": per_seed_var,
        "world_floor_var_test": floor,
        "seeds_needed": plan(per_seed_var, floor, delta, level, power),
        "min_worlds": min_worlds,
        "worlds_planned": w2,
        "seeds_needed_at_planned_worlds": plan(comp["var_seed"] + comp["var_resid"] / w2, comp["var_world"] / w2,
                                               delta, level, power),
    }


def _stage_times(job: Path) -> dict[str, float]:
    """The wall time [s] of each of the chain's per-seed stages (:data:`PILOT_STAGES`) the job timed
    (in its ``logs/timings/``, or ``reports/timings/`` for a job run before the timings left the
    outputs)."""
    times = {}
    for stage in PILOT_STAGES:
        f = next((d / f"{stage}.json" for d in (job / "logs" / "timings", job / "reports" / "timings")
                  if (d / f"{stage}.json").is_file()), None)
        if f is not None:
            try:
                times[stage] = float(json.loads(f.read_text())["wall_time_s"])
            except (ValueError, KeyError, TypeError) as exc:
                raise SweepReportError(f"{f}: no wall_time_s ({exc})") from None
    return times


def power_page(res: dict) -> str:
    """The pilot's page (reports/studies/power/README.md)."""
    lines = ["# Power analysis: how many seeds decide the claims", "",
             "Generated by `qann power` from the pilot run (`qann sweep -m study=pilot`): the primary arm "
             f"(faithful) on seeds {res['seeds'][0]}-{res['seeds'][-1]} ({len(res['seeds'])} seeds, disjoint from "
             f"every reported set), scored on the {res['worlds']} validation worlds. Method: Colas, Sigaud, Oudeyer "
             "2018 (\"How many random seeds?\"), adapted to the four verdicts (docs/verdicts.md): a figure is "
             "decided when its interval excludes the line or lies inside +- delta; the seeds needed are the fewest "
             f"at which the crossed bootstrap's {100 * res['level']:.0f} % interval decides with "
             f"{100 * res['power']:.0f} % power in the worst case over the true difference, on "
             f"{res['test_worlds']} test worlds.", "",
             "| figure | delta | pilot mean | between-seed var | between-world var | residual var | "
             f"bootstrap se (pilot: measured / predicted) | seeds needed on {res['test_worlds']} worlds | "
             "fewest worlds (any seeds) | seeds needed on the planned worlds | training time then |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for key, f in res["figures"].items():
        n, n2 = f["seeds_needed"], f["seeds_needed_at_planned_worlds"]
        t = "n/a" if n2 is None else f"{n2 * res['wall_s_per_seed'] / 3600:.1f} h"
        lines.append(f"| {key}{' (primary)' if key == PILOT_FIGURES[0][0] else ''} | {f['delta']} | {f['mean']:+.4f} | "
                     f"{f['var_seed']:.5f} | {f['var_world']:.5f} | {f['var_resid']:.5f} | "
                     f"{f['pilot_boot_se']:.4f} / {f['predicted_pilot_se']:.4f} | "
                     f"{n if n else 'none: the worlds limit'} | {f['min_worlds']} | {n2 if n2 else '> 100,000'} "
                     f"({f['worlds_planned']} worlds) | {t} |")
    lines += ["", f"Wall time per seed of the chain ({', '.join(res['stage_wall_s'])}), 2 processes on this "
              f"machine: {res['wall_s_per_seed']:.1f} s (evaluation not counted).", "",
              "Every seed is scored on the same worlds, so the planning variance of a mean over S seeds and W "
              "worlds is var_seed / S + var_world / W + var_resid / (S W): the worlds' share does not shrink with "
              "the seeds. When var_world / W alone is above what a decision allows, no number of seeds decides on "
              "W worlds; the table then gives the fewest worlds that could (with unlimited seeds) and the seeds "
              "needed on twice that many. (The report's crossed bootstrap draws one world resample shared by every "
              "seed and so carries the shared-world term; it counts the residual about three times, mildly "
              "conservative: docs/verdicts.md.) The secondary figures are "
              "sized here at 95 %; the report judges them at Holm's levels, which need more.", ""]
    return "\n".join(lines)


def power_conf(res: dict) -> str:
    """conf/power/default.yaml: the pilot's figures, as the report reads them."""
    import yaml

    body = {"pilot": {"study": "conf/study/pilot.yaml", "seeds": res["seeds"], "split": "validation",
                      "worlds": res["worlds"], "level": res["level"], "power": res["power"],
                      "wall_s_per_seed": res["wall_s_per_seed"]},
            "figures": {k: {kk: (round(v, 6) if isinstance(v, float) else v) for kk, v in f.items()
                            if kk in ("delta", "mean", "var_seed", "var_world", "var_resid", "per_seed_var_test",
                                      "world_floor_var_test", "seeds_needed", "min_worlds", "worlds_planned",
                                      "seeds_needed_at_planned_worlds")}
                        for k, f in res["figures"].items()}}
    head = ("# The power analysis's pilot (written by `qann power multirun/studies/pilot/0 --conf "
            "conf/power/default.yaml`;\n# do not edit by hand). The seed counts in conf/config.yaml were set once "
            "from these figures.\n")
    return head + yaml.safe_dump(body, sort_keys=False)


# -- replication: the verdicts of two runs on disjoint seed sets (``qann replication``) ----------


def run_verdicts(root: str | Path) -> dict:
    """Every verdict of a finished `dvc repro` in folder ``root`` (its reports/): family -> arm ->
    claim -> {verdict, seeds, seeds_needed, tests}, judged as the report judges them (primary arm
    confirmatory, the others exploratory; a degenerate ANN-only arm makes C1's half untestable)."""
    from ..evaluation.claims import family_claims
    from ..evaluation.evaluation import arm_summary

    root = Path(root)
    ev_file = root / "reports" / "metrics" / "evaluate.json"
    if not ev_file.is_file():
        raise SweepReportError(f"{root}: no reports/metrics/evaluate.json: run `dvc repro` there first")
    ev_all = json.loads(ev_file.read_text())
    import yaml

    params = root / "params.yaml"
    pilot = (yaml.safe_load(params.read_text()) or {}).get("power") if params.is_file() else None
    arms = list(ev_all.get("arms") or [None])
    primary = ev_all.get("primary_arm")
    families = {"test": ev_all, **(ev_all.get("families") or {})}
    out = {}
    for fam, fe in families.items():
        out[fam] = {}
        for arm in arms:
            f = root / "reports" / "arms" / str(arm) / "metrics" / "ann_only.json"
            status = json.loads(f.read_text()) if arm is not None and f.is_file() else None
            c = family_claims(arm_summary(fe, arm), arm, primary, fam, status, pilot)
            out[fam][str(arm)] = {k: {"verdict": v["verdict"], "seeds": v["seeds"], "seeds_needed": v["seeds_needed"],
                                      "tests": v["tests"]} for k, v in c.items()}
    return {"seeds": ev_all.get("seeds"), "primary_arm": primary, "verdicts": out}


def replication_page(a: dict, b: dict) -> tuple[str, list[dict]]:
    """The verdicts of run ``a`` beside run ``b`` (:func:`run_verdicts`), family by family: each
    claim's verdict and primary figure on both seed sets, and whether they contradict (one holds
    where the other does not hold or reads no effect, or the reverse)."""
    def fig(c):
        t = c["tests"][0]
        lo, hi = t["ci"]
        if t["value"] is None:
            return "n/a"
        pct = t["figure"] != "path_length_ratio"
        k = 100 if pct else 1
        if lo is None:
            return f"{k * t['value']:+.1f} (not judged)" if pct else f"{t['value']:.3f} (not judged)"
        return f"{k * t['value']:+.1f} [{k * lo:+.1f}, {k * hi:+.1f}]" if pct else f"{t['value']:.3f} [{lo:.3f}, {hi:.3f}]"

    decided = {"holds", "does not hold", "no effect"}
    rows, lines, missing = [], [], []
    sa, sb = a["seeds"], b["seeds"]
    lines += ["# Replication: the verdicts on two disjoint seed sets", "",
              f"Seeds A: {sa}; seeds B: {sb}. Each claim's verdict and its first figure (value [95 % or Holm interval]) "
              "on both sets, per test family and arm. A **contradiction** is a claim decided one way on one set and "
              "another way on the other (holds against does not hold or no effect): it would mean the intervals are "
              "too narrow; \"does not hold\" against \"no effect\" counts as one too. \"not shown\" on either side "
              "is no contradiction: it is a shortfall of data.", ""]
    for fam in a["verdicts"]:
        lines += [f"## {fam}", "", "| arm | claim | verdict A | first figure A | verdict B | first figure B | agree |",
                  "|---|---|---|---|---|---|---|"]
        for arm, cs in a["verdicts"][fam].items():
            for k, ca in cs.items():
                cb = ((b["verdicts"].get(fam) or {}).get(arm) or {}).get(k)
                if cb is None:
                    missing.append(f"{fam} / {arm} / {k}")
                    continue
                va, vb = ca["verdict"], cb["verdict"]
                contra = va in decided and vb in decided and va != vb
                agree = "contradiction" if contra else ("same" if va == vb else "compatible")
                rows.append({"family": fam, "arm": arm, "claim": k, "verdict_a": va, "verdict_b": vb, "agree": agree})
                lines.append(f"| `{arm}` | {k} | {va} | {fig(ca)} | {vb} | {fig(cb)} | {agree} |")
        lines.append("")
    n = sum(r["agree"] == "contradiction" for r in rows)
    lines += [f"{n} contradiction{'s' if n != 1 else ''} in {len(rows)} claim verdicts."
              + (f" Not in run B, so not compared: {', '.join(missing)}." if missing else ""), ""]
    return "\n".join(lines), rows

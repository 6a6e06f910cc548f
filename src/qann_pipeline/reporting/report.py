"""The comparison report: ``reports/report.md`` and ``reports/figures/*.png``, generated from the
pipeline's metrics, curves and trajectories. Nothing in it is written by hand: the verdict on the
paper's claim ("Q-ANN finds shorter paths than Q-learning alone", section VI) is computed from the
paired comparison by :func:`verdict`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd

from ..core.errors import MissingInputError, QannError
from ..core.paths import STAGES
from ..evaluation.methods import BASELINE, BY_NAME, OPTIMAL, color, label, ordered

PACKAGES = ("numpy", "pymunk", "gymnasium", "torch", "stable-baselines3", "hydra-core", "dvc", "pandas", "matplotlib")
HEADLINE = {"success": "success_rate", "spl": "spl", "path_ratio": "path_ratio"}  # headline key: metric



# the committed study pages (reports/studies/<name>/, conf/study/<name>.yaml), as the report lists them
STUDIES = (
    ("qann", "the Q-ANN's readings of the paper (training set, trainer, inputs, retraining signal and exploration): "
             "30 named variants (`variant=`)"),
    ("quantization", "the state's levels: presets, the sonar edge, the goal-distance and bearing edges"),
    ("hidden", "eq. (1)'s a over 1..10 with each trainer"),
    ("reward", "eq. (4)-(5): the sonar weights' scale, w8, w9, the time cost, the terminal terms"),
    ("rates", "alpha's schedule and floor, gamma, the rates of eq. (6), eq. (7) and retraining"),
    ("tune_qann", "Optuna (TPE) over the Q-ANN's free parameters, validation SPL"),
    ("tune_dqn", "Optuna (TPE) over DQN's, the same trials and seeds"),
    ("tuned", "both tuned configs on the test worlds beside the defaults"),
    ("tune_faithful", "Optuna over the faithful arm's open values (its column of docs/arms.md), validation success"),
)
# the study pages that are not sweeps (a module of their own: `python -m qann_pipeline.evaluation.<module>`)
PAGES = (
    ("readings", "eq. (6)-(7)'s readings (output rule x per-sample or batch steps x input scaling) by copy accuracy "
                 "(`python -m qann_pipeline.evaluation.readings`)"),
    ("weak_copies", "why the supervised copies are weak on most seeds: measurements and one-change interventions "
                    "(`python -m qann_pipeline.evaluation.copy_diagnosis`)"),
)

def _fmt(m: dict | None, pct: bool = False, digits: int = 3) -> str:
    if not m or m.get("value") is None:
        return "n/a"
    v, (lo, hi) = m["value"], m["ci95"]
    if pct:
        return f"{100 * v:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]" if lo is not None else f"{100 * v:.1f} %"
    return f"{v:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]" if lo is not None else f"{v:.{digits}f}"


def summary_table(ev: dict) -> str:
    lines = ["| method | success | collision | time-out | SPL | path ratio (successes) | episodes |",
             "|---|---|---|---|---|---|---|"]
    for m, v in ev["methods"].items():
        lines.append(f"| {label(m)} | {_fmt(v['success_rate'], True)} | {_fmt(v['collision_rate'], True)} | "
                     f"{_fmt(v['timeout_rate'], True)} | {_fmt(v['spl'])} | {_fmt(v['path_ratio'])} "
                     f"(n = {v['path_ratio'].get('n', 0)}) | {v['n_episodes']} |")
    return "\n".join(lines)


def paired_table(ev: dict) -> str:
    lines = ["| comparison (a vs b) | success difference | SPL difference | tasks both solved | path ratio a/b | "
             "a shorter on |", "|---|---|---|---|---|---|"]
    for key, p in ev.get("paired", {}).items():
        a, b = key.split("_vs_")
        lines.append(f"| {label(a)} vs {label(b)} | {_fmt(p['success_rate_diff'], True)} | {_fmt(p['spl_diff'])} | "
                     f"{p['both_solved']} of {p['tasks']} | {_fmt(p['path_length_ratio'])} | "
                     f"{_fmt(p['a_shorter_share'], True)} |")
    return "\n".join(lines)


def _versions() -> dict[str, str]:
    out = {}
    for p in PACKAGES:
        try:
            out[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            out[p] = "not installed"
    return out


def _save(fig, path: Path) -> None:
    from ..core.io import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)


def trajectory_figure(world, traj: pd.DataFrame, task: int, title: str, path: Path) -> None:
    """The manner of the paper's Fig. 4 and 5: one world, every method's path, the optimal path,
    start and goal."""
    from matplotlib.figure import Figure

    from ..envs.render import draw_world

    fig = Figure(figsize=(6.4, 6.0))
    ax = fig.add_axes([0.08, 0.08, 0.62, 0.84])
    draw_world(ax, world, show_tasks=False)
    t = world.tasks[task]
    for m in (OPTIMAL.name, *ordered(sorted(set(traj["method"]) - {OPTIMAL.name}))):
        d = traj[(traj["method"] == m) & (traj["task"] == task)].sort_values("step")
        if d.empty:
            continue
        ax.plot(d["x"], d["y"], "--" if m == "optimal" else "-", color=color(m), lw=2.2 if m == "optimal" else 1.4,
                label=label(m), alpha=0.9)
        if m != "optimal":
            ax.plot(d["x"].iloc[-1], d["y"].iloc[-1], "x", color=color(m), ms=6)
    ax.plot(*t.start, "o", color="black", ms=7, label="start")
    ax.plot(*t.goal, "*", color="#2ca02c", ms=15, label="goal")
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    _save(fig, path)


def _by_seed(path: Path):
    """(seed, rows) of a per-seed curve CSV, or nothing when it is absent."""
    if not Path(path).is_file():
        return []
    c = pd.read_csv(path)
    return list(c.groupby("seed")) if "seed" in c.columns else [(0, c)]


def curves_figure(paths, path: Path) -> None:
    """Each learner's training curve, one line per training seed."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 7.5))
    axes = fig.subplots(2, 2)
    panels = [
        (axes[0, 0], paths.qlearn_greedy, "episode", "success_rate", color("q_only"),
         "Q-learning: greedy table on the validation tasks", "episode"),
        (axes[0, 1], paths.train_ann_curve, "epoch", "val_accuracy", color("q_ann"),
         "Q-ANN supervised: accuracy on the validation samples", "epoch"),
        (axes[1, 0], paths.retrain_ann_evals, "episode", "success_rate", color("q_ann_retrained"),
         "Q-ANN retraining: validation success", "retraining episode"),
        (axes[1, 1], paths.train_dqn_curve, "timestep", "success_rate", color("dqn"),
         "DQN: greedy validation evaluations", "env step"),
    ]
    for ax, f, x, y, col, title, xlabel in panels:
        for k, (_seed, c) in enumerate(_by_seed(f)):
            if y in c and c[y].notna().any():
                ax.plot(c[x], c[y], "o-", ms=3, lw=1, color=col, alpha=0.7, label="one line per seed" if k == 0 else None)
        ax.set(title=title, xlabel=xlabel, ylim=(0, 1))
        ax.title.set_fontsize(9)
        if ax.lines:
            ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, path)


def learning_speed(paths, grid_points: int = 60) -> pd.DataFrame:
    """Validation success against env steps for every learner, each seed's curve interpolated
    onto one grid (held flat after its last evaluation), then the mean and a 95 % t-interval
    over seeds. Q-learning: the greedy table's evaluations; Q-ANN: the supervised network at its
    table's step count, then along retraining; ANN-only and DQN: their own evaluations."""
    from ..evaluation.metrics import t_half_width

    curves: dict[str, dict[int, tuple[np.ndarray, np.ndarray]]] = {}
    steps_at: dict[int, pd.DataFrame] = {}
    for s, c in _by_seed(paths.qlearn_curve):
        steps_at[s] = pd.DataFrame({"episode": c["episode"] + 1, "steps": c["steps"].cumsum()})
    for s, g in _by_seed(paths.qlearn_greedy):
        if s in steps_at:
            x = np.interp(g["episode"], steps_at[s]["episode"], steps_at[s]["steps"])
            curves.setdefault("q_only", {})[s] = (x, g["success_rate"].to_numpy(float))
    for s, g in _by_seed(paths.retrain_ann_evals):
        if s in steps_at and "steps" in g:
            base = float(steps_at[s]["steps"].iloc[-1])
            curves.setdefault("q_ann_retrained", {})[s] = (base + g["steps"].to_numpy(float), g["success_rate"].to_numpy(float))
    for s, g in _by_seed(paths.ann_only_evals):
        curves.setdefault("ann_only", {})[s] = (g["steps"].to_numpy(float), g["success_rate"].to_numpy(float))
    for s, g in _by_seed(paths.train_dqn_curve):
        g = g.dropna(subset=["success_rate"])
        if len(g):
            curves.setdefault("dqn", {})[s] = (g["timestep"].to_numpy(float), g["success_rate"].to_numpy(float))
    rows = []
    for m, per in curves.items():
        top = max(float(x.max()) for x, _ in per.values())
        grid = np.linspace(0.0, top, grid_points)
        ys = np.array([np.where(grid < x.min(), np.nan, np.interp(grid, x, y)) for x, y in per.values()])
        for k, g in enumerate(grid):
            col = ys[:, k][~np.isnan(ys[:, k])]
            if not len(col):
                continue
            half = t_half_width(col)
            half = 0.0 if half is None else half  # one seed: no band
            rows.append({"method": m, "steps": float(g), "mean": float(col.mean()), "lo": float(col.mean() - half),
                         "hi": float(col.mean() + half), "seeds": int(len(col))})
    return pd.DataFrame(rows, columns=["method", "steps", "mean", "lo", "hi", "seeds"])


def learning_speed_figure(speed: pd.DataFrame, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 4.5))
    ax = fig.add_subplot()
    for m, g in speed.groupby("method", sort=False):
        ax.plot(g["steps"], g["mean"], color=color(m), label=label(m))
        ax.fill_between(g["steps"], g["lo"], g["hi"], color=color(m), alpha=0.2)
    ax.set(xlabel="env steps of training", ylabel="validation success", ylim=(0, 1),
           title="Learning speed: mean over seeds, 95 % t-interval")
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, path)


def summary_figure(ev: dict, path: Path) -> None:
    from matplotlib.figure import Figure

    methods = list(ev["methods"])
    fig = Figure(figsize=(10, 3.8))
    axes = fig.subplots(1, 3)
    for ax, key, title in zip(axes, ("success_rate", "spl", "path_ratio"), ("success rate", "SPL", "path ratio (successes)")):
        vals, los, his = [], [], []
        for m in methods:
            v = ev["methods"][m][key]
            val = v["value"] if v["value"] is not None else np.nan
            lo, hi = (v["ci95"] if v["ci95"][0] is not None else (val, val))
            vals.append(val)
            los.append(val - lo)
            his.append(hi - val)
        ax.bar(range(len(methods)), vals, yerr=[los, his], color=[color(m) for m in methods], capsize=3, alpha=0.85)
        for i, m in enumerate(methods):  # each training seed's figure as a dot
            per = [p for p in (ev["methods"][m][key].get("per_seed") or {}).values() if p is not None]
            ax.plot([i] * len(per), per, "o", color="black", ms=3, alpha=0.7)
        ax.set_xticks(range(len(methods)), [label(m) for m in methods], rotation=40, ha="right", fontsize=7)
        ax.set_title(title + " (95 % CI, seeds x worlds)", fontsize=9)
    fig.tight_layout()
    _save(fig, path)


def per_seed_table(ev: dict) -> str:
    """Success and SPL of every learned method per training seed."""
    seeds = [str(s) for s in ev.get("seeds", [])]
    learned = [m for m in ev["methods"] if m in BY_NAME and BY_NAME[m].artefact is not None]
    if not seeds or not learned:
        return ""
    lines = ["| method | " + " | ".join(f"seed {s}" for s in seeds) + " |", "|---|" + "---|" * len(seeds)]
    for m in learned:
        sr, spl = ev["methods"][m]["success_rate"]["per_seed"], ev["methods"][m]["spl"]["per_seed"]
        cells = [f"{100 * sr[s]:.1f} % / {spl[s]:.3f}" if sr.get(s) is not None else "n/a" for s in seeds]
        lines.append(f"| {label(m)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def robustness_table(ev: dict) -> str:
    """Success and collision rate per method (rows) and sensor condition (columns)."""
    rob = ev.get("robustness") or {}
    if len(rob) < 2:
        return ""
    conds = list(rob)
    lines = ["| method | " + " | ".join("nominal" if c == "none" else c for c in conds) + " |",
             "|---|" + "---|" * len(conds)]
    for m in rob[conds[0]]:
        cells = []
        for c in conds:
            v = rob[c].get(m)
            cells.append("n/a" if v is None else f"{_fmt(v['success_rate'], True)} / {_fmt(v['collision_rate'], True)}")
        lines.append(f"| {label(m)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def robustness_figure(ev: dict, path: Path) -> None:
    from matplotlib.figure import Figure

    rob = ev["robustness"]
    conds = list(rob)
    fig = Figure(figsize=(11, 3.8))
    axes = fig.subplots(1, 2)
    x = np.arange(len(conds))
    methods = list(rob[conds[0]])
    width = 0.8 / max(len(methods), 1)
    for ax, key, title in zip(axes, ("success_rate", "collision_rate"), ("success rate", "collision rate")):
        for j, m in enumerate(methods):
            vals = [rob[c][m][key] for c in conds]
            v = np.array([d["value"] for d in vals], dtype=float)
            lo = np.array([d["ci95"][0] if d["ci95"][0] is not None else d["value"] for d in vals], dtype=float)
            hi = np.array([d["ci95"][1] if d["ci95"][1] is not None else d["value"] for d in vals], dtype=float)
            ax.bar(x + (j - (len(methods) - 1) / 2) * width, v, width, yerr=[v - lo, hi - v], color=color(m),
                   label=label(m), capsize=2)
        ax.set_xticks(x, ["nominal" if c == "none" else c for c in conds], fontsize=8)
        ax.set(ylim=(0, 1), title=f"{title} under sensor perturbations (95 % CI over worlds)")
    axes[0].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    _save(fig, path)


class ReportError(QannError, ValueError):
    """A metrics file the report needs is unreadable; the message names it."""


def _read(path: Path) -> dict:
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ReportError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None


def headline(ev: dict, claims: dict) -> dict[str, dict]:
    """Per method: success, SPL, path ratio (means over seeds); the paper's method also carries
    the claims' verdicts. What `dvc metrics show` prints, one row per method."""
    from ..evaluation.methods import MAIN

    out = {}
    for m, v in ev["methods"].items():
        out[m] = {k: (None if v[metric]["value"] is None else round(v[metric]["value"], 4)) for k, metric in HEADLINE.items()}
        if m == MAIN:
            out[m].update({k: c["verdict"] for k, c in claims.items()})
    return out


def _seeds_table(metrics: dict, rows: list[tuple[str, str, callable]]) -> str:
    """One row per (label, stage, figure of a seed's metrics), one column per training seed."""
    seeds = [str(s) for s in metrics["evaluate"].get("seeds", [])]
    lines = ["| | " + " | ".join(f"seed {s}" for s in seeds) + " |", "|---|" + "---|" * len(seeds)]
    for text, stage, fig in rows:
        per = metrics.get(stage, {}).get("seeds") or {}
        cells = []
        for s in seeds:
            try:
                cells.append(fig(per[s]))
            except (KeyError, TypeError):
                cells.append("n/a")
        lines.append(f"| {text} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _pct(x) -> str:
    return "n/a" if x is None else f"{100 * x:.0f} %"


ARM_ABOUT = {
    "paper_literal": "every choice as printed, the paper's own numbers",
    "faithful": "the paper's rules as printed (eq. 7 winner-only, no exploration in retraining, no terminal reward "
                "terms), the values it leaves open chosen on the validation worlds",
    "beyond": "the best Q-ANN-family variant on validation, anything allowed (LVQ1, exploration, shaped terminal terms)",
}


def _arm_config(cfg, data, arm: str | None):
    """The PipelineConfig of arm ``arm`` (the base config when None)."""
    from ..core.arms import apply_arm
    from ..core.config import to_dict
    from ..pipeline.settings import load_config

    if arm is None:
        return cfg
    return load_config(apply_arm(data if isinstance(data, dict) else to_dict(cfg), arm))


def _ann_only_status(m: dict) -> str | None:
    """The ANN-only arm's overall status in its stage's metrics (learned / degenerate), if any."""
    from ..evaluation.claims import ann_only_state

    return ann_only_state(m)[0] if m and ("status" in m or "overall" in m) else None


def build_report(cfg, paths, n_trajectory_figures: int = 3) -> dict:
    """Write the report, its figures, the learning-speed curves and the headline metrics;
    returns the claims' verdicts (of the primary arm, with every arm's under ``arms``).
    ``cfg``: a composed config mapping or a PipelineConfig. With the paper's arms
    (:mod:`qann_pipeline.core.arms`), one section per arm, the primary one first, each with its own
    claims and its departures from the paper; the shared methods (DQN, the references) appear in
    each arm's tables beside that arm's methods."""
    from ..pipeline.settings import load_config

    data = cfg
    cfg = load_config(cfg)
    inp = _read_inputs(paths)
    parts = {arm: _arm_part(arm, cfg, data, inp, paths, n_trajectory_figures) for arm in inp.arms}
    verdicts = {arm: part.verdicts for arm, part in parts.items()}
    fam_verdicts: dict[str, dict] = {}
    for arm, part in parts.items():
        for f, v in part.fam_verdicts.items():
            fam_verdicts.setdefault(f, {})[arm] = v
    statuses = {arm: part.status for arm, part in parts.items()}
    lines = _verdict_lines(cfg, paths, inp, verdicts, fam_verdicts) + _overview_lines(inp, verdicts, statuses)
    for arm in inp.arms:
        lines += parts[arm].lines
    lines += _studies_lines(paths) + _setup_lines(cfg, paths, inp)
    _write_outputs(paths, [part.speed for part in parts.values()], {arm: part.head for arm, part in parts.items()},
                   lines)
    main = verdicts[inp.arms[0]]
    out = {"report": str(paths.report), "claims": {k: c["verdict"] for k, c in main.items()},
           "figures": [str(f) for part in parts.values() for f in part.figs]}
    if inp.arms != [None]:
        out["primary_arm"] = inp.primary
        out["arms"] = {a: {k: c["verdict"] for k, c in v.items()} for a, v in verdicts.items()}
    if fam_verdicts:
        out["families"] = {f: {str(a): {k: c["verdict"] for k, c in v.items()} for a, v in fv.items()}
                           for f, fv in fam_verdicts.items()}
    return out


@dataclass(frozen=True)
class _Inputs:
    """What the report reads once for every arm: the shared stages' metrics (``evaluate``'s among
    them), the arms (the primary one first; ``[None]`` without arms), the trajectories, and the
    other families' episodes, the tasks' difficulty and the test split's episodes (those three
    only where the families and the difficulty are there)."""

    shared: dict
    ev_all: dict
    arms: list
    primary: str | None
    traj: pd.DataFrame
    fam_episodes: dict
    difficulty: pd.DataFrame | None
    test_episodes: pd.DataFrame | None


def _read_inputs(paths) -> _Inputs:
    """The report's shared inputs; a missing evaluation or trajectories file is a MissingInputError."""
    from ..core.paths import ARM_STAGES

    shared = {s: _read(paths.metrics_file(s)) for s in STAGES if s not in ("report", *ARM_STAGES)}
    ev_all = shared["evaluate"]
    if not ev_all:
        raise MissingInputError(paths.metrics_file("evaluate"), "no evaluation")
    if not paths.trajectories.is_file():
        raise MissingInputError(paths.trajectories, "no trajectories")
    arms = list(ev_all["arms"]) if "arms" in ev_all else [None]
    primary = ev_all.get("primary_arm") if arms != [None] else None
    if primary in arms:
        arms = [primary] + [a for a in arms if a != primary]
    traj = pd.read_csv(paths.trajectories)
    fam_episodes = {f: pd.read_csv(paths.families / f / "episodes.csv") for f in (ev_all.get("families") or {})
                    if (paths.families / f / "episodes.csv").is_file()}
    difficulty = (pd.read_csv(paths.families / "difficulty.csv") if (paths.families / "difficulty.csv").is_file()
                  else None)
    test_episodes = pd.read_csv(paths.episodes) if difficulty is not None and fam_episodes else None
    return _Inputs(shared, ev_all, arms, primary, traj, fam_episodes, difficulty, test_episodes)


@dataclass(frozen=True)
class _ArmPart:
    """One chain's share of the report: its section's lines and trajectory figures, its claims'
    verdicts on the test split and on each other family, its ANN-only status, its learning-speed
    rows (with the arm's column) and its headline rows."""

    lines: list[str]
    figs: list[Path]
    verdicts: dict
    fam_verdicts: dict
    status: str | None
    speed: pd.DataFrame
    head: dict


def _arm_part(arm, cfg, data, inp: _Inputs, paths, n_trajectory_figures: int) -> _ArmPart:
    """Judge one chain's claims and write its section (figures included), in the order the
    report has always drawn them."""
    from ..core.arms import departures
    from ..core.paths import ARM_STAGES
    from ..evaluation.claims import family_claims
    from ..evaluation.evaluation import arm_summary

    p = paths if arm is None else paths.arm(arm)
    metrics = {**inp.shared, **{s: _read(p.metrics_file(s)) for s in ARM_STAGES}}
    ev = arm_summary(inp.ev_all, arm)
    status = _ann_only_status(metrics.get("ann_only") or {})
    verdicts = family_claims(ev, arm, inp.primary, "test", metrics.get("ann_only"), cfg.power)
    fam_ev = {f: arm_summary(fe, arm) for f, fe in (inp.ev_all.get("families") or {}).items()}
    fam_verdicts = {f: family_claims(fe, arm, inp.primary, f, metrics.get("ann_only"), cfg.power)
                    for f, fe in fam_ev.items()}
    traj = inp.traj
    tr = traj if arm is None or "arm" not in traj else traj[traj["arm"].isin([arm, "all"])]
    figures = paths.figures if arm is None else paths.figures / arm
    speed = learning_speed(p)
    a_cfg = _arm_config(cfg, data, arm)
    lines, traj_figs = _arm_section(arm, inp.primary, a_cfg, ev, metrics, p, paths, tr, figures, speed, verdicts,
                                    status, departures(a_cfg), n_trajectory_figures)
    lines += family_lines(arm, fam_ev, inp.fam_episodes, inp.test_episodes, inp.difficulty, figures, paths)
    return _ArmPart(lines, traj_figs, verdicts, fam_verdicts, status,
                    speed if arm is None else speed.assign(arm=arm), headline(ev, verdicts))


def _verdict_lines(cfg, paths, inp: _Inputs, verdicts: dict, fam_verdicts: dict) -> list[str]:
    """The report's title, the primary comparison, the verdict tables (the test split, then each
    other family), the rule and what the power analysis's pilot says of the seeds."""
    from ..evaluation.claims import RULE, primary_line

    arms, primary, ev_all = inp.arms, inp.primary, inp.ev_all
    lines = [
        "# Q-ANN reproduction: report",
        "",
        f"Generated by `dvc repro` (stage `report`) from the metrics in `{paths.cfg.metrics}/`"
        + ("" if arms == [None] else f" and `{paths.cfg.arm_reports}/`") + "; do not edit by hand.",
        "Paper: Xiao, Liao, Zhou, \"Mobile Robot Path Planning Based on Q-ANN\".",
        "",
    ]
    first_line = primary_line(verdicts[arms[0]])
    if first_line:
        lines += [f"**Primary comparison** (arm `{arms[0]}`): {first_line}.", ""]
    lines += ["## Verdicts", "", "On the random-box test worlds (the test split):", "",
              verdict_table(arms, primary, verdicts), ""]
    for f, fv in fam_verdicts.items():
        fe = ev_all["families"][f]
        lines += [f"On the {f} family ({fe.get('worlds')} worlds never trained or selected on: "
                  f"{FAMILY_ABOUT.get(f, f)}; the same statistics):", "", verdict_table(arms, primary, fv), ""]
    lines += [f"Rule: {RULE}.", "", *pilot_lines(cfg.power, len(ev_all.get("seeds", [])), paths), ""]
    return lines


def _overview_lines(inp: _Inputs, verdicts: dict, statuses: dict) -> list[str]:
    """The arms and their table (with arms), then the evaluation's context: its seeds and worlds."""
    from ..evaluation.claims import context_lines
    from ..evaluation.evaluation import arm_summary

    arms, primary, ev_all = inp.arms, inp.primary, inp.ev_all
    seeds = ev_all.get("seeds", [])
    first = arm_summary(ev_all, primary)
    n_worlds = first["methods"][next(iter(first["methods"]))]["n_worlds"]
    lines = []
    if arms != [None]:
        lines += ["## The paper's claims, arm by arm", "",
                  f"Each arm is a full chain (its own Q-learning, export, supervised training, retraining and ANN-only "
                  f"comparator) on the same tasks; **`{primary}` is the primary arm**. The arms:", ""]
        lines += [f"- `{a}`{' (primary)' if a == primary else ''}: {ARM_ABOUT.get(a, 'a user-defined arm')}."
                  for a in arms]
        lines += ["", _arms_table(arms, primary, ev_all, verdicts, statuses), ""]
    lines += [*context_lines(first), "",
              f"{len(seeds)} training seeds ({', '.join(map(str, seeds))}) x {n_worlds} test "
              "worlds; every selection (kept table, early stopping, checkpoints, kept weights) was made on the "
              "validation worlds.", ""]
    return lines


def _studies_lines(paths) -> list[str]:
    """The list of the committed study pages, linked from the report."""
    import os

    lines = ["## Studies", "", "Sweeps of the free parameters on the validation worlds (training seeds 0-2; "
             "`qann sweep -m study=NAME`, then `qann sweep-report multirun/studies/NAME --out reports/studies/NAME`), "
             "committed in the repository:", ""]
    studies = Path(os.path.relpath(paths.reports / "studies", paths.report.parent))
    lines += [f"- [{name}]({(studies / name).as_posix()}/): {what}" for name, what in STUDIES + PAGES]
    return lines


def _setup_lines(cfg, paths, inp: _Inputs) -> list[str]:
    """The report's set-up: the worlds, the key settings, where the wall times are, the package versions."""
    arms = inp.arms
    lines = ["", "## Set-up", ""]
    gw = inp.shared["generate_worlds"]
    if gw:
        lines += [f"- Worlds: {gw['train']['worlds']} training worlds ({gw['train']['tasks']} tasks), "
                  f"{gw['validation']['worlds']} validation worlds ({gw['validation']['tasks']} tasks), "
                  f"{gw['test']['worlds']} test worlds ({gw['test']['tasks']} tasks), seed {gw.get('seed')}; "
                  f"{100 * gw['test'].get('blocked_share', 0):.0f} % of test tasks have no straight path."]
    lines += [f"- `seeds`: {list(cfg.seeds)}",
              f"- `env.sonar (model, cone_deg, noise_std)`: {[cfg.env.sonar.model, cfg.env.sonar.cone_deg, cfg.env.sonar.noise_std]}",
              f"- `dqn (total_timesteps, net_arch)`: {[cfg.dqn.total_timesteps, (cfg.dqn.hyperparams.get('policy_kwargs') or {}).get('net_arch')]}",
              f"- `evaluate.max_steps`: {cfg.evaluate.max_steps}"]
    lines += ["", f"Stage wall times: in `{paths.cfg.timings}/`"
              + ("" if arms == [None] else f" (each arm's in `{paths.cfg.timings}/arms/<arm>/`)")
              + ", local logs of the run that wrote them: not DVC outputs and not committed, so that an identical"
              " rerun changes no tracked byte.", "",
              "Package versions: " + ", ".join(f"{k} {v}" for k, v in _versions().items()), ""]
    return lines


def _write_outputs(paths, speeds: list[pd.DataFrame], heads: dict, lines: list[str]) -> None:
    """Write the learning-speed curves, the headline metrics (one folder per arm) and the report."""
    from ..core.io import atomic_write_csv, atomic_write_dir, atomic_write_json, atomic_write_text

    atomic_write_csv(paths.learning_speed, pd.concat(speeds, ignore_index=True) if speeds else pd.DataFrame())

    def fill_headline(tmp: Path) -> None:
        for arm, rows in heads.items():
            folder = tmp if arm is None else tmp / arm
            folder.mkdir(parents=True, exist_ok=True)
            for m, row in rows.items():
                atomic_write_json(folder / f"{m}.json", row)

    atomic_write_dir(paths.headline, fill_headline)
    atomic_write_text(paths.report, "\n".join(lines))

FAMILY_ABOUT = {"structured": "rooms with doors, serpentine corridors, U-shaped traps, walls between start and goal, "
                              "and the example ROS office map"}
DIFFICULTY_BINS = 4  # quantile bins of each difficulty metric in the difficulty figure
DIFFICULTY_METHODS = ("q_only", "q_ann_retrained", "ann_only", "dqn", "bug2", "straight_to_goal")


def kind_table(ep: pd.DataFrame) -> str:
    """Success per world kind (rows: methods; each cell the mean over seeds of the per-seed success
    on that kind's tasks, and the tasks)."""
    from ..worlds import family_kind

    ep = ep.assign(kind=[family_kind(w) for w in ep["world"]])
    kinds = sorted(ep["kind"].unique())
    lines = ["| method | " + " | ".join(kinds) + " |", "|---|" + "---|" * len(kinds)]
    for m in ordered(sorted(set(ep["method"]))):
        d = ep[ep["method"] == m]
        cells = []
        for k in kinds:
            dk = d[d["kind"] == k]
            per = dk.groupby("seed")["success"].mean()
            cells.append(f"{100 * per.mean():.0f} % ({dk.groupby('seed').size().iloc[0]})" if len(per) else "n/a")
        lines.append(f"| {label(m)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def difficulty_figure(ep: pd.DataFrame, difficulty: pd.DataFrame, path: Path) -> pd.DataFrame:
    """Each method's success against each BARN difficulty metric (quantile bins over every test
    task of every family), one panel per metric; returns the plotted table."""
    from matplotlib.figure import Figure

    from ..worlds.difficulty import METRICS

    j = ep.merge(difficulty, on=["family", "world", "task"], how="inner")
    rows = []
    for metric in METRICS:
        # quarters by rank over the tasks (ties split by task order, so each quarter holds a quarter
        # of the tasks even where many share a value, as tortuosity 1 does)
        order = difficulty.sort_values([metric, "family", "world", "task"], kind="mergesort").reset_index(drop=True)
        order["bin"] = (np.arange(len(order)) * DIFFICULTY_BINS // max(1, len(order))).astype(int)
        jb = j.merge(order[["family", "world", "task", "bin"]], on=["family", "world", "task"], how="inner")
        for m in [m for m in DIFFICULTY_METHODS if m in set(jb["method"])]:
            for k in range(DIFFICULTY_BINS):
                d = jb[(jb["method"] == m) & (jb["bin"] == k)]
                if len(d):
                    rows.append({"metric": metric, "method": m, "bin": k, "lo": float(d[metric].min()),
                                 "hi": float(d[metric].max()), "center": float(d[metric].median()),
                                 "success": float(d["success"].mean()), "episodes": int(len(d))})
    table = pd.DataFrame(rows)
    fig = Figure(figsize=(15, 3.7))
    for i, metric in enumerate(METRICS):
        ax = fig.add_subplot(1, len(METRICS), i + 1)
        for m in DIFFICULTY_METHODS:
            d = table[(table["metric"] == metric) & (table["method"] == m)] if len(table) else table
            if len(d):
                ax.plot(d["bin"] + 1, d["success"], "o-", color=color(m), label=label(m), lw=1.4, ms=3)
        q = table[table["metric"] == metric].groupby("bin")[["lo", "hi"]].agg({"lo": "min", "hi": "max"}) \
            if len(table) else pd.DataFrame()
        ax.set_xticks([k + 1 for k in q.index], [f"{r.lo:.3g}-\n{r.hi:.3g}" for r in q.itertuples()], fontsize=7)
        ax.set_title(metric.replace("_", " "), fontsize=9)
        ax.set_ylim(-0.02, 1.02)
        ax.tick_params(labelsize=8)
        if i == 0:
            ax.set_ylabel("success rate")
    fig.axes[-1].legend(fontsize=7, loc="upper right")
    fig.suptitle("Success against difficulty (BARN metrics): each quarter of the test tasks of both families by "
                 "rank, its range below", fontsize=10)
    fig.tight_layout()
    _save(fig, path)
    return table


def family_lines(arm, fam_ev: dict, fam_episodes: dict, test_episodes, difficulty, figures: Path, paths) -> list[str]:
    """The report's lines on the other test families for one arm: every method's table, success
    per world kind, and success against difficulty (both families; ``test_episodes``: the test
    split's, read once by the caller)."""
    import os

    if not fam_ev:
        return []
    h = "##" if arm is None else "###"
    lines = []
    for f, fe in fam_ev.items():
        lines += [f"{h} The {f} family: every method", "",
                  f"{fe.get('worlds')} worlds never trained or selected on ({FAMILY_ABOUT.get(f, f)}), the same "
                  "methods, seeds and statistics as the test split.", "", summary_table(fe), ""]
        rob = robustness_table(fe)
        if rob:
            lines += [f"Robustness on the {f} family: the test split's sensor perturbations on these tasks (cells: "
                      "success / collisions, 95 % intervals over seeds x worlds).", "", rob, ""]
        ep = fam_episodes.get(f)
        if ep is not None:
            if "arm" in ep:
                ep = ep[ep["arm"].isin([arm, "all"])] if arm is not None else ep
            lines += ["Success per world kind (mean over seeds; tasks per seed in brackets):", "", kind_table(ep), ""]
    if difficulty is not None and fam_episodes and test_episodes is not None:
        test = test_episodes.assign(family="test")
        if "arm" in test and arm is not None:
            test = test[test["arm"].isin([arm, "all"])]
        parts = [test]
        for f, ep in fam_episodes.items():
            if "arm" in ep and arm is not None:
                ep = ep[ep["arm"].isin([arm, "all"])]
            parts.append(ep.assign(family=f))
        table = difficulty_figure(pd.concat(parts, ignore_index=True), difficulty, figures / "difficulty.png")
        link = Path(os.path.relpath(figures / "difficulty.png", paths.report.parent)).as_posix()
        lines += [f"![success against difficulty]({link})", "",
                  "Difficulty per test task after BARN (Perille, Truong, Xiao, Stone 2020): the mean distance to the "
                  "closest obstacle along the optimal path, average visibility and characteristic dimension (the "
                  "narrowest passage) there, dispersion (openings around it) and the optimal path's tortuosity "
                  f"(its length over the straight line); {len(difficulty)} tasks "
                  f"({', '.join(f'{k} {v}' for k, v in difficulty['family'].value_counts().items())}). Success per "
                  f"quarter of each metric: {_difficulty_summary(table)}.", ""]
    return lines


def _difficulty_summary(table: pd.DataFrame) -> str:
    """Per method: success in the easiest and the hardest quarter of tortuosity, in words."""
    if table.empty:
        return "n/a"
    t = table[table["metric"] == "tortuosity"]
    parts = []
    for m in [m for m in DIFFICULTY_METHODS if m in set(t["method"])]:
        d = t[t["method"] == m].sort_values("bin")
        parts.append(f"{label(m)} {100 * d['success'].iloc[0]:.0f} % on the least tortuous quarter, "
                     f"{100 * d['success'].iloc[-1]:.0f} % on the most")
    return "; ".join(parts)


def pilot_lines(power: dict, n_seeds: int, paths) -> list[str]:
    """What the power analysis's pilot (``power``: conf/power/, written by `qann power`) says of
    the seeds: the variance components of the primary comparison and the seeds that decide it."""
    import os

    from ..evaluation.claims import PILOT_FIGURES

    figs, pilot = (power or {}).get("figures") or {}, (power or {}).get("pilot") or {}
    f = figs.get(PILOT_FIGURES[0][0])
    if not f:
        return ["No power analysis in conf/power/: run `qann sweep -m study=pilot`, then `qann power`."]
    page = Path(os.path.relpath(paths.reports / "studies" / "power", paths.report.parent)).as_posix()
    ps = pilot.get("seeds") or []
    n, per = f.get("seeds_needed"), pilot.get("wall_s_per_seed")
    n2, w2 = f.get("seeds_needed_at_planned_worlds"), f.get("worlds_planned")
    if n:
        need = f"needs about {n} seeds" + (f" (about {n * per / 3600:.1f} h of the arm's training here)" if per else "")
    else:
        need = (f"needs more worlds than the test split's: with every seed on the same worlds the worlds' share of "
                f"the variance stays whatever the seeds, and it alone is too wide below {f.get('min_worlds')} worlds; "
                f"on {w2} worlds it would take about {n2} seeds"
                + (f" ({n2 * per / 3600:.1f} h of the arm's training here, before evaluating)" if n2 and per else ""))
    return [f"Seeds: {n_seeds} per learner, set once from the power analysis's pilot ([page]({page}/); "
            f"`conf/power/default.yaml`): the primary arm on seeds {ps[0] if ps else '?'}-{ps[-1] if ps else '?'}, "
            f"validation worlds. Its primary comparison's paired success difference has between-seed variance "
            f"{f['var_seed']:.4f}, between-world {f['var_world']:.4f} and residual {f['var_resid']:.4f}; deciding it "
            f"against +-{100 * f['delta']:.0f} points at {100 * pilot.get('power', 0.8):.0f} % power {need}. The "
            "seed count fits the time budget instead, so a claim left not shown is a measured shortfall of data, "
            "not a sign of no effect."]


def verdict_table(arms, primary, verdicts) -> str:
    """One row per arm, claim and figure: the figure's role and level, value and interval at that
    level, its verdict, the claim's verdict, the seeds used and, for a claim not shown, the seeds
    a decision would need."""
    lines = ["| arm | claim | verdict | figure | role (level) | value [interval] | figure's verdict | seeds | "
             "seeds needed |", "|---|---|---|---|---|---|---|---|---|"]
    for a in arms:
        name = "(one chain)" if a is None else f"`{a}`" + (" (primary)" if a == primary else "")
        for k, c in verdicts[a].items():
            for i, t in enumerate(c.get("tests", [])):
                lo, hi = t["ci"]
                pct = t["figure"] != "path_length_ratio"
                if t["value"] is None:
                    val = "n/a"
                elif pct:
                    val = f"{100 * t['value']:+.1f} pts" + (f" [{100 * lo:+.1f}, {100 * hi:+.1f}]" if lo is not None else "")
                else:
                    val = f"{t['value']:.3f}" + (f" [{lo:.3f}, {hi:.3f}]" if lo is not None else "")
                need = t["seeds_needed"] if t["verdict"] == "not shown" else ""
                if t["verdict"] == "not shown" and need is None:
                    need = "unknown"
                role = f"{t['role']} ({100 * t['level']:.4g} %)"
                if t.get("not_judged"):
                    val, need, role = f"{val}; not judged: {t['not_judged']}", "n/a", "not judged"
                elif t["verdict"] == "not shown" and t["seeds_needed"] is None:
                    need = t.get("why_no_seeds") or "unknown"
                first = i == 0
                lines.append(f"| {name if first else ''} | {k if first else ''} | {('**' + c['verdict'] + '**') if first else ''} "
                             f"| {t['text']} | {role} | {val} | {t['verdict']} | "
                             f"{c['seeds'] if first else ''} | {need} |")
            if k == "C1" and (c.get("halves") or {}).get("ann_only") == "untestable":
                lines.append("| | | | vs ANN-only | | | untestable (ANN-only degenerate) | | |")
    return "\n".join(lines)


def _arms_table(arms, primary, ev_all, verdicts, statuses) -> str:
    """One row per arm: its claims' verdicts, the ANN-only status, the three Q-ANN-family methods' success."""
    from ..evaluation.evaluation import arm_summary

    lines = ["| arm | C1 | C2 | C3 | ANN-only | Q-only success | Q-ANN (supervised) | Q-ANN (retrained) | ANN-only success |",
             "|---|---|---|---|---|---|---|---|---|"]
    for a in arms:
        ev = arm_summary(ev_all, a)
        m = ev["methods"]
        st = statuses[a] or "n/a"
        v = verdicts[a]
        cell = lambda k, m=m: _fmt(m[k]["success_rate"], True) if k in m else "n/a"  # noqa: E731
        lines.append(f"| `{a}`{' (primary)' if a == primary else ''} | {v['C1']['verdict']} | {v['C2']['verdict']} | "
                     f"{v['C3']['verdict']} | {st} | {cell('q_only')} | {cell('q_ann')} | {cell('q_ann_retrained')} | "
                     f"{cell('ann_only')} |")
    return "\n".join(lines)


def _arm_section(arm, primary, cfg, ev, metrics, p, paths, traj, figures, speed, verdicts, status, deps,
                 n_trajectory_figures) -> tuple[list[str], list[Path]]:
    """The report's lines about one chain (an arm, or the one chain of a config without arms)."""
    import os

    from ..evaluation.claims import claim_lines

    fig_link = Path(os.path.relpath(figures, paths.report.parent))
    summary_figure(ev, figures / "summary.png")
    curves_figure(p, figures / "learning_curves.png")
    learning_speed_figure(speed, figures / "learning_speed.png")
    traj_figs = _trajectory_figures(traj, paths, figures, n_trajectory_figures)
    h = "##" if arm is None else "###"
    lines = _arm_heading(arm, primary, deps)
    lines += [f"{h} The paper's claims" + ("" if arm is None else f" in arm `{arm}`"), "", *claim_lines(ev, verdicts), ""]
    if status is not None:
        am = metrics.get("ann_only") or {}
        lines += [f"ANN-only status: **{status}**" + (f" ({am['status_text']})" if am.get("status_text") else "") + ".", ""]
    lines += _test_world_lines(h, ev, fig_link)
    lines += [f"{h} Learning speed", "", "Validation success against env steps of training, every learner on one "
              "axis (Q-ANN: the supervised network at its table's step count, then along retraining).", "",
              f"![learning speed]({fig_link / 'learning_speed.png'})", ""]
    lines += _robustness_lines(h, ev, figures, fig_link)
    lines += [f"{h} Trajectories", "", "In the manner of the paper's Fig. 4 and 5: one test world, each method's path "
              "(a cross marks where it ended), the optimal path, start and goal.", ""]
    lines += [f"![{f.stem}]({fig_link / f.name})" for f in traj_figs]
    lines += _training_lines(h, metrics, fig_link)
    lines += _config_lines(h, arm, cfg)
    return lines, traj_figs


def _trajectory_figures(traj: pd.DataFrame, paths, figures: Path, n_trajectory_figures: int) -> list[Path]:
    """The trajectory figures of the first ``n_trajectory_figures`` test worlds of ``traj`` (those
    whose world file is there), each on the task with the longest optimal path."""
    from ..worlds import load_world

    traj_figs = []
    for name in list(dict.fromkeys(traj["world"]))[:n_trajectory_figures]:
        wpath = paths.test_worlds / f"{name}.json"
        if not wpath.is_file():
            continue
        world = load_world(wpath, check_reachable=False)
        d = traj[traj["world"] == name]
        # the task with the longest optimal path shows the most
        opt = d[d["method"] == "optimal"].groupby("task").apply(
            lambda g: float(np.hypot(np.diff(g["x"]), np.diff(g["y"])).sum()), include_groups=False)
        task = int(opt.idxmax()) if len(opt) else 0
        f = figures / f"trajectories_{name}.png"
        trajectory_figure(world, d, task, f"test {name}, task {task} (first training seed)", f)
        traj_figs.append(f)
    return traj_figs


def _arm_heading(arm, primary, deps) -> list[str]:
    """An arm's heading, what it is and its departures from the paper (nothing without arms)."""
    if arm is None:
        return []
    lines = [f"## Arm `{arm}`{' (primary)' if arm == primary else ''}", "", f"{ARM_ABOUT.get(arm, 'A user-defined arm')}.", ""]
    if deps["beyond"]:
        lines += ["Beyond the paper's rules:", ""] + [f"- {d}" for d in deps["beyond"]] + [""]
    if deps["readings"]:
        lines += ["Values the paper leaves open or only supposes, set otherwise here:", ""] + \
            [f"- {d}" for d in deps["readings"]] + [""]
    if not deps["beyond"] and not deps["readings"]:
        lines += ["Every choice as printed.", ""]
    return lines


def _test_world_lines(h: str, ev: dict, fig_link: Path) -> list[str]:
    """Every method on the test worlds: the summary table and how to read it, Q-learning's unvisited
    states, the summary figure, the per-seed table and the paired comparisons."""
    lines = [f"{h} Test worlds: every method", "", summary_table(ev), "",
             "Each figure is the mean over training seeds of the per-seed figure; intervals: crossed "
             "bootstrap over seeds and worlds (one world resample shared by every seed; Agarwal et al. 2021, Owen 2007). SPL: success weighted by optimal / "
             "actual path length (Anderson et al. 2018). Path ratio: path length over the optimal (planner, robot "
             "radius inflated) on successful episodes. The references (straight-to-goal, Bug2, random) are not "
             "trained: one seed."]
    if BASELINE in ev["methods"] and "unvisited_share" in ev["methods"][BASELINE]:
        u = ev.get("unvisited_tasks", {})
        lines += ["", f"Q-learning only spent {100 * ev['methods'][BASELINE]['unvisited_share']:.1f} % of its steps "
                      f"in states its table never visited; {u.get('episodes', 0)} of its test episodes met one (C3's "
                      "tasks)."]
    lines += ["", f"![summary]({fig_link / 'summary.png'})", "", "Per training seed (success / SPL):", "",
              per_seed_table(ev), "", f"{h} Paired comparisons", "", paired_table(ev), ""]
    return lines


def _robustness_lines(h: str, ev: dict, figures: Path, fig_link: Path) -> list[str]:
    """The sensor perturbations' table and figure (drawn here), where the evaluation has them."""
    rob_table = robustness_table(ev)
    if not rob_table:
        return []
    robustness_figure(ev, figures / "robustness.png")
    return [f"{h} Robustness: sensor perturbations", "",
            "Every method again on the same test tasks with the sonar readings perturbed (Gaussian noise "
            "of the given standard deviation [m], or each reading lost, reading max range, with the given "
            "probability); the controllers are the same, trained on the nominal sensor. Cells: success / "
            "collisions, 95 % intervals over seeds x worlds.", "", rob_table, "",
            f"![robustness]({fig_link / 'robustness.png'})", ""]


def _training_lines(h: str, metrics: dict, fig_link: Path) -> list[str]:
    """The training curves' figure and every learner's training figures per seed."""
    return ["", f"{h} Training", "", f"![learning curves]({fig_link / 'learning_curves.png'})", "",
            _seeds_table(metrics, [
                ("Q-learning: env steps", "qlearn", lambda m: f"{m['steps']:,}"),
                ("Q-learning: kept episode", "qlearn", lambda m: str(m["kept_episode"])),
                ("Q-learning: kept table, validation success", "qlearn", lambda m: _pct(m["greedy_success_rate"])),
                ("Q-learning: kept table, training success", "qlearn", lambda m: _pct(m["train_greedy_success_rate"])),
                ("Q-ANN: validation accuracy (teacher's labels)", "train_ann", lambda m: f"{m['val_accuracy']:.3f}"),
                ("Q-ANN: epochs (best)", "train_ann", lambda m: f"{m['epochs_run']} ({m['best_epoch']})"),
                ("retraining: validation success before -> kept", "retrain_ann",
                 lambda m: f"{_pct(m['before']['success_rate'])} -> {_pct(m['after']['success_rate'])}"),
                ("retraining: kept episode", "retrain_ann", lambda m: str(m["kept_episode"])),
                ("ANN-only: env steps", "ann_only", lambda m: f"{m['steps']:,}"),
                ("ANN-only: validation success start -> kept", "ann_only",
                 lambda m: f"{_pct(m['before']['success_rate'])} -> {_pct(m['after']['success_rate'])}"),
                ("DQN: kept step (validation success)", "train_dqn",
                 lambda m: f"{m['kept_timestep']:,} ({_pct(m['kept_eval_success_rate'])})"),
            ]), ""]


def _config_lines(h: str, arm, cfg) -> list[str]:
    """The chain's key settings, one line each."""
    key = {
        "quantization": cfg.quantization.name,
        "reward.w": list(cfg.reward.w),
        "reward.collision / goal / time_cost": [cfg.reward.collision, cfg.reward.goal, cfg.reward.time_cost],
        "qlearning (gamma, episodes per world, max steps)": [cfg.qlearning.gamma, cfg.qlearning.episodes,
                                                             cfg.qlearning.max_steps],
        "qlearning.epsilon (start, end, decay_share)": [cfg.qlearning.epsilon.start, cfg.qlearning.epsilon.end,
                                                        cfg.qlearning.epsilon.decay_share],
        "ann (a, trainer, steps, lr_hidden, lr_kohonen)": [cfg.ann.a, cfg.ann.trainer, cfg.ann.steps, cfg.ann.lr_hidden,
                                                           cfg.ann.lr_kohonen],
        "ann (samples, labels, targets, input_scaling, output_rule, class_weights, dagger rounds)": [
            cfg.ann.samples, cfg.ann.labels, cfg.ann.targets, cfg.ann.input_scaling, cfg.ann.output_rule,
            cfg.ann.class_weights, cfg.ann.dagger.rounds],
        "retrain (episodes, lr, hidden, signal, epsilon)": [cfg.retrain.episodes, cfg.retrain.lr, cfg.retrain.hidden,
                                                            cfg.retrain.signal, cfg.retrain.epsilon],
    }
    lines = [f"{h} Configuration" + ("" if arm is None else f" of arm `{arm}`"), ""]
    lines += [f"- `{k}`: {v}" for k, v in key.items()] + [""]
    return lines

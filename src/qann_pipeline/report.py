"""The comparison report: ``reports/report.md`` and ``reports/figures/*.png``, generated from the
pipeline's metrics, curves and trajectories. Nothing in it is written by hand: the verdict on the
paper's claim ("Q-ANN finds shorter paths than Q-learning alone", section VI) is computed from the
paired comparison by :func:`verdict`.
"""

from __future__ import annotations

import json
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd

from .errors import MissingInputError, QannError
from .methods import BASELINE, METHOD_NAMES, OPTIMAL, color, label
from .paths import STAGES

PACKAGES = ("numpy", "pymunk", "gymnasium", "torch", "stable-baselines3", "hydra-core", "dvc", "pandas", "matplotlib")
HEADLINE = {"success": "success_rate", "spl": "spl", "path_ratio": "path_ratio"}  # headline key: metric


def verdict(pair: dict | None, name: str = "Q-ANN") -> tuple[str, str]:
    """``holds`` / ``does not hold`` / ``not shown`` for "``name`` finds shorter paths than
    Q-learning alone", from the paired path-length difference (``name`` - Q-only) on the tasks
    both solved: its 95 % interval wholly below 0, wholly above 0, or containing 0."""
    if not pair or pair.get("both_solved", 0) == 0 or pair["path_length_diff_m"]["value"] is None:
        return "not shown", (f"The claim that {name} finds shorter paths than Q-learning alone is **not shown**: "
                             "no unseen task was solved by both methods.")
    d = pair["path_length_diff_m"]
    lo, hi = d["ci95"]
    n = pair["both_solved"]
    ratio = pair["path_length_ratio"]["value"]
    if lo is None or hi is None:
        return "not shown", (f"The claim that {name} finds shorter paths than Q-learning alone is **not shown**: on "
                             f"the {n} unseen tasks both solved its path is {d['value']:+.2f} m against Q-learning "
                             "alone, with no interval.")
    figures = (f"on the {n} unseen tasks both solved, {name}'s path is {d['value']:+.2f} m "
               f"(95 % CI {lo:+.2f} to {hi:+.2f} m; ratio {ratio:.3f}) against Q-learning alone")
    if hi < 0:
        return "holds", f"The claim that {name} finds shorter paths than Q-learning alone **holds** here: {figures}."
    if lo > 0:
        return "does not hold", (f"The claim that {name} finds shorter paths than Q-learning alone **does not hold** "
                                 f"here: {figures}.")
    return "not shown", (f"The claim that {name} finds shorter paths than Q-learning alone is **not shown**: "
                         f"{figures}; the interval contains 0.")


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
    lines = ["| comparison | tasks both solved | path difference [m] | path ratio | shorter on | success difference |",
             "|---|---|---|---|---|---|"]
    for key, p in ev.get("paired", {}).items():
        a = key.removesuffix(f"_vs_{BASELINE}")
        lines.append(f"| {label(a)} vs Q-learning only | {p['both_solved']} of {p['tasks']} | "
                     f"{_fmt(p['path_length_diff_m'], digits=2)} | {_fmt(p['path_length_ratio'])} | "
                     f"{_fmt(p['a_shorter_share'], True)} | {_fmt(p['success_rate_diff'], True)} |")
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
    from .io import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)


def trajectory_figure(world, traj: pd.DataFrame, task: int, title: str, path: Path) -> None:
    """The manner of the paper's Fig. 4 and 5: one world, every method's path, the optimal path,
    start and goal."""
    from matplotlib.figure import Figure

    from .render import draw_world

    fig = Figure(figsize=(6.4, 6.0))
    ax = fig.add_axes([0.08, 0.08, 0.62, 0.84])
    draw_world(ax, world, show_tasks=False)
    t = world.tasks[task]
    for m in (OPTIMAL.name, *METHOD_NAMES):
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


def curves_figure(paths, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 7.5))
    axes = fig.subplots(2, 2)
    ax = axes[0, 0]
    f = paths.qlearn_curve
    if f.is_file():
        c = pd.read_csv(f)
        w = max(1, len(c) // 50)
        ax.plot(c["episode"], c["success"].rolling(w, min_periods=1).mean(), label=f"training episodes (mean of {w})",
                color="#999999")
    f = paths.qlearn_greedy
    if f.is_file():
        g = pd.read_csv(f)
        ax.plot(g["episode"], g["success_rate"], "o-", label="greedy table, success", color="#d62728")
        ax.plot(g["episode"], g["timeout_rate"], "s--", label="greedy table, time-outs", color="#d62728", alpha=0.5)
    ax.set(title="Q-learning (training tasks)", xlabel="episode", ylabel="rate", ylim=(0, 1))
    ax.legend(fontsize=7)
    ax = axes[0, 1]
    f = paths.train_ann_curve
    if f.is_file():
        c = pd.read_csv(f)
        ax.plot(c["epoch"], c["train_accuracy"], label="train")
        if c["val_accuracy"].notna().any():
            ax.plot(c["epoch"], c["val_accuracy"], label="held-out states")
    ax.set(title="Q-ANN supervised training", xlabel="epoch", ylabel="accuracy")
    ax.legend(fontsize=7)
    ax = axes[1, 0]
    f = paths.retrain_ann_evals
    if f.is_file():
        c = pd.read_csv(f)
        ax.plot(c["episode"], c["success_rate"], "o-", label="success")
        ax.plot(c["episode"], c["collision_rate"], "s--", label="collisions")
        ax.plot(c["episode"], c["timeout_rate"], "^:", label="time-outs")
    ax.set(title="Q-ANN retraining (training tasks)", xlabel="retraining episode", ylabel="rate", ylim=(0, 1))
    ax.legend(fontsize=7)
    ax = axes[1, 1]
    f = paths.train_dqn_curve
    if f.is_file():
        c = pd.read_csv(f)
        if c["success_rate"].notna().any():
            ax.plot(c["timestep"], c["success_rate"], "o-", color="#ff7f0e", label="EvalCallback success")
    ax.set(title="DQN (EvalCallback on training tasks)", xlabel="env step", ylabel="success rate", ylim=(0, 1))
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, path)


def summary_figure(ev: dict, path: Path) -> None:
    from matplotlib.figure import Figure

    methods = list(ev["methods"])
    fig = Figure(figsize=(10, 3.6))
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
        ax.bar(range(len(methods)), vals, yerr=[los, his], color=[color(m) for m in methods], capsize=3)
        ax.set_xticks(range(len(methods)), [label(m) for m in methods], rotation=40, ha="right", fontsize=7)
        ax.set_title(title + " (95 % CI over worlds)", fontsize=9)
    fig.tight_layout()
    _save(fig, path)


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


def headline(ev: dict, verdicts: dict[str, str]) -> dict[str, dict]:
    """Per method: success, SPL, path ratio, and the verdict on its paired claim where it has
    one; what `dvc metrics show` prints, one row per method."""
    out = {}
    for m, v in ev["methods"].items():
        out[m] = {k: (None if v[metric]["value"] is None else round(v[metric]["value"], 4)) for k, metric in HEADLINE.items()}
        if m in verdicts:
            out[m]["shorter_paths"] = verdicts[m]
    return out


def build_report(cfg, paths, n_trajectory_figures: int = 3) -> dict:
    """Write the report, its figures and the headline metrics; returns the verdicts. ``cfg``: a
    composed config mapping or a PipelineConfig."""
    import os

    from .io import atomic_write_dir, atomic_write_json, atomic_write_text
    from .settings import load_config
    from .worlds import load_world

    cfg = load_config(cfg)

    metrics = {s: _read(paths.metrics_file(s)) for s in STAGES if s != "report"}
    ev = metrics["evaluate"]
    if not ev:
        raise MissingInputError(paths.metrics_file("evaluate"), "no evaluation")
    if not paths.trajectories.is_file():
        raise MissingInputError(paths.trajectories, "no trajectories")
    figures = paths.figures
    fig_link = Path(os.path.relpath(figures, paths.report.parent))
    summary_figure(ev, figures / "summary.png")
    curves_figure(paths, figures / "learning_curves.png")
    traj = pd.read_csv(paths.trajectories)
    traj_figs = []
    for name in list(dict.fromkeys(traj["world"]))[:n_trajectory_figures]:
        wpath = paths.unseen_worlds / f"{name}.json"
        if not wpath.is_file():
            continue
        world = load_world(wpath, check_reachable=False)
        d = traj[traj["world"] == name]
        # the task with the longest optimal path shows the most
        opt = d[d["method"] == "optimal"].groupby("task").apply(
            lambda g: float(np.hypot(np.diff(g["x"]), np.diff(g["y"])).sum()), include_groups=False)
        task = int(opt.idxmax()) if len(opt) else 0
        f = figures / f"trajectories_{name}.png"
        trajectory_figure(world, d, task, f"unseen {name}, task {task}", f)
        traj_figs.append(f)
    pairs = ev.get("paired", {})
    main_label, main_sentence = verdict(pairs.get(f"q_ann_retrained_vs_{BASELINE}"), "the retrained Q-ANN")
    sup_label, sup_sentence = verdict(pairs.get(f"q_ann_vs_{BASELINE}"), "the supervised Q-ANN")
    q, a, r, dq, gw = metrics["qlearn"], metrics["train_ann"], metrics["retrain_ann"], metrics["train_dqn"], metrics["generate_worlds"]
    lines = [
        "# Q-ANN reproduction: report",
        "",
        f"Generated by `dvc repro` (stage `report`) from the metrics in `{paths.cfg.metrics}/`; do not edit by hand.",
        "Paper: Xiao, Liao, Zhou, \"Mobile Robot Path Planning Based on Q-ANN\".",
        "",
        "## Verdict",
        "",
        main_sentence,
        "",
        sup_sentence,
        "",
        "Path lengths are compared on the tasks both methods solved; the success columns below say how many "
        "that is. Intervals are 95 % percentile bootstraps over unseen worlds "
        f"({ev['methods'][next(iter(ev['methods']))]['n_worlds']} worlds, one training seed).",
        "",
        "## Unseen worlds: every method",
        "",
        summary_table(ev),
        "",
        "SPL: success weighted by optimal / actual path length (Anderson et al. 2018). Path ratio: path length over "
        "the optimal (planner, robot radius inflated) on successful episodes.",
    ]
    if BASELINE in ev["methods"] and "unvisited_share" in ev["methods"][BASELINE]:
        lines += ["", f"Q-learning only spent {100 * ev['methods'][BASELINE]['unvisited_share']:.1f} % of its steps "
                      "in states its table never visited (their greedy action is a tie-break)."]
    lines += ["", f"![summary]({fig_link / 'summary.png'})", "", "## Paired against Q-learning only", "", paired_table(ev), ""]
    rob_table = robustness_table(ev)
    if rob_table:
        robustness_figure(ev, figures / "robustness.png")
        lines += ["## Robustness: sensor perturbations", "",
                  "Every method again on the same unseen tasks with the sonar readings perturbed (Gaussian noise "
                  "of the given standard deviation [m], or each reading lost, reading max range, with the given "
                  "probability); the controllers are the same, trained on the nominal sensor. Cells: success / "
                  "collisions, 95 % intervals over worlds.", "", rob_table, "",
                  f"![robustness]({fig_link / 'robustness.png'})", ""]
    lines += ["## Trajectories", "", "In the manner of the paper's Fig. 4 and 5: one unseen world, each method's path "
              "(a cross marks where it ended), the optimal path, start and goal.", ""]
    lines += [f"![{f.stem}]({fig_link / f.name})" for f in traj_figs]
    lines += ["", "## Learning", "", f"![learning curves]({fig_link / 'learning_curves.png'})", ""]
    if q:
        lines += [f"- Q-learning [{q.get('quantization')}, {q.get('n_states')} states]: {q.get('episodes_run')} episodes, "
                  f"{q.get('steps')} steps; converged: {q.get('converged_at') or 'no (budget ran out)'}; "
                  f"{q.get('states_visited')} states visited ({100 * q.get('states_visited_share', 0):.1f} %). Kept table "
                  f"(episode {q.get('kept_episode')}): greedy success {100 * q.get('greedy_success_rate', 0):.0f} % on the "
                  f"{q.get('training_tasks')} training tasks (collisions {100 * q.get('greedy_collision_rate', 0):.0f} %, "
                  f"time-outs {100 * q.get('greedy_timeout_rate', 0):.0f} %); last table "
                  f"{100 * q.get('last_greedy_success_rate', 0):.0f} %."]
    if a:
        va = a.get("val_accuracy")
        lines += [f"- Q-ANN [{a.get('trainer')}, n = {a.get('hidden_size')} hidden]: accuracy {a.get('train_accuracy', 0):.3f} "
                  f"on training samples, {'n/a' if va is None else f'{va:.3f}'} on held-out states, best epoch "
                  f"{a.get('best_epoch')} of {a.get('epochs_run')}."]
    if r:
        b, af = r["before"], r["after"]
        lines += [f"- Retraining ({r.get('episodes')} episodes): greedy success on the training tasks "
                  f"{100 * b['success_rate']:.0f} % -> {100 * af['success_rate']:.0f} %, collisions "
                  f"{100 * b['collision_rate']:.0f} % -> {100 * af['collision_rate']:.0f} %."]
    if dq:
        fs = dq.get("final_eval_success_rate")
        lines += [f"- DQN: {dq.get('total_timesteps')} steps; last EvalCallback success on training tasks "
                  f"{'n/a' if fs is None else f'{100 * fs:.0f} %'}."]
    lines += ["", "## Set-up", ""]
    if gw:
        lines += [f"- Worlds: {gw['train']['worlds']} training worlds ({gw['train']['tasks']} tasks), "
                  f"{gw['unseen']['worlds']} unseen worlds ({gw['unseen']['tasks']} tasks), seed {gw.get('seed')}; "
                  f"{100 * gw['unseen'].get('blocked_share', 0):.0f} % of unseen tasks have no straight path."]
    key = {
        "quantization": cfg.quantization.name,
        "env.sonar (model, cone_deg, noise_std)": [cfg.env.sonar.model, cfg.env.sonar.cone_deg,
                                                   cfg.env.sonar.noise_std],
        "reward.w": list(cfg.reward.w),
        "reward.collision / goal / time_cost": [cfg.reward.collision, cfg.reward.goal, cfg.reward.time_cost],
        "qlearning (gamma, episodes per world, max steps)": [cfg.qlearning.gamma, cfg.qlearning.episodes,
                                                             cfg.qlearning.max_steps],
        "ann (a, trainer, lr_hidden, lr_kohonen)": [cfg.ann.a, cfg.ann.trainer, cfg.ann.lr_hidden, cfg.ann.lr_kohonen],
        "retrain (episodes, lr, hidden)": [cfg.retrain.episodes, cfg.retrain.lr, cfg.retrain.hidden],
        "dqn.total_timesteps": cfg.dqn.total_timesteps,
        "evaluate.max_steps": cfg.evaluate.max_steps,
    }
    lines += [f"- `{k}`: {v}" for k, v in key.items()]
    lines += ["", f"Stage wall times are in `{paths.cfg.timings}/` (kept out of the results, so that reruns compare "
              "byte for byte).", "",
              "Package versions: " + ", ".join(f"{k} {v}" for k, v in _versions().items()), ""]
    verdicts = {"q_ann_retrained": main_label, "q_ann": sup_label}
    heads = headline(ev, verdicts)

    def fill_headline(tmp: Path) -> None:
        for m, row in heads.items():
            atomic_write_json(tmp / f"{m}.json", row)

    atomic_write_dir(paths.headline, fill_headline)
    atomic_write_text(paths.report, "\n".join(lines))
    return {"report": str(paths.report), "verdict": main_label, "verdict_supervised": sup_label,
            "figures": [str(f) for f in traj_figs]}

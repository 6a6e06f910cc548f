"""Evaluation on the unseen (test) worlds (docs/design.md section 5): every method runs the same tasks.

Methods (:mod:`qann_pipeline.evaluation.methods`): ``q_only`` (greedy on the table; the share of its steps in
states the table never visited is reported), ``q_ann`` (supervised), ``q_ann_retrained``,
``ann_only``, ``dqn`` (SB3), each once per training seed, and the references ``straight_to_goal``
(reactive), ``bug2`` (the classic wall follower) and ``random``; every task also gets its optimal length from the planner (robot radius
inflated). Every method runs again under each configured sensor perturbation (the robustness table).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..core.config import require
from ..core.errors import QannError
from ..core.progress import progress_iter
from ..core.seeds import int_seed
from .methods import (
    BASELINE,
    MAIN,
    METHOD_NAMES,
    METHODS,
    OPTIMAL,
    PAIRS,
    REFERENCE_SEED,
    MethodError,
    known,
    method,
    ordered,
)


@dataclass(frozen=True)
class StraightToGoalConfig:
    near: float = 0.5  # [m] a front sonar nearer than this makes it turn away
    bearing_tolerance: float = 0.3  # [rad] it turns towards the goal beyond this bearing

    def check(self, prefix: str) -> None:
        require(self.near > 0, f"{prefix}.near", "must be > 0")
        require(0 < self.bearing_tolerance < math.pi, f"{prefix}.bearing_tolerance", "must be in (0, pi)")


@dataclass(frozen=True)
class Bug2Config:
    """``evaluate.bug2``: the Bug2 reference (controllers.Bug2Controller)."""

    near: float = 0.45  # [m] a front sonar (#3, #4; #2, #5 at 0.8 x this) nearer than this is a hit
    follow_distance: float = 0.5  # [m] the wall-side diagonal (#1 or #6) nearer than 0.9 x this: turn away
    lost_distance: float = 0.9  # [m] both wall-side sonars (#0 + #1 or #7 + #6) beyond this: the wall is lost
    heading_tolerance: float = 0.4  # [rad] towards the goal: turn beyond this bearing
    mline_tolerance: float = 0.15  # [m] within this of the start-goal line counts as meeting it
    leave_margin: float = 0.3  # [m] leave only this much closer to the goal than the hit point
    min_follow_steps: int = 3  # steps on the boundary before a leave

    def check(self, prefix: str) -> None:
        for key in ("near", "follow_distance", "lost_distance", "mline_tolerance"):
            require(getattr(self, key) > 0, f"{prefix}.{key}", f"must be > 0 m, got {getattr(self, key)}")
        require(self.lost_distance > self.follow_distance, f"{prefix}.lost_distance",
                f"must be > follow_distance ({self.follow_distance}), got {self.lost_distance}")
        require(0 < self.heading_tolerance < math.pi, f"{prefix}.heading_tolerance", "must be in (0, pi) rad")
        require(self.leave_margin >= 0, f"{prefix}.leave_margin", "must be >= 0 m")
        require(self.min_follow_steps >= 1, f"{prefix}.min_follow_steps",
                "must be >= 1 (a hit on the start-goal line would otherwise leave at once)")


NOMINAL = "none"  # the sensor condition of the config itself


@dataclass(frozen=True)
class PerturbationConfig:
    """A sensor perturbation of the robustness table; it replaces the env's sonar noise."""

    noise_std: float = 0.0  # [m] Gaussian noise on every reading
    dropout: float = 0.0  # probability that a reading is lost (reads max range)

    def check(self, prefix: str) -> None:
        require(self.noise_std >= 0, f"{prefix}.noise_std", f"must be >= 0, got {self.noise_std}")
        require(0 <= self.dropout < 1, f"{prefix}.dropout", f"must be in [0, 1), got {self.dropout}")

    @property
    def name(self) -> str:
        parts = [f"noise={self.noise_std:g}"] if self.noise_std else []
        parts += [f"dropout={self.dropout:g}"] if self.dropout else []
        return ",".join(parts) or NOMINAL

    def apply(self, sonar):
        return replace(sonar, noise_std=self.noise_std, dropout=self.dropout)

    @classmethod
    def from_text(cls, text: str, key: str = "--perturb") -> "PerturbationConfig":
        """``noise=0.05``, ``dropout=0.1`` or both, comma-separated (units as the fields)."""
        from ..core.config import ConfigError, parse

        data = {}
        for part in filter(None, (p.strip() for p in text.split(","))):
            k, sep, v = part.partition("=")
            field = {"noise": "noise_std", "noise_std": "noise_std", "dropout": "dropout"}.get(k.strip())
            if not sep or field is None:
                raise ConfigError(f"{key}: {part!r} is not noise=<m> or dropout=<probability>")
            try:
                data[field] = float(v)
            except ValueError:
                raise ConfigError(f"{key}: {part!r}: {v!r} is not a number") from None
        return parse(cls, data, key)


DEFAULT_PERTURBATIONS = (PerturbationConfig(noise_std=0.02), PerturbationConfig(noise_std=0.05),
                         PerturbationConfig(noise_std=0.1), PerturbationConfig(dropout=0.1))


@dataclass(frozen=True)
class EvaluateConfig:
    methods: tuple[str, ...] = METHOD_NAMES  # which methods run
    max_steps: int = 500  # per episode; then a time-out
    bootstrap_samples: int = 2000  # resamples of worlds for the 95 % intervals
    seed: int = 0  # seeds the bootstrap and the random method
    trajectory_worlds: int = 3  # the first k unseen worlds keep every method's (x, y) per step
    on_invalid_world: str = "skip"  # skip: report and go on; refuse: stop before running anything
    straight_to_goal: StraightToGoalConfig = StraightToGoalConfig()
    bug2: Bug2Config = Bug2Config()
    # every method again under each sensor perturbation (the robustness table); [] for none
    perturbations: tuple[PerturbationConfig, ...] = DEFAULT_PERTURBATIONS
    # the pipeline's evaluate stage: the unseen test worlds (the default, what the report is
    # about) or the validation worlds (studies that choose between variants; the test worlds
    # stay unseen)
    split: str = "test"
    # the other test families scored beside the test split (conf/worlds/ structured; never trained or
    # selected on), with the same statistics; on the test split only. () for none
    families: tuple[str, ...] = ("structured",)

    def check(self, prefix: str) -> None:
        require(self.split in ("test", "validation"), f"{prefix}.split", f"must be test or validation, got {self.split!r}")
        for f in self.families:
            require(f in ("structured",), f"{prefix}.families", f"unknown family {f!r} (known: structured)")
        require(len(set(self.families)) == len(self.families), f"{prefix}.families", "repeats a family")
        require(len(self.methods) >= 1, f"{prefix}.methods", "needs at least one method")
        for m in self.methods:
            require(m in known(), f"{prefix}.methods", f"unknown method {m!r} (known: {', '.join(known())})")
        require(len(set(self.methods)) == len(self.methods), f"{prefix}.methods", "repeats a method")
        require(self.max_steps >= 1, f"{prefix}.max_steps", "must be >= 1")
        require(self.bootstrap_samples >= 100, f"{prefix}.bootstrap_samples", "must be >= 100")
        require(self.trajectory_worlds >= 0, f"{prefix}.trajectory_worlds", "must be >= 0")
        require(self.on_invalid_world in ("skip", "refuse"), f"{prefix}.on_invalid_world", "must be skip or refuse")
        names = [p.name for p in self.perturbations]
        require(len(set(names)) == len(names), f"{prefix}.perturbations", f"repeats a perturbation: {names}")
        require(NOMINAL not in names, f"{prefix}.perturbations", "a perturbation needs noise_std > 0 or dropout > 0")


def model_files(paths, models_dir: str | Path | None = None) -> dict[str, Path]:
    """The file of every learned method: the pipeline's (``paths``), or those of the same names
    in a user's folder ``models_dir``."""
    from .methods import baseline_names

    out = {}
    for m in METHODS:
        if m.artefact is not None:
            out[m.name] = getattr(paths, m.artefact) if models_dir is None else Path(models_dir) / paths.file_name(m.artefact)
    for name in baseline_names():  # the config's further baselines: <models>/<name>/seed_<s>/<name>.zip
        out[name] = paths.baseline_file(name) if models_dir is None else Path(models_dir) / f"{name}.zip"
    return out


class EvaluationError(QannError, ValueError):
    """A model file a requested method needs is missing or broken, or no world is usable."""


def check_files(methods, files: dict[str, Path]) -> None:
    missing = [str(files[m]) for m in methods if method(m).artefact is not None and not files[m].is_file()]
    if missing:
        names = ", ".join(sorted({f.name for f in files.values()}))
        raise EvaluationError(f"model files not found: {', '.join(missing)} (a models folder holds {names}; "
                              "or leave those methods out)")


def load_controllers(methods, files: dict[str, Path], env_cfg, cfg: EvaluateConfig) -> dict:
    """Every requested controller, or an :class:`EvaluationError` before any episode runs."""
    check_files(methods, files)
    try:
        return {m: method(m).load(files.get(m), env_cfg, cfg) for m in methods}
    except (QannError, MethodError) as exc:
        raise EvaluationError(str(exc)) from None


def check_models(files_by_seed: dict[int, dict[str, Path]], env_cfg, cfg: EvaluateConfig) -> None:
    """Load every learned method's file of every seed once, so that a bad model file is one line
    before the worlds are read and planned (the files are small: loading them again per seed's
    evaluation costs milliseconds)."""
    learned = [m for m in cfg.methods if method(m).artefact is not None]
    for files in files_by_seed.values():
        load_controllers(learned, files, env_cfg, cfg)


def conditions(env_cfg, cfg: EvaluateConfig) -> list[tuple[str, object]]:
    """(name, env config) of every sensor condition: the nominal one, then each perturbation."""
    return [(NOMINAL, env_cfg)] + [(p.name, replace(env_cfg, sonar=p.apply(env_cfg.sonar))) for p in cfg.perturbations]


def plan_tasks(worlds: list[tuple[str, object]], env_cfg) -> list[list[tuple[float, list]]]:
    """The optimal path of every task of ``worlds`` (name, World): per world, per task, (its
    length as the episodes score it, its waypoints). The stop rule fires inside the goal disk,
    so the scored length ends ``goal_radius`` short of the goal point (the last leg is straight)."""
    from ..worlds.planners import VisibilityGraphPlanner

    out = []
    for _, world in worlds:
        planner = VisibilityGraphPlanner(world, env_cfg.robot.radius)
        plans = [planner.plan(task.start, task.goal) for task in world.tasks]
        out.append([(max(p.length - env_cfg.goal_radius, 1e-9), list(p.waypoints)) for p in plans])
    return out


def _run_conditions(ws: list, conds: list, controllers: dict, jobs: list, keep: list, bank, reward_cfg,
                    progress: bool, slots: int) -> dict:
    """Every controller under every sensor condition ``conds`` on the batched rollout engine (one
    engine per condition, ``slots`` robots at once): {(condition, method): its results per job},
    the trajectories kept for the ``keep`` jobs under the nominal sensor."""
    from ..envs.engine import RolloutEngine
    from ..learners.controllers import run_episodes

    units = [(cname, c, m) for cname, c in conds for m in controllers]
    it = progress_iter(progress, units, desc=f"evaluate ({len(ws)} worlds, {len(conds)} sensor conditions)",
                       unit="method")
    results, engines = {}, {}
    for cname, c, m in it:
        if cname not in engines:
            engines[cname] = RolloutEngine(ws, c, reward_cfg, n_slots=max(1, min(slots, len(jobs))), bank=bank)
        nominal = cname == NOMINAL
        results[cname, m] = run_episodes(engines[cname], controllers[m], jobs, keep if nominal else None)
    return results


def _episode_row(cname: str, name: str, t: int, m: str, r, optimal: float) -> dict:
    """One episode's row of the episodes CSV (``r``: its rollout result)."""
    return {
        "perturbation": cname, "world": name, "task": t, "method": m, "success": int(r.success),
        "collision": int(r.collision), "timeout": int(r.timeout), "steps": r.steps,
        "path_length": r.path_length, "optimal_length": optimal,
        "unvisited_share": (r.unvisited_steps / r.steps) if r.unvisited_steps is not None else None,
    }


def _episode_rows(worlds: list[tuple[str, object]], conds: list, controllers: dict, results: dict, keep: list,
                  plans: list) -> tuple[list[dict], list[dict]]:
    """The episode rows (per world, task, sensor condition, method) and the trajectory rows (the
    optimal path, then each method's nominal trajectory, of the ``keep`` tasks), in that order."""
    rows, traj = [], []
    j = 0
    for k, (name, world) in enumerate(worlds):
        for t in range(len(world.tasks)):
            optimal, waypoints = plans[k][t]
            if keep[j]:
                traj.extend({"world": name, "task": t, "method": "optimal", "step": i, "x": x, "y": y}
                            for i, (x, y) in enumerate(waypoints))
            for cname, _ in conds:
                nominal = cname == NOMINAL
                for m in controllers:
                    r = results[cname, m][j]
                    rows.append(_episode_row(cname, name, t, m, r, optimal))
                    if keep[j] and nominal:
                        traj.extend({"world": name, "task": t, "method": m, "step": i, "x": x, "y": y}
                                    for i, (x, y) in enumerate(r.trajectory))
            j += 1
    return rows, traj


def evaluate_worlds(worlds: list[tuple[str, object]], controllers: dict, env_cfg, reward_cfg, cfg: EvaluateConfig,
                    progress: bool = False, slots: int = 1024,
                    plans: list | None = None) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Run every controller on every task of ``worlds`` (name, World), under the nominal sensor
    and under each of ``cfg.perturbations``, on the batched rollout engine (``slots`` robots at
    once). Returns the nominal episodes, the trajectories of the first ``cfg.trajectory_worlds``
    worlds (nominal; the optimal path as method ``optimal``) and the perturbed episodes (with
    their ``perturbation``). ``plans`` (from :func:`plan_tasks`) saves planning the same tasks
    again when one evaluation calls this once per seed."""
    from ..envs.physics import WorldBank

    conds = [(name, replace(c, max_steps=cfg.max_steps)) for name, c in conditions(env_cfg, cfg)]
    ws = [w for _, w in worlds]
    # Every method starts a task from the same seed (sonar noise, if any), so results do not
    # depend on which other methods ran before.
    jobs = [(k, t, int_seed(cfg.seed, "evaluate.episode", k, t))
            for k, w in enumerate(ws) for t in range(len(w.tasks))]
    keep = [k < cfg.trajectory_worlds for k, _, _ in jobs]
    bank = WorldBank.from_worlds(ws, env_cfg.robot.radius + env_cfg.sonar.max_range)
    results = _run_conditions(ws, conds, controllers, jobs, keep, bank, reward_cfg, progress, slots)
    plans = plan_tasks(worlds, env_cfg) if plans is None else plans
    rows, traj = _episode_rows(worlds, conds, controllers, results, keep, plans)
    df = pd.DataFrame(rows)
    is_nominal = df["perturbation"] == NOMINAL
    episodes = df[is_nominal].drop(columns="perturbation").reset_index(drop=True)
    perturbed = df[~is_nominal].reset_index(drop=True)
    return episodes, pd.DataFrame(traj, columns=["world", "task", "method", "step", "x", "y"]), perturbed


@dataclass(frozen=True)
class EvalOutputs:
    """Where an evaluation writes: per-episode CSV, trajectories CSV, summary JSON."""

    episodes: Path
    trajectories: Path
    robustness: Path  # the perturbed episodes
    summary: Path

    @classmethod
    def in_dir(cls, paths, out_dir: str | Path) -> "EvalOutputs":
        """The pipeline's file names (``paths``) inside a user's folder ``out_dir``."""
        out = Path(out_dir)
        return cls(out / paths.file_name("episodes"), out / paths.file_name("trajectories"),
                   out / paths.file_name("robustness"), out / paths.metrics_file("evaluate").name)


def run_evaluation(worlds, files_by_seed: dict[int, dict[str, Path]], env_cfg, reward_cfg, cfg: EvaluateConfig,
                   outputs: EvalOutputs, progress: bool = False, extra: dict | None = None, jobs: int = 1,
                   arm_files: dict[str, dict[int, dict[str, Path]]] | None = None, primary_arm: str | None = None,
                   before_write=None) -> dict:
    """Every method on every task of ``worlds`` (see :func:`evaluate_all`), written to
    ``outputs``; returns the summary (plus ``extra``). ``before_write`` (no arguments) runs
    once everything has run, before the files are written (a caller's own outputs)."""
    summary, episodes, traj, perturbed = evaluate_all(worlds, files_by_seed, env_cfg, reward_cfg, cfg, progress, jobs,
                                                      arm_files, primary_arm)
    summary.update(extra or {})
    if before_write is not None:
        before_write()
    write_results(outputs, episodes, traj, perturbed, summary)
    return summary


@dataclass(frozen=True)
class _MethodGroups:
    """The requested methods by how often they run: the references once (seed -1), the shared
    learned ones once per seed, the arm-scoped ones (an arm's chain) once per arm and seed."""

    refs: list[str]
    shared: list[str]
    arm_scoped: list[str]


def _method_groups(cfg: EvaluateConfig, arm_files: dict | None) -> _MethodGroups:
    """``cfg.methods`` split into :class:`_MethodGroups` (arm-scoped: those whose file lies in an
    arm's folder, only with ``arm_files``)."""
    from ..core.paths import ARM_DATA

    learned = [m for m in cfg.methods if method(m).artefact is not None]
    refs = [m for m in cfg.methods if method(m).artefact is None]
    arm_scoped = [m for m in learned if method(m).artefact in ARM_DATA] if arm_files else []
    shared = [m for m in learned if m not in arm_scoped]
    return _MethodGroups(refs, shared, arm_scoped)


def _check_all_files(groups: _MethodGroups, files_by_seed: dict[int, dict[str, Path]],
                     arm_files: dict[str, dict[int, dict[str, Path]]] | None) -> None:
    """Every model file of every seed (and arm) present, before any episode runs."""
    for files in files_by_seed.values():
        check_files(groups.shared, files)
    for per in (arm_files or {}).values():
        for files in per.values():
            check_files(groups.arm_scoped, files)


def _units(groups: _MethodGroups, seeds: list[int], arm_files: dict | None) -> list[tuple[str, int]]:
    """The (arm, seed) units of an evaluation, in run order: the references (arm ``all``, seed -1),
    the shared methods per seed, then each arm's chain per seed."""
    from ..core.arms import SHARED

    return (([(SHARED, REFERENCE_SEED)] if groups.refs else []) + ([(SHARED, s) for s in seeds] if groups.shared else [])
            + ([(a, s) for a in (arm_files or {}) for s in seeds] if groups.arm_scoped else []))


def _summaries(episodes: pd.DataFrame, perturbed: pd.DataFrame, cfg: EvaluateConfig, n_worlds: int,
               seeds: list[int], arm_files: dict | None, primary_arm: str | None) -> dict:
    """The evaluation's summary: one chain's (:func:`summarize`, its worlds, seeds and
    robustness), or with ``arm_files`` one per arm over its methods and the shared ones."""
    from ..core.arms import SHARED

    if arm_files is None:
        summary = summarize(episodes, cfg)
        summary["worlds"] = n_worlds
        summary["seeds"] = seeds
        summary["robustness"] = robustness(episodes, perturbed, cfg)
        return summary
    summary = {"primary_arm": primary_arm, "worlds": n_worlds, "seeds": seeds, "arms": {}}
    for a in arm_files:
        ep_a = episodes[episodes["arm"].isin([a, SHARED])].drop(columns="arm")
        pe_a = perturbed[perturbed["arm"].isin([a, SHARED])].drop(columns="arm")
        summary["arms"][a] = {**summarize(ep_a, cfg), "robustness": robustness(ep_a, pe_a, cfg)}
    return summary


def evaluate_all(worlds, files_by_seed: dict[int, dict[str, Path]], env_cfg, reward_cfg, cfg: EvaluateConfig,
                 progress: bool = False, jobs: int = 1, arm_files: dict[str, dict[int, dict[str, Path]]] | None = None,
                 primary_arm: str | None = None) -> tuple[dict, pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Every method on every task of ``worlds``: each learned one once per training seed (its
    files in ``files_by_seed[seed]``), the references once (seed column -1); the summary over
    seeds. Every model file is checked before any episode runs. Returns (summary, episodes,
    trajectories, perturbed episodes); :func:`run_evaluation` writes them.

    With ``arm_files`` (arm -> seed -> files: the paper's arms, :mod:`qann_pipeline.core.arms`), the
    methods of each arm's chain (those whose file lies in an arm's folder: Q-only, the Q-ANNs,
    ANN-only) run once per arm and seed, the others (DQN, the references) once, with the arm
    column ``all``; the summary then holds one summary per arm (``arms``), each over that arm's
    methods and the shared ones, paired by task as before."""
    from ..core.arms import SHARED
    from ..core.seeds import per_seed

    groups = _method_groups(cfg, arm_files)
    seeds = list(files_by_seed)
    _check_all_files(groups, files_by_seed, arm_files)
    units = _units(groups, seeds, arm_files)
    plans = plan_tasks(worlds, env_cfg)
    first = {units[0]} | ({(SHARED, seeds[0])} if groups.shared and seeds else set()) | \
        {(a, seeds[0]) for a in (arm_files or {}) if groups.arm_scoped and seeds}

    def one(unit):
        arm, key = unit
        if key == REFERENCE_SEED:
            methods, files = groups.refs, {}
        elif arm == SHARED:
            methods, files = groups.shared, files_by_seed[key]
        else:
            methods, files = groups.arm_scoped, arm_files[arm][key]
        controllers = load_controllers(methods, files, env_cfg, cfg)
        # trajectories: the references and the first training seed (of each arm)
        c = cfg if unit in first else replace(cfg, trajectory_worlds=0)
        ep, tr, pe = evaluate_worlds(worlds, controllers, env_cfg, reward_cfg, c, progress=progress and jobs == 1,
                                     plans=plans)
        if unit != units[0]:
            tr = tr[tr["method"] != OPTIMAL.name]
        return tuple(d.assign(seed=key, arm=arm) for d in (ep, tr, pe))

    def name(unit) -> str:
        arm, key = unit
        if key == REFERENCE_SEED:
            return "the references"
        return f"{'the shared methods' if arm == SHARED else f'arm {arm}'}, seed {key}"

    results = per_seed(one, units, jobs, "evaluate", progress, name=name, unit="evaluation")
    episodes, traj, perturbed = (pd.concat([r[k] for r in results], ignore_index=True) for k in range(3))
    if arm_files is None:  # one chain: no arm column
        episodes, traj, perturbed = (d.drop(columns="arm") for d in (episodes, traj, perturbed))
    summary = _summaries(episodes, perturbed, cfg, len(worlds), seeds, arm_files, primary_arm)
    return summary, episodes, traj, perturbed


def arm_summary(ev: dict, arm: str | None = None) -> dict:
    """One chain's summary from evaluate's metrics: arm ``arm``'s (the primary one when None),
    with the evaluation's ``worlds``, ``seeds`` and ``split``; the metrics themselves when the
    evaluation had no arms."""
    if "arms" not in ev:
        return ev
    name = arm or ev.get("primary_arm") or next(iter(ev["arms"]))
    return {**ev["arms"][name], **{k: ev[k] for k in ("worlds", "seeds", "split") if k in ev}}


def unvisited_tasks(episodes: pd.DataFrame) -> pd.DataFrame:
    """The episodes of the (seed, world, task)s where Q-learning only met a state its table
    never visited (any method's rows of those tasks; the references' rows of any seed)."""
    q = episodes[(episodes["method"] == BASELINE) & (episodes["unvisited_share"].astype(float) > 0)]
    keys = set(zip(q["seed"], q["world"], q["task"]))
    tasks = set(zip(q["world"], q["task"]))
    seeded = [(s, w, t) in keys for s, w, t in zip(episodes["seed"], episodes["world"], episodes["task"])]
    ref = [(s == REFERENCE_SEED and (w, t) in tasks) for s, w, t in zip(episodes["seed"], episodes["world"], episodes["task"])]
    return episodes[np.array(seeded) | np.array(ref)]


def summarize(episodes: pd.DataFrame, cfg: EvaluateConfig) -> dict:
    """Per method the figures over seeds x worlds; every pair of :data:`PAIRS`, paired by task
    within each seed; the same pair of the paper's main claim on the tasks where Q-learning only
    met unvisited states (C3)."""
    from .metrics import method_metrics_over_seeds, paired_over_seeds

    out = {"methods": {}, "paired": {}, "unvisited_tasks": {}}
    present = set(episodes["method"])
    for m in ordered(sorted(present)):
        d = episodes[episodes["method"] == m]
        out["methods"][m] = method_metrics_over_seeds(d, cfg.bootstrap_samples, cfg.seed)
        if m == BASELINE:  # share of all its steps (not a mean of per-episode shares)
            unvisited = (d["unvisited_share"].astype(float) * d["steps"]).sum()
            out["methods"][m]["unvisited_share"] = float(unvisited / d["steps"].sum())
    outside = [m for m in ordered(sorted(present)) if m not in METHOD_NAMES]  # a user's methods: vs Q-only too
    for a, b in (*PAIRS, *((m, BASELINE) for m in outside)):
        if a in present and b in present:
            out["paired"][f"{a}_vs_{b}"] = paired_over_seeds(episodes, a, b, cfg.bootstrap_samples, cfg.seed)
    if BASELINE in present:
        sub = unvisited_tasks(episodes)
        out["unvisited_tasks"]["episodes"] = int((sub["method"] == BASELINE).sum())
        for a in [m for m in (MAIN, "ann_only", "dqn") if m in present]:
            if len(sub):
                out["unvisited_tasks"][f"{a}_vs_{BASELINE}"] = paired_over_seeds(sub, a, BASELINE, cfg.bootstrap_samples,
                                                                                cfg.seed)
    return out


def robustness(episodes: pd.DataFrame, perturbed: pd.DataFrame, cfg: EvaluateConfig) -> dict:
    """Per sensor condition (nominal first) and method: success and collision rates, SPL, each
    with its bootstrap interval over worlds."""
    from .metrics import method_metrics_over_seeds

    out = {}
    frames = [(NOMINAL, episodes)] + [(p.name, perturbed[perturbed["perturbation"] == p.name]) for p in cfg.perturbations]
    for cname, df in frames:
        out[cname] = {}
        for m in ordered(sorted(set(df["method"]))):
            mm = method_metrics_over_seeds(df[df["method"] == m], cfg.bootstrap_samples, cfg.seed)
            out[cname][m] = {k: mm[k] for k in ("success_rate", "collision_rate", "spl")}
    return out


def write_results(outputs: EvalOutputs, episodes: pd.DataFrame, trajectories: pd.DataFrame, perturbed: pd.DataFrame,
                  summary: dict) -> None:
    """Each file is written whole or not at all."""
    from ..core.io import atomic_write_json, atomic_write_text

    atomic_write_text(outputs.episodes, episodes.to_csv(index=False, float_format="%.6g"))
    atomic_write_text(outputs.robustness, perturbed.to_csv(index=False, float_format="%.6g"))
    atomic_write_text(outputs.trajectories, trajectories.to_csv(index=False, float_format="%.4f"))
    atomic_write_json(outputs.summary, summary)


def load_worlds_for_eval(paths, robot_radius: float, on_invalid: str = "skip", limits=None):
    """World files or folders -> [(name, World)], and the problems of the invalid ones. With
    ``refuse`` any invalid file stops it; with ``skip`` they are reported and left out."""
    from ..worlds import WorldError, WorldLimits, load_world, world_files

    files = world_files(paths)
    loaded, bad = [], []
    for f in files:
        try:
            w = load_world(f, robot_radius, limits=limits or WorldLimits())
        except WorldError as exc:
            bad.append(str(exc))
            continue
        if not w.tasks:
            bad.append(f"{f}: tasks: the world has no tasks to evaluate")
            continue
        loaded.append((f, w))
    # a world is named by its file stem, or by its path where two valid files share a stem
    stems = Counter(f.stem for f, _ in loaded)
    good = [(f.stem if stems[f.stem] == 1 else str(f), w) for f, w in loaded]
    if bad and on_invalid == "refuse":
        raise EvaluationError("invalid world files (nothing was run):\n" + "\n".join(bad))
    if not good:
        raise EvaluationError("no valid world files" + (":\n" + "\n".join(bad) if bad else f" in {list(map(str, paths))}"))
    return good, bad

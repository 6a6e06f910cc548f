"""Sweeps: the whole pipeline per Hydra multirun job.

``qann sweep -m key=v1,v2 ...`` is a Hydra multirun over ``conf/``: each job runs every stage
in-process (:func:`run_pipeline`) inside its own output folder (``multirun/<date>/<n>/``): the
resolved config (Hydra's ``.hydra/``), the worlds, models, metrics and a ``summary.json``. The
launcher is joblib unless an override picks another (``hydra/launcher=submitit_local``,
``submitit_slurm``, ``ray``).

A job runs only the stages someone reads (:func:`skipped_stages`): a study's job
(``study=qann``: three seeds, three methods, the validation worlds) trains neither the ANN-only
arm nor the DQN and writes no report; a DQN-only study trains no Q-table either.

A job whose config or input is bad (a :class:`~qann_pipeline.core.errors.QannError`, raised by the
config check before any stage) fails alone: one line on stderr naming the key, ``failed.json``
in its folder, NaN to the sweeper; the others go on and ``qann sweep`` exits 1 naming the
failures (``HYDRA_FULL_ERROR=1`` raises instead, with the traceback). A finished job run again
is skipped, and stages shared between jobs come from the stage cache
(:mod:`qann_pipeline.sweeps.stagecache`).

Concurrent sweeps never mix results: ``qann sweep`` holds its sweep folder (a kernel lock,
:mod:`qann_pipeline.core.locks`) from its first batch to its end, so a second sweep on the same
folder (a named study run twice at once, two default folders stamped in the same second) is
refused in one line naming the folder and the holder; each job also holds its own folder. The jobs
that run as children of ``qann sweep`` die with it (:mod:`qann_pipeline.core.lifeline`).

``qann sweep-report DIR`` (:mod:`qann_pipeline.sweeps.sweep_report`) gathers a multirun's jobs.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..core.errors import QannError
from ..core.io import atomic_write_json
from ..core.paths import STAGES, Paths
from ..evaluation.metrics import t_half_width
from ..pipeline.settings import SweepConfig, load_config

# the stages each evaluated method needs, upstream included (dvc.yaml's deps; a test checks them):
# the ANN-only arm reads the budgets of qlearn and retrain_ann (their metrics)
Q_STAGES = ("qlearn", "export_qtable", "train_ann", "retrain_ann")
METHOD_STAGES = {
    "q_only": ("qlearn",),
    "q_ann": ("qlearn", "export_qtable", "train_ann"),
    "q_ann_retrained": Q_STAGES,
    "ann_only": (*Q_STAGES, "ann_only"),
    "dqn": ("train_dqn",),
}


def skipped_stages(cfg) -> dict[str, str]:
    """The stages that nobody reads in a run of ``cfg`` (a PipelineConfig), each with its reason:
    ``ann_only`` and ``train_dqn`` when their method is not in ``evaluate.methods`` (only the
    evaluation and the report read their outputs, and the report does without them), the
    Q-learning stages when no evaluated method needs them and no report reads their metrics
    (a DQN-only study), ``report`` when ``evaluate.split`` is not ``test`` (the report is about
    the unseen test worlds), ``train_baseline`` when no further baseline is configured."""
    e = cfg.evaluate
    out = {}
    if not cfg.baselines:
        out["train_baseline"] = "no baselines configured (conf/baseline/)"
    if "ann_only" not in e.methods:
        out["ann_only"] = "ann_only is not in evaluate.methods"
    if "dqn" not in e.methods:
        out["train_dqn"] = "dqn is not in evaluate.methods"
    if e.split != "test":
        out["report"] = f"evaluate.split is {e.split}: the report is about the test worlds"
        needed = {s for m in e.methods for s in METHOD_STAGES.get(m, ())}
        for stage in Q_STAGES:
            if stage not in needed:
                out[stage] = f"no method of evaluate.methods ({', '.join(e.methods)}) reads it"
    return out


@dataclass(frozen=True)
class _JobRun:
    """What every stage of one job runs with: the checked config and its plain data, the job's
    folder and paths, and the stage cache (None without one) with each cached stage's key."""

    cfg: Any
    data: Any
    root: Path
    paths: Paths
    progress: bool
    store: Any
    keys: dict[str, str]


def _finished_before(root: Path, key: str | None) -> dict[str, Any] | None:
    """The summary of a finished run of the same key in ``root`` (``job.json``), rebuilt from its
    stages' metrics and written again; None when there is none to reuse."""
    done = root / "job.json"
    if key and done.is_file() and (root / "summary.json").is_file():
        record = json.loads(done.read_text())
        if record.get("key") == key and isinstance(record.get("metrics"), dict):
            print(f"[{root}] finished before (same config and source): skipped, its summary rebuilt from its "
                  "stages' metrics", flush=True)
            summary = job_summary(record["metrics"])
            atomic_write_json(root / "summary.json", summary)
            return summary
    return None


def _run_stage(job: _JobRun, name: str) -> tuple[Any, Any]:
    """One stage of a job, run or (with the stage cache) copied from a job that ran the same
    inputs: its metrics and its timing (seconds, or the cache key and the copy's seconds)."""
    import importlib

    from .stagecache import stage_outs

    module = importlib.import_module(f"qann_pipeline.stages.{name}")
    t0 = time.perf_counter()
    if name not in job.keys:
        print(f"[{job.root}] {name} ...", flush=True)
        metrics = module.run(job.cfg, job.paths, progress=job.progress)
        return metrics, round(time.perf_counter() - t0, 3)
    store, key = job.store, job.keys[name]
    outs = stage_outs(job.data, name)
    with store.hold(name, key):
        got = store.restore(name, key, outs, job.root)
        if got is None:
            print(f"[{job.root}] {name} ...", flush=True)
            metrics = module.run(job.cfg, job.paths, progress=job.progress)
            store.store(name, key, outs, job.root, metrics)
            return metrics, round(time.perf_counter() - t0, 3)
        print(f"[{job.root}] {name}: the same inputs ran before, outputs copied from the stage cache "
              f"({store.entry(name, key)})", flush=True)
        return got, {"cached": key, "copy_s": round(time.perf_counter() - t0, 3)}


def _write_job(root: Path, key: str | None, metrics: dict[str, Any], times: dict[str, Any]) -> dict[str, Any]:
    """A finished job's ``summary.json``, ``timings.json`` and (with a key) ``job.json``; returns the summary."""
    summary = job_summary(metrics)
    atomic_write_json(root / "summary.json", summary)
    atomic_write_json(root / "timings.json", times)  # apart: summary.json is the same on a rerun
    if key:
        # the stages' metrics, from which a rerun rebuilds the summary (of the report's, its verdicts: the rest
        # names files under this root, and job.json is the same bytes wherever the job ran)
        kept = {k: ({"claims": v.get("claims")} if k == "report" else v) for k, v in metrics.items()}
        atomic_write_json(root / "job.json", {"key": key, "metrics": kept})
    return summary


def run_pipeline(cfg: dict[str, Any], root: Path, progress: bool = False, stages=STAGES,
                 cache: str | Path | None = None) -> dict[str, Any]:
    """Every stage in order on ``cfg`` (a resolved config dict) with outputs under ``root``, but
    those of :func:`skipped_stages` (each named on stdout). The whole config is validated first:
    a bad value fails before any stage runs.

    A job folder that holds a finished run of the same config and stage sources (``job.json``'s
    key, :func:`~qann_pipeline.sweeps.stagecache.job_key`) is not run again: its summary is rebuilt from
    the stages' metrics kept in ``job.json`` and returned (a study run again after an
    interruption skips the jobs that finished). With
    ``cache`` (a folder), each stage is looked up in the stage cache by its inputs' key and copied
    from there when another job computed it (:mod:`qann_pipeline.sweeps.stagecache`)."""
    from .stagecache import StageCache, job_key, stage_keys

    # one chain on the base config: the paper's arms are dvc repro's (qann_pipeline.core.arms; a study of
    # an arm applies it to the base, `+arm@_global_=NAME`)
    data = {**cfg, "arms": {}} if isinstance(cfg, dict) else cfg
    cfg = load_config(data)  # the whole config: what dvc.yaml's check_config stage does, so it is not run
    stages = [s for s in stages if s != "check_config"]
    root = Path(root)
    skip = skipped_stages(cfg)
    key = job_key(data, [s for s in stages if s not in skip]) if isinstance(data, dict) else None
    paths = Paths({"paths": cfg.paths}, root)
    summary = _finished_before(root, key)
    if summary is not None:
        return summary
    store = StageCache(cache) if cache is not None and isinstance(data, dict) else None
    keys = stage_keys(data, [s for s in stages if s not in skip]) if store else {}
    job = _JobRun(cfg, data, root, paths, progress, store, keys)
    metrics: dict[str, Any] = {}
    times: dict[str, Any] = {}
    for name in stages:
        if name in skip:
            print(f"[{root}] {name} skipped: {skip[name]}", flush=True)
            continue
        metrics[name], times[name] = _run_stage(job, name)
    return _write_job(root, key, metrics, times)


def _seed_values(stage: dict, *keys: str) -> list[float]:
    """A stage's per-seed figure (``keys`` into each seed's metrics), of the seeds that have it."""
    vals = []
    for m in (stage.get("seeds") or {}).values():
        for k in keys:
            m = m.get(k) if isinstance(m, dict) else None
        if isinstance(m, (int, float)) and not isinstance(m, bool):
            vals.append(float(m))
    return vals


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
    (evaluate's ``value``); ``success_rate_lo/_hi`` and ``spl_lo/_hi``, evaluate's crossed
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


FAILURES_ENV = "QANN_SWEEP_FAILURES"  # the file a sweep's jobs name their failures in
SWEEP_PID_ENV = "QANN_SWEEP_PID"  # the pid of the `qann sweep` process that launched the jobs


def _log_failure(line: str) -> None:
    """A failed job's line in the file that ``qann sweep`` lists at its end (jobs on this host)."""
    log = os.environ.get(FAILURES_ENV)
    if log:
        with open(log, "a") as fh:
            fh.write(line + "\n")


def _resolved(cfg) -> dict[str, Any]:
    """A job's config as plain data; an interpolation that cannot be resolved (a loop such as
    ``ann.a=${ann.a}``) is a :class:`~qann_pipeline.core.config.ConfigError` naming the key."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from ..core.config import ConfigError, omegaconf_message

    try:
        return OmegaConf.to_container(cfg, resolve=True)
    except OmegaConfBaseException as exc:
        raise ConfigError(omegaconf_message(exc)) from None


def _die_with_sweep() -> None:
    """A job that descends from the ``qann sweep`` process (joblib's workers are its children,
    submitit_local's tasks the children of submitit's controller) ends when that process dies
    (:mod:`qann_pipeline.core.lifeline`); a job the launcher started elsewhere (a SLURM node, a ray
    worker) or in the sweep's own process is left to its launcher: a cluster's jobs outlive their
    submitter by design (``scancel`` stops them), and ray stops a dead driver's tasks."""
    from ..core.lifeline import watch_ancestor

    pid = os.environ.get(SWEEP_PID_ENV, "")
    if pid.isdigit() and int(pid) != os.getpid():
        watch_ancestor(int(pid))


class _QuietSacct(logging.Filter):
    """Drops submitit's "Bypassing sacct error" warnings (set QANN_SACCT_WARNINGS=1 to see them)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "Bypassing sacct error" not in record.getMessage()


def precheck_jobs(launcher, job_overrides, initial_job_idx: int) -> int:
    """Every job of a batch composed and validated in the launching process, before any job
    starts: a bad job's one line comes at once, whatever the launcher (its own run then fails
    alone with the same line and its failed.json, and the others go on). Returns the number of
    bad jobs. A config that cannot be composed here is left to the job to report."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from ..core.config import omegaconf_message

    bad = 0
    for k, overrides in enumerate(job_overrides):
        try:
            cfg = launcher.hydra_context.config_loader.load_sweep_config(launcher.config, list(overrides))
            data = OmegaConf.to_container(cfg, resolve=False)
            data.pop("hydra", None)
            load_config(OmegaConf.to_container(OmegaConf.create(data), resolve=True))
        except (QannError, OmegaConfBaseException) as exc:
            bad += 1
            text = exc if isinstance(exc, QannError) else omegaconf_message(exc)
            print(f"[job #{initial_job_idx + k}: {' '.join(overrides)}] error: {text} "
                  "(checked before launching; the other jobs run)", file=sys.stderr, flush=True)
        except Exception:  # noqa: BLE001 - not ours to judge here; the job reports it
            continue
    return bad


class _Refused(BaseException):
    """A sweep refused before any job is launched. A BaseException, so that it passes Hydra's own
    report of errors (which adds its traceback hint) and :func:`hydra_sweep` prints it in one line."""


class _SweepFolders:
    """The sweep folders this process launches into, each held (:func:`~.core.locks.exclusive`)
    from its first batch until :func:`hydra_sweep` returns: a second sweep on the same folder is
    refused at once, naming the folder and this process, instead of writing its jobs' results
    into the folders of this one's (a lock dies with its holder, ``kill -9`` included)."""

    def __init__(self):
        self.stack = contextlib.ExitStack()
        self.held: set[Path] = set()

    def hold(self, folder: Path) -> None:
        from ..core.locks import FolderInUse, exclusive

        folder = folder.resolve()
        if folder not in self.held:
            try:
                self.stack.enter_context(exclusive(folder, "sweep folder"))
            except FolderInUse as exc:
                raise _Refused(str(exc)) from None
            self.held.add(folder)

    def release(self) -> None:
        self.stack.close()
        self.held.clear()


_FOLDERS = _SweepFolders()


class _CheckedLaunch:
    """A launcher's ``launch`` with :func:`precheck_jobs` first; a
    module-level class, so that a launcher that pickles itself (submitit does) can still pickle it.
    A first batch whose every job fails the check launches nothing: the sweep stops at once."""

    def __init__(self, launcher):
        self.launcher = launcher
        self.launch = type(launcher).launch  # the class's function: pickled by name, never this wrapper

    def __call__(self, job_overrides, initial_job_idx):
        bad = precheck_jobs(self.launcher, job_overrides, initial_job_idx)
        if job_overrides and bad == len(job_overrides) and initial_job_idx == 0:
            raise _Refused(f"every job of the sweep ({bad}) failed its config check: nothing was launched")
        _no_idle_workers(self.launcher, len(job_overrides))
        return self.launch(self.launcher, job_overrides, initial_job_idx)


def _no_idle_workers(launcher, n_jobs: int) -> None:
    """Hydra's joblib launcher starts ``n_jobs`` workers (default: one per core) whatever the batch:
    a worker that never runs a job never watches ``qann sweep`` (:func:`_die_with_sweep`), so it would
    outlive a killed sweep, idle, for loky's five minutes. At most one worker per job of the batch."""
    from collections.abc import MutableMapping

    kwargs = getattr(launcher, "joblib", None)
    if isinstance(kwargs, MutableMapping) and n_jobs > 0:
        from joblib import effective_n_jobs

        kwargs["n_jobs"] = min(effective_n_jobs(kwargs.get("n_jobs", -1)), n_jobs)


def _checking_launchers():
    """Hydra's sweepers and launchers, wrapped: the sweep folder is held before the sweeper writes
    into it (its ``multirun.yaml``), and :func:`precheck_jobs` sees every batch first."""
    from contextlib import contextmanager

    from hydra.core.plugins import Plugins

    @contextmanager
    def patched():
        original, original_sweeper = Plugins.instantiate_launcher, Plugins.instantiate_sweeper

        def instantiate(self, *args, **kwargs):
            launcher = original(self, *args, **kwargs)
            launcher.launch = _CheckedLaunch(launcher)
            return launcher

        def instantiate_sweeper(self, *, config, **kwargs):
            _FOLDERS.hold(Path(str(config.hydra.sweep.dir)))
            return original_sweeper(self, config=config, **kwargs)

        Plugins.instantiate_launcher, Plugins.instantiate_sweeper = instantiate, instantiate_sweeper
        try:
            yield
        finally:
            Plugins.instantiate_launcher, Plugins.instantiate_sweeper = original, original_sweeper

    return patched()


def _hydra_args(argv: list[str]) -> list[str]:
    """Hydra's arguments: ``argv``, with the joblib launcher for a multirun that names none."""
    args = list(argv)
    if not any(a.startswith("hydra/launcher=") for a in args) and ("-m" in args or "--multirun" in args):
        args.append("hydra/launcher=joblib")
    return args


def _job_cache(sweep: dict[str, Any], cwd: str) -> Any:
    """A job's stage cache folder (``sweep.cache``, relative to where ``qann sweep`` ran), or None."""
    cache = sweep.get("cache")
    if cache is not None and not Path(cache).is_absolute():
        cache = Path(cwd) / cache
    return cache


def _job_done(out: Path, summary: dict[str, Any], sweep: dict[str, Any]) -> float:
    """A finished job's line (its verdicts, else its objective) and the objective for the sweeper."""
    objective = sweep.get("objective") or SweepConfig().objective
    shown = {k: v for k, v in summary.items() if k.startswith("verdict.")} or {
        objective: summary.get(objective), "evaluate.split": summary.get("evaluate.split")}
    print(f"[{out}] done: " + ", ".join(f"{k} {v}" for k, v in shown.items()), flush=True)
    value = summary.get(objective)
    return float(value) if value is not None else float("nan")


def _run_job(cfg) -> float | None:
    """One Hydra job: the whole pipeline in its own folder (held while it runs); a bad config or
    input fails this job alone with one line and its ``failed.json``, NaN to the sweeper."""
    from hydra.core.hydra_config import HydraConfig

    from ..core.locks import FolderInUse, exclusive

    hc = HydraConfig.get()
    out = Path(hc.runtime.output_dir)
    _die_with_sweep()
    try:
        data = _resolved(cfg)
        sweep = (data.get("sweep") or {})
        cache = _job_cache(sweep, hc.runtime.cwd)
        with exclusive(out, "job folder"):  # another sweep's job in this folder: this one fails alone
            (out / "failed.json").unlink(missing_ok=True)  # of an earlier run of this job
            summary = run_pipeline(data, out, progress=False, cache=cache)
    except FolderInUse as exc:  # another run's folder: say so, and leave its files (no failed.json there)
        print(f"[{out}] error: {exc}", file=sys.stderr, flush=True)
        _log_failure(f"{out}: {exc}")
        return float("nan")
    except QannError as exc:  # a bad value or input: this job fails with one line, the others go on
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        print(f"[{out}] error: {exc}", file=sys.stderr, flush=True)
        atomic_write_json(out / "failed.json", {"error": str(exc), "overrides": list(hc.overrides.task)})
        _log_failure(f"{out}: {exc}")
        return float("nan")
    return _job_done(out, summary, sweep)


@contextlib.contextmanager
def _sweep_process(args: list[str]):
    """Hydra's ``sys.argv`` and the jobs' environment (the failures file it yields, this pid) for
    the sweep's length; then the sweep folders released and everything as it was."""
    import tempfile

    saved, saved_env = sys.argv, {k: os.environ.get(k) for k in (FAILURES_ENV, SWEEP_PID_ENV)}
    sys.argv = ["qann-sweep"] + args
    fd, failures = tempfile.mkstemp(prefix="qann-sweep-failures-", suffix=".txt")
    os.close(fd)
    os.environ[FAILURES_ENV] = failures  # the jobs (joblib's workers, submitit's on this host) append to it
    os.environ[SWEEP_PID_ENV] = str(os.getpid())
    try:
        yield failures
    finally:
        _FOLDERS.release()
        sys.argv = saved
        for k, v in saved_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        Path(failures).unlink(missing_ok=True)


def _report_failures(lines: list[str]) -> int:
    """The failed jobs' lines at the sweep's end: 1 when there are any, else 0."""
    if lines:
        print(f"{len(lines)} job(s) failed (each folder holds failed.json; HYDRA_FULL_ERROR=1 shows the traceback):",
              file=sys.stderr)
        for line in lines:
            print(f"  {line}", file=sys.stderr)
        return 1
    return 0


def hydra_sweep(argv: list[str], config_dir: str | Path = "conf") -> int:
    """``qann sweep`` : run Hydra on ``conf/`` with ``argv`` (``-m`` and overrides)."""
    import hydra

    config_dir = Path(config_dir).resolve()
    if not (config_dir / "config.yaml").is_file():
        print(f"error: {config_dir}/config.yaml not found (run from the repository root or pass --config-dir)",
              file=sys.stderr)
        return 2
    args = _hydra_args(argv)
    if not os.environ.get("QANN_SACCT_WARNINGS"):
        # submitit polls sacct, which fails on clusters without accounting: a warning per poll and job
        logging.getLogger("submitit").addFilter(_QuietSacct())

    @hydra.main(version_base=None, config_path=str(config_dir), config_name="config")
    def _job(cfg) -> float | None:
        return _run_job(cfg)

    with _sweep_process(args) as failures:
        try:
            with _checking_launchers():
                _job()
            lines = Path(failures).read_text().splitlines()
        except _Refused as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    return _report_failures(lines)

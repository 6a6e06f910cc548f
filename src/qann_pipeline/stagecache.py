"""How a sweep's job runs (the ``sweep`` section) and the stage cache its jobs share.

A study's points often share their upstream stages: every point of the ``hidden`` study trains
the same Q-tables, only the network differs. With ``sweep.cache`` set (the studies set
``multirun/stage_cache``), :func:`qann_pipeline.sweep.run_pipeline` keys each stage by what it
reads, as dvc.yaml declares it (the stage's ``params``, its source files, and the keys of the
stages whose outputs it depends on), and copies a stage's outputs from
the cache where another job (of this sweep or an earlier one) already computed them under the
same key, instead of running it again. An entry is written atomically (a folder renamed into
place) under a lock, so two jobs that need the same key at once compute it once.

``sweep.objective`` is the figure a job returns to the sweeper (Optuna maximises it).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from .config import ConfigError

PACKAGE = Path(__file__).resolve().parent
DVC_YAML = PACKAGE.parents[1] / "dvc.yaml"
OBJECTIVE_METRICS = ("success_rate", "spl", "collision_rate", "path_ratio")
CACHE_FORMAT = 2  # of an entry (2: every file a stage writes, plots and metrics included)


@dataclass(frozen=True)
class SweepConfig:
    """A Hydra multirun job's settings; no stage reads them (``dvc repro`` ignores them)."""

    name: str | None = None  # the study (conf/study/<name>.yaml) the job belongs to, for its page
    objective: str = "q_ann_retrained.spl"  # <method>.<metric> a job returns to the sweeper (the best point of a page)
    cache: str | None = None  # the stage cache folder (relative: to where `qann sweep` ran); null: none
    warm_start: Any = None  # tuning studies: Optuna's first trial, tuned key -> its default (qann_pipeline.tuning)

    def check(self, prefix: str) -> None:
        from .methods import METHOD_NAMES

        if self.warm_start is not None and not isinstance(self.warm_start, dict):
            raise ConfigError(f"{prefix}.warm_start: expected a mapping of tuned key -> value, got {self.warm_start!r}")
        method, _, metric = self.objective.rpartition(".")
        if method not in METHOD_NAMES or metric not in OBJECTIVE_METRICS:
            raise ConfigError(f"{prefix}.objective: must be <method>.<metric> with a method of "
                              f"{', '.join(METHOD_NAMES)} and a metric of {', '.join(OBJECTIVE_METRICS)}, "
                              f"got {self.objective!r}")


# -- the stages' declared inputs, from dvc.yaml -------------------------------------------------


@lru_cache(maxsize=1)
def stage_specs(dvc_yaml: Path = DVC_YAML) -> dict[str, dict[str, list[str]]]:
    """Per stage of dvc.yaml: its ``params`` (dotted keys), ``deps`` and ``outs`` (its outs, plots
    and metrics: every file it writes; raw strings, ``${paths.*}`` unresolved). Empty when the file is not there (an installed package without
    the repository): then nothing is cached."""
    import yaml

    if not Path(dvc_yaml).is_file():
        return {}
    stages = yaml.safe_load(Path(dvc_yaml).read_text())["stages"]

    def names(items):
        return [next(iter(i)) if isinstance(i, dict) else i for i in items or []]

    return {name: {"params": names(s.get("params")), "deps": names(s.get("deps")),
                   "outs": names(s.get("outs")) + names(s.get("plots")) + names(s.get("metrics"))}
            for name, s in stages.items()}


_PATH_REF = re.compile(r"\$\{paths\.([a-z_]+)\}")


def resolve(item: str, paths: dict[str, str]) -> str:
    """A dvc.yaml path with its ``${paths.key}`` references filled in from the config's paths."""
    return _PATH_REF.sub(lambda m: str(paths[m.group(1)]), item)


def _get(cfg: dict[str, Any], dotted: str) -> Any:
    node: Any = cfg
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


REPO = PACKAGE.parents[1]


def _numbers(value: Any) -> Any:
    """Integers as floats, so that ``ann.a=4`` (Optuna's draw) and ``4.0`` (conf/) key alike."""
    if isinstance(value, dict):
        return {k: _numbers(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_numbers(v) for v in value]
    if isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


@lru_cache(maxsize=None)
def source_hash(*files: str) -> str:
    """The content of the source ``files`` (paths relative to the repository; a folder: every .py
    file under it): a cached stage of other code is not reused."""
    h = hashlib.sha256()
    for name in sorted(files):
        path = REPO / name
        for f in sorted(path.rglob("*.py")) if path.is_dir() else [path]:
            h.update(str(f.relative_to(REPO)).encode())
            h.update(f.read_bytes() if f.is_file() else b"<missing>")
    return h.hexdigest()


def stage_keys(cfg: dict[str, Any], stages) -> dict[str, str]:
    """Per stage of ``stages`` (in run order): the hash of its params' values, of its source
    files and of the keys of the earlier stages whose outputs it reads (dvc.yaml's ``deps``), so
    that a change upstream reaches it."""
    specs = stage_specs()
    paths = cfg["paths"]
    keys: dict[str, str] = {}
    outs_of: dict[str, set[str]] = {}
    for name in stages:
        spec = specs.get(name)
        if spec is None:
            continue
        deps = {resolve(d, paths).rstrip("/") for d in spec["deps"]}
        upstream = {up: k for up, k in keys.items() if outs_of[up] & deps}
        code = tuple(d for d in deps if d.startswith("src/"))
        blob = json.dumps({"stage": name, "format": CACHE_FORMAT, "source": source_hash(*code),
                           "params": {p: _numbers(_get(cfg, p)) for p in spec["params"]}, "upstream": upstream},
                          sort_keys=True, default=str)
        keys[name] = hashlib.sha256(blob.encode()).hexdigest()[:24]
        outs_of[name] = {resolve(o, paths).rstrip("/") for o in spec["outs"]}
    return keys


def stage_outs(cfg: dict[str, Any], stage: str) -> list[str]:
    """The stage's outputs (relative paths) as dvc.yaml declares them."""
    return [resolve(o, cfg["paths"]).rstrip("/") for o in stage_specs()[stage]["outs"]]


# -- the cache --------------------------------------------------------------------------------


@contextlib.contextmanager
def _locked(lock: Path):
    import fcntl

    lock.parent.mkdir(parents=True, exist_ok=True)
    with open(lock, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _copy(src: Path, dst: Path) -> None:
    if src.is_dir():
        shutil.copytree(src, dst, dirs_exist_ok=True)
    else:
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst)


class StageCache:
    """Outputs of stages by key, under ``root``/<stage>/<key>/ (the outputs at their relative
    paths, and ``entry.json``: the stage's metrics)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)

    def entry(self, stage: str, key: str) -> Path:
        return self.root / stage / key

    @contextlib.contextmanager
    def hold(self, stage: str, key: str):
        """The lock of one entry: a second job that needs it waits, then finds it filled."""
        with _locked(self.root / stage / f"{key}.lock"):
            yield

    def restore(self, stage: str, key: str, outs: list[str], job_root: Path) -> dict | None:
        """Copy a filled entry's outputs into ``job_root`` and return its metrics; None if empty."""
        entry = self.entry(stage, key)
        meta = entry / "entry.json"
        if not meta.is_file():
            return None
        for rel in outs:
            src = entry / "outs" / rel
            if src.exists():
                dst = job_root / rel
                if dst.is_dir():
                    shutil.rmtree(dst)
                _copy(src, dst)
        return json.loads(meta.read_text())["metrics"]

    def store(self, stage: str, key: str, outs: list[str], job_root: Path, metrics: dict) -> None:
        """Copy a stage's outputs from ``job_root`` into a new entry (renamed into place)."""
        entry = self.entry(stage, key)
        if (entry / "entry.json").is_file():
            return
        entry.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{key}.", dir=entry.parent))
        try:
            for rel in outs:
                src = job_root / rel
                if src.exists():
                    _copy(src, tmp / "outs" / rel)
            (tmp / "entry.json").write_text(json.dumps({"stage": stage, "key": key, "job": str(job_root),
                                                        "metrics": metrics}, default=str))
            if entry.exists():
                shutil.rmtree(entry)
            os.replace(tmp, entry)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)


def job_key(cfg: dict[str, Any], stages) -> str:
    """A job's whole config (but ``sweep`` and ``jobs``, which change no output) and the keys of
    its ``stages`` (their source files included): a rerun of a study recognises the jobs that
    finished under this key (their summary is rebuilt from their stage metrics)."""
    data = {k: v for k, v in cfg.items() if k not in ("sweep", "jobs", "hydra")}
    blob = json.dumps({"config": data, "stages": stage_keys(cfg, stages)}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]

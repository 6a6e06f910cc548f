"""The stage cache a sweep's jobs share (the ``sweep`` section's dataclass, ``SweepConfig``, lives in
:mod:`qann_pipeline.pipeline.settings` with every other section).

A study's points often share their upstream stages: every point of the ``hidden`` study trains
the same Q-tables, only the network differs. With ``sweep.cache`` set (the studies set
``multirun/stage_cache``), :func:`qann_pipeline.sweeps.sweep.run_pipeline` keys each stage by what it
reads, as dvc.yaml declares it (the stage's ``params``, its source files, and the keys of the
stages whose outputs it depends on), and copies a stage's outputs from
the cache where another job (of this sweep or an earlier one) already computed them under the
same key, instead of running it again. An entry is written atomically (a folder renamed into
place) under a lock, so two jobs that need the same key at once compute it once; its record,
written last, holds every file's SHA-256, checked before the files are used (a damaged entry is
dropped and recomputed).

``sweep.objective`` is the figure a job returns to the sweeper (Optuna maximises it).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import shutil
from functools import lru_cache
from pathlib import Path
from typing import Any

PACKAGE = Path(__file__).resolve().parents[1]  # qann_pipeline/
DVC_YAML = PACKAGE.parents[1] / "dvc.yaml"
CACHE_FORMAT = 4  # of an entry (2: every file a stage writes, plots and metrics included; 3: checksums; 4: keyed by
# the resolved deps and outs)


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

    # A sweep job trains one chain on the base config (qann_pipeline.core.arms): a stage dvc.yaml runs
    # once per arm (``foreach``) is read as that one chain's stage (its ``--arm`` params dropped,
    # its arm folders read back as the chain's own by :func:`resolve`), and the shared stages'
    # deps on the arms' folders as deps on what those stages write.
    specs, arm_data, arm_reports = {}, [], []
    for name, st in stages.items():
        if name == "train_baseline":
            # the further baselines (a foreach over ``baselines``, not over the arms): never cached;
            # evaluate's key holds the whole ``baselines`` section and evaluate's sources load them
            continue
        body = st.get("do", st)
        outs = names(body.get("outs")) + names(body.get("plots")) + names(body.get("metrics"))
        specs[name] = {"params": [p for p in names(body.get("params")) if "${key}" not in p],
                       "deps": names(body.get("deps")), "outs": outs}
        if "foreach" in st:
            arm_data += [o for o in outs if o.startswith(ARM_DATA_REF)]
            arm_reports += [o for o in outs if o.startswith(ARM_REPORTS_REF)]
    for spec in specs.values():
        spec["deps"] = [x for d in spec["deps"] for x in
                        (arm_data if d == "${paths.arms}" else arm_reports if d == "${paths.arm_reports}"
                         else ["${paths.dqn_dir}"] if d == "${paths.models}" else [d])]
    return specs


ARM_DATA_REF = "${paths.arms}/${key}/"
ARM_REPORTS_REF = "${paths.arm_reports}/${key}/"


_PATH_REF = re.compile(r"\$\{paths\.([a-z_]+)\}")


def resolve(item: str, paths: dict[str, str]) -> str:
    """A dvc.yaml path with its ``${paths.key}`` references filled in from the config's paths;
    an arm's folder (``${paths.arms}/${key}/qtable``, ``${paths.arm_reports}/${key}/metrics/``)
    as the one chain's (``data/qtable``, ``reports/metrics/``): the layout of
    :meth:`qann_pipeline.core.paths.Paths.arm`."""
    from ..core.paths import ARM_FOLDERS

    if item.startswith(ARM_DATA_REF):
        item = f"{Path(paths['arms']).parent.as_posix()}/{item[len(ARM_DATA_REF):]}"
    elif item.startswith(ARM_REPORTS_REF):
        rest = item[len(ARM_REPORTS_REF):]
        for k in ARM_FOLDERS:
            folder = Path(paths[k]).name + "/"
            if rest.startswith(folder):
                item = f"{paths[k]}/{rest[len(folder):]}"
                break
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
        outs = sorted(resolve(o, paths).rstrip("/") for o in spec["outs"])
        # the resolved deps and outs too: ``paths`` is no stage's param (dvc.lock records where they are)
        blob = json.dumps({"stage": name, "format": CACHE_FORMAT, "source": source_hash(*code),
                           "params": {p: _numbers(_get(cfg, p)) for p in spec["params"]}, "upstream": upstream,
                           "deps": sorted(deps), "outs": outs},
                          sort_keys=True, default=str)
        keys[name] = hashlib.sha256(blob.encode()).hexdigest()[:24]
        outs_of[name] = {resolve(o, paths).rstrip("/") for o in spec["outs"]}
    return keys


def stage_outs(cfg: dict[str, Any], stage: str) -> list[str]:
    """The stage's outputs (relative paths) as dvc.yaml declares them."""
    return [resolve(o, cfg["paths"]).rstrip("/") for o in stage_specs()[stage]["outs"]]


# -- the cache --------------------------------------------------------------------------------


def _copy(src: Path, dst: Path) -> None:
    if src.is_dir():
        shutil.copytree(src, dst, dirs_exist_ok=True)
    else:
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _manifest(folder: Path) -> dict[str, dict[str, Any]]:
    """Every file under ``folder``: its relative path -> size [bytes] and SHA-256."""
    if not folder.is_dir():
        return {}
    return {f.relative_to(folder).as_posix(): {"size": f.stat().st_size, "sha256": _sha256(f)}
            for f in sorted(folder.rglob("*")) if f.is_file()}


class CorruptEntry(Exception):
    """A cache entry whose record is missing, unreadable or does not match its files."""


MARKER = ".qann-stage-cache"  # at a cache's root: what `qann cache` needs before it removes anything
KEY = re.compile(r"[0-9a-f]{24}")  # an entry's folder name (stage_keys)
TEMPORARY = re.compile(r"\.[0-9a-f]{24}\.(?:[a-z0-9_]{8}|old\.\d+|dropped\.\d+)")  # atomic_write_dir's and drop's


def _digest(record: dict) -> str:
    """The SHA-256 of a record's content but its digest (sorted JSON), so that an edited metric
    is caught as surely as an edited file."""
    body = {k: v for k, v in record.items() if k != "digest"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, default=str).encode()).hexdigest()


def _is_file_record(want: Any) -> bool:
    return (isinstance(want, dict) and type(want.get("size")) is int and isinstance(want.get("sha256"), str))


class StageCache:
    """Outputs of stages by key, under ``root``/<stage>/<key>/: the outputs at their relative paths
    under ``outs/``, and ``entry.json``, written last: the stage's metrics and the size and SHA-256
    of every file under ``outs/``. An entry is built in a temporary folder and renamed into place,
    so a folder without a readable ``entry.json`` is not an entry; before its files are used they
    are checked against the record, and a bad entry (a truncated file, an edited one, a file
    missing or added, a damaged record) is dropped with one line saying so and the stage runs
    again. ``qann cache verify`` and ``qann cache prune`` keep a cache in check."""

    def __init__(self, root: str | Path):
        self.root = Path(root)

    def entry(self, stage: str, key: str) -> Path:
        return self.root / stage / key

    def lock(self, stage: str, key: str) -> Path:
        return self.root / stage / f"{key}.lock"

    @contextlib.contextmanager
    def hold(self, stage: str, key: str):
        """The lock of one entry: a second job that needs it waits, then finds it filled."""
        from ..core.locks import waiting

        with waiting(self.lock(stage, key)):
            yield

    @staticmethod
    def check(entry: Path) -> dict:
        """An entry's record, after its files are checked against it; :class:`CorruptEntry` naming
        the first problem otherwise."""
        meta = entry / "entry.json"
        try:
            record = json.loads(meta.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise CorruptEntry("entry.json: missing (an unfinished entry)") from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise CorruptEntry(f"entry.json: unreadable ({type(exc).__name__})") from None
        if (not isinstance(record, dict) or record.get("format") != CACHE_FORMAT
                or not isinstance(record.get("metrics"), dict) or not isinstance(record.get("files"), dict)
                or not all(_is_file_record(w) for w in record["files"].values())):
            raise CorruptEntry("entry.json: not a record of this cache format")
        if record.get("digest") != _digest(record):
            raise CorruptEntry("entry.json: its content does not match its digest (edited or damaged)")
        try:
            found = _manifest(entry / "outs")
        except OSError as exc:
            raise CorruptEntry(f"outs: unreadable ({exc.strerror or type(exc).__name__})") from None
        for rel, want in record["files"].items():
            got = found.get(rel)
            if got is None:
                raise CorruptEntry(f"outs/{rel}: missing")
            if got != want:
                raise CorruptEntry(f"outs/{rel}: {got['size']} bytes, SHA-256 {got['sha256'][:12]}..., recorded "
                                   f"{want.get('size')} bytes, {str(want.get('sha256'))[:12]}...")
        extra = sorted(set(found) - set(record["files"]))
        if extra:
            raise CorruptEntry(f"outs/{extra[0]}: not in the record")
        return record

    def drop(self, entry: Path) -> None:
        """Remove an entry (renamed aside first, so that no reader finds half of it)."""
        if entry.exists():
            aside = entry.with_name(f".{entry.name}.dropped.{os.getpid()}")
            os.replace(entry, aside)
            shutil.rmtree(aside, ignore_errors=True)

    def restore(self, stage: str, key: str, outs: list[str], job_root: Path) -> dict | None:
        """Copy a filled entry's outputs into ``job_root`` and return its metrics; None if there is
        no entry, or if the entry was bad (dropped, with one line on stderr: the caller recomputes).
        Call it holding the entry's lock (:meth:`hold`)."""
        import sys

        entry = self.entry(stage, key)
        if not entry.exists():
            return None
        try:
            record = self.check(entry)
        except CorruptEntry as exc:
            print(f"[{job_root}] {stage}: the stage cache's entry {entry} is damaged ({exc}): dropped, "
                  "the stage runs again", file=sys.stderr, flush=True)
            self.drop(entry)
            return None
        from ..core.lifeline import check_parent

        check_parent()  # an orphaned job copies nothing into its folder
        for rel in outs:
            src = entry / "outs" / rel
            if src.exists():
                dst = job_root / rel
                if dst.is_dir():
                    shutil.rmtree(dst)
                _copy(src, dst)
        os.utime(entry / "entry.json")  # the entry's last use, for `qann cache prune --unused-days`
        return record["metrics"]

    def store(self, stage: str, key: str, outs: list[str], job_root: Path, metrics: dict) -> None:
        """Copy a stage's outputs from ``job_root`` into a new entry (renamed into place): the files
        first, then their record, fsynced, then the rename."""
        from ..core.io import atomic_write_dir, atomic_write_text

        entry = self.entry(stage, key)
        if (entry / "entry.json").is_file():
            return

        def fill(tmp: Path) -> None:
            for rel in outs:
                src = job_root / rel
                if src.exists():
                    _copy(src, tmp / "outs" / rel)
            record = json.loads(json.dumps({"format": CACHE_FORMAT, "stage": stage, "key": key, "job": str(job_root),
                                            "files": _manifest(tmp / "outs"), "metrics": metrics}, default=str))
            record["digest"] = _digest(record)
            atomic_write_text(tmp / "entry.json", json.dumps(record))

        marker = self.root / MARKER
        if not marker.is_file():
            atomic_write_text(marker, f"a qann-pipeline stage cache (format {CACHE_FORMAT}): `qann cache verify|prune`\n")
        atomic_write_dir(entry, fill)

    # -- upkeep: qann cache verify / prune ------------------------------------------------------

    def is_cache(self) -> bool:
        """Whether ``root`` is a stage cache (its marker, written with its first entry)."""
        return (self.root / MARKER).is_file()

    def _stages(self) -> list[Path]:
        if not self.root.is_dir():
            return []
        return [d for d in sorted(self.root.iterdir()) if d.is_dir() and d.name in stage_specs()]

    def entries(self) -> list[tuple[str, Path]]:
        """Every (stage, entry folder) of the cache, finished or not: folders named like a key under
        a folder named like a stage of dvc.yaml (nothing else is ever counted, or removed)."""
        return [(d.name, e) for d in self._stages() for e in sorted(d.iterdir()) if e.is_dir() and KEY.fullmatch(e.name)]

    def leftovers(self) -> list[Path]:
        """Temporary folders (named as :func:`~qann_pipeline.core.io.atomic_write_dir` and :meth:`drop` name
        them) that no live process is filling: a job killed while storing."""
        from ..core.locks import is_held

        return [tmp for d in self._stages() for tmp in sorted(d.glob(".*"))
                if tmp.is_dir() and TEMPORARY.fullmatch(tmp.name) and not is_held(d / f"{tmp.name[1:25]}.lock")]

    def verify(self, drop: bool = False) -> list[tuple[Path, str, bool]]:
        """Check every entry against its record; ``drop``: remove the bad ones (each under its lock,
        skipping one a job holds). Returns (entry, problem, dropped) for every bad entry."""
        bad = []
        for stage, entry in self.entries():
            try:
                self.check(entry)
            except CorruptEntry as exc:
                bad.append((entry, str(exc), drop and self._drop_unheld(stage, entry)))
        return bad

    def _drop_unheld(self, stage: str, entry: Path) -> bool:
        """Remove ``entry`` unless a job holds its lock now; whether it was removed."""
        from ..core.locks import try_hold

        fh = try_hold(self.lock(stage, entry.name))
        if fh is None:
            return False  # a job is using it now
        with fh:
            self.drop(entry)  # the lock file stays: a job may be waiting on it
        return True

    def prune(self, unused_days: float | None = None, max_bytes: int | None = None,
              now: float | None = None) -> list[tuple[Path, int]]:
        """Remove the entries not used for ``unused_days`` (the time of their last store or restore),
        then the least recently used ones until the cache holds at most ``max_bytes``, and every
        leftover temporary folder; an entry a job holds is kept. Returns (entry, bytes) removed."""
        import time

        now = time.time() if now is None else now
        items = []
        for stage, entry in self.entries():
            try:  # an entry a job drops meanwhile is skipped
                meta = entry / "entry.json"
                used = meta.stat().st_mtime if meta.is_file() else entry.stat().st_mtime
                size = sum(f.stat().st_size for f in entry.rglob("*") if f.is_file())
            except FileNotFoundError:
                continue
            items.append((used, stage, entry, size))
        items.sort(key=lambda t: (t[0], str(t[2])))
        total = sum(t[3] for t in items)
        removed = []
        for used, stage, entry, size in items:
            old = unused_days is not None and now - used > unused_days * 86400.0
            over = max_bytes is not None and total > max_bytes
            if (old or over) and self._drop_unheld(stage, entry):
                removed.append((entry, size))
                total -= size
        for tmp in self.leftovers():
            shutil.rmtree(tmp, ignore_errors=True)
        return removed


def job_key(cfg: dict[str, Any], stages) -> str:
    """A job's whole config (but ``sweep`` and ``jobs``, which change no output) and the keys of
    its ``stages`` (their source files included): a rerun of a study recognises the jobs that
    finished under this key (their summary is rebuilt from their stage metrics)."""
    data = {k: v for k, v in cfg.items() if k not in ("sweep", "jobs", "hydra")}
    blob = json.dumps({"config": data, "stages": stage_keys(cfg, stages)}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]

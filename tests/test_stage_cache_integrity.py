"""The stage cache trusts no entry it has not checked: each entry's record (written last) holds the
size and SHA-256 of every file; a damaged entry is dropped, with one line, and recomputed; `qann
cache verify` and `qann cache prune` keep a cache in check."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from qann_pipeline.sweeps.stagecache import StageCache

OUTS = ["data/qtable", "reports/plots/qlearn_curve.csv", "reports/metrics/qlearn.json"]
K1 = "0123456789abcdef01234567"  # an entry's key: 24 hex digits, as stage_keys makes them
KEYS = {"old": "a" * 24, "mid": "b" * 24, "new": "c" * 24}


def _job(root: Path, tag: str = "a") -> Path:
    (root / "data/qtable/seed_0").mkdir(parents=True)
    (root / "data/qtable/seed_0/qtable.npz").write_bytes(os.urandom(4096))
    (root / "reports/plots").mkdir(parents=True)
    (root / "reports/plots/qlearn_curve.csv").write_text("seed,episode,success\n" + "0,1,0.5\n" * 500)
    (root / "reports/metrics").mkdir(parents=True)
    (root / "reports/metrics/qlearn.json").write_text(json.dumps({"tag": tag}))
    return root


def _stored(tmp_path) -> tuple[StageCache, Path]:
    store = StageCache(tmp_path / "cache")
    job = _job(tmp_path / "job")
    with store.hold("qlearn", K1):
        store.store("qlearn", K1, OUTS, job, {"seeds": {"0": {"success": 0.5}}})
    return store, job


def _restore(store, dest: Path):
    with store.hold("qlearn", K1):
        return store.restore("qlearn", K1, OUTS, dest)


def test_an_intact_entry_restores_byte_for_byte(tmp_path):
    store, job = _stored(tmp_path)
    record = json.loads((store.entry("qlearn", K1) / "entry.json").read_text())
    assert set(record["files"]) == {"data/qtable/seed_0/qtable.npz", "reports/plots/qlearn_curve.csv",
                                    "reports/metrics/qlearn.json"}
    assert _restore(store, tmp_path / "b") == {"seeds": {"0": {"success": 0.5}}}
    for rel in record["files"]:
        assert (tmp_path / "b" / rel).read_bytes() == (job / rel).read_bytes()
    assert store.verify() == []


@pytest.mark.parametrize("damage, problem", [
    (lambda e: _truncate(e / "outs/reports/plots/qlearn_curve.csv"),
     r"outs/reports/plots/qlearn_curve\.csv: 1\d\d bytes, SHA-256 .*, recorded 4\d\d\d bytes"),
    (lambda e: _truncate(e / "outs/data/qtable/seed_0/qtable.npz"), r"outs/data/qtable/seed_0/qtable\.npz: "),
    (lambda e: (e / "outs/data/qtable/seed_0/qtable.npz").unlink(), r"outs/data/qtable/seed_0/qtable\.npz: missing"),
    (lambda e: (e / "outs/reports/extra.csv").write_text("x"), r"outs/reports/extra\.csv: not in the record"),
    (lambda e: (e / "entry.json").write_text(""), r"entry\.json: unreadable \(JSONDecodeError\)"),
    (lambda e: (e / "entry.json").write_text("[1, 2]"), r"entry\.json: not a record of this cache format"),
    (lambda e: (e / "entry.json").unlink(), r"entry\.json: missing \(an unfinished entry\)"),
    (lambda e: _edit_record(e, lambda r: r["files"].update({k: "x" for k in r["files"]})),
     r"entry\.json: not a record of this cache format"),
    (lambda e: _edit_record(e, lambda r: r["metrics"]["seeds"]["0"].update(success=0.9)),
     r"entry\.json: its content does not match its digest"),
])
def test_a_damaged_entry_is_dropped_with_one_line_and_recomputed(tmp_path, capsys, damage, problem):
    """Before: a truncated CSV was copied silently, a truncated npz failed every later job, an empty
    entry.json raised a traceback."""
    import re

    store, job = _stored(tmp_path)
    entry = store.entry("qlearn", K1)
    damage(entry)
    assert [p for _, p, _ in store.verify()] and re.search(problem, store.verify()[0][1])
    assert _restore(store, tmp_path / "b") is None  # the caller runs the stage again
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(rf"qlearn: the stage cache's entry {re.escape(str(entry))} is damaged "
                                       rf"\({problem}.*\): dropped, the stage runs again", err[0]), err
    assert not entry.exists() and not (tmp_path / "b").exists()
    with store.hold("qlearn", K1):  # the recomputed stage's outputs make a good entry again
        store.store("qlearn", K1, OUTS, job, {"seeds": {}})
    assert _restore(store, tmp_path / "c") == {"seeds": {}} and store.verify() == []


def _edit_record(entry: Path, change) -> None:
    record = json.loads((entry / "entry.json").read_text())
    change(record)
    (entry / "entry.json").write_text(json.dumps(record))


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 30])


@pytest.mark.slow
def test_a_job_on_a_damaged_cache_recomputes_and_matches_an_uncached_run(tmp_path):
    """run_pipeline end to end: the cached Q-table truncated between two jobs of the same key; the
    second job says so, recomputes the stage and gets the figures of a job without any cache."""
    import contextlib
    import io

    import yaml

    from qann_pipeline.cli import compose_params
    from qann_pipeline.sweeps.sweep import run_pipeline

    conf = Path(__file__).resolve().parents[1] / "conf"
    cfg = yaml.safe_load(compose_params(conf, ["experiment=debug", "study=qann", "seeds=[0]", "jobs=1",
                                               "evaluate.methods=[q_only]", "sweep.objective=q_only.spl"]))
    cache = tmp_path / "cache"
    with contextlib.redirect_stdout(io.StringIO()):
        first = run_pipeline(cfg, tmp_path / "a", cache=cache)
    npz = next((cache / "qlearn").glob("*/outs/**/qtable.npz"))
    _truncate(npz)
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()) as out, contextlib.redirect_stderr(err):
        second = run_pipeline(cfg, tmp_path / "b", cache=cache)
    assert "qlearn: the stage cache's entry" in err.getvalue() and "is damaged" in err.getvalue()
    assert "qlearn ..." in out.getvalue()  # recomputed
    assert "generate_worlds: the same inputs ran before" in out.getvalue()  # the intact entry is used
    assert second == first
    assert StageCache(cache).verify() == []


def test_prune_by_age_and_by_size_keeps_a_held_entry_and_removes_leftovers(tmp_path):
    store = StageCache(tmp_path / "cache")
    now = time.time()
    for i, (name, key) in enumerate(KEYS.items()):
        job = _job(tmp_path / f"job_{name}", name)
        store.store("qlearn", key, OUTS, job, {})
        t = now - (10 - 4 * i) * 86400  # used 10, 6 and 2 days ago
        os.utime(store.entry("qlearn", key) / "entry.json", (t, t))
    (tmp_path / f"cache/qlearn/.{KEYS['old']}.x1y2z3w4").mkdir()  # a killed job's temporary folder
    (tmp_path / "cache/qlearn/.keep").mkdir()  # not ours: never touched
    (tmp_path / "cache/notes").mkdir()  # not a stage: never touched
    removed = store.prune(unused_days=7, now=now)
    assert [e.name for e, _ in removed] == [KEYS["old"]]
    assert not (tmp_path / f"cache/qlearn/.{KEYS['old']}.x1y2z3w4").exists()
    size = sum(f.stat().st_size for f in store.entry("qlearn", KEYS["new"]).rglob("*") if f.is_file())
    with store.hold("qlearn", KEYS["mid"]):  # a job is using "mid", the least recent: the next one goes instead
        removed = store.prune(max_bytes=size, now=now)
    assert [e.name for e, _ in removed] == [KEYS["new"]]
    assert [e.name for _, e in store.entries()] == [KEYS["mid"]]
    assert [e.name for e, _ in store.prune(max_bytes=0, now=now)] == [KEYS["mid"]] and store.entries() == []
    assert (tmp_path / "cache/qlearn/.keep").is_dir() and (tmp_path / "cache/notes").is_dir()


@pytest.mark.slow
def test_qann_cache_verify_and_prune_on_the_command_line(tmp_path):
    store, _ = _stored(tmp_path)
    _truncate(store.entry("qlearn", K1) / "outs/reports/plots/qlearn_curve.csv")

    def qann(*args):
        return subprocess.run([sys.executable, "-m", "qann_pipeline.cli", "cache", *args], capture_output=True,
                              text=True, timeout=120)

    res = qann("verify", str(tmp_path / "cache"))
    assert res.returncode == 1 and "Traceback" not in res.stderr
    assert res.stdout.startswith(f"{store.entry('qlearn', K1)}: outs/reports/plots/qlearn_curve.csv: ")
    assert "1 entries, 1 bad (0 dropped)" in res.stderr
    res = qann("verify", "--drop", str(tmp_path / "cache"))
    assert res.returncode == 0 and res.stdout.rstrip().endswith("; dropped")
    assert not store.entry("qlearn", K1).exists()
    res = qann("prune", str(tmp_path / "nowhere"), "--unused-days", "1")
    assert res.returncode == 2 and res.stderr.strip() == (f"error: {tmp_path / 'nowhere'}: no such folder "
                                                          "(a stage cache: sweep.cache)")
    multirun = tmp_path / "multirun" / "2026-12-16" / "11-00-00" / "0"  # a folder that is not a cache
    multirun.mkdir(parents=True)
    for args in (["verify", "--drop"], ["prune", "--max-size", "0"]):
        res = qann(*args, str(tmp_path / "multirun"))
        assert res.returncode == 2 and res.stderr.strip() == (f"error: {tmp_path / 'multirun'}: not a stage cache "
                                                              "(no .qann-stage-cache file; sweep.cache names the folder)")
    assert multirun.is_dir()  # nothing removed
    res = qann("prune", str(tmp_path / "cache"), "--max-size", "1e300")  # no limit, no overflow
    assert res.returncode == 0 and "0 entries removed" in res.stderr
    res = qann("prune", str(tmp_path / "cache"), "--max-size", "-1")
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    assert "argument --max-size: expected a finite number >= 0, got '-1'" in res.stderr

"""The ``qann`` command on hostile arguments: every numeric option range-checked as the config is
(before: ``--robot-radius nan`` crashed a numba kernel, ``-1`` passed a start inside an obstacle,
``--seed -1`` was a traceback), an interpolation loop in an override, an output folder that cannot
be written (read-only or full: before, an OSError traceback after the whole evaluation)."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
OFFICE = REPO / "examples/worlds/office.json"
MAP = REPO / "examples/maps/office.yaml"


def qann(*args, cwd=REPO, timeout=180):
    t0 = time.monotonic()
    res = subprocess.run([sys.executable, "-m", "qann_pipeline.cli", *map(str, args)], capture_output=True,
                         text=True, cwd=cwd, timeout=timeout)
    res.seconds = time.monotonic() - t0
    return res


def one_line(res, rc=2) -> str:
    assert res.returncode == rc, (res.returncode, res.stderr[-2000:])
    assert "Traceback" not in res.stderr, res.stderr[-2000:]
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.parametrize("args, option, want", [
    (["world", "validate", "--robot-radius", "nan", OFFICE], "--robot-radius", "a finite number > 0, got 'nan'"),
    (["world", "validate", "--robot-radius", "-1", OFFICE], "--robot-radius", "a finite number > 0, got '-1'"),
    (["world", "validate", "--robot-radius", "inf", OFFICE], "--robot-radius", "a finite number > 0, got 'inf'"),
    (["world", "render", OFFICE, "--out", "x.png", "--robot-radius", "0"], "--robot-radius", "> 0, got '0'"),
    (["world", "import", MAP, "--out", "x.json", "--robot-radius", "nan"], "--robot-radius", "got 'nan'"),
    (["world", "import", MAP, "--out", "x.json", "--seed", "-1"], "--seed", "an integer >= 0, got '-1'"),
    (["world", "import", MAP, "--out", "x.json", "--tasks", "-3"], "--tasks", "an integer >= 0, got '-3'"),
    (["world", "import", MAP, "--out", "x.json", "--task", "1", "nan", "2", "3"], "--task", "a finite number"),
    (["world", "import", MAP, "--out", "x.json", "--min-distance", "-0.5"], "--min-distance", ">= 0"),
    (["world", "generate", "--seed", "-1", "--out", "x.json"], "--seed", "an integer >= 0, got '-1'"),
    (["world", "generate", "--seed", "1", "--goals", "0", "--out", "x.json"], "--goals", "an integer >= 1"),
    (["bench", "planner", "--sizes", "10", "-5"], "--sizes", "an integer >= 1, got '-5'"),
    (["bench", "env", "--steps", "1e9"], "--steps", "an integer >= 1, got '1e9'"),
])
def test_numeric_options_are_range_checked_in_one_line(tmp_path, args, option, want):
    line = one_line(qann(*args, cwd=tmp_path))
    assert f"error: argument {option}" in line and want in line, line
    assert not list(tmp_path.iterdir())  # nothing written


def test_an_interpolation_loop_is_one_line():
    res = qann("params", "ann.a=${ann.a}", "--out", "/dev/null")
    assert one_line(res) == "config error: ann.a: Recursive interpolation detected"


@pytest.mark.slow
def test_an_output_folder_under_a_file_fails_before_the_evaluation(tmp_path):
    (tmp_path / "file").write_text("")
    res = qann("evaluate", "--worlds", OFFICE, "--methods", "straight_to_goal", "--out", tmp_path / "file/out", cwd=tmp_path)
    assert one_line(res) == f"error: {tmp_path / 'file/out'}: cannot write here (Not a directory)"
    assert res.seconds < 60


@pytest.fixture
def tiny_fs(tmp_path):
    """A 64 KiB tmpfs (root only; skipped where mounting is not allowed)."""
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here (needs root)")
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


@pytest.mark.slow
def test_a_full_or_read_only_file_system_fails_before_the_evaluation(tiny_fs):
    res = qann("evaluate", "--worlds", OFFICE, "--methods", "straight_to_goal", "--out", tiny_fs / "out")
    assert one_line(res) == f"error: {tiny_fs / 'out'}: cannot write here (No space left on device)"
    assert not (tiny_fs / "out" / "episodes.csv").exists()
    subprocess.run(["mount", "-o", "remount,ro", str(tiny_fs)], check=True)
    res = qann("evaluate", "--worlds", OFFICE, "--methods", "straight_to_goal", "--out", tiny_fs / "out2")
    assert one_line(res) == f"error: {tiny_fs / 'out2'}: cannot write here (Read-only file system)"


def test_check_writable_leaves_nothing_behind(tmp_path):
    from qann_pipeline.core.io import check_writable

    check_writable(tmp_path / "a" / "b")
    assert not (tmp_path / "a").exists()  # the folders made for the probe are gone again
    (tmp_path / "c").mkdir()
    check_writable(tmp_path / "c")
    assert (tmp_path / "c").is_dir() and not list((tmp_path / "c").iterdir())

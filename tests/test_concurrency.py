"""Concurrent and interrupted runs never mix or leave results behind (issue: hostile inputs and
concurrent runs): a killed stage takes its worker processes with it, two sweeps never share a sweep
folder, a job folder is held by one job, a lock dies with its holder."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]


def _alive(pid: int) -> bool:
    """A process that runs (a zombie waiting for its reaper counts as gone)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            if ppid == pid:
                out.append(int(d.name))
    return out


def _wait(cond, timeout: float, step: float = 0.1) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(step)
    return cond()


@pytest.mark.slow
def test_workers_of_a_killed_parent_die_and_publish_nothing(tmp_path):
    """per_seed's loky workers, parent killed with SIGKILL while they work: they are gone within a
    second or so and never rename their output into place (before: they finished and wrote it)."""
    script = textwrap.dedent(f"""
        import os, time
        from pathlib import Path
        from qann_pipeline.core.io import atomic_write_text
        from qann_pipeline.core.seeds import per_seed

        def one(seed):
            d = Path({str(tmp_path)!r})
            (d / f"started_{{seed}}").write_text(str(os.getpid()))
            time.sleep(6)
            atomic_write_text(d / f"out_{{seed}}.txt", "written after the parent died")
            return seed

        per_seed(one, [0, 1], 2)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=tmp_path)
    try:
        assert _wait(lambda: all((tmp_path / f"started_{s}").is_file() for s in (0, 1)), 90), "workers never started"
        workers = [int((tmp_path / f"started_{s}").read_text()) for s in (0, 1)]
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        assert _wait(lambda: not any(_alive(w) for w in workers), 3.0), "a worker outlived its killed parent"
        time.sleep(6.5)  # past the moment the workers would have written
        assert not list(tmp_path.glob("out_*")), "an orphaned worker wrote its output"
    finally:
        proc.kill()


def test_a_worker_run_in_its_parent_watches_nothing(tmp_path):
    """joblib's sequential fallback (no process pool: JOBLIB_MULTIPROCESSING=0) runs the seeds in the
    caller itself: the watch must not take it for an orphan and end it."""
    script = "from qann_pipeline.core.seeds import per_seed; print(per_seed(abs, [1, 2], 2))"
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                         env={**os.environ, "JOBLIB_MULTIPROCESSING": "0"})
    assert res.returncode == 0 and res.stdout.strip() == "[1, 2]", res.stderr[-2000:]


def test_a_grandchild_dies_with_the_ancestor_it_watches(tmp_path):
    """submitit_local's tasks are children of its controller, not of `qann sweep`: a task watching
    the sweep as an ancestor ends when the sweep is killed although its parent lives on."""
    task = ("import sys, time; from pathlib import Path; from qann_pipeline.core.lifeline import watch_ancestor; "
            "watch_ancestor(int(sys.argv[1])) and Path(sys.argv[2]).write_text('watching'); time.sleep(60)")
    controller = ("import subprocess, sys, time; p = subprocess.Popen([sys.executable, '-c', sys.argv[1], sys.argv[2], "
                  "sys.argv[3] + '.watching']); open(sys.argv[3], 'w').write(str(p.pid)); time.sleep(60)")
    top = ("import os, subprocess, sys, time; subprocess.Popen([sys.executable, '-c', sys.argv[1], sys.argv[2], "
           "str(os.getpid()), sys.argv[3]], start_new_session=True); time.sleep(60)")
    pids = tmp_path / "task.pid"
    sweep = subprocess.Popen([sys.executable, "-c", top, controller, task, str(pids)], stdout=subprocess.PIPE)
    try:
        assert _wait(lambda: pids.is_file() and pids.read_text().strip(), 60)
        child = int(pids.read_text())
        controllers = [p for p in _children(sweep.pid)]
        assert _wait(lambda: _alive(child), 10) and controllers
        assert _wait(lambda: (tmp_path / "task.pid.watching").is_file(), 30), "the task does not watch the sweep"
        os.kill(sweep.pid, signal.SIGKILL)
        sweep.wait()
        assert _wait(lambda: not _alive(child), 5.0), "the task outlived the sweep it watched"
        assert all(_alive(c) for c in controllers)  # its parent lives on: the ancestor is what it watched
    finally:
        sweep.kill()
        for c in _children(sweep.pid) + locals().get("controllers", []):
            with contextlib.suppress(ProcessLookupError):
                os.kill(c, signal.SIGKILL)


@pytest.mark.slow
def test_a_killed_stage_leaves_no_worker_behind(tmp_path):
    """`python -m qann_pipeline.stages.train_dqn` on two seeds with jobs=2, killed with SIGKILL once
    its workers train: no worker is left, and no model file appears afterwards."""
    from qann_pipeline.cli import compose_params

    text = compose_params(REPO / "conf", ["experiment=debug", "jobs=2", "dqn.total_timesteps=200000",
                                          "dqn.eval_freq=100000",  # the ROS map from outside the repository:
                                          f"worlds.structured.maps=[{REPO / 'examples/maps/office.yaml'}]"])
    (tmp_path / "params.yaml").write_text(text)
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    subprocess.run([sys.executable, "-m", "qann_pipeline.stages.generate_worlds"], cwd=tmp_path, check=True,
                   capture_output=True, env=env)
    stage = subprocess.Popen([sys.executable, "-m", "qann_pipeline.stages.train_dqn"], cwd=tmp_path,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    try:
        # the stage forks its two workers (seeds.per_seed; loky would add a resource tracker)
        assert _wait(lambda: len(_children(stage.pid)) >= 2, 120, 0.2), "the stage's workers never started"
        time.sleep(3.0)  # the workers start training
        kids = _children(stage.pid)
        os.kill(stage.pid, signal.SIGKILL)
        stage.wait()
        assert _wait(lambda: not any(_alive(k) for k in kids), 5.0), \
            f"left behind: {[k for k in kids if _alive(k)]}"
        paths = yaml.safe_load(text)["paths"]
        time.sleep(1.0)  # past the next poll of any worker that was still alive
        assert not list(tmp_path.glob(f"{paths['dqn_dir']}/**/*.zip")), "a killed stage's worker wrote a model"
    finally:
        stage.kill()


def is_held(lock):
    from qann_pipeline.core.locks import is_held

    return is_held(lock)


def test_a_folder_lock_refuses_a_second_holder_and_dies_with_the_first(tmp_path):
    """exclusive(): a second process is refused at once, naming the folder and the holder; after
    the holder is killed (no cleanup runs) the folder is free again."""
    from qann_pipeline.core.locks import FolderInUse, exclusive

    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import time
        from qann_pipeline.core.locks import exclusive
        with exclusive({str(tmp_path)!r}, "sweep folder"):
            print("held", flush=True)
            time.sleep(60)
    """)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        assert is_held(tmp_path / ".qann.lock")
        with pytest.raises(FolderInUse, match=rf"^{tmp_path}: this sweep folder is in use by pid {holder.pid} "):
            with exclusive(tmp_path, "sweep folder"):
                pass
        holder.send_signal(signal.SIGKILL)
        holder.wait()
        with exclusive(tmp_path, "sweep folder"):  # free: the kernel dropped the dead holder's lock
            assert is_held(tmp_path / ".qann.lock")
        assert not is_held(tmp_path / ".qann.lock")
    finally:
        holder.kill()


def _sweep(args, cwd=REPO, **kw):
    return subprocess.Popen([sys.executable, "-m", "qann_pipeline.cli", "sweep", "-m", *args], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


@pytest.mark.slow
def test_two_sweeps_on_one_folder_never_mix_and_a_killed_sweep_takes_its_jobs(tmp_path):
    """The issue's case: two sweeps on one hydra.sweep.dir at once (before: both exit 0, job 0 said
    ann.a=3 and held ann.a=2's results). The second is refused in one line naming the folder and the
    first's pid, before it writes anything there. Then the first, killed with SIGKILL mid-job, takes
    its job processes (joblib's workers) with it."""
    sweep_dir = tmp_path / "s"
    # a long first job (a DQN of 10^5 steps), so that it is still running when the second sweep starts
    # (two jobs: joblib runs a single job in the launching process itself)
    first = _sweep(["experiment=debug", "ann.a=2,4", "dqn.total_timesteps=100000", f"hydra.sweep.dir={sweep_dir}"])
    try:
        assert _wait(lambda: all((sweep_dir / j / ".qann.lock").is_file() for j in "01"), 120), \
            "the first sweep's jobs never started"
        assert is_held(sweep_dir / ".qann.lock")
        second = _sweep(["experiment=debug", "ann.a=3", f"hydra.sweep.dir={sweep_dir}"])
        out, err = second.communicate(timeout=120)
        assert second.returncode == 2, err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in err, err
        assert lines[0].startswith(f"error: {sweep_dir.resolve()}: this sweep folder is in use by pid {first.pid} ")
        assert first.poll() is None, "the first sweep ended before the second was checked: lengthen its job"
        assert "ann.a=2" in (sweep_dir / "multirun.yaml").read_text()
        assert "ann.a=3" not in (sweep_dir / "multirun.yaml").read_text()
        for j, a in (("0", 2), ("1", 4)):
            assert yaml.safe_load((sweep_dir / j / ".hydra" / "overrides.yaml").read_text()) == [
                "experiment=debug", f"ann.a={a}", "dqn.total_timesteps=100000"]
        jobs = _children(first.pid)
        assert jobs, "the first sweep has no job processes"
        os.kill(first.pid, signal.SIGKILL)
        first.wait()
        assert _wait(lambda: not any(_alive(j) for j in jobs), 5.0), f"left behind: {[j for j in jobs if _alive(j)]}"
        assert not any(is_held(sweep_dir / j / ".qann.lock") for j in ("", "0", "1"))
    finally:
        first.kill()


@pytest.mark.slow
def test_a_sweep_whose_every_job_is_bad_launches_nothing(tmp_path):
    """Every job fails its config check (a value out of range, an interpolation loop): one line
    each, then the sweep stops before launching (exit 2); no job folder is made."""
    sweep_dir = tmp_path / "s"
    proc = _sweep(["experiment=debug", "ann.a=20,${ann.a}", f"hydra.sweep.dir={sweep_dir}"])
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert lines[0].startswith("[job #0: experiment=debug ann.a=20] error: ann.a: must be in [1, 10] (eq. 1), got 20.0")
    assert "ann.a: Recursive interpolation detected" in lines[1]
    assert lines[2] == "error: every job of the sweep (2) failed its config check: nothing was launched"
    assert not (sweep_dir / "0").exists() and not (sweep_dir / "1").exists()


def test_a_file_system_without_flock_warns_once_and_runs_unlocked(tmp_path, monkeypatch, capsys):
    """Some cluster mounts answer flock with ENOLCK: the run goes on, with one warning line, instead
    of a traceback that would end the sweep."""
    import errno
    import fcntl

    from qann_pipeline.core import locks

    def no_locks(fd, flags):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(fcntl, "flock", no_locks)
    with locks.exclusive(tmp_path, "sweep folder"):
        pass
    with locks.waiting(tmp_path / "x.lock"):
        pass
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"warning: {tmp_path / name}: the file system cannot lock files (No locks available): concurrent "
                   "runs on it are not kept apart" for name in (".qann.lock", "x.lock")]
    assert not locks.is_held(tmp_path / ".qann.lock")

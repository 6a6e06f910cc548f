"""Worker processes die with the process that started them.

A stage trains its seeds on joblib's (loky's) worker processes, and a sweep runs its jobs on them.
When that parent is killed (``kill -9`` of a stage, of ``qann sweep``), loky's workers are not told:
they would go on training and write their outputs minutes after DVC has recorded the stage as
failed. So each worker, before its first task, calls :func:`watch_parent` with the pid of the
process that launched it (or :func:`watch_ancestor`, for a job that a launcher's own controller
process started: submitit_local's): a daemon thread then checks every :data:`POLL_S` seconds that
the process is still there (a dead parent's children are re-parented; an ancestor is identified by
its pid and its start time, so a reused pid does not count) and ends this process at once if not.
:func:`check_parent` makes the same check at the last moment before an output is renamed into place
(:mod:`qann_pipeline.core.io`), so an orphan never publishes a file, even between two polls.

A kernel feature (Linux's ``PR_SET_PDEATHSIG``) would fire when the *thread* that forked the
worker exits, not the process, which loky's helper threads would trigger; the poll has no such
catch and costs nothing measurable (one system call each 0.2 s).
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from pathlib import Path

POLL_S = 0.2  # [s] between two checks of the watched process
EXIT_ORPHANED = 75  # the exit status of a worker whose parent died (EX_TEMPFAIL)

_gone: Callable[[], bool] | None = None  # the test of the watched process's death, once one is watched
_watched: int | None = None
_lock = threading.Lock()


def _orphaned() -> None:
    os._exit(EXIT_ORPHANED)  # no cleanup: an orphan's half-done work must not reach the disk


def start_time(pid: int) -> str | None:
    """The start time of a live process (``/proc/<pid>/stat``'s field 22, in clock ticks since
    boot), None when there is no such process, it is a zombie, or there is no ``/proc``."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return None if fields[0] in ("Z", "X") else fields[19]


def ancestors() -> list[int]:
    """This process's ancestors, parent first (empty without ``/proc``)."""
    out, pid = [], os.getppid()
    while pid > 1 and len(out) < 64:
        out.append(pid)
        try:
            pid = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            break
    return out


def _watch(pid: int, gone: Callable[[], bool]) -> None:
    global _gone, _watched
    if gone():
        _orphaned()
    with _lock:
        if _watched == pid:
            return
        _gone, _watched = gone, pid
    threading.Thread(target=_poll, args=(gone,), name="qann-lifeline", daemon=True).start()


def _poll(gone: Callable[[], bool]) -> None:
    while True:
        time.sleep(POLL_S)
        if gone():
            _orphaned()


def watch_parent(parent_pid: int) -> None:
    """In a worker: end this process as soon as ``parent_pid`` is no longer its parent (at once if
    it is not its parent now). Idempotent: a reused worker starts one watcher."""
    _watch(parent_pid, lambda: os.getppid() != parent_pid)


def watch_ancestor(pid: int) -> bool:
    """End this process as soon as ``pid``, one of its ancestors, dies. False (nothing watched) when
    ``pid`` is not an ancestor or there is no ``/proc`` to tell."""
    started = start_time(pid)
    if started is None or pid not in ancestors():
        return False
    _watch(pid, lambda: start_time(pid) != started)
    return True


def check_parent() -> None:
    """End this process now if the process it watches has died (a no-op in a process that watches
    none: a DVC stage, ``qann``, a test)."""
    if _gone is not None and _gone():
        _orphaned()


def in_worker(fn, arg, parent_pid: int):
    """``fn(arg)`` in a worker process that dies with ``parent_pid``: what joblib runs. Run in
    ``parent_pid`` itself (joblib's sequential fallback), it watches nothing."""
    if os.getpid() != parent_pid:
        watch_parent(parent_pid)
    return fn(arg)

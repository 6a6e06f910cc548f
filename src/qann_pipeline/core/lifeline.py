"""Worker processes die with the process that started them.

A stage trains its seeds on joblib's (loky's) worker processes, and a sweep runs its jobs on them.
When that parent is killed (``kill -9`` of a stage, of ``qann sweep``), loky's workers are not told:
they would go on training and write their outputs minutes after DVC has recorded the stage as
failed. So each worker, before its first task, calls :func:`watch_parent` with the pid of the
process that launched it: a daemon thread then checks every :data:`POLL_S` seconds that the
parent is still its parent (a dead parent's children are re-parented) and ends the process at once
if not. :func:`check_parent` makes the same check at the last moment before an output is renamed
into place (:mod:`qann_pipeline.io`), so an orphan never publishes a file, even between two polls.

A kernel feature (Linux's ``PR_SET_PDEATHSIG``) would fire when the *thread* that forked the
worker exits, not the process, which loky's helper threads would trigger; the poll has no such
catch and costs nothing measurable (one system call each 0.2 s).
"""

from __future__ import annotations

import os
import threading
import time

POLL_S = 0.2  # [s] between two checks of the parent
EXIT_ORPHANED = 75  # the exit status of a worker whose parent died (EX_TEMPFAIL)

_watched: int | None = None  # the parent this process watches, once watch_parent was called
_lock = threading.Lock()


def _orphaned() -> None:
    os._exit(EXIT_ORPHANED)  # no cleanup: an orphan's half-done work must not reach the disk


def watch_parent(parent_pid: int) -> None:
    """In a worker: end this process as soon as ``parent_pid`` is no longer its parent (at once if
    it is not its parent now). Idempotent: a reused worker starts one watcher."""
    global _watched
    if os.getppid() != parent_pid:
        _orphaned()
    with _lock:
        if _watched == parent_pid:
            return
        _watched = parent_pid
    threading.Thread(target=_watch, args=(parent_pid,), name="qann-lifeline", daemon=True).start()


def _watch(parent_pid: int) -> None:
    while True:
        time.sleep(POLL_S)
        if os.getppid() != parent_pid:
            _orphaned()


def check_parent() -> None:
    """End this process now if it watches a parent that has died (a no-op in a process that
    watches none: a DVC stage, ``qann``, a test)."""
    if _watched is not None and os.getppid() != _watched:
        _orphaned()


def in_worker(fn, arg, parent_pid: int):
    """``fn(arg)`` in a worker process that dies with ``parent_pid``: what joblib runs."""
    watch_parent(parent_pid)
    return fn(arg)

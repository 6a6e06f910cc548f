"""Locks that die with their holder: ``flock`` on a lock file.

A kernel lock is released when its process ends, however it ends (``kill -9`` included), so a
lock never outlives the run that took it, unlike a marker file. The lock file keeps the holder's
pid and command for the message of whoever finds it taken.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import sys
from collections.abc import Iterator
from pathlib import Path

from ..errors import QannError


class FolderInUse(QannError):
    """A folder that a run writes into is held by another live process."""


def _holder(lock: Path) -> str:
    try:
        text = lock.read_text(encoding="utf-8", errors="replace").strip()[:200]
    except OSError:
        text = ""
    return text or "another process"


@contextlib.contextmanager
def exclusive(folder: str | Path, what: str = "folder", name: str = ".qann.lock") -> Iterator[Path]:
    """Hold ``folder``/``name`` for this process, or raise :class:`FolderInUse` at once naming the
    folder and its holder. Released on exit from the block, or when the process dies."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    lock = folder / name
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise FolderInUse(f"{folder}: this {what} is in use by {_holder(lock)}; wait for it to finish or "
                              "choose another folder") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()} ({' '.join(sys.argv)[:120]})\n".encode())
        yield lock
    finally:
        os.close(fd)  # closing the descriptor releases the lock


@contextlib.contextmanager
def waiting(lock: str | Path) -> Iterator[None]:
    """Hold ``lock`` (a file), waiting while another process holds it."""
    lock = Path(lock)
    lock.parent.mkdir(parents=True, exist_ok=True)
    with open(lock, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def is_held(lock: str | Path) -> bool:
    """Whether a live process holds ``lock`` now (False when there is no such file)."""
    try:
        fd = os.open(lock, os.O_RDONLY)
    except FileNotFoundError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False

"""Locks that die with their holder: ``flock`` on a lock file.

A kernel lock is released when its process ends, however it ends (``kill -9`` included), so a
lock never outlives the run that took it, unlike a marker file. The lock file keeps the holder's
pid and command for the message of whoever finds it taken. On a file system without ``flock``
(some cluster mounts) the run goes on unlocked, with one warning line; on one whose locks hold per
host only (NFS without lock forwarding), two hosts are not kept apart.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import sys
from collections.abc import Iterator
from pathlib import Path

from .errors import QannError


class FolderInUse(QannError):
    """A folder that a run writes into is held by another live process."""


NO_LOCKS = {errno.ENOSYS, errno.ENOLCK, errno.EOPNOTSUPP, errno.EINVAL}  # flock not supported by the file system


def _flock(fd: int, flags: int, where: Path) -> bool:
    """``flock`` ``fd``; False (after one warning line) where the file system has no such locks."""
    try:
        fcntl.flock(fd, flags)
    except BlockingIOError:
        raise
    except OSError as exc:
        if exc.errno not in NO_LOCKS:
            raise
        print(f"warning: {where}: the file system cannot lock files ({exc.strerror}): concurrent runs on it are "
              "not kept apart", file=sys.stderr, flush=True)
        return False
    return True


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
            locked = _flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB, lock)
        except BlockingIOError:
            raise FolderInUse(f"{folder}: this {what} is in use by {_holder(lock)}; wait for it to finish or "
                              "choose another folder") from None
        if locked:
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
        _flock(fh.fileno(), fcntl.LOCK_EX, lock)
        yield  # closing the file releases the lock


def is_held(lock: str | Path) -> bool:
    """Whether a live process holds ``lock`` now (False when there is no such file, or no locks)."""
    try:
        fd = os.open(lock, os.O_RDONLY)
    except FileNotFoundError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    except OSError as exc:
        if exc.errno not in NO_LOCKS:
            raise
    finally:
        os.close(fd)
    return False


def try_hold(lock: str | Path):
    """An open file holding ``lock`` (close it to release), or None when another process holds it."""
    fh = open(lock, "a")
    try:
        _flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB, Path(lock))
    except BlockingIOError:
        fh.close()
        return None
    return fh

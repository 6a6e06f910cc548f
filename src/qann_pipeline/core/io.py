"""Atomic output: a file or folder appears whole or not at all.

Each writer writes to a temporary sibling, flushes it to disk (``fsync``) and renames it into
place (``os.replace``), so an interrupted stage never leaves a half-written output behind for DVC
or a user to pick up, and a crash after the rename cannot leave an empty file. Files get the
usual permissions (0666 less the umask: 0644 by default), not ``mkstemp``'s private 0600.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from .errors import QannError
from .lifeline import check_parent


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _finish(tmp: str | Path, path: Path, mode: int = 0o666) -> None:
    """Give ``tmp`` the usual permissions, flush it to disk and rename it to ``path``."""
    os.chmod(tmp, mode & ~_umask())
    fd = os.open(tmp, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    check_parent()  # a worker whose stage was killed publishes nothing
    os.replace(tmp, path)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        _finish(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | Path, obj: Any) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n")


def atomic_write_csv(path: str | Path, rows) -> None:
    """Rows (a list of dicts or a DataFrame) as CSV, 6 significant digits."""
    import pandas as pd

    df = rows if isinstance(rows, pd.DataFrame) else pd.DataFrame(rows)
    atomic_write_text(path, df.to_csv(index=False, float_format="%.6g"))


def atomic_torch_save(path: str | Path, obj: Any) -> None:
    """``torch.save`` through memory: saved to a file name, torch names the zip's records after
    it (a random temporary name would change the bytes); this way the same tensors give the
    same bytes."""
    import io

    import torch

    buf = io.BytesIO()
    torch.save(obj, buf)
    atomic_write_bytes(path, buf.getvalue())


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` for a writer that wants a file name (numpy,
    torch, pandas); on success it replaces ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix or ".tmp")
    os.close(fd)
    try:
        yield Path(tmp)
        _finish(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_dir(path: str | Path, fill: Callable[[Path], None]) -> None:
    """Build a folder with ``fill(tmp_dir)`` beside ``path``, then swap it in by two renames
    (old folder aside, new one in place): a reader never sees a partly written folder. If the
    process dies between the renames, the old folder survives as ``.<name>.old.<pid>``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}."))
    try:
        fill(tmp)
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it 0700
        check_parent()
        old = None
        if path.exists():
            old = path.with_name(f".{path.name}.old.{os.getpid()}")
            os.replace(path, old)
        os.replace(tmp, path)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def atomic_save_npz(path: str | Path, **arrays) -> None:
    """``numpy.savez_compressed`` with fixed zip timestamps, so the same arrays give the same
    bytes (numpy stamps each member with the current time), written atomically. Plain arrays
    only: it loads with ``numpy.load(allow_pickle=False)``."""
    import zipfile

    import numpy as np

    with atomic_path(path) as tmp:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for name, value in arrays.items():
                arr = np.asanyarray(value)
                if arr.dtype.hasobject:
                    raise TypeError(f"{name}: object arrays would need pickle")
                info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                with zf.open(info, "w", force_zip64=True) as fh:
                    np.lib.format.write_array(fh, arr, allow_pickle=False)


class OutputError(QannError):
    """An output folder that cannot be written."""


def check_writable(folder: str | Path, probe_bytes: int = 1 << 20) -> None:
    """Write (then remove) a ``probe_bytes`` file in ``folder``, so that a read-only, full or
    forbidden file system is one line before the work, not a traceback after it. Folders made for
    the probe are removed again: a run that fails later leaves no empty output folder behind."""
    folder = Path(folder)
    made = []
    try:
        for parent in [*reversed(folder.parents), folder]:
            if not parent.exists():
                parent.mkdir()
                made.append(parent)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".qann-probe.")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(b"\0" * probe_bytes)
                fh.flush()
                os.fsync(fh.fileno())
        finally:
            Path(tmp).unlink(missing_ok=True)
    except OSError as exc:
        raise OutputError(f"{folder}: cannot write here ({exc.strerror or type(exc).__name__})") from None
    finally:
        for d in reversed(made):
            d.rmdir()

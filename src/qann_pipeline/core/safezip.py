"""Model files read without trusting their declared sizes: a zip's directory, its members'
uncompressed sizes and their sum are checked against limits before any member is read, so a small
file that inflates to gigabytes (a zip bomb, a directory of a million entries) is refused in one
line naming the file, the member and the limit. The Q-table's npz, the Q-ANN's torch file and the
DQN's SB3 zip are all zips; each loader sets its own :class:`ZipLimits`."""

from __future__ import annotations

import io
import reprlib
import struct
import zipfile
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from .errors import QannError

MAX_ZIP_DIRECTORY = 1 << 20  # [bytes] a model zip's central directory (the project's: under 2 KB)
# Errors that reading a damaged zip raises: zipfile's, the decompressor's (a flipped bit in a
# deflated member), a short read, a member name flagged UTF-8 that is not, and RuntimeError: a
# member flagged encrypted, an unknown compression method or zip version (NotImplementedError).
ZIP_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, OSError, UnicodeDecodeError, RuntimeError)
# Errors that torch's weights-only unpickler raises on an altered pickle (past its own
# UnpicklingError): a memo index or an opcode's argument that is not there, a short read.
UNPICKLE_ERRORS = (RuntimeError, ValueError, KeyError, IndexError, TypeError, AttributeError, EOFError, struct.error)
_EOCD = struct.Struct("<4s4H2LH")  # end of central directory: signature, disks, entries, size, offset, comment
_EOCD64_LOCATOR = struct.Struct("<4sLQL")
_EOCD64 = struct.Struct("<4sQ2H2L4Q")  # ... entries on this disk, entries, size, offset


@dataclass(frozen=True)
class ZipLimits:
    """What a model zip may declare, checked from its directory before any member is read."""

    members: int  # entries in the directory
    member: int  # [bytes] the uncompressed size of each member
    total: int  # [bytes] the members' uncompressed sizes summed
    why: str = ""  # how the byte limits are derived, for the message


_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 40


def short(value) -> str:
    """A repr of user data of at most 60 characters (reprlib visits only the first few items of a
    deep or huge value, so even a structure of shared references is cheap)."""
    text = _REPR.repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def reason(exc: BaseException) -> str:
    """An exception as ``Type: the first line of its message`` (at most 100 characters)."""
    lines = str(exc).splitlines()
    return f"{type(exc).__name__}: {lines[0][:100] if lines else ''}"


def member_name(name: str) -> str:
    """A zip member's name for a one-line message: as it is when short and printable."""
    return name if len(name) <= 60 and name.isprintable() else short(name)


def _directory_size(fp) -> tuple[int, int]:
    """(entries, bytes) of a zip's central directory as its end record declares them, the record
    found as :mod:`zipfile` finds it (the ZIP64 record just before its locator overrides the
    plain one), so that a directory of millions of entries is refused before zipfile turns every
    entry into an object."""
    fp.seek(0, io.SEEK_END)
    size = fp.tell()
    fp.seek(max(size - _EOCD.size, 0))
    tail = fp.read()
    if not (len(tail) == _EOCD.size and tail[:4] == b"PK\x05\x06" and tail[-2:] == b"\0\0"):
        start = max(size - (1 << 16) - _EOCD.size, 0)  # an archive comment of up to 64 KiB follows
        fp.seek(start)
        tail = fp.read()
        at = tail.rfind(b"PK\x05\x06")
        if at < 0 or len(tail) - at < _EOCD.size:
            raise zipfile.BadZipFile("File is not a zip file")
        tail, size = tail[at: at + _EOCD.size], start + at + _EOCD.size
    *_, entries, cd_size, _, _ = _EOCD.unpack(tail)
    at64 = size - _EOCD.size - _EOCD64_LOCATOR.size - _EOCD64.size
    if at64 >= 0:
        fp.seek(at64)
        rec = fp.read(_EOCD64.size + _EOCD64_LOCATOR.size)
        if rec[_EOCD64.size: _EOCD64.size + 4] == b"PK\x06\x07" and rec[:4] == b"PK\x06\x06":
            *_, entries, cd_size, _ = _EOCD64.unpack(rec[: _EOCD64.size])
    return entries, cd_size


@contextmanager
def open_model_zip(source: Path | bytes, where: str, limits: ZipLimits,
                   error: type[QannError]) -> Iterator[zipfile.ZipFile]:
    """``source`` (a file, or a file's bytes) open as a zip, once its directory's declared size
    and entries and its members' declared uncompressed sizes are within ``limits``; otherwise an
    ``error`` naming ``where`` and the limit. A damaged zip raises one of :data:`ZIP_ERRORS`."""
    with io.BytesIO(source) if isinstance(source, bytes) else open(source, "rb") as fp:
        entries, cd_size = _directory_size(fp)
        if cd_size > MAX_ZIP_DIRECTORY:
            raise error(f"{where}: a zip directory of {cd_size:,} bytes, over the limit of {MAX_ZIP_DIRECTORY:,} bytes")
        if entries > limits.members:
            raise error(f"{where}: {entries:,} zip members, over the limit of {limits.members:,}")
        with zipfile.ZipFile(fp) as zf:
            infos = zf.infolist()
            if len(infos) > limits.members:
                raise error(f"{where}: {len(infos):,} zip members, over the limit of {limits.members:,}")
            for info in infos:
                if info.file_size > limits.member:
                    raise error(f"{where}: {member_name(info.filename)}: {info.file_size:,} bytes uncompressed, over "
                                f"the limit of {limits.member:,} bytes{limits.why}")
            total = sum(info.file_size for info in infos)
            if total > limits.total:
                raise error(f"{where}: its members hold {total:,} bytes uncompressed, over the limit of "
                            f"{limits.total:,} bytes{limits.why}")
            yield zf


def check_member(zf: zipfile.ZipFile, name: str, limit: int, where: str, error: type[QannError], why: str = "") -> None:
    """That member ``name`` declares at most ``limit`` bytes uncompressed (``why``: how that
    limit is derived, for the message). A missing member: KeyError."""
    size = zf.getinfo(name).file_size
    if size > limit:
        raise error(f"{where}: {member_name(name)}: {size:,} bytes uncompressed, over the limit of {limit:,} "
                    f"bytes{why}")


def read_member(zf: zipfile.ZipFile, name: str, limit: int, where: str, error: type[QannError], why: str = "") -> bytes:
    """Member ``name``'s bytes (zipfile checks their CRC), once :func:`check_member` passes."""
    check_member(zf, name, limit, where, error, why)
    return zf.read(name)


def check_torch_zip(blob: bytes, where: str, limits: ZipLimits, error: type[QannError]) -> None:
    """``blob`` is torch's zip format with its declared sizes within ``limits`` and every record's
    CRC good, before ``torch.load(..., weights_only=True)`` reads it (torch's reader checks no CRC;
    zipfile does, on reading); else an ``error`` naming ``where``. Torch's legacy format, or any
    other file, is refused: only a zip's sizes can be checked first."""
    if blob[:2] != b"PK":
        raise error(f"{where}: not a zip archive (torch's format), so it is never unpickled")
    with open_model_zip(blob, where, limits, error) as zf:
        for info in zf.infolist():
            zf.read(info)

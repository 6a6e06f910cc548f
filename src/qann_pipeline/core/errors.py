"""The errors a user can cause: bad config, bad or missing input files, broken model files.

Every one of them derives from :class:`QannError` and its message names the file or the config
key, so an entry point (a DVC stage, the ``qann`` command, a sweep job) catches that one class
and prints one line; anything else is a bug and keeps its traceback. The library never says how
to rebuild a missing input (DVC, a sweep or a user's own folder may have produced it): the entry
points add that.
"""

from __future__ import annotations

from pathlib import Path


class QannError(Exception):
    """A user-facing error; the message names the file or the config key."""


class MissingInputError(QannError, FileNotFoundError):
    """An input file or folder that an operation reads does not exist."""

    def __init__(self, path: str | Path, what: str = "no such file"):
        self.path = Path(path)
        super().__init__(f"{path}: {what}")

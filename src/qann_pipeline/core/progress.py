"""Progress for long work, on stderr: tqdm bars on a terminal, plain lines elsewhere.

A tqdm bar redraws itself with carriage returns; written to a file or a pipe (``dvc repro > log``,
a SLURM job's output) that becomes one ever longer line. So where stderr is not a terminal,
progress is a line per event (a finished seed, a validation evaluation) with the elapsed time.
"""

from __future__ import annotations

import sys
import time


def progress_bar(enabled: bool, **kwargs):
    """A tqdm bar refreshed at most once a second, or None when ``enabled`` is false; off a
    terminal a disabled bar (tqdm's ``disable=None``: it draws nothing). Every bar of
    the package is made with ``disable=None``."""
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(mininterval=1.0, disable=None, **kwargs)


def progress_iter(enabled: bool, iterable, **kwargs):
    """``iterable`` itself, or a :func:`progress_bar` over it where ``enabled``."""
    bar = progress_bar(enabled, iterable=iterable, **kwargs)
    return iterable if bar is None else bar


def is_terminal(stream=None) -> bool:
    """Whether ``stream`` (default stderr) is a terminal, where a bar can redraw in place."""
    stream = sys.stderr if stream is None else stream
    return bool(getattr(stream, "isatty", lambda: False)())


def progress_line(text: str) -> None:
    """One line of progress on stderr, flushed (it reaches a log file as it happens)."""
    print(text, file=sys.stderr, flush=True)


class SeedProgress:
    """Progress over a stage's training seeds: one bar on a terminal, else a line per finished
    seed with its own time, the count done and the elapsed time. Disabled: silent."""

    def __init__(self, desc: str, seeds: list, processes: int, enabled: bool, stream=None, name=None,
                 unit: str = "seed"):
        self.desc, self.n, self.enabled, self.unit = desc, len(seeds), enabled, unit
        self.name = name or (lambda s: f"seed {s}")
        self.start = time.perf_counter()
        self.done = 0
        self.bar = None
        if not enabled:
            return
        if is_terminal(stream):
            from tqdm import tqdm

            self.bar = tqdm(total=self.n, desc=f"{desc} {unit}s", unit=unit, file=stream or sys.stderr, disable=False)
        else:
            progress_line(f"{desc}: {self.n} {unit}{'s' * (self.n != 1)} on {processes} "
                          f"process{'es' * (processes != 1)}")

    def seed_done(self, seed, seconds: float | None = None) -> None:
        """Seed ``seed`` (or any work item, named by ``name``) finished (in ``seconds`` of its own,
        when known)."""
        self.done += 1
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.set_postfix_str(f"{self.name(seed)} done")
            self.bar.update(1)
            return
        own = "" if seconds is None else f" in {seconds:.1f} s"
        progress_line(f"{self.desc}: {self.name(seed)} done{own} ({self.done}/{self.n} {self.unit}s, "
                      f"{time.perf_counter() - self.start:.0f} s elapsed)")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()

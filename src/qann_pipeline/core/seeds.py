"""Training seeds: every learner is trained once per seed (docs/design.md section 5), the seeds of a
stage in parallel on joblib's worker processes.

``seeds`` (a list of ints >= 0, no repeats) and ``jobs`` (worker processes, 1 = in-process) are
top-level config keys. Each seed's run is a pure function of the config and the seed, so the
outputs do not depend on ``jobs``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

from .config import ConfigError


def seeds_of(cfg: Any) -> tuple[int, ...]:
    data = cfg.seeds if dataclasses.is_dataclass(cfg) else (cfg or {}).get("seeds", (0,))
    if not isinstance(data, (list, tuple)) or not data:
        raise ConfigError(f"seeds: expected a non-empty list of integers, got {data!r}")
    if any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in data):
        raise ConfigError(f"seeds: every seed must be an integer >= 0, got {list(data)}")
    if len(set(data)) != len(data):
        raise ConfigError(f"seeds: repeats a seed: {list(data)}")
    return tuple(int(s) for s in data)


def jobs_of(cfg: Any) -> int:
    data = cfg.jobs if dataclasses.is_dataclass(cfg) else (cfg or {}).get("jobs", 1)
    if isinstance(data, bool) or not isinstance(data, int) or data < 1:
        raise ConfigError(f"jobs: must be an integer >= 1, got {data!r}")
    return data


def per_seed(fn: Callable[[int], Any], seeds: Sequence[int], jobs: int, desc: str = "", progress: bool = False) -> list:
    """``[fn(s) for s in seeds]``, on ``min(jobs, len(seeds))`` worker processes (a line per
    finished seed when ``progress``). The workers die with this process
    (:mod:`qann_pipeline.core.lifeline`): a killed stage leaves none behind to write outputs.

    On Linux the workers are forked from this process (:func:`_forked`): they start with its
    modules imported and its compiled kernels loaded, where a fresh (loky) worker spends seconds
    importing and loading them again, each stage. Elsewhere, joblib's loky workers."""
    n = min(jobs, len(seeds))
    if n <= 1 or _FORKED["fn"] is not None:  # a forked worker runs its own seeds in-process
        out = []
        for s in seeds:
            out.append(fn(s))
            if progress:
                print(f"{desc}: seed {s} done", flush=True)
        return out
    import os

    from .lifeline import in_worker

    parent = os.getpid()
    if _can_fork():
        return _forked(fn, list(seeds), n, desc, progress)
    from joblib import Parallel, delayed

    return Parallel(n_jobs=n, backend="loky", verbose=10 if progress else 0)(
        delayed(in_worker)(fn, s, parent) for s in seeds)


_FORKED: dict[str, Any] = {"fn": None, "parent": None, "threads": None}  # in a forked worker: what it runs


def _can_fork() -> bool:
    import multiprocessing
    import sys

    return sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods()


def _run_forked(seed: int):
    from threadpoolctl import threadpool_limits

    from .lifeline import in_worker

    # each worker's BLAS and OpenMP pools at cpu_count // workers threads, as joblib gives loky's
    # workers (a forked one inherits the parent's: two workers of 2 threads each on 2 cores made
    # the beyond arm's numpy training 1.4x slower)
    with threadpool_limits(limits=_FORKED["threads"]):
        return in_worker(_FORKED["fn"], seed, _FORKED["parent"])


def _forked(fn: Callable[[int], Any], seeds: list[int], n: int, desc: str, progress: bool) -> list:
    """``fn`` on ``n`` processes forked from this one: ``fn`` itself is inherited, not pickled
    (the seed goes in and the result comes back pickled). A seed's exception is raised here."""
    import multiprocessing
    import os

    _FORKED.update(fn=fn, parent=os.getpid(), threads=max(1, (os.cpu_count() or 1) // n))
    try:
        with multiprocessing.get_context("fork").Pool(n) as pool:
            pending = {s: pool.apply_async(_run_forked, (s,)) for s in seeds}
            out = []
            for s in seeds:
                out.append(pending[s].get())
                if progress:
                    print(f"{desc}: seed {s} done", flush=True)
            pool.close()
            pool.join()
        return out
    finally:
        _FORKED.update(fn=None, parent=None, threads=None)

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

import numpy as np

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


def per_seed(fn: Callable[[int], Any], seeds: Sequence[int], jobs: int, desc: str = "", progress: bool = False,
             name: Callable[[Any], str] | None = None, unit: str = "seed") -> list:
    """``[fn(s) for s in seeds]``, on ``min(jobs, len(seeds))`` worker processes; with ``progress``,
    a bar over the seeds on a terminal, else a line per finished seed (:class:`~.progress.SeedProgress`;
    ``name`` and ``unit`` word its lines where the items are not plain seeds). The workers die with this process
    (:mod:`qann_pipeline.core.lifeline`): a killed stage leaves none behind to write outputs.

    On Linux the workers are forked from this process (:func:`_forked`): they start with its
    modules imported and its compiled kernels loaded, where a fresh (loky) worker spends seconds
    importing and loading them again, each stage. Elsewhere, joblib's loky workers."""
    import time

    from .progress import SeedProgress

    n = min(jobs, len(seeds))
    nested = _FORKED["fn"] is not None  # a forked worker runs its own seeds in-process, silently
    bar = SeedProgress(desc, list(seeds), max(1, n), progress and not nested, name=name, unit=unit)
    try:
        if n <= 1 or nested:
            out = []
            for s in seeds:
                t0 = time.perf_counter()
                out.append(fn(s))
                bar.seed_done(s, time.perf_counter() - t0)
            return out
        import os

        from .lifeline import in_worker

        parent = os.getpid()
        if _can_fork():
            return _forked(fn, list(seeds), n, bar)
        from joblib import Parallel, delayed

        out = []
        for s, r in zip(seeds, Parallel(n_jobs=n, backend="loky", return_as="generator")(
                delayed(in_worker)(fn, s, parent) for s in seeds)):
            out.append(r)
            bar.seed_done(s)
        return out
    finally:
        bar.close()


_FORKED: dict[str, Any] = {"fn": None, "parent": None, "threads": None}  # in a forked worker: what it runs


def _can_fork() -> bool:
    import multiprocessing
    import sys

    return sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods()


def _run_forked(seed: int):
    import time

    from threadpoolctl import threadpool_limits

    from .lifeline import in_worker

    # each worker's BLAS and OpenMP pools at cpu_count // workers threads, as joblib gives loky's
    # workers (a forked one inherits the parent's: two workers of 2 threads each on 2 cores made
    # the beyond arm's numpy training 1.4x slower)
    t0 = time.perf_counter()
    with threadpool_limits(limits=_FORKED["threads"]):
        return in_worker(_FORKED["fn"], seed, _FORKED["parent"]), time.perf_counter() - t0


def _forked(fn: Callable[[int], Any], seeds: list[int], n: int, bar) -> list:
    """``fn`` on ``n`` processes forked from this one: ``fn`` itself is inherited, not pickled
    (the seed goes in and the result comes back pickled). A seed's exception is raised here.
    ``bar`` (a :class:`~.progress.SeedProgress`) hears of each seed as it finishes, in any order."""
    import multiprocessing
    import os
    import queue

    _FORKED.update(fn=fn, parent=os.getpid(), threads=max(1, (os.cpu_count() or 1) // n))
    finished: queue.SimpleQueue = queue.SimpleQueue()
    try:
        with multiprocessing.get_context("fork").Pool(n) as pool:
            pending = {s: pool.apply_async(_run_forked, (s,), callback=lambda r, s=s: finished.put((s, r[1])),
                                           error_callback=lambda e, s=s: finished.put((s, None)))
                       for s in seeds}
            for _ in seeds:  # in the order they finish
                s, seconds = finished.get()
                if seconds is None:
                    pending[s].get()  # raises the seed's exception
                bar.seed_done(s, seconds)
            out = [pending[s].get()[0] for s in seeds]
            pool.close()
            pool.join()
        return out
    finally:
        _FORKED.update(fn=None, parent=None, threads=None)


# --- Named random streams ---------------------------------------------------------------------------
#
# Every random generator of the pipeline is drawn from one base seed (a training seed, the
# worlds' seed, the evaluation's seed) and a named stream: ``numpy.random.SeedSequence([seed, tag,
# *keys])`` with the stream's fixed integer tag and the keys that tell its draws apart (world,
# task, evaluation number, restart). Two streams never share a tag, so no two uses of one seed draw
# the same numbers (the Q-table's exploration and the retraining's, the ANN's initial weights and
# its epoch order), and no stream is a shifted copy of another (``seed + 1``, ``seed * 1000 + k``).
# The tags are part of the outputs: changing one changes every result drawn from it. Within a
# stream every use passes the same number of keys: SeedSequence pads short entropy with zeros, so
# keys (k,) and (k, 0) would draw the same numbers.

STREAMS: dict[str, int] = {
    # worlds (worlds/splits.py, worlds/structured.py): the splits in SPLITS order, then the family
    "worlds.train": 0,
    "worlds.test": 1,
    "worlds.validation": 2,
    "worlds.structured": 3,
    "worlds.map_tasks": 4,  # the start/goal draws of an imported map of the structured family
    # noise of the selection evaluations (evaluation number, world, task)
    "qlearn.eval_noise": 7,
    "retrain.eval_noise": 11,
    "dqn.eval_noise": 13,
    "baselines.eval_noise": 14,  # a further SB3 baseline's (conf/baseline/)
    # learners
    "qlearn.explore": 20,  # epsilon-greedy draws (python's random.Random)
    "qlearn.envs": 21,  # the gymnasium envs' reset seeds, per training world
    "qlearn.training_eval_noise": 22,  # the kept table scored on the training tasks
    "ann.init": 23,  # torch's initial weights (per DAgger round)
    "ann.epochs": 24,  # the epochs' sample order (per DAgger round)
    "ann.validation_split": 25,  # the held-out states when no validation samples are given
    "retrain.explore": 26,  # the retraining rule's exploration
    "retrain.envs": 27,  # the gymnasium envs' reset seeds, per training world
    "ann_only.init": 28,  # the ANN-only arm's random start
    "references.eval_noise": 29,  # the no-learning references the ANN-only arm is measured against
    "dqn.train": 30,  # SB3's seed (its numpy, torch and python generators)
    "baselines.train": 31,  # a further baseline's SB3 seed (PPO, A2C; algo dqn keeps dqn.train)
    # evaluation
    "evaluate.episode": 40,  # an evaluated episode's sonar noise (world, task)
    "bootstrap": 41,  # the confidence intervals' resamples (one key per figure)
    "bootstrap.ann_only_status": 42,  # the ANN-only arm's learned-or-degenerate test (per seed; pooled)
    "evaluate.random_policy": 43,  # the random reference policy's actions
}


def seed_sequence(seed: int, stream: str, *keys: int) -> np.random.SeedSequence:
    """The :class:`numpy.random.SeedSequence` of ``stream`` (a name in :data:`STREAMS`) for
    ``seed`` and ``keys``."""
    if stream not in STREAMS:
        raise KeyError(f"unknown random stream {stream!r}; one of {', '.join(STREAMS)}")
    return np.random.SeedSequence([int(seed), STREAMS[stream], *(int(k) for k in keys)])


def rng(seed: int, stream: str, *keys: int) -> np.random.Generator:
    """A numpy generator on ``stream`` for ``seed`` and ``keys``."""
    return np.random.default_rng(seed_sequence(seed, stream, *keys))


def int_seed(seed: int, stream: str, *keys: int) -> int:
    """A 32-bit integer seed on ``stream``, for an API that takes an int (an env's reset, torch,
    python's random, SB3)."""
    return int(seed_sequence(seed, stream, *keys).generate_state(1)[0])

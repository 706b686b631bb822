"""Studies: many independent trials, on one core, a process pool or a cluster.

A *study* is a trial function and a list of configurations. :func:`run_trials`
calls ``trial(config, rng)`` once per configuration and returns the records in
the order of the configurations. Each trial draws its randomness from its own
generator, made from the configuration's child of
``numpy.random.SeedSequence(seed).spawn(len(configs))``, so the records depend
on the seed and the configurations only: not on the executor, the number of
workers, the chunking or the order in which trials finish.

Write a trial as a module-level function (or a :func:`functools.partial` of
one) taking a small picklable configuration and a :class:`numpy.random.Generator`
and returning a small picklable record (numbers, strings, tuples, small arrays;
not images). Then::

    records = run_trials(trial, configs, seed=7)               # serial
    records = run_trials(trial, configs, seed=7, workers=4)    # 4 processes
    with process_pool(4) as pool:                              # several studies, one pool
        records = run_trials(trial, configs, seed=7, executor=pool)
    with distributed.Client(cluster) as client:                # a cluster
        records = run_trials(trial, configs, seed=7, executor=client.get_executor())

This module imports nothing heavy: ``tqdm`` and :mod:`concurrent.futures`
are imported when a study runs, OpenCV only inside worker processes (to give
each one OpenCV thread, so that N workers use N cores, not N x N threads).
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from . import validate
from .opencv_threads import opencv_fork_safe

__all__ = ["run_trials", "process_pool", "TrialError"]

#: The progress bar appears only once a study has run this long (seconds).
PROGRESS_DELAY_S = 2.0
#: Chunks in flight per worker: enough to keep every worker busy while results come back.
_PENDING_PER_WORKER = 2
#: Largest default chunk: trials a worker runs per task when the caller does not say.
_MAX_DEFAULT_CHUNK = 64


class TrialError(RuntimeError):
    """A trial raised: the message names the configuration and the original error.

    Attributes
    ----------
    index : int
        Position of the failing configuration in ``configs``.
    config : object
        The failing configuration.

    The original exception is chained as ``__cause__`` (across processes, its
    traceback text).
    """

    def __init__(self, message: str, index: int, config: Any) -> None:
        super().__init__(message)
        self.index = index
        self.config = config

    def __reduce__(self):
        return (type(self), (self.args[0], self.index, self.config))


def _trial_name(trial: Callable) -> str:
    """A readable name of a trial function or a partial of one."""
    func = getattr(trial, "func", trial)
    return getattr(func, "__qualname__", None) or repr(func)


def _one_opencv_thread() -> None:
    """Give this process one OpenCV thread, if OpenCV is installed (worker initializer)."""
    import importlib.util

    if importlib.util.find_spec("cv2") is not None:
        import cv2

        cv2.setNumThreads(1)


def _run_chunk(trial: Callable, start: int, configs: list, root: tuple, parent_pid: int) -> list:
    """Run ``trial`` on ``configs``, which are ``configs[start:start + len]`` of the study.

    Trial ``start + k`` gets the generator of the study's child ``start + k``, made
    here from the root ``(entropy, spawn_key, pool_size)`` exactly as
    :meth:`numpy.random.SeedSequence.spawn` makes it. In a process other than the
    caller's (a process pool, a Dask worker) OpenCV is first limited to one
    thread; in the caller's own process (serial, a thread pool) its setting is
    left alone.
    """
    if os.getpid() != parent_pid:
        _one_opencv_thread()
    entropy, spawn_key, pool_size = root
    records = []
    for index, config in enumerate(configs, start):
        child = np.random.SeedSequence(entropy, spawn_key=(*spawn_key, index), pool_size=pool_size)
        try:
            records.append(trial(config, np.random.default_rng(child)))
        except Exception as exc:
            raise TrialError(
                f"trial {_trial_name(trial)} failed on configs[{index}] = {config!r}: "
                f"{type(exc).__name__}: {exc}", index, config,
            ) from exc
    return records


def _root(seed) -> tuple:
    """(entropy, spawn_key, pool_size) of ``SeedSequence(seed)`` (or of a SeedSequence)."""
    if isinstance(seed, (bool, np.bool_, np.random.Generator)):
        seq = None
    elif isinstance(seed, np.random.SeedSequence):
        seq = seed
    else:
        try:
            seq = np.random.SeedSequence(seed)
        except (TypeError, ValueError):
            seq = None
    if seq is None:
        raise ValueError(
            f"seed must be an int >= 0, a sequence of them or a numpy.random.SeedSequence, "
            f"got {seed!r}"
        )
    return seq.entropy, tuple(seq.spawn_key), seq.pool_size


def _count_or_none(name: str, value) -> int | None:
    return None if value is None else validate.count(name, value)


def process_pool(workers: int):
    """A :class:`~concurrent.futures.ProcessPoolExecutor` for studies: one OpenCV thread each.

    The processes are started by ``forkserver`` (``spawn`` where there is
    none), never ``fork``, which can hang a child of a process whose OpenCV
    threads are running; so, as on macOS and Windows, trials must be importable
    (module-level) and a script must guard its entry point with
    ``if __name__ == "__main__":``. Use it as a context manager, or shut it down.

    Parameters
    ----------
    workers : int
        Number of processes, >= 1.

    Returns
    -------
    concurrent.futures.ProcessPoolExecutor
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    workers = validate.count("workers", workers)
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    return ProcessPoolExecutor(max_workers=workers, mp_context=context,
                               initializer=_one_opencv_thread)


def run_trials(
    trial: Callable[[Any, np.random.Generator], Any],
    configs: Iterable,
    *,
    seed,
    executor=None,
    workers: int | None = None,
    progress: bool = True,
    chunk_size: int | None = None,
    max_pending: int | None = None,
) -> list:
    """Run ``trial(config, rng)`` for every configuration; the records, in order.

    Parameters
    ----------
    trial : callable
        ``trial(config, rng) -> record``. Picklable (a module-level function or
        a :func:`functools.partial` of one) when it runs in other processes.
    configs : iterable
        Small picklable configurations, one trial each.
    seed : int, sequence of int or numpy.random.SeedSequence
        Trial ``i`` gets ``numpy.random.default_rng(children[i])`` with
        ``children = SeedSequence(seed).spawn(len(configs))``. A SeedSequence
        stands for its entropy and spawn key: the children are those of a fresh
        copy, so passing the same one repeats the study. Children are made in
        the workers, one chunk at a time.
    executor : concurrent.futures.Executor, optional
        Where to run: a thread or process pool, ``client.get_executor()`` of
        ``dask.distributed``, ... It is used, not shut down.
    workers : int, optional
        Without an executor: run on a :func:`process_pool` of this many
        processes, created and shut down here (to run several studies on one
        pool, make it once and pass it as ``executor``). Neither given: serial,
        in this process.
    progress : bool
        Show a ``tqdm`` progress bar on stderr once the study has run for
        :data:`PROGRESS_DELAY_S` (redrawn every 0.1 s on a terminal, every 5 s into
        a log file).
    chunk_size : int, optional
        Trials per task sent to the executor (default: about four tasks per
        worker, at most 64 trials each). Chunks amortise the cost of a task
        for many small trials; they do not change the records.
    max_pending : int, optional
        Tasks submitted but not yet collected (default: two per worker). New
        chunks are submitted as old ones finish, so a study of millions of
        trials never holds millions of futures.

    Returns
    -------
    list
        ``[trial(configs[0], rng_0), trial(configs[1], rng_1), ...]``, the same
        for every executor, number of workers and chunk size.

    Raises
    ------
    TrialError
        When a trial raises: the message names the trial, the configuration's
        index and ``repr``, and the original error (chained as ``__cause__``).
        Chunks not yet started are cancelled.
    ValueError
        For a non-callable trial, a bad seed, both ``executor`` and ``workers``,
        or a count that is not an int >= 1.
    """
    if not callable(trial):
        raise ValueError(f"trial must be callable as trial(config, rng), got {trial!r}")
    opencv_fork_safe()  # a user's executor may fork this process (Linux's default)
    root = _root(seed)
    workers = _count_or_none("workers", workers)
    chunk_size = _count_or_none("chunk_size", chunk_size)
    max_pending = _count_or_none("max_pending", max_pending)
    if executor is not None and workers is not None:
        raise ValueError("pass either executor or workers, not both (workers makes a process "
                         "pool; an executor brings its own workers)")
    configs = list(configs)
    n = len(configs)

    from tqdm import tqdm

    tty = bool(getattr(sys.stderr, "isatty", lambda: False)())
    bar = tqdm(total=n, disable=not progress, file=sys.stderr, desc=_trial_name(trial),
               unit="trial", dynamic_ncols=tty, delay=PROGRESS_DELAY_S,
               mininterval=0.1 if tty else 5.0)
    try:
        if executor is None and workers is None:
            records = []
            for index, config in enumerate(configs):
                records.extend(_run_chunk(trial, index, [config], root, os.getpid()))
                bar.update(1)
            return records
        if executor is not None:
            return _run_on(executor, trial, configs, root, bar, chunk_size, max_pending,
                           getattr(executor, "_max_workers", None) or os.cpu_count() or 1)
        with process_pool(workers) as pool:
            return _run_on(pool, trial, configs, root, bar, chunk_size, max_pending, workers)
    finally:
        bar.close()


def _run_on(executor, trial, configs, root, bar, chunk_size, max_pending, n_workers) -> list:
    """Submit ``configs`` in chunks, at most ``max_pending`` at a time; records in order."""
    from concurrent.futures import FIRST_COMPLETED, wait

    n = len(configs)
    if chunk_size is None:
        chunk_size = max(1, min(_MAX_DEFAULT_CHUNK, math.ceil(n / (4 * n_workers))))
    if max_pending is None:
        max_pending = _PENDING_PER_WORKER * n_workers
    starts = iter(range(0, n, chunk_size))
    records: list = [None] * n
    pending: dict = {}
    parent = os.getpid()
    try:
        while True:
            while len(pending) < max_pending:
                start = next(starts, None)
                if start is None:
                    break
                chunk = configs[start:start + chunk_size]
                pending[executor.submit(_run_chunk, trial, start, chunk, root, parent)] = start
            if not pending:
                return records
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                start = pending.pop(future)
                out = future.result()
                records[start:start + len(out)] = out
                bar.update(len(out))
    finally:
        for future in pending:
            future.cancel()

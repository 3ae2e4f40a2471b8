"""The pluggable parallel map the tuner evaluates each generation through.

The tuner needs exactly one thing from an executor: ``map(fn, iterable)``
returning the results in order. Anything with that method fits:

* :class:`SerialExecutor`, in-process (tests, ``--workers 1``);
* :func:`process_pool`, the default: a :class:`concurrent.futures.ProcessPoolExecutor`
  sized to the machine, with workers that ignore Ctrl-C (the parent handles it);
* any :class:`concurrent.futures.Executor`;
* a Dask cluster: ``Client("tcp://host:8786").get_executor()`` returns a
  ``concurrent.futures``-style executor whose ``map(fn, iterable)`` runs on the
  cluster. Pass it as ``executor=`` to :func:`pipetrack.tuning.tune`; nothing
  in the tuner changes.

Tasks are batched by the caller (:func:`batched_map`): one task is a list of
missions, so that pickling and scheduling overheads stay small against the
work (about 100 short missions per task is a good size on a local pool).
Results never depend on the executor, the number of workers or the batch
size: each task is a pure function of its inputs and results are gathered in
input order.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import os
import signal
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Protocol, TypeVar, runtime_checkable

from pipetrack.errors import ConfigError, TuningError

__all__ = [
    "MapExecutor",
    "SerialExecutor",
    "batched_map",
    "default_workers",
    "make_executor",
    "process_pool",
]

T = TypeVar("T")
R = TypeVar("R")


@runtime_checkable
class MapExecutor(Protocol):
    """What the tuner needs from an executor: an ordered ``map``."""

    def map(self, fn: Callable[[Any], Any], iterable: Iterable[Any], /) -> Iterable[Any]:
        """Apply ``fn`` to every item; results in input order."""
        ...


class SerialExecutor:
    """Run every task in the calling process, one after another."""

    def map(self, fn: Callable[[T], R], iterable: Iterable[T], /) -> Iterator[R]:
        """Apply ``fn`` to every item, in order, in this process.

        Parameters
        ----------
        fn
            The task function.
        iterable
            The task arguments.

        Returns
        -------
        Iterator
            The results, in order.
        """
        return iter([fn(item) for item in iterable])


def default_workers() -> int:
    """Number of CPUs this process may run on (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def _ignore_sigint() -> None:  # pragma: no cover - runs in the worker processes
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # one BLAS thread per worker: the pool is the parallelism
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    with contextlib.suppress(ImportError):
        import cv2

        cv2.setNumThreads(1)


def process_pool(workers: int | None = None) -> ProcessPoolExecutor:
    """A local process pool for tuning.

    Parameters
    ----------
    workers
        Number of worker processes; ``None`` = :func:`default_workers`.

    Returns
    -------
    concurrent.futures.ProcessPoolExecutor
        Started with the ``forkserver`` method where available (``spawn``
        otherwise), so workers never inherit the parent's threads (a progress
        bar's) or locks. Workers ignore SIGINT and use one OpenCV thread.
        Use it as a context manager, or call ``shutdown()``.
    """
    n = default_workers() if workers is None else workers
    if n < 1:
        raise ConfigError(f"workers: got {n}, expected an integer >= 1")
    methods = multiprocessing.get_all_start_methods()
    method = "forkserver" if "forkserver" in methods else "spawn"
    return ProcessPoolExecutor(
        max_workers=n,
        mp_context=multiprocessing.get_context(method),
        initializer=_ignore_sigint,
    )


def make_executor(workers: int | None) -> SerialExecutor | ProcessPoolExecutor:
    """The default executor for a worker count.

    Parameters
    ----------
    workers
        1 -> :class:`SerialExecutor` (no pool overhead); ``None`` or more ->
        :func:`process_pool`.

    Returns
    -------
    SerialExecutor or concurrent.futures.ProcessPoolExecutor
    """
    if workers is not None and workers < 1:
        raise ConfigError(f"workers: got {workers}, expected an integer >= 1")
    if workers == 1:
        return SerialExecutor()
    return process_pool(workers)


def _chunks(items: Sequence[T], size: int) -> list[list[T]]:
    return [list(items[i : i + size]) for i in range(0, len(items), size)]


def batched_map(
    executor: MapExecutor,
    fn: Callable[[list[T]], list[R]],
    items: Sequence[T],
    *,
    batch_size: int | None = None,
    workers_hint: int | None = None,
    max_batch: int = 100,
) -> list[R]:
    """Map a batch function over ``items`` through ``executor``, flattening the results.

    Parameters
    ----------
    executor
        Anything with ``map(fn, iterable)``.
    fn
        Takes a list of items, returns one result per item (a picklable,
        module-level function for process pools and clusters).
    items
        The work.
    batch_size
        Items per task; ``None`` picks about 4 tasks per worker, at most
        ``max_batch`` items each.
    workers_hint
        Workers to size the batches for (``None`` = :func:`default_workers`).
    max_batch
        Upper bound of the automatic batch size.

    Returns
    -------
    list
        One result per item, in order.
    """
    if not items:
        return []
    if batch_size is None:
        workers = workers_hint or default_workers()
        batch_size = max(1, min(max_batch, math.ceil(len(items) / (4 * workers))))
    if batch_size < 1:
        raise ConfigError(f"batch_size: got {batch_size}, expected an integer >= 1")
    results: list[R] = []
    for part in executor.map(fn, _chunks(items, batch_size)):
        results.extend(part)
    if len(results) != len(items):
        raise TuningError(
            f"executor returned {len(results)} results for {len(items)} items; "
            "expected one per item (does its map() keep every result?)"
        )
    return results

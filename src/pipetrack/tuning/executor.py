"""The pluggable parallel map the tuner evaluates each generation through.

The tuner needs exactly one thing from an executor: ``map(fn, iterable)``
returning the results in order. Anything with that method fits:

* :class:`SerialExecutor`, in-process (tests, ``--workers 1``);
* :func:`process_pool`, the default: a :class:`concurrent.futures.ProcessPoolExecutor`
  sized to the machine, with workers that ignore Ctrl-C (the parent handles it);
  :func:`shutdown_executor` stops it, at once when the work is abandoned
  (Ctrl-C, SIGTERM), and :func:`stop_helper_processes` stops the forkserver
  and the resource tracker it leaves, so that no process outlives the run;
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
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar, runtime_checkable

from pipetrack import _checks
from pipetrack._worker import BLOCKED_AT_START, ONE_THREAD_ENV, init_worker
from pipetrack.errors import TuningError

__all__ = [
    "ExecutorLease",
    "MapExecutor",
    "SerialExecutor",
    "WhileMapping",
    "batched_map",
    "default_workers",
    "leased_executor",
    "make_executor",
    "process_pool",
    "shutdown_executor",
    "stop_helper_processes",
]

#: Seconds to wait for a killed worker or a stopped helper process to exit.
_JOIN_TIMEOUT_S = 10.0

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


#: Blocked while the forkserver starts (:func:`_start_forkserver`).
_BLOCKED_AT_START = set(BLOCKED_AT_START)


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
        bar's) or locks. Workers ignore SIGINT, from the moment they are
        forked (a Ctrl-C in the terminal reaches the whole process group
        while they still import), and use one OpenCV thread. Use it as a
        context manager, or call :func:`shutdown_executor`.
    """
    n = default_workers() if workers is None else workers
    _checks.integer("workers", n, low=1)
    methods = multiprocessing.get_all_start_methods()
    method = "forkserver" if "forkserver" in methods else "spawn"
    if method == "forkserver":
        _start_forkserver()
    return ProcessPoolExecutor(
        max_workers=n,
        mp_context=multiprocessing.get_context(method),
        initializer=init_worker,
    )


def _start_forkserver() -> None:
    """Start multiprocessing's forkserver (if not running) with SIGINT and SIGTERM blocked.

    The forkserver and every worker it forks inherit the blocked signals. A
    Ctrl-C that reaches the process group while a worker starts (before its
    initializer ignores SIGINT) stays pending instead of printing a
    ``KeyboardInterrupt`` traceback from the worker; a SIGTERM sent to the
    whole group (``kill -- -PGID``, a service manager) does not kill the
    forkserver before it has reaped its workers. The forkserver still ends
    when this process stops it or exits.
    """
    from multiprocessing import forkserver, resource_tracker

    # the tracker first: starting it unblocks both signals again (it blocks them itself)
    resource_tracker.ensure_running()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _BLOCKED_AT_START)
    # one BLAS thread in the forkserver too: it may load numpy (preloading __main__)
    saved = {var: os.environ.get(var) for var in ONE_THREAD_ENV}
    try:
        for var, value in saved.items():
            os.environ[var] = value or "1"
        forkserver.ensure_running()
    finally:
        for var, value in saved.items():
            if value is None:
                os.environ.pop(var, None)
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def shutdown_executor(executor: MapExecutor, *, abandon: bool = False) -> None:
    """Shut down an executor that has ``shutdown()``; a no-op for one without.

    Parameters
    ----------
    executor
        The executor (:func:`make_executor`'s, or any other).
    abandon
        The work still running is not wanted (Ctrl-C, SIGTERM): pending tasks
        are cancelled and a local process pool's workers are killed at once
        instead of finishing their tasks (a task can be a hundred missions).
        Without it, running tasks finish first.
    """
    shutdown = getattr(executor, "shutdown", None)
    if shutdown is None:
        return
    if abandon and isinstance(executor, ProcessPoolExecutor):
        _kill_workers(executor)
    shutdown(wait=True, cancel_futures=True)


def _kill_workers(pool: ProcessPoolExecutor) -> None:
    kill_workers = getattr(pool, "kill_workers", None)  # Python >= 3.14
    if kill_workers is not None:  # pragma: no cover - newer Pythons
        kill_workers()
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for p in processes:
        with contextlib.suppress(Exception):
            p.kill()
    for p in processes:
        with contextlib.suppress(Exception):
            p.join(_JOIN_TIMEOUT_S)


def stop_helper_processes() -> None:
    """Stop the forkserver and the resource tracker this process started, if any.

    A process pool leaves both running (they would exit only after this
    process does, re-parented to PID 1 meanwhile). A command-line run calls
    this before it exits; later pools start new ones. Shut the pools down
    first (:func:`shutdown_executor`): while a worker process of this one
    still runs, this does nothing (the tracker would wait for it).
    """
    import sys

    if multiprocessing.active_children():
        return
    forkserver = sys.modules.get("multiprocessing.forkserver")
    if forkserver is not None:
        with contextlib.suppress(Exception):
            forkserver._forkserver._stop()
    tracker = sys.modules.get("multiprocessing.resource_tracker")
    if tracker is not None:
        with contextlib.suppress(Exception):
            tracker._resource_tracker._stop()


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
    if workers is not None:
        _checks.integer("workers", workers, low=1)
    if workers == 1:
        return SerialExecutor()
    return process_pool(workers)


@dataclass(slots=True)
class ExecutorLease:
    """The executor :func:`leased_executor` lends, and how to end it.

    Attributes
    ----------
    executor
        The executor to use.
    abandon
        Passed to :func:`shutdown_executor` when the lease ends (for an
        executor the lease made): True (the default) until the work has
        finished normally, so that an error or Ctrl-C kills the workers.
    """

    executor: MapExecutor
    abandon: bool = True


@contextlib.contextmanager
def leased_executor(executor: MapExecutor | None, workers: int | None) -> Iterator[ExecutorLease]:
    """``executor``, or a :func:`make_executor` one shut down on exit.

    Parameters
    ----------
    executor
        The caller's executor (never shut down here), or None.
    workers
        The size of the executor made when ``executor`` is None.

    Yields
    ------
    ExecutorLease
        Set its ``abandon`` to False once the work has ended normally.
    """
    lease = ExecutorLease(make_executor(workers) if executor is None else executor)
    try:
        yield lease
    finally:
        if executor is None:
            shutdown_executor(lease.executor, abandon=lease.abandon)


class WhileMapping:
    """An executor that runs ``job`` here once its first ``map`` has handed out the tasks.

    For work this process would otherwise do while its workers sit idle (an
    import the next stage needs): a process pool's or a Dask client's
    ``map`` submits every task before it returns, so ``job`` runs while they
    do. With an executor that computes inside ``map`` (:class:`SerialExecutor`)
    it merely runs after them. Results are ``executor``'s, unchanged.

    Parameters
    ----------
    executor
        The executor that does the work.
    job
        Run once, after the first ``map`` call has submitted its tasks.
    """

    def __init__(self, executor: MapExecutor, job: Callable[[], object]) -> None:
        self.executor = executor
        self._job: Callable[[], object] | None = job

    def map(self, fn: Callable[[Any], Any], iterable: Iterable[Any], /) -> Iterable[Any]:
        """``executor.map(fn, iterable)``, then ``job`` the first time.

        Parameters
        ----------
        fn
            The task function.
        iterable
            The task arguments.

        Returns
        -------
        Iterable
            ``executor``'s results, in order.
        """
        results = self.executor.map(fn, iterable)
        job, self._job = self._job, None
        if job is not None:
            job()
        return results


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
    _checks.integer("batch_size", batch_size, low=1)
    results: list[R] = []
    for part in executor.map(fn, _chunks(items, batch_size)):
        results.extend(part)
    if len(results) != len(items):
        raise TuningError(
            f"executor returned {len(results)} results for {len(items)} items; "
            "expected one per item (does its map() keep every result?)"
        )
    return results

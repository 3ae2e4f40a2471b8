"""An ordered ``map`` on a Dask distributed cluster: :class:`DaskExecutor`.

Each item becomes one task (``Client.map`` with ``pure=False``, so equal
items are still computed once each); results come back in input order, so
a run gives what the local process pool gives for the same seeds: the
tasks are pure functions of their inputs (``docs/tuning.md``). A worker
lost in the middle of a task (its process killed, its machine gone) is not
an error: the scheduler runs the task again on another worker, and the
result is gathered once; a task that kills ``allowed-failures`` workers in
a row (Dask's default 3) fails the map with ``KilledWorker``.
"""

from __future__ import annotations

import contextlib
import logging
import re
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

from pipetrack.errors import ConfigError, MissingDependencyError, PipetrackRuntimeError

__all__ = ["LOCAL_PREFIX", "DaskExecutor", "dask_executor", "parse_scheduler"]

#: ``--scheduler local:N`` starts a local cluster of N worker processes.
LOCAL_PREFIX = "local:"
#: How long to wait for a scheduler to answer, or local workers to start (s).
CONNECT_TIMEOUT_S = 60.0

_EXTRA = "pip install 'pipetrack[distributed]'"
#: Environment of local workers: one BLAS and one OpenCV thread each, as the
#: process pool's workers have (the workers are the parallelism).
_ONE_THREAD = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "OPENCV_FOR_THREADS_NUM": "1",
}
_ADDRESS = re.compile(r"^(?:(tcp|tls|ws|wss|inproc|ucx)://)?[^\s/:]+(?::\d+)?/?$")

T = TypeVar("T")
R = TypeVar("R")


def _require_distributed() -> Any:
    try:
        import distributed
    except ImportError as exc:
        raise MissingDependencyError(
            f"--scheduler needs the optional package dask[distributed] ({_EXTRA}): {exc}"
        ) from None
    return distributed


def parse_scheduler(text: str) -> tuple[str, int | None]:
    """Read a ``--scheduler`` value.

    Parameters
    ----------
    text
        ``local:N`` (N >= 1 worker processes on this machine) or a scheduler
        address: ``tcp://host:8786``, ``host:8786``, ``tls://...``.

    Returns
    -------
    tuple
        ``("local", N)`` or ``(address, None)``.

    Raises
    ------
    ConfigError
        If the value is neither.
    """
    value = text.strip()
    if value.startswith(LOCAL_PREFIX):
        count = value[len(LOCAL_PREFIX) :]
        if not count.isdigit() or int(count) < 1:
            raise ConfigError(
                f"--scheduler: expected local:N with N >= 1 worker processes, got {text!r}"
            )
        return "local", int(count)
    if not value or not _ADDRESS.match(value):
        raise ConfigError(
            "--scheduler: expected a Dask scheduler address (tcp://HOST:8786) or local:N, "
            f"got {text!r}"
        )
    return value, None


class DaskExecutor:
    """An ordered ``map`` over a :class:`distributed.Client`.

    Parameters
    ----------
    client
        A connected client.

    Notes
    -----
    :meth:`map` returns an iterator; results are gathered one by one in
    input order, so a caller can report progress. Leaving it early (an
    error, Ctrl-C) cancels the tasks not gathered yet.
    """

    def __init__(self, client: Any) -> None:
        self.client = client

    @property
    def workers(self) -> int:
        """Worker processes the scheduler knows now (at least 1)."""
        info = self.client.scheduler_info()
        return max(1, len(info.get("workers", {})))

    def map(self, fn: Callable[[T], R], iterable: Iterable[T], /) -> Iterator[R]:
        """Run ``fn`` on every item on the cluster; results in input order.

        Parameters
        ----------
        fn
            A module-level (picklable) function, importable on the workers.
        iterable
            The items.

        Returns
        -------
        Iterator
            The results, in order.
        """
        items = list(iterable)
        futures = self.client.map(fn, items, pure=False) if items else []
        return self._gather(futures)

    def _gather(self, futures: list[Any]) -> Iterator[Any]:
        done = 0
        try:
            for future in futures:
                yield future.result()
                done += 1
        finally:
            if done < len(futures):
                with contextlib.suppress(Exception):
                    self.client.cancel(futures[done:])

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Nothing to stop here: :func:`dask_executor` closes the client and cluster."""


@contextlib.contextmanager
def dask_executor(
    scheduler: str, *, timeout_s: float = CONNECT_TIMEOUT_S
) -> Iterator[DaskExecutor]:
    """Connect to a Dask scheduler, or start a local cluster, for the ``with`` block.

    Parameters
    ----------
    scheduler
        ``local:N`` or an address (:func:`parse_scheduler`).
    timeout_s
        How long to wait for the scheduler (or the local workers).

    Yields
    ------
    DaskExecutor

    Raises
    ------
    ConfigError
        If ``scheduler`` is malformed.
    PipetrackRuntimeError
        If the scheduler does not answer within ``timeout_s``.
    MissingDependencyError
        If ``dask[distributed]`` is not installed.

    Notes
    -----
    A local cluster listens on 127.0.0.1 only (its dashboard at a free port), one thread
    per worker process (the tasks are CPU-bound Python) and is stopped when
    the block ends. Workers of a remote cluster must be able to import
    pipetrack (the same version) and, for batches, see the same files.
    """
    address, local_workers = parse_scheduler(scheduler)
    distributed = _require_distributed()
    cluster: Any = None
    try:
        if local_workers is not None:
            cluster = distributed.LocalCluster(
                n_workers=local_workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                # the scheduler's HTTP server (health, dashboard) runs anyway: on
                # loopback at a free port, never 0.0.0.0:8787
                dashboard_address="127.0.0.1:0",
                silence_logs=logging.ERROR,
                env=dict(_ONE_THREAD),
            )
            client = distributed.Client(cluster, timeout=timeout_s)
            client.wait_for_workers(local_workers, timeout=timeout_s)
        else:
            client = distributed.Client(address, timeout=timeout_s)
    except (OSError, TimeoutError) as exc:
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close()
        where = "the local cluster" if local_workers is not None else address
        raise PipetrackRuntimeError(
            f"--scheduler: {where} did not answer within {timeout_s:g} s ({exc})"
        ) from None
    try:
        yield DaskExecutor(client)
    finally:
        with contextlib.suppress(Exception):
            client.close()
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close()

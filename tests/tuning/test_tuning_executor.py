"""The pluggable map: ordered results, batching, any ``map(fn, iterable)`` fits."""

from __future__ import annotations

import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import ConfigError, TuningError
from pipetrack.tuning.executor import (
    MapExecutor,
    SerialExecutor,
    batched_map,
    default_workers,
    make_executor,
    process_pool,
    shutdown_executor,
    stop_helper_processes,
)


def square_all(items: list[int]) -> list[int]:
    """A module-level batch function (picklable for process pools)."""
    return [i * i for i in items]


class DaskLikeExecutor:
    """Mimics ``distributed.Client.get_executor()``: map(fn, *iterables, **kwargs)."""

    def __init__(self) -> None:
        self.calls = 0

    def map(
        self, fn: Callable[..., Any], *iterables: Iterable[Any], **kwargs: Any
    ) -> Iterator[Any]:
        self.calls += 1
        assert not kwargs
        return iter([fn(*args) for args in zip(*iterables, strict=True)])


class DroppingExecutor:
    """A broken executor that loses the last result."""

    def map(self, fn: Callable[[Any], Any], iterable: Iterable[Any], /) -> Iterator[Any]:
        return iter([fn(x) for x in list(iterable)[:-1]])


@settings(max_examples=30, deadline=None)
@given(n=st.integers(0, 60), batch=st.one_of(st.none(), st.integers(1, 17)))
def test_batched_map_is_ordered_and_complete(n: int, batch: int | None) -> None:
    items = list(range(n))
    out = batched_map(SerialExecutor(), square_all, items, batch_size=batch, workers_hint=2)
    assert out == [i * i for i in items]


def test_thread_pool_and_dask_like_executors_fit() -> None:
    items = list(range(25))
    expected = [i * i for i in items]
    with ThreadPoolExecutor(max_workers=2) as pool:
        assert batched_map(pool, square_all, items, batch_size=4) == expected
    dask_like = DaskLikeExecutor()
    assert isinstance(dask_like, MapExecutor)
    assert batched_map(dask_like, square_all, items, batch_size=4) == expected
    assert dask_like.calls == 1


def test_process_pool_gives_the_serial_answer() -> None:
    items = list(range(40))
    with process_pool(2) as pool:
        assert batched_map(pool, square_all, items, batch_size=7) == square_all(items)


def test_automatic_batch_size_bounds() -> None:
    seen: list[int] = []

    def record(batch: list[int]) -> list[int]:
        seen.append(len(batch))
        return batch

    batched_map(SerialExecutor(), record, list(range(1000)), workers_hint=2, max_batch=100)
    # 1000 items, 2 workers: about 4 tasks per worker -> 125, capped at 100
    assert max(seen) == 100
    assert sum(seen) == 1000


def test_lost_results_are_an_error() -> None:
    with pytest.raises(TuningError, match="expected one per item"):
        batched_map(DroppingExecutor(), square_all, list(range(10)), batch_size=3)


def test_worker_counts() -> None:
    assert default_workers() >= 1
    assert isinstance(make_executor(1), SerialExecutor)
    with pytest.raises(ConfigError, match="workers"):
        make_executor(0)
    with pytest.raises(ConfigError, match="batch_size"):
        batched_map(SerialExecutor(), square_all, [1, 2], batch_size=0)


def _children_of_this_process() -> list[int]:
    me = str(os.getpid())
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                state, ppid = (entry / "stat").read_text().rsplit(")", 1)[1].split()[:2]
            except OSError:
                continue
            if ppid == me and state != "Z":
                found.append(int(entry.name))
    return found


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_an_abandoned_pool_is_killed_at_once_and_leaves_no_process() -> None:
    # Ctrl-C / SIGTERM mid-generation: tasks of a minute each are not waited for, and
    # the forkserver and resource tracker the pool started are stopped as well
    pool = process_pool(2)
    futures = [pool.submit(time.sleep, 60.0) for _ in range(2)]
    deadline = time.monotonic() + 60
    while not all(f.running() for f in futures) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert len(_children_of_this_process()) >= 2  # the forkserver and the tracker at least
    start = time.monotonic()
    shutdown_executor(pool, abandon=True)
    assert time.monotonic() - start < 30.0  # not the 60 s the tasks would take
    assert multiprocessing.active_children() == []
    stop_helper_processes()
    assert _children_of_this_process() == []


def test_while_mapping_runs_its_job_once_after_the_tasks_are_handed_out() -> None:
    from pipetrack.tuning.executor import WhileMapping

    log: list[str] = []

    class Recording:
        def map(self, fn: Any, iterable: Any, /) -> Any:
            items = list(iterable)
            log.append(f"submitted {len(items)}")
            return iter([fn(i) for i in items])

    ex = WhileMapping(Recording(), lambda: log.append("job"))
    assert list(ex.map(abs, [-1, -2])) == [1, 2]
    assert list(ex.map(abs, [-3])) == [3]
    assert log == ["submitted 2", "job", "submitted 1"]

"""``--scheduler``: batches and tuning on a Dask cluster give the local results; lost workers.

Every cluster here is a ``LocalCluster`` on 127.0.0.1 with worker processes
(``processes=True``), started by :func:`pipetrack.cluster.dask_executor`.
Nothing is timed: a loaded machine only makes the tests slower. A worker
is killed with SIGKILL while it runs a task; Dask's scheduler then runs
the task again on another worker (``distributed``'s documented handling
of a lost worker), so each result arrives once.
"""

from __future__ import annotations

import json
import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from robotics_helpers import records_without_timings, write_video

from pipetrack.analysis.batch import run_batch
from pipetrack.cluster import DaskExecutor, dask_executor, parse_scheduler
from pipetrack.errors import ConfigError
from pipetrack.tuning.executor import SerialExecutor, batched_map, process_pool, shutdown_executor

pytestmark = pytest.mark.slow

#: Generous bounds for a loaded 2-core machine (never a pass/fail on speed).
WAIT_S = 300.0


@pytest.fixture(scope="module")
def cluster() -> Iterator[DaskExecutor]:
    with dask_executor("local:2", timeout_s=WAIT_S) as ex:
        yield ex


def square_all(xs: list[int]) -> list[int]:
    return [x * x for x in xs]


def test_parse_scheduler() -> None:
    assert parse_scheduler("local:3") == ("local", 3)
    assert parse_scheduler("tcp://10.0.0.5:8786") == ("tcp://10.0.0.5:8786", None)
    assert parse_scheduler("head-node:8786") == ("head-node:8786", None)
    for bad in ("local:0", "local:x", "", "tcp://a b:1", "http://x/y/z"):
        with pytest.raises(ConfigError, match="--scheduler"):
            parse_scheduler(bad)


def test_the_local_cluster_listens_on_loopback_only(cluster: DaskExecutor) -> None:
    info = cluster.client.scheduler_info()
    assert info["address"].startswith("tcp://127.0.0.1:")
    assert len(info["workers"]) == 2
    assert all(address.startswith("tcp://127.0.0.1:") for address in info["workers"])
    assert cluster.client.dashboard_link.startswith("http://127.0.0.1:")


def test_map_is_ordered_and_complete(cluster: DaskExecutor) -> None:
    items = list(range(57))
    assert batched_map(cluster, square_all, items, batch_size=4) == [x * x for x in items]
    assert list(cluster.map(square_all, [])) == []


def test_tuning_through_dask_gives_the_process_pool_result(cluster: DaskExecutor) -> None:
    from pipetrack.steering import PAPER_FIS, load_steering_fis
    from pipetrack.tuning.cmaes import tune
    from pipetrack.tuning.cost import SuiteObjective
    from pipetrack.tuning.parameters import ParameterSpace
    from pipetrack.tuning.suites import named_suite

    space = ParameterSpace.from_system(load_steering_fis(PAPER_FIS), variables=["x5", "x6"])
    objective = SuiteObjective(named_suite("tiny"))
    kwargs = {"budget": 2, "seed": 3, "popsize": 4}
    on_dask = tune(space, objective, executor=cluster, **kwargs)
    pool = process_pool(2)
    try:
        on_pool = tune(space, objective, executor=pool, **kwargs)
    finally:
        shutdown_executor(pool)
    serial = tune(space, objective, executor=SerialExecutor(), **kwargs)
    for other in (on_pool, serial):
        assert on_dask.z == other.z
        assert on_dask.cost == other.cost
        assert [r.best_cost for r in on_dask.history] == [r.best_cost for r in other.history]


def test_batch_through_dask_gives_the_serial_records(
    cluster: DaskExecutor, tmp_path: Path
) -> None:
    sources = [str(write_video(tmp_path / f"d{k}.mp4", 4 + k)) for k in range(3)]
    on_dask = run_batch(sources, tmp_path / "dask", executor=cluster)
    run_batch(sources, tmp_path / "serial")
    assert [s.records for s in on_dask.sources] == [4, 5, 6]
    assert [s.state for s in on_dask.sources] == ["done"] * 3
    for k in range(3):
        assert records_without_timings(tmp_path / "dask" / f"d{k}.jsonl") == (
            records_without_timings(tmp_path / "serial" / f"d{k}.jsonl")
        )


def _kill_a_busy_worker(ex: DaskExecutor, out: Path) -> int:
    """Wait until a source is being written, then SIGKILL the worker process running it."""
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        busy = [w for w, keys in ex.client.processing().items() if keys]
        if busy and list(out.glob(".*.jsonl.partial")):
            pids = ex.client.run(os.getpid, workers=busy[:1])
            (pid,) = pids.values()
            os.kill(pid, signal.SIGKILL)
            return int(pid)
        time.sleep(0.05)
    raise AssertionError("no source was ever in progress")


def test_a_worker_killed_mid_run_loses_and_duplicates_nothing(tmp_path: Path) -> None:
    import threading

    n = 6
    sources = [str(write_video(tmp_path / f"s{k}.mp4", 60)) for k in range(n)]
    out = tmp_path / "out"
    seen: list[str] = []
    with dask_executor("local:2", timeout_s=WAIT_S) as ex:
        killed: list[int] = []
        killer = threading.Thread(target=lambda: killed.append(_kill_a_busy_worker(ex, out)))
        killer.start()
        outcome = run_batch(sources, out, executor=ex, on_outcome=lambda o: seen.append(o.source))
        killer.join(WAIT_S)
    assert killed, "the worker was not killed"
    assert seen == sources  # every source reported once, in order
    assert [s.state for s in outcome.sources] == ["done"] * n
    assert [s.records for s in outcome.sources] == [60] * n
    for k in range(n):
        lines = (out / f"s{k}.jsonl").read_text().splitlines()
        assert [json.loads(line)["index"] for line in lines] == list(range(60))
    assert not list(out.glob(".*.partial"))
    combined = json.loads((out / "batch.summary.json").read_text())
    assert combined["records"] == 60 * n


def test_tune_cli_on_a_local_cluster_writes_the_pool_result(tmp_path: Path) -> None:
    from pipetrack.cli import main

    common = ["tune", "--suite", "tiny", "--budget", "1", "--popsize", "4", "--init", "base"]
    common += ["--no-validate", "--seed", "2"]
    for out, extra in (("dask", ["--scheduler", "local:1"]), ("pool", ["--workers", "2"])):
        with pytest.raises(SystemExit) as info:
            main([*common, "--out", str(tmp_path / out), *extra])
        assert info.value.code in (0, None)
    assert (tmp_path / "dask" / "tuned.fis").read_text() == (
        tmp_path / "pool" / "tuned.fis"
    ).read_text()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--scheduler", "local:0"], "expected local:N"),
        (["--scheduler", "local:1", "--workers", "2"], "--workers: not with --scheduler"),
    ],
)
def test_tune_scheduler_usage_errors_exit_2(
    tmp_path: Path, args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    from pipetrack.cli import main

    with pytest.raises(SystemExit) as info:
        main(["tune", "--suite", "tiny", "--out", str(tmp_path / "t"), *args])
    assert info.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "t").exists()


def test_a_scheduler_that_does_not_answer_is_one_clear_error() -> None:
    from pipetrack.errors import PipetrackRuntimeError

    # nothing listens on the discard port of the loopback interface
    with (
        pytest.raises(PipetrackRuntimeError, match=r"tcp://127\.0\.0\.1:9 did not answer"),
        dask_executor("tcp://127.0.0.1:9", timeout_s=2),
    ):
        pass

"""Benchmark: tuning and survey-batch throughput on a Dask cluster against the process pool.

Issue 23, point 4: ``--scheduler local:N`` runs the same work as the local
process pool (``--workers N``) through ``dask.distributed``. Measured here
on 1 and 2 workers, in the same run:

* tuning: 2 steering systems flown on the ``small`` suite (18 missions,
  a small tuning generation), missions per second;
* batches: 3 generated videos of 30 frames (240 x 320) through
  :func:`pipetrack.analysis.batch.run_batch`, frames per second.

Every executor is warmed up first (worker processes started and pipetrack
imported), so the figures are steady-state throughput; the local cluster's
start-up and shut-down times are printed apart. The pool and the cluster
run each workload in turn, twice, and the best times are compared, so a
burst of load from elsewhere on a shared machine hits both alike. The
ratio is Dask's throughput over the process pool's with the same number
of workers.

Targets: the results are identical (mission scores, batch records without
their timings), and on these short tasks the cluster keeps at least half
the pool's throughput (ratio >= 0.5; the overhead per task is fixed, so
longer tasks, as in a real survey, do better). Single measurements on a
shared machine: the ratios move by some 10 %.

Run alone with ``.venv/bin/python benchmarks/bench_distributed.py`` (under two
minutes on 2 cores).
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from pipetrack.analysis.batch import run_batch
from pipetrack.cluster import dask_executor
from pipetrack.steering import PAPER_FIS, PAPER_TUNED_FIS, load_steering_fis
from pipetrack.tuning import evaluate_suite, named_suite, process_pool
from pipetrack.tuning.executor import shutdown_executor

RATIO_TARGET = 0.5
REPEATS = 2
N_VIDEOS, N_FRAMES = 3, 30
N_MISSIONS = 2 * 9  # 2 systems on the 9 missions of "small"


def _videos(folder: Path) -> list[str]:
    paths = []
    for k in range(N_VIDEOS):
        path = folder / f"dive{k}.mp4"
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), 25.0, (320, 240))
        rng = np.random.default_rng(k)
        for i in range(N_FRAMES):
            image = np.clip(rng.normal(70, 12, (240, 320, 3)), 0, 255).astype(np.uint8)
            b = 110 + 2 * i + 5 * k
            cv2.line(image, (b, 239), (b + 30, 0), (200, 205, 210), 28, cv2.LINE_AA)
            writer.write(image)
        writer.release()
        paths.append(str(path))
    return paths


def _records(folder: Path) -> list[list[dict[str, Any]]]:
    out = []
    for k in range(N_VIDEOS):
        rows = [json.loads(x) for x in (folder / f"dive{k}.jsonl").read_text().splitlines()]
        for row in rows:
            row.pop("timings_ms")
        out.append(rows)
    return out


def _workloads(videos: list[str], tmp: Path) -> dict[str, Callable[[Any, str], Any]]:
    """The two workloads, each a function of (executor, label) returning its results."""
    systems = [load_steering_fis(p) for p in (PAPER_FIS, PAPER_TUNED_FIS)]
    suite = named_suite("small")

    def tuning(ex: Any, label: str) -> Any:
        return evaluate_suite(systems, suite, ex)

    def batch(ex: Any, label: str) -> Any:
        run_batch(videos, tmp / label, executor=ex)
        out = _records(tmp / label)
        shutil.rmtree(tmp / label)
        return out

    return {"tuning": tuning, "batch": batch}


def _warm_up(ex: Any, videos: list[str], tmp: Path, label: str) -> None:
    """Start the workers and import pipetrack there (not part of the throughput)."""
    evaluate_suite([load_steering_fis(PAPER_FIS)], named_suite("tiny"), ex)
    run_batch(videos[:1], tmp / f"warm-{label}", executor=ex)


def _compare(pool: Any, dask: Any, videos: list[str], tmp: Path) -> dict[str, Any]:
    """Best seconds of each workload on each executor, run in turn, and whether they agree."""
    work = _workloads(videos, tmp)
    times: dict[tuple[str, str], list[float]] = {}
    same = True
    for rep in range(REPEATS):
        for name, fn in work.items():
            results = []
            for label, ex in (("pool", pool), ("dask", dask)):
                t0 = time.perf_counter()
                results.append(fn(ex, f"{label}{rep}"))
                times.setdefault((name, label), []).append(time.perf_counter() - t0)
            same &= results[0] == results[1]
    return {"best_s": {k: min(v) for k, v in times.items()}, "same": same}


def main() -> int:
    """Run the benchmark; exit status 1 if a target is missed."""
    verdicts: list[tuple[str, bool, str]] = []
    rows = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        videos = _videos(tmp)
        for workers in (1, 2):
            t0 = time.perf_counter()
            with dask_executor(f"local:{workers}") as dask:
                start_s = time.perf_counter() - t0
                pool = process_pool(workers)
                try:
                    _warm_up(pool, videos, tmp, f"pool{workers}")
                    _warm_up(dask, videos, tmp, f"dask{workers}")
                    measured = _compare(pool, dask, videos, tmp)
                finally:
                    shutdown_executor(pool)
                t1 = time.perf_counter()
            rows.append((workers, measured, start_s, time.perf_counter() - t1))

    print(f"{'workers':>7} {'workload':<34} {'process pool':>13} {'dask local':>11} {'ratio':>6}")
    units = {"tuning": N_MISSIONS, "batch": N_VIDEOS * N_FRAMES}
    for workers, measured, start_s, stop_s in rows:
        for name, label in (
            ("tuning", f"tuning, missions/s ({N_MISSIONS} missions)"),
            ("batch", f"batch, frames/s ({N_VIDEOS} x {N_FRAMES} frames)"),
        ):
            pool_rate = units[name] / measured["best_s"][(name, "pool")]
            dask_rate = units[name] / measured["best_s"][(name, "dask")]
            ratio = dask_rate / pool_rate
            print(f"{workers:>7} {label:<34} {pool_rate:>13.1f} {dask_rate:>11.1f} {ratio:>6.2f}")
            verdicts.append(
                (
                    f"dask/pool {name} throughput >= {RATIO_TARGET} on {workers} worker(s)",
                    ratio >= RATIO_TARGET,
                    f"{ratio:.2f}",
                )
            )
        print(f"{'':>7} local cluster start {start_s:.1f} s, stop {stop_s:.1f} s")
        same = measured["same"]
        verdicts.append(
            (f"identical results on {workers} worker(s)", same, "yes" if same else "NO")
        )

    print("\ntargets:")
    for name, ok, value in verdicts:
        print(f"  [{'PASS' if ok else 'FAIL'}] {name}: {value}")
    return 0 if all(ok for _, ok, _ in verdicts) else 1


if __name__ == "__main__":
    sys.exit(main())

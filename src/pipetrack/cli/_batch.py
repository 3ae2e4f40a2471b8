"""``pipetrack analyze --batch DIR``: many sources, resumable, locally or on a Dask cluster."""

from __future__ import annotations

import contextlib
import json
import sys
from collections.abc import Iterator, Mapping
from typing import Any

import click

__all__ = ["run_batch_command"]


@contextlib.contextmanager
def _executor(scheduler: str | None, workers: int | None) -> Iterator[Any]:
    """The executor of a batch: a Dask cluster, a local process pool, or none (in turn)."""
    if scheduler is not None:
        from pipetrack.cluster import dask_executor

        with dask_executor(scheduler) as ex:
            yield ex
        return
    if workers is None or workers == 1:
        yield None
        return
    from pipetrack.tuning.executor import process_pool, shutdown_executor, stop_helper_processes

    pool = process_pool(workers)
    abandon = True
    try:
        yield pool
        abandon = False
    finally:
        shutdown_executor(pool, abandon=abandon)
        stop_helper_processes()


def run_batch_command(
    source: tuple[str, ...],
    *,
    batch_dir: str,
    scheduler: str | None,
    workers: int | None,
    refused: Mapping[str, object],
    fmt: str | None,
    band: tuple[int, int] | None,
    polarity: str | None,
    method: str | None,
    vision_file: str | None,
    vision_set: tuple[str, ...],
    camera: tuple[float, float, float] | None,
    step_m: float,
    pipe_diameter_m: float,
    fis: str | None,
    no_memory: bool,
    fps: float | None,
    max_frames: int | None,
    duration_s: float | None,
    quiet: bool,
) -> int:
    """Run a batch as ``analyze --batch`` parsed it; returns the exit code.

    Exit codes: 0 every source finished with no failed frame, 1 a source
    failed or some frames did (the combined summary says which), 2 bad
    arguments (nothing analysed).
    """
    from pipetrack.analysis.batch import BatchOptions, expand_sources, run_batch
    from pipetrack.cli.analyze import _segments, _vision_options
    from pipetrack.errors import ConfigError

    for option, value in refused.items():
        if value is not None:
            raise ConfigError(
                f"{option}: not with --batch (every source gets DIR/NAME.jsonl and "
                "DIR/NAME.summary.json)"
            )
    if scheduler is not None and workers is not None:
        raise ConfigError("--workers: not with --scheduler (the cluster has its own workers)")
    if scheduler is not None:
        from pipetrack.cluster import parse_scheduler

        parse_scheduler(scheduler)  # a malformed value: exit 2 before anything runs
    sources = expand_sources(list(source))
    options = BatchOptions(
        fis=fis,
        band=band,
        polarity=polarity,
        memory=not no_memory,
        vision=_vision_options(vision_file, method, vision_set),
        segments=_segments(camera, step_m=step_m, pipe_diameter_m=pipe_diameter_m),
        fps=fps,
        max_frames=max_frames,
        duration_s=duration_s,
        fmt=fmt or "jsonl",
    )
    total = len(sources)
    seen = [0]

    def report(outcome: Any) -> None:
        seen[0] += 1
        if quiet:
            return
        what = {
            "done": f"{outcome.records} records, {outcome.frames_found} found, "
            f"{outcome.frames_failed} failed",
            "skipped": "finished earlier, skipped",
            "failed": f"FAILED: {outcome.error}",
        }[outcome.state]
        click.echo(f"[{seen[0]}/{total}] {outcome.source}: {what}", err=True)

    with _executor(scheduler, workers) as ex:
        outcome = run_batch(sources, batch_dir, options=options, executor=ex, on_outcome=report)
    if not quiet:
        combined = json.loads(outcome.summary_path.read_text(encoding="utf-8"))
        click.echo(
            f"batch: {combined['sources_finished']}/{combined['sources']} sources finished "
            f"({combined['sources_skipped']} skipped), {combined['sources_failed']} failed; "
            f"summary: {outcome.summary_path}",
            err=True,
        )
        sys.stderr.flush()
    if outcome.exit_code != 0:
        from pipetrack.errors import PipetrackRuntimeError

        failed = len(outcome.failed)
        frames = sum(s.frames_failed for s in outcome.sources)
        raise PipetrackRuntimeError(
            f"analyze --batch: {failed} source(s) failed and {frames} frame(s) could not be "
            f"read or processed; {outcome.summary_path} lists them (a re-run retries the "
            "failed sources only)"
        )
    return 0

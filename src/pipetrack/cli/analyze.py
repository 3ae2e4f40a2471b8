"""``pipetrack analyze``: perception and steering over footage (a thin layer on the API).

Heavy modules (NumPy, OpenCV, rich, pipetrack.analysis) are imported inside
the command so that ``pipetrack --help`` stays fast.

A run that fails on its arguments (exit code 2) writes nothing: outputs are
checked against each other and against the inputs before the source is
opened, every output is checked or opened before the first frame, and what
the run created is removed if it fails on such an error later.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from pipetrack.cli._vision_options import vision_options, vision_set_option

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.analysis import FrameResult, Summary
    from pipetrack.io import FrameSource

__all__ = ["analyze", "exit_code_for"]


def exit_code_for(summary: Summary) -> int:
    """The exit code of a finished run: 0 if no frame failed, 1 if some did.

    Parameters
    ----------
    summary
        The run's summary.

    Returns
    -------
    int
        A run stopped by Ctrl-C or SIGTERM is judged on the frames it
        processed, like a run bounded by ``--max-frames``.
    """
    return 1 if summary.frames_failed > 0 or summary.stopped_by.startswith("error") else 0


#: FFmpeg's AV_LOG_QUIET, for ``OPENCV_FFMPEG_LOGLEVEL``.
_FFMPEG_QUIET = "-8"


@contextlib.contextmanager
def _quiet_opencv(*, enabled: bool) -> Iterator[None]:
    """Keep OpenCV's and FFmpeg's own log lines off stderr while the command runs.

    The command reports every failure in one line of its own; the warnings
    OpenCV and FFmpeg print around it (``moov atom not found``, ``VIDEOIO
    (FFMPEG): backend is generally available but can't be used``, a refused
    connection) only bury it. The library leaves both logs alone. FFmpeg
    reads ``OPENCV_FFMPEG_LOGLEVEL`` once per process, when OpenCV first
    uses it, so it is set before any video is opened. A level the user set
    (``OPENCV_LOG_LEVEL``, ``OPENCV_FFMPEG_LOGLEVEL``) is kept; ``--debug``
    keeps everything.
    """
    if not enabled:
        yield
        return
    import cv2

    set_env = "OPENCV_FFMPEG_LOGLEVEL" not in os.environ
    if set_env:
        os.environ["OPENCV_FFMPEG_LOGLEVEL"] = _FFMPEG_QUIET
    log = cv2.utils.logging
    level = log.getLogLevel()
    if "OPENCV_LOG_LEVEL" not in os.environ:
        log.setLogLevel(log.LOG_LEVEL_SILENT)
    try:
        yield
    finally:
        log.setLogLevel(level)
        if set_env:
            os.environ.pop("OPENCV_FFMPEG_LOGLEVEL", None)


def _debug_requested() -> bool:
    """Whether ``pipetrack --debug`` was given (the group's option)."""
    ctx = click.get_current_context(silent=True)
    obj = None if ctx is None else ctx.find_root().obj
    return isinstance(obj, dict) and bool(obj.get("debug"))


def _exits_with_usage_code(exc: BaseException) -> bool:
    """Whether ``pipetrack.cli.main`` turns ``exc`` into exit code 2 (bad usage or input)."""
    from pipetrack.errors import PipetrackError, PipetrackRuntimeError

    if isinstance(exc, PipetrackError):
        return not isinstance(exc, PipetrackRuntimeError)
    return isinstance(exc, FileNotFoundError | IsADirectoryError | PermissionError)


def _check_distinct_outputs(outputs: Mapping[str, str | os.PathLike[str] | None]) -> None:
    """Refuse two outputs on one file (``x.jsonl`` and ``./x.jsonl`` are one) or both on stdout."""
    from pipetrack.errors import ConfigError

    seen: dict[str | Path, tuple[str, str]] = {}
    for option, target in outputs.items():
        if target is None:
            continue
        text = os.fspath(target)
        key: str | Path = "-" if text == "-" else Path(text).resolve()
        if key in seen:
            first, first_text = seen[key]
            if key == "-":
                raise ConfigError(
                    f"{first} and {option} both write to standard output ('-'); "
                    "send one of them to a file"
                )
            same = text if text == first_text else f"{first_text} and {text}, i.e. {key}"
            raise ConfigError(
                f"{first} and {option} name the same file ({same}); give each output its own"
            )
        seen[key] = (option, text)


def _input_files(source: FrameSource) -> list[Path]:
    """The files a source reads (none for cameras, streams and iterables)."""
    from pipetrack.io import BagSource, ImageFileSource, ImageSequenceSource, VideoFileSource

    if isinstance(source, BagSource):
        return [source.path]
    if isinstance(source, ImageSequenceSource):
        return list(source.paths)
    if isinstance(source, ImageFileSource | VideoFileSource):
        return [source.path]
    return []


def _check_not_overwriting(
    source: FrameSource, outputs: Mapping[str, str | os.PathLike[str] | None]
) -> None:
    """Refuse an output that is an input file, or annotated images over the input images."""
    from pipetrack.errors import ConfigError
    from pipetrack.io import ImageFileSource, ImageSequenceSource

    files = _input_files(source)
    inputs = {p.resolve() for p in files}
    named = isinstance(source, ImageFileSource | ImageSequenceSource)
    folders = {p.parent for p in inputs} if named else set()
    for option, target in outputs.items():
        if target is None or os.fspath(target) == "-":
            continue
        resolved = Path(target).resolve()
        if resolved in inputs:
            raise ConfigError(f"{option}: {target} is an input file; refusing to overwrite it")
        if option == "--annotate" and resolved in folders:
            raise ConfigError(
                f"--annotate: {target} is the folder of the input images, and annotated "
                "frames keep their source names; refusing to overwrite them (give another "
                "folder)"
            )


def _records_expected(source: FrameSource, max_frames: int | None) -> int | None:
    """How many records the run will write, if known (a bound, for a single-image output)."""
    count = source.frame_count
    if max_frames is None:
        return count
    return max_frames if count is None else min(count, max_frames)


class _Progress:
    """A rich progress bar (frames known) or live rate line (streams), or nothing."""

    def __init__(self, *, enabled: bool, total: int | None, description: str) -> None:
        self.enabled = enabled
        self._progress: Any = None
        self._task: Any = None
        self._found = 0
        self._done = 0
        self.total = total
        self.description = description

    def __enter__(self) -> _Progress:
        if not self.enabled:
            return self
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            SpinnerColumn,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        console = Console(stderr=True)
        if self.total is not None:
            columns: list[Any] = [
                TextColumn("[bold]{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[rate]}"),
                TextColumn("{task.fields[found]}"),
                TimeRemainingColumn(),
            ]
        else:
            columns = [
                SpinnerColumn(),
                TextColumn("[bold]{task.description}"),
                TextColumn("{task.completed:.0f} frames"),
                TextColumn("{task.fields[rate]}"),
                TextColumn("{task.fields[found]}"),
                TimeElapsedColumn(),
            ]
        self._progress = Progress(*columns, console=console, transient=False)
        self._progress.__enter__()
        self._task = self._progress.add_task(self.description, total=self.total, rate="", found="")
        return self

    def update(self, result: FrameResult, *, fps: float | None, dropped: int) -> None:
        """Advance by one record."""
        if not self.enabled:
            return
        self._done += 1
        self._found += result.status in ("found", "low_confidence")
        rate = "" if fps is None else f"{fps:6.1f} fps"
        if dropped:
            rate += f"  dropped {dropped}"
        latency = result.record.timings_ms.get("latency")
        if self.total is None and latency is not None:
            rate += f"  latency {latency:5.1f} ms"
        found = f"found {100.0 * self._found / self._done:5.1f} %"
        self._progress.update(self._task, advance=1, rate=rate, found=found)

    def __exit__(self, *exc: object) -> None:
        if self._progress is not None:
            self._progress.__exit__(None, None, None)


def _emit_summary(
    summary: Summary, target: str | os.PathLike[str] | None, *, records_on_stdout: bool
) -> None:
    """Write the summary to its file (or ``-``), else print it (stderr if records use stdout)."""
    from pipetrack.analysis import write_summary

    if target is not None:
        write_summary(summary, target)
        return
    import json

    from pipetrack.io.writers import json_ready

    click.echo(json.dumps(json_ready(summary.to_dict()), indent=2), err=records_on_stdout)


def _print_report(summary: Summary, *, outputs: list[str]) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console(stderr=True)
    table = Table(title=f"pipetrack analyze: {summary.source}", title_justify="left")
    table.add_column("frames")
    table.add_column("", justify="right")
    table.add_row("records", str(summary.records))
    table.add_row("found", str(summary.frames_found))
    table.add_row("low confidence", str(summary.frames_low_confidence))
    table.add_row("lost", f"{summary.frames_lost} in {len(summary.lost_intervals)} interval(s)")
    table.add_row("failed", str(summary.frames_failed))
    if summary.realtime:
        table.add_row("dropped (stale)", str(summary.frames_dropped))
    for stage, stats in summary.timings_ms.items():
        if stats.count:
            table.add_row(f"{stage} ms", f"median {stats.median_ms:.2f}, p95 {stats.p95_ms:.2f}")
    table.add_row("stopped by", summary.stopped_by)
    console.print(table)
    for line in outputs:
        console.print(line)


_CAMERA_OPTIONS = (
    click.option(
        "--camera",
        nargs=3,
        type=float,
        default=None,
        metavar="HEIGHT_M PITCH_DEG VFOV_DEG",
        help="Camera height above the seabed, tilt below the horizontal and vertical field of "
        "view: cut the segments centred on the step rows (the cut paper_tuned.fis was tuned "
        "with) instead of at equal image heights.",
    ),
    click.option(
        "--step-m",
        type=click.FloatRange(min=0, min_open=True),
        default=0.225,
        show_default=True,
        help="With --camera: the vehicle's step, one per segment.",
    ),
    click.option(
        "--pipe-diameter-m",
        type=click.FloatRange(min=0),
        default=0.0,
        show_default=True,
        help="With --camera: the pipe's diameter (the cut is made at its centreline's height).",
    ),
)


def camera_options(command: Any) -> Any:
    """``--camera``, ``--step-m`` and ``--pipe-diameter-m`` (see :func:`_segments`), shared by
    the commands that perceive."""
    for option in reversed(_CAMERA_OPTIONS):
        command = option(command)
    return command


#: ``--method``, shared by the commands that perceive (``analyze``, ``follow``).
method_option = click.option(
    "--method",
    type=click.Choice(["threshold", "learned", "auto", "lines", "hybrid"]),
    default=None,
    help="Perception method: the paper's threshold band, the learned segmenter, the "
    "learned one where it is confident, the band between the pipe's straight edges "
    "(lines), or threshold when found else lines (hybrid) (default: threshold, or the "
    "--vision file's).",
)
#: ``--vision FILE.toml``, shared by the commands that perceive.
_vision_file_option = click.option(
    "--vision",
    "vision_file",
    type=click.Path(dir_okay=False),
    default=None,
    metavar="FILE.toml",
    help="Perception options from a TOML file (every option of pipetrack.vision."
    "VisionOptions, as group tables or flat keys; docs/vision.md, Options). --vision-set, "
    "--band, --polarity, --method and --camera are set on top of it.",
)


video_codec_option = click.option(
    "--video-codec",
    type=click.Choice(["auto", "h264", "mp4v"]),
    default=None,
    help="Codec of an --annotate video (only with --annotate): auto (the default) = H.264 "
    "when pipetrack[video] (imageio-ffmpeg) is installed, else OpenCV's mp4v (MJPG in .avi); "
    "h264 needs pipetrack[video].",
)


def video_codec_choice(video_codec: str | None, annotate: str | None) -> str:
    """The codec of the annotated video; a ``--video-codec`` without ``--annotate`` is an error."""
    if video_codec is not None and annotate is None:
        from pipetrack.errors import ConfigError

        raise ConfigError(
            f"--video-codec: {video_codec!r} given without --annotate FILE (it sets the codec "
            "of the annotated video only)"
        )
    return video_codec or "auto"


def vision_option(command: Any) -> Any:
    """``--vision FILE.toml`` and ``--vision-set GROUP.FIELD=VALUE``, shared by the commands
    that perceive."""
    return _vision_file_option(vision_set_option(command))


@click.command("analyze", context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("source", nargs=-1, required=True)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, allow_dash=True),
    help="Per-frame records: FILE.jsonl, FILE.csv, or '-' for JSON Lines on stdout.",
)
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["jsonl", "csv"]),
    default=None,
    help="Records format (default: from the --output extension, else jsonl).",
)
@click.option(
    "--annotate",
    type=click.Path(allow_dash=False),
    help="Annotated frames: a folder (one image per frame, named after the source images), "
    "a video (.mp4 .avi .mkv .mov), or an image file (.png .jpg) for a one-frame run.",
)
@video_codec_option
@click.option(
    "--summary",
    "summary_path",
    type=click.Path(dir_okay=False, allow_dash=True),
    help="Summary JSON file ('-' for stdout). Default: next to --output as "
    "NAME.summary.json; without --output, on stdout (stderr if records go to stdout).",
)
@click.option(
    "--band",
    nargs=2,
    type=click.IntRange(-1, 255),
    default=None,
    metavar="T1 T2",
    help="Fixed threshold band, T1 < gray <= T2, -1 <= T1 < T2 <= 255 (default: found per frame).",
)
@click.option(
    "--polarity",
    type=click.Choice(["auto", "light", "dark"]),
    default=None,
    help="Whether the pipe is lighter or darker than the seabed (default: auto, or the "
    "--vision file's).",
)
@method_option
@vision_option
@camera_options
@click.option(
    "--fis",
    default=None,
    metavar="FILE|paper|paper_tuned|direct",
    help="Steering fuzzy system (.fis, .fcl, .fll); default: the shipped paper_tuned.fis.",
)
@click.option(
    "--no-memory",
    is_flag=True,
    help="Treat every frame on its own (no tracking region or band smoothing).",
)
@click.option(
    "--fps",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Frame rate of image sequences (default 1) or of a video stating none.",
)
@click.option(
    "--realtime",
    is_flag=True,
    help="Capture on its own thread, analyse only the newest frame, drop stale ones "
    "(cameras, streams; files are read at their own frame rate).",
)
@click.option(
    "--max-frames",
    type=click.IntRange(min=1),
    default=None,
    metavar="N",
    help="Stop after N records.",
)
@click.option(
    "--duration",
    "duration_s",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    metavar="S",
    help="Stop after S seconds (source time for files, wall clock for live sources).",
)
@click.option(
    "--mcap",
    type=click.Path(dir_okay=False),
    default=None,
    metavar="FILE.mcap",
    help="Also write an MCAP file for Foxglove: camera, overlay, planned path, status "
    "(ROS 2 messages; needs pipetrack[ros]).",
)
@click.option(
    "--batch",
    "batch_dir",
    type=click.Path(file_okay=False),
    default=None,
    metavar="DIR",
    help="Survey batch: every SOURCE (files, globs, folders of videos or bags, text files "
    "listing sources) on its own into DIR/NAME.jsonl and NAME.summary.json, plus "
    "DIR/batch.summary.json; a re-run skips the sources already finished.",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS|local:N",
    help="With --batch: run the sources on a Dask cluster (tcp://HOST:8786), or on N local "
    "worker processes (local:N); needs pipetrack[distributed].",
)
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=None,
    help="With --batch: sources analysed at once in a local process pool (default 1).",
)
@click.option("-q", "--quiet", is_flag=True, help="No progress display and no report on stderr.")
def analyze(
    source: tuple[str, ...],
    output: str | None,
    fmt: str | None,
    annotate: str | None,
    video_codec: str | None,
    summary_path: str | None,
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
    realtime: bool,
    max_frames: int | None,
    duration_s: float | None,
    mcap: str | None,
    batch_dir: str | None,
    scheduler: str | None,
    workers: int | None,
    quiet: bool,
) -> int:
    """Run perception and steering over SOURCE: images, a video, a camera or a stream.

    SOURCE is an image, several images, a folder or glob pattern of images
    (natural order), a video file, a ROS bag (bag:PATH[:TOPIC]), a camera
    index (0, 1, ...) or a stream URL (rtsp://, http://, udp://, ...). With
    --batch DIR, every SOURCE is a survey of its own (see docs/analyze.md).

    Exit codes: 0 every frame was analysed, 1 some frames failed (the summary
    says how many), 2 bad arguments or an unreadable source. Ctrl-C or
    SIGTERM ends the run cleanly: complete records, a finalised video and
    the summary (press Ctrl-C three times to abort at once).
    """
    if batch_dir is not None:
        from pipetrack.cli._batch import run_batch_command

        with _quiet_opencv(enabled=not _debug_requested()):
            return run_batch_command(
                source,
                batch_dir=batch_dir,
                scheduler=scheduler,
                workers=workers,
                refused={
                    "--output": output,
                    "--annotate": annotate,
                    "--video-codec": video_codec,
                    "--summary": summary_path,
                    "--mcap": mcap,
                    "--realtime": realtime or None,
                },
                fmt=fmt,
                band=band,
                polarity=polarity,
                method=method,
                vision_file=vision_file,
                vision_set=vision_set,
                camera=camera,
                step_m=step_m,
                pipe_diameter_m=pipe_diameter_m,
                fis=fis,
                no_memory=no_memory,
                fps=fps,
                max_frames=max_frames,
                duration_s=duration_s,
                quiet=quiet,
            )
    if scheduler is not None or workers is not None:
        from pipetrack.errors import ConfigError

        option = "--scheduler" if scheduler is not None else "--workers"
        raise ConfigError(f"{option}: only with --batch DIR (one source runs in this process)")
    with _quiet_opencv(enabled=not _debug_requested()):
        return _run(
            source,
            output=output,
            fmt=fmt,
            annotate=annotate,
            video_codec=video_codec_choice(video_codec, annotate),
            summary_path=summary_path,
            band=band,
            polarity=polarity,
            method=method,
            vision_file=vision_file,
            vision_set=vision_set,
            camera=camera,
            step_m=step_m,
            pipe_diameter_m=pipe_diameter_m,
            fis=fis,
            no_memory=no_memory,
            fps=fps,
            realtime=realtime,
            max_frames=max_frames,
            duration_s=duration_s,
            mcap=mcap,
            quiet=quiet,
        )


def _segments(
    camera: tuple[float, float, float] | None, *, step_m: float, pipe_diameter_m: float
) -> Any:
    """The segment cut ``--camera`` asks for, else ``None`` (the paper's equal heights)."""
    if camera is None:
        return None
    from pipetrack.vision import CameraGeometry, step_segments

    height_m, pitch_deg, vfov_deg = camera
    return step_segments(
        CameraGeometry(height_m=height_m, pitch_deg=pitch_deg, vfov_deg=vfov_deg),
        step_m=step_m,
        pipe_diameter_m=pipe_diameter_m,
    )


def _vision_options(
    vision_file: str | None, method: str | None, vision_set: tuple[str, ...] = ()
) -> Any:
    """``--vision FILE`` with ``--vision-set`` and ``--method`` on top, else ``None``
    (the defaults)."""
    return vision_options(vision_file, method, vision_set)


def _run(
    source: tuple[str, ...],
    *,
    output: str | None,
    fmt: str | None,
    annotate: str | None,
    video_codec: str,
    summary_path: str | None,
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
    realtime: bool,
    max_frames: int | None,
    duration_s: float | None,
    mcap: str | None,
    quiet: bool,
) -> int:
    """The command's body (options as :func:`analyze` parsed them); returns the exit code."""
    from pipetrack.analysis import ResultWriter, default_summary_path, stop_on_signals
    from pipetrack.analysis import analyze as run_analysis
    from pipetrack.io.writers import CreatedPaths, OutputClosedError, check_output_file

    vision = _vision_options(vision_file, method, vision_set)
    segments = _segments(camera, step_m=step_m, pipe_diameter_m=pipe_diameter_m)
    spec: str | list[str] = source[0] if len(source) == 1 else list(source)
    if summary_path is not None:
        summary_target: str | Path | None = summary_path
    elif output is not None:
        summary_target = default_summary_path(output)
    else:
        summary_target = None
    outputs = {
        "--output": output,
        "--annotate": annotate,
        ("--summary" if summary_path is not None else "the summary (next to --output)"): (
            summary_target
        ),
        "--mcap": mcap,
    }
    _check_distinct_outputs(outputs)  # before the source opens: a slow stream need not wait
    run = run_analysis(
        spec,
        fis=fis,
        band=band,
        polarity=polarity,  # type: ignore[arg-type]  # click.Choice checked it
        memory=not no_memory,
        segments=segments,
        vision=vision,
        realtime=realtime,
        max_frames=max_frames,
        duration_s=duration_s,
        fps=fps,
        # a video straight to luma for a gray-only method, unless frames are shown
        decode="color" if annotate is not None or mcap is not None else "auto",
    )
    to_stdout = output == "-" or summary_path == "-"
    show = not quiet and sys.stdout.isatty() and sys.stderr.isatty() and not to_stdout
    summary_dirs = CreatedPaths()
    mcap_out: Any = None
    try:  # bad output arguments: exit 2 with nothing written, not even a summary
        _check_not_overwriting(run.source, outputs)
        if summary_target is not None and os.fspath(summary_target) != "-":
            summary_dirs = check_output_file(summary_target)
        if mcap is not None:
            mcap_out = _open_mcap(mcap, step_m=step_m, created=summary_dirs)
        writer = ResultWriter(
            records=output,
            fmt=fmt,  # type: ignore[arg-type]  # click.Choice checked it
            annotate=annotate,
            video_codec=video_codec,  # type: ignore[arg-type]  # click.Choice checked it
            fps=run.source.fps or fps or 25.0,
            frame_size_hw=run.source.frame_size,
            frame_count=_records_expected(run.source, max_frames),
        )
    except BaseException:
        if mcap_out is not None:
            mcap_out.discard()
        summary_dirs.remove()
        run.close()
        raise
    # after a signal the outputs are complete: a second one must not kill the exit
    with run, stop_on_signals(run, ignore_after_stop=True):
        usage_failure = False
        try:
            with (
                writer,
                _Progress(
                    enabled=show,
                    total=None if realtime else run.source.frame_count,
                    description=Path(run.source.description).name or run.source.description,
                ) as progress,
            ):
                for result in run:
                    try:
                        writer.write(result)
                        if mcap_out is not None:
                            mcap_out.write(result)
                    except OutputClosedError:  # `pipetrack analyze -o - | head`: stop quietly
                        run.stop("output closed")
                        devnull = os.open(os.devnull, os.O_WRONLY)
                        os.dup2(devnull, sys.stdout.fileno())  # no BrokenPipeError at exit
                        break
                    elapsed_s = run.elapsed_s
                    progress.update(
                        result,
                        fps=run.records / elapsed_s if elapsed_s > 0 else None,
                        dropped=run.frames_dropped,
                    )
        except BaseException as exc:
            usage_failure = _exits_with_usage_code(exc)
            interrupted = isinstance(exc, KeyboardInterrupt)
            run.stop("interrupted" if interrupted else f"error: {exc}")
            raise
        finally:
            run.close()
            summary = run.summary
            if mcap_out is not None:  # the footer: a complete file, also after Ctrl-C
                if usage_failure:
                    mcap_out.discard()
                else:
                    mcap_out.close()
            if usage_failure:  # exit 2 writes nothing: drop what the run made
                writer.discard()
                summary_dirs.remove()
            else:
                try:
                    _emit_summary(summary, summary_target, records_on_stdout=output == "-")
                except BaseException as exc:
                    if _exits_with_usage_code(exc):
                        writer.discard()
                        summary_dirs.remove()
                    raise
    if show:
        outputs_shown = [f"records: {output}"] if output else []
        if annotate:
            outputs_shown.append(f"annotated: {annotate}")
        if mcap:
            outputs_shown.append(f"mcap: {mcap}")
        if summary_target is not None:
            outputs_shown.append(f"summary: {summary_target}")
        _print_report(summary, outputs=outputs_shown)
    return exit_code_for(summary)


class _McapOutput:
    """``--mcap``: the run's results in an MCAP file, removed again if the run fails on input."""

    def __init__(self, writer: Any, created: Any, existed: bool) -> None:
        self.writer = writer
        self.created = created
        self.existed = existed

    def write(self, result: FrameResult) -> None:
        self.writer.write(result)

    def close(self) -> None:
        self.writer.close()

    def discard(self) -> None:
        self.writer.close()
        if not self.existed:
            with contextlib.suppress(OSError):
                Path(self.writer.path).unlink()


def _open_mcap(target: str, *, step_m: float, created: Any) -> _McapOutput:
    """Check and open the ``--mcap`` file (its folders are recorded in ``created``)."""
    from pipetrack.foxglove import ResultMcapWriter
    from pipetrack.io.writers import check_output_file

    path = Path(target)
    existed = path.exists()
    made = check_output_file(path)
    created.paths.extend(made.paths)
    return _McapOutput(ResultMcapWriter(path, step_m=step_m), created, existed)

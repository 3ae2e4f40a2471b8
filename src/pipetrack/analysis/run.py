"""The analysis loop: frames in, per-frame results out (``pipetrack.analyze``)."""

from __future__ import annotations

import time
from collections.abc import Generator, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Self

import cv2

from pipetrack import _checks
from pipetrack.analysis.realtime import FramePrefetcher, LatestFrameGrabber
from pipetrack.analysis.results import FrameResult, make_record
from pipetrack.analysis.summary import Summary, SummaryBuilder
from pipetrack.errors import ConfigError, PipetrackError
from pipetrack.io.closing import Closing
from pipetrack.io.frame import Frame
from pipetrack.io.sources import (
    STREAM_TIMEOUT_S,
    FrameSource,
    PacedSource,
    SourceSpec,
    open_source,
)

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from pipetrack.fuzzy import FuzzySystem
    from pipetrack.steering import LostPolicy, SteeringController
    from pipetrack.vision import SegmentCut, Tracker, VisionOptions

__all__ = ["DECODE_CHOICES", "Analysis", "DecodeChoice", "analyze"]

Polarity = Literal["auto", "light", "dark"]
#: What ``analyze`` decodes a video to: ``"auto"`` (luma for a gray-only
#: method, else colour), ``"color"`` or ``"luma"``.
DecodeChoice = Literal["auto", "color", "luma"]
DECODE_CHOICES: tuple[DecodeChoice, ...] = ("auto", "color", "luma")


class Analysis(Closing, Iterator[FrameResult]):
    """A running analysis: iterate it for :class:`FrameResult` objects.

    Made by :func:`analyze`; see there for the parameters. The source is
    opened when the analysis is made and closed when the iteration ends,
    :meth:`close` is called or the ``with`` block exits.

    Attributes
    ----------
    source
        The frame source.
    tracker
        Perception (a :class:`pipetrack.vision.Tracker`).
    controller
        The steering controller.
    realtime
        Whether stale frames are dropped (capture on its own thread).
    max_frames, duration_s
        The run's bounds (``None``: none).
    prefetch
        Frames a file is decoded ahead of the analysis (0: in turn).
    opencv_threads
        OpenCV's worker threads while the run iterates (``None``: as they are).
    """

    def __init__(
        self,
        source: FrameSource,
        *,
        tracker: Tracker,
        controller: SteeringController,
        realtime: bool = False,
        max_frames: int | None = None,
        duration_s: float | None = None,
        prefetch: int = 2,
        opencv_threads: int | None = 1,
    ) -> None:
        self.source = source
        self.tracker = tracker
        self.controller = controller
        self.realtime = realtime
        self.max_frames = max_frames
        self.duration_s = duration_s
        self.prefetch = prefetch
        self.opencv_threads = opencv_threads
        self._prefetcher: FramePrefetcher | None = None
        self._stop_reason: str | None = None
        self._stopped_by: str | None = None
        self._start = time.perf_counter()
        self._end: float | None = None
        self._grabber: LatestFrameGrabber | None = None
        self._builder = SummaryBuilder(
            source=source.description,
            source_kind=source.kind,
            decoded=source.decoded,
            realtime=realtime,
            frames_expected=source.frame_count,
            started_unix_s=time.time(),
        )
        self._gen = self._run()

    # -- iteration ----------------------------------------------------------
    def __iter__(self) -> Self:
        return self

    def __next__(self) -> FrameResult:
        return next(self._gen)

    def close(self) -> None:
        """End the run now: stop the capture thread and close the source (idempotent)."""
        if self._stopped_by is None:
            self.stop("stop")
        self._gen.close()
        if self._stopped_by is None:  # closed before the first frame: the loop never ran
            self._end = time.perf_counter()
            self._stopped_by = self._stop_reason or "stop"
            self.source.close()

    # -- control --------------------------------------------------------------
    def stop(self, reason: str = "stop") -> None:
        """Ask the run to end after the frame in progress (safe from signal handlers).

        Parameters
        ----------
        reason
            Recorded as the summary's ``stopped_by`` (the first reason wins),
            e.g. ``"SIGINT"``.
        """
        # No lock: a signal handler may run while the main thread is in here, and a
        # plain attribute assignment is atomic; the first reason wins.
        if self._stop_reason is None:
            self._stop_reason = reason

    @property
    def stop_requested(self) -> str | None:
        """The reason given to :meth:`stop`, or ``None``."""
        return self._stop_reason

    @property
    def finished(self) -> bool:
        """Whether the run has ended (source exhausted, bounded, stopped or failed)."""
        return self._stopped_by is not None

    @property
    def records(self) -> int:
        """Records yielded so far (cheap; for progress displays)."""
        return self._builder.records

    @property
    def frames_dropped(self) -> int:
        """Stale frames dropped so far (real-time mode)."""
        return self._builder.frames_dropped

    @property
    def elapsed_s(self) -> float:
        """Wall-clock seconds since the run started (until it ended)."""
        end = self._end if self._end is not None else time.perf_counter()
        return end - self._start

    @property
    def summary(self) -> Summary:
        """Counts, lost intervals and timing statistics so far (final once finished)."""
        end = self._end if self._end is not None else time.perf_counter()
        return self._builder.build(
            wall_time_s=end - self._start,
            stopped_by=self._stopped_by or "running",
        )

    def to_dict(self) -> dict[str, object]:
        """The :attr:`summary` as plain JSON-ready values (the summary JSON)."""
        return self.summary.to_dict()

    def plot(self) -> Figure:
        """The run at a glance (see :func:`pipetrack.plots.analysis.plot_summary`).

        Returns
        -------
        matplotlib.figure.Figure
        """
        from pipetrack.plots.analysis import plot_summary

        return plot_summary(self.summary)

    # -- the loop -------------------------------------------------------------
    def _bound_reached(self, first_timestamp_s: float | None, frame: Frame | None) -> str | None:
        if self._stop_reason is not None:
            return self._stop_reason
        if self.max_frames is not None and self._builder.records >= self.max_frames:
            return "max_frames"
        if self.duration_s is not None:
            if self.realtime or self.source.live:
                elapsed_s = time.perf_counter() - self._start
            elif frame is not None and first_timestamp_s is not None:
                elapsed_s = frame.timestamp_s - first_timestamp_s
            else:
                elapsed_s = 0.0
            if elapsed_s >= self.duration_s:
                return "duration"
        return None

    def _run(self) -> Generator[FrameResult, None, None]:
        stopped_by = "error"
        threads = cv2.getNumThreads()
        if self.opencv_threads is not None:
            cv2.setNumThreads(self.opencv_threads)
        try:
            if self.realtime:
                stopped_by = yield from self._run_realtime()
            else:
                stopped_by = yield from self._run_offline()
        except GeneratorExit:
            stopped_by = self._stop_reason or "stop"
            raise
        except KeyboardInterrupt:
            stopped_by = self._stop_reason or "interrupted"
            raise
        except BaseException as exc:
            stopped_by = f"error: {exc}"
            raise
        finally:
            if self.opencv_threads is not None:
                cv2.setNumThreads(threads)
            self._end = time.perf_counter()
            self._stopped_by = stopped_by
            ended = True
            if self._grabber is not None:
                ended = self._grabber.stop()
                untaken = self._grabber.captured - self._grabber.taken
                self._builder.add_dropped(max(0, untaken - self._builder.frames_dropped))
            if self._prefetcher is not None:
                ended = self._prefetcher.stop()
            if ended:  # a thread stuck in a read keeps its capture (released at exit)
                self.source.close()

    def _next_offline(self) -> Iterator[Frame | None]:
        """Frames in order (``None``: nothing yet, look at the bounds and ask again)."""
        if self.prefetch > 0 and not self.source.live:
            self._prefetcher = prefetcher = FramePrefetcher(self.source, depth=self.prefetch)
            prefetcher.start()
            while True:
                frame = prefetcher.get(timeout_s=0.05)
                if frame is None and prefetcher.ended:
                    return
                yield frame
        yield from self.source

    def _run_offline(self) -> Generator[FrameResult, None, str]:
        frames = self._next_offline()
        first: float | None = None
        while True:
            reason = self._bound_reached(first, None)
            if reason is not None:
                return reason
            try:
                frame = next(frames)
            except StopIteration:
                return "end"
            if frame is None:
                continue
            if first is None:
                first = frame.timestamp_s
            reason = self._bound_reached(first, frame)
            if reason == "duration":
                return reason
            result = self._process(frame, dropped_before=0)
            self._builder.add(result.record)
            yield result

    def _run_realtime(self) -> Generator[FrameResult, None, str]:
        source = self.source if self.source.live else PacedSource(self.source)
        self.source = source
        self._grabber = grabber = LatestFrameGrabber(source).start()
        while True:
            reason = self._bound_reached(None, None)
            if reason is not None:
                return reason
            grabbed = grabber.take(timeout_s=0.05)
            if grabbed is None:
                if grabber.exhausted:
                    return "end"
                continue
            result = self._process(grabbed.frame, dropped_before=grabbed.dropped_before)
            self._builder.add(result.record)
            yield result

    def _process(self, frame: Frame, *, dropped_before: int) -> FrameResult:
        timings = {"decode": frame.decode_ms}
        if frame.image is None:
            record = make_record(frame, timings_ms=timings, dropped_before=dropped_before)
            return FrameResult(frame, record)
        t0 = time.perf_counter()
        try:
            perception = self.tracker.update(frame.image)
            t1 = time.perf_counter()
            decision = self.controller.decide(perception)
        except PipetrackError as exc:
            error = f"{self.source.description}: frame {frame.index}: {exc}"
            record = make_record(
                frame, error=error, timings_ms=timings, dropped_before=dropped_before
            )
            return FrameResult(frame, record)
        t2 = time.perf_counter()
        timings["perception"] = (t1 - t0) * 1e3
        timings["decision"] = (t2 - t1) * 1e3
        timings["total"] = frame.decode_ms + (t2 - t0) * 1e3
        if frame.capture_s > 0:
            timings["latency"] = (t2 - frame.capture_s) * 1e3
        record = make_record(
            frame,
            perception=perception,
            decision=decision,
            timings_ms=timings,
            dropped_before=dropped_before,
        )
        return FrameResult(frame, record, perception, decision)


def _decoding(decode: DecodeChoice, options: VisionOptions) -> Literal["color", "luma"]:
    """What to decode a video to for perception with ``options``."""
    if decode == "auto":
        return "luma" if options.gray_only else "color"
    if decode == "luma" and not options.gray_only:
        raise ConfigError(
            f"decode: 'luma' with method {options.method!r}, which reads colour; use 'auto' "
            "or 'color'"
        )
    return decode


def analyze(  # over 80 lines: most are the docstring of 20 parameters
    source: SourceSpec,
    *,
    fis: FuzzySystem | str | Path | None = None,
    band: tuple[int, int] | None = None,
    polarity: Polarity | None = None,
    memory: bool = True,
    segments: SegmentCut | None = None,
    vision: VisionOptions | None = None,
    lost_policy: LostPolicy | None = None,
    tracker: Tracker | None = None,
    controller: SteeringController | None = None,
    realtime: bool = False,
    max_frames: int | None = None,
    duration_s: float | None = None,
    fps: float | None = None,
    prefetch: int = 2,
    decode: DecodeChoice = "auto",
    opencv_threads: int | None = 1,
) -> Analysis:
    """Run perception and the steering controller over every frame of a source.

    Parameters
    ----------
    source
        A path (image, video, folder), a glob pattern, a list of image files,
        a camera index, a stream URL, or a :class:`pipetrack.io.FrameSource`
        (see :func:`pipetrack.io.open_source`).
    fis
        The steering fuzzy system (a system, a file, ``"paper"``,
        ``"paper_tuned"``); ``None`` is the shipped ``paper.fis``.
    band
        Fixed threshold band ``(T1, T2)`` (``T1 < F <= T2``); ``None`` finds it
        per frame.
    polarity
        ``"auto"``, ``"light"`` (pipe brighter than the seabed) or ``"dark"``;
        ``None`` (default): that of ``vision`` (``"auto"`` by default).
    memory
        Whether perception tracks the pipe from frame to frame (region of
        interest, band smoothing) or treats every frame on its own.
    segments
        Where the segments are cut (:class:`pipetrack.vision.SegmentCut`,
        e.g. :func:`pipetrack.vision.step_segments` for the cut
        ``paper_tuned.fis`` was tuned with); ``None`` is the paper's equal
        image heights (or the cut of ``vision``).
    vision
        Every perception option, as a :class:`pipetrack.vision.VisionOptions`
        tree (for example from :meth:`~pipetrack.vision.VisionOptions.from_toml`,
        ``pipetrack analyze --vision FILE``); ``band``, ``polarity`` and
        ``segments``, when given, are set on top of it. ``None``: the
        defaults.
    lost_policy
        The controller's lost-pipeline behaviour (default
        :class:`pipetrack.steering.LostPolicy`).
    tracker, controller
        Ready-made perception tracker and controller, for options not listed
        here; they exclude ``band``/``polarity``/``memory``/``segments``/``vision`` and
        ``fis``/``lost_policy`` respectively.
    realtime
        Capture on its own thread and analyse only the newest frame, dropping
        stale ones (for cameras and streams; a file is then read at its own
        frame rate, like a camera).
    max_frames
        Stop after this many records.
    duration_s
        Stop after this many seconds: of source time for files, of wall-clock
        time for live sources and real-time runs. A stream then also waits
        at most this long to open and for each read (when that is shorter
        than :data:`pipetrack.io.sources.STREAM_TIMEOUT_S`).
    fps
        Frame rate of image sequences (default 1), or of a video whose
        container states none.
    prefetch
        Files (not real-time): frames decoded ahead on a reading thread while
        the current one is analysed (the overlap of the paper's Fig. 11,
        nothing dropped); 0 reads and analyses in turn on one thread.
    decode
        What a video file is decoded to. ``"auto"`` (default): straight to
        gray (the decoder's luma, :class:`pipetrack.io.VideoFileSource`) when
        the method looks at gray only (``"threshold"``,
        :data:`pipetrack.vision.GRAY_METHODS`), saving the conversion to BGR
        and back; else BGR. ``"color"``: BGR frames always (for colour
        overlays of the results, :meth:`FrameResult.overlay`). ``"luma"``:
        gray frames, refused for a method that reads colour. Other sources
        and a ready-made ``FrameSource`` are read as they are.
    opencv_threads
        OpenCV's worker threads (``cv2.setNumThreads``) while the run
        iterates, restored when it ends; ``None`` leaves them alone. Default
        1: perception works on pictures at most 480 px wide, where OpenCV's
        thread pool gains no wall time and doubles the CPU (measured on 720p
        frames: 1.16 ms of wall and of CPU with one thread; 1.17 ms of wall
        and 2.33 ms of CPU with two). Decoding uses FFmpeg's own threads
        either way. Code run between iterations sees the setting too.

    Returns
    -------
    Analysis
        An iterator of :class:`FrameResult`; its ``summary`` holds the run's
        statistics. The source is opened now.

    Raises
    ------
    SourceError
        If the source is missing or unreadable.
    ConfigError
        If an option is invalid.

    Examples
    --------
    >>> import pipetrack
    >>> for result in pipetrack.analyze("survey.mp4", max_frames=100):  # doctest: +SKIP
    ...     print(result.index, result.status, result.set_point)
    """
    if max_frames is not None:
        _checks.integer("max_frames", max_frames, low=1)
    if duration_s is not None:
        _checks.number(
            "duration_s", duration_s, low=0, low_open=True, expected="a positive number of seconds"
        )
    _checks.integer("prefetch", prefetch, low=0)
    _checks.choice("polarity", polarity, (None, "auto", "light", "dark"))
    _checks.choice("decode", decode, DECODE_CHOICES)
    if opencv_threads is not None:
        _checks.integer("opencv_threads", opencv_threads, low=1)
    if tracker is not None and (
        band is not None
        or polarity is not None
        or not memory
        or segments is not None
        or vision is not None
    ):
        raise ConfigError(
            "tracker: given together with band, polarity, memory, segments or vision; set "
            "them on the tracker"
        )
    if controller is not None and (fis is not None or lost_policy is not None):
        raise ConfigError("controller: given together with fis or lost_policy; set them on it")
    if controller is None:
        from pipetrack.steering import SteeringController

        if lost_policy is None:
            controller = SteeringController(fis)
        else:
            controller = SteeringController(fis, lost_policy=lost_policy)
    if tracker is None:
        from pipetrack.vision import Tracker

        overrides: dict[str, Any] = {} if segments is None else dict(segments._asdict())
        if band is not None:
            overrides["band"] = band
        if polarity is not None:
            overrides["polarity"] = polarity
        tracker = Tracker(vision, memory=memory, **overrides)
    timeout_s = None if duration_s is None else min(STREAM_TIMEOUT_S, duration_s)
    frame_source = open_source(
        source, fps=fps, timeout_s=timeout_s, decode=_decoding(decode, tracker.options)
    )
    frame_source.open()
    return Analysis(
        frame_source,
        tracker=tracker,
        controller=controller,
        realtime=realtime,
        max_frames=max_frames,
        duration_s=duration_s,
        prefetch=prefetch,
        opencv_threads=opencv_threads,
    )

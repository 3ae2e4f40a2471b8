"""Where a run's results go: records (JSON Lines / CSV) and annotated frames."""

from __future__ import annotations

import os
import queue
import threading
import time
from pathlib import Path
from typing import IO, Literal

import numpy as np
import numpy.typing as npt

from pipetrack import _checks
from pipetrack.analysis.records import CSV_COLUMNS
from pipetrack.analysis.results import FrameResult
from pipetrack.io.closing import Closing
from pipetrack.io.h264 import H264VideoWriter
from pipetrack.io.writers import (
    DEFAULT_VIDEO_CODEC,
    CsvWriter,
    ImageFileWriter,
    ImageFolderWriter,
    JsonlWriter,
    VideoCodec,
    VideoFileWriter,
    open_image_writer,
)

__all__ = ["RecordFormat", "ResultWriter", "default_summary_path", "record_format_for"]

RecordFormat = Literal["jsonl", "csv"]


def record_format_for(
    target: str | os.PathLike[str] | IO[str], fmt: RecordFormat | None
) -> RecordFormat:
    """The records format: ``fmt`` if given, else ``.csv`` -> CSV, anything else JSON Lines.

    Parameters
    ----------
    target
        The records file (or ``"-"``, or a stream).
    fmt
        An explicit format, or ``None``.

    Returns
    -------
    str
        ``"jsonl"`` or ``"csv"``.
    """
    if fmt is not None:
        _checks.choice("format", fmt, ("jsonl", "csv"))
        return fmt
    if isinstance(target, str | os.PathLike) and Path(target).suffix.lower() == ".csv":
        return "csv"
    return "jsonl"


def default_summary_path(records: str | os.PathLike[str]) -> Path | None:
    """Where the summary goes next to a records file: ``run.jsonl`` -> ``run.summary.json``.

    Parameters
    ----------
    records
        The records file; ``"-"`` (standard output) has no summary file.

    Returns
    -------
    pathlib.Path or None
    """
    if os.fspath(records) == "-":
        return None
    path = Path(records)
    return path.with_name(f"{path.stem}.summary.json")


class ResultWriter(Closing):
    """Write each :class:`FrameResult` as a record and, optionally, an annotated frame.

    Parameters
    ----------
    records
        Records file (``.jsonl``, ``.csv``), ``"-"`` for standard output, an
        open text stream, or ``None`` for none.
    fmt
        ``"jsonl"`` or ``"csv"``; ``None`` decides by the extension.
    annotate
        For the annotated frames: a folder (one image per frame, named after
        the source's image files, else ``frame_000000.png`` ...), a video
        file (``.mp4``, ``.avi``, ``.mkv``, ``.mov``), an image file
        (``.png``, ``.jpg``, ...; one frame only), or ``None``.
    video_codec
        Codec of an annotated video: ``"auto"`` (H.264 through ffmpeg when
        ``pipetrack[video]`` is installed, else OpenCV's mp4v), ``"h264"``
        or ``"mp4v"`` (:func:`pipetrack.io.writers.video_codec_for`).
    fps
        Frame rate of an annotated video (the source's; 25 if unknown).
    frame_size_hw
        The source's ``(height, width)``, for placeholders drawn before the
        first good frame.
    frame_count
        How many results will be written, if known (an image file as
        ``annotate`` needs 1).

    Raises
    ------
    ConfigError, OutputError
        If an output cannot be written; nothing is left behind then.
    MissingDependencyError
        If ``video_codec="h264"`` and imageio-ffmpeg is not installed.

    Notes
    -----
    Every record gets one annotated frame, error records a placeholder the
    size of the source's frames, so a video has exactly as many frames as
    the records file has lines. ``annotate_ms`` and ``write_ms`` accumulate
    the time spent here.

    Records are written at once; annotated frames are drawn and encoded on
    a writer thread, beside the analysis of the next frames (OpenCV's
    drawing and encoding release the GIL; an H.264 video is encoded by a
    separate ffmpeg process that the thread feeds), with at most
    :data:`ANNOTATE_QUEUE_FRAMES` results waiting, so that a slow encoder
    holds the analysis back instead of filling the memory. An error of the
    annotated output is raised by the next :meth:`write` or by
    :meth:`close`; :meth:`close` writes every frame still waiting.

    The annotated output is checked first (a video writer is test-opened),
    the records file opened last, so a bad ``annotate`` never truncates an
    existing records file. :meth:`discard` removes what the writer created
    (files and folders that did not exist before), for a run that failed.
    """

    def __init__(
        self,
        *,
        records: str | os.PathLike[str] | IO[str] | None = None,
        fmt: RecordFormat | None = None,
        annotate: str | os.PathLike[str] | None = None,
        video_codec: VideoCodec = DEFAULT_VIDEO_CODEC,
        fps: float | None = None,
        frame_size_hw: tuple[int, int] | None = None,
        frame_count: int | None = None,
    ) -> None:
        self.format: RecordFormat | None = None
        self.records: JsonlWriter | CsvWriter | None = None
        self.images: (
            ImageFolderWriter | ImageFileWriter | VideoFileWriter | H264VideoWriter | None
        ) = None
        self.annotate_ms = 0.0
        self._records_ms = 0.0
        self._encode_ms = 0.0  # added to by the writer thread only
        self._size_hw = frame_size_hw
        self._annotator: _Annotator | None = None
        self._canvas: npt.NDArray[np.uint8] | None = None  # the writer thread's drawing buffer
        try:
            if records is not None:
                self.format = record_format_for(records, fmt)
            if annotate is not None:
                self.images = open_image_writer(
                    annotate,
                    fps=fps or 25.0,
                    frame_count=frame_count,
                    video_codec=video_codec,
                )
            if records is not None:
                self.records = (
                    CsvWriter(records, fieldnames=CSV_COLUMNS)
                    if self.format == "csv"
                    else JsonlWriter(records)
                )
        except BaseException:
            self.discard()
            raise

    def write(self, result: FrameResult) -> None:
        """Write one result (record line, then annotated frame)."""
        start = time.perf_counter()
        if self.records is not None:
            if isinstance(self.records, CsvWriter):
                self.records.write(result.record.to_row())
            else:
                self.records.write(result.record.to_dict())
        self._records_ms += (time.perf_counter() - start) * 1e3
        if self.images is not None:
            if result.frame.image is not None:
                self._size_hw = (
                    int(result.frame.image.shape[0]),
                    int(result.frame.image.shape[1]),
                )
            elif self._size_hw is None and isinstance(
                self.images, VideoFileWriter | H264VideoWriter
            ):
                self._size_hw = self.images.frame_size
            if self._annotator is None:
                self._annotator = _Annotator(self)
            self._annotator.put(result, self._size_hw)

    def _annotate(self, result: FrameResult, size_hw: tuple[int, int] | None) -> None:
        """Draw and write one annotated frame (on the writer thread)."""
        images = self.images
        if images is None:  # pragma: no cover - only started with an image writer
            return
        start = time.perf_counter()
        image = result.overlay(size_hw=size_hw, out=self._canvas_for(result))
        mid = time.perf_counter()
        images.write(image, index=result.index, name=result.frame.name)
        self.annotate_ms += (mid - start) * 1e3
        self._encode_ms += (time.perf_counter() - mid) * 1e3

    def _canvas_for(self, result: FrameResult) -> npt.NDArray[np.uint8] | None:
        """The buffer the writer thread draws a frame in, reused while the size stays.

        Every image writer has taken the frame's pixels (encoded, piped or
        saved) when its ``write`` returns, so one buffer serves every frame:
        no 6 MB allocation, and its page faults, per 1080p frame. ``None``
        (a new array) for an error frame's placeholder.
        """
        frame = result.frame.image
        if frame is None:
            return None
        shape = (int(frame.shape[0]), int(frame.shape[1]), 3)
        if self._canvas is None or self._canvas.shape != shape:
            self._canvas = np.empty(shape, np.uint8)
        return self._canvas

    @property
    def write_ms(self) -> float:
        """Milliseconds spent writing records and encoding annotated frames."""
        return self._records_ms + self._encode_ms

    def _stop_annotating(self) -> None:
        """Let the writer thread write what waits, and end it (raising its error, if any)."""
        annotator, self._annotator = self._annotator, None
        if annotator is not None:
            annotator.finish()

    def close(self) -> None:
        """Close the records file and finalise the annotated output (idempotent)."""
        try:
            if self.records is not None:
                self.records.close()
        finally:
            try:
                self._stop_annotating()
            finally:
                if self.images is not None:
                    self.images.close()

    def discard(self) -> None:
        """Close and remove every file and folder this writer created (after a failed run).

        Files that existed before the writer was made are left in place.
        """
        annotator, self._annotator = self._annotator, None
        if annotator is not None:
            annotator.abandon()
        if self.records is not None:
            self.records.discard()
        if self.images is not None:
            self.images.discard()


#: Results waiting for the annotation thread at most (about 6 MB each at 1080p).
ANNOTATE_QUEUE_FRAMES = 4

_STOP = None


class _Annotator:
    """The writer thread of a :class:`ResultWriter`'s annotated frames (a bounded queue)."""

    def __init__(self, owner: ResultWriter) -> None:
        self._owner = owner
        self._queue: queue.Queue[tuple[FrameResult, tuple[int, int] | None] | None] = queue.Queue(
            maxsize=ANNOTATE_QUEUE_FRAMES
        )
        self._error: BaseException | None = None
        self._dropping = False
        self._thread = threading.Thread(target=self._run, name="pipetrack-annotate", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is _STOP:
                return
            if self._error is not None or self._dropping:
                continue  # keep taking items so that put() never blocks forever
            try:
                self._owner._annotate(*item)
            except BaseException as exc:  # raised in the caller's thread by put()/finish()
                self._error = exc

    def _raise(self) -> None:
        error, self._error = self._error, None
        if error is not None:
            self._dropping = True
            raise error

    def put(self, result: FrameResult, size_hw: tuple[int, int] | None) -> None:
        """Queue one result (blocks while the queue is full); raises the thread's error."""
        self._raise()
        self._queue.put((result, size_hw))

    def finish(self) -> None:
        """Write everything queued, end the thread, raise its error if any."""
        self._queue.put(_STOP)
        self._thread.join()
        self._raise()

    def abandon(self) -> None:
        """End the thread without writing what waits (the output is being removed)."""
        self._dropping = True
        self._queue.put(_STOP)
        self._thread.join()

"""Real-time capture: a thread that reads frames and keeps only the newest.

The paper (Fig. 11) proposes to work on the next image while the vehicle
executes the last decisions. :class:`LatestFrameGrabber` is that overlap for
a live source: capture runs on its own thread at the camera's rate, the
analysis takes the newest frame whenever it is ready for one, and frames it
had no time for are dropped and counted, never queued (a queue would make
every decision older than the last).
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterator
from dataclasses import dataclass

from pipetrack import _checks
from pipetrack.errors import PipetrackError, PipetrackRuntimeError
from pipetrack.io.frame import Frame
from pipetrack.io.sources import FrameSource

__all__ = ["FramePrefetcher", "Grabbed", "LatestFrameGrabber"]


@dataclass(frozen=True, slots=True)
class Grabbed:
    """A frame taken from the grabber.

    Attributes
    ----------
    frame
        The newest frame when it was taken.
    dropped_before
        Frames captured since the previous take and overwritten by newer ones.
    """

    frame: Frame
    dropped_before: int


class LatestFrameGrabber:
    """Read a source on a background thread, keeping only the latest frame.

    Parameters
    ----------
    source
        An opened (or openable) frame source; the thread iterates it.

    Attributes
    ----------
    captured
        Frames read from the source so far.
    dropped
        Frames overwritten by a newer one before they were taken.
    taken
        Frames handed out by :meth:`take`.

    Notes
    -----
    The source is iterated on the capture thread only. :meth:`stop` asks the
    thread to end after its current read and waits for it; the caller closes
    the source afterwards. An exception on the capture thread is re-raised by
    :meth:`take` as :class:`~pipetrack.errors.PipetrackRuntimeError` (or as
    itself when it is a pipetrack error).
    """

    def __init__(self, source: FrameSource) -> None:
        self.source = source
        self._cond = threading.Condition()
        self._slot: Frame | None = None
        self._pending_drops = 0
        self._done = False
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self.captured = 0
        self.dropped = 0
        self.taken = 0
        self._thread = threading.Thread(
            target=self._run, name=f"pipetrack-capture:{source.description}", daemon=True
        )

    def start(self) -> LatestFrameGrabber:
        """Start the capture thread.

        Returns
        -------
        LatestFrameGrabber
            ``self``.
        """
        self.source.open()
        self._thread.start()
        return self

    def _run(self) -> None:
        frames: Iterator[Frame] = iter(self.source)
        try:
            for frame in frames:
                with self._cond:
                    if self._slot is not None:
                        self.dropped += 1
                        self._pending_drops += 1
                    self._slot = frame
                    self.captured += 1
                    self._cond.notify_all()
                if self._stop.is_set():
                    break
        except BaseException as exc:  # handed to the consumer thread by take()
            self._error = exc
        finally:
            with self._cond:
                self._done = True
                self._cond.notify_all()

    @property
    def exhausted(self) -> bool:
        """Whether the source ended and every frame was taken or dropped."""
        with self._cond:
            return self._done and self._slot is None

    @property
    def pending_drops(self) -> int:
        """Frames dropped since the last take (not yet reported by one)."""
        with self._cond:
            return self._pending_drops

    def take(self, timeout_s: float | None = None) -> Grabbed | None:
        """The newest frame not taken yet, waiting for one if needed.

        Parameters
        ----------
        timeout_s
            Longest wait; ``None`` waits until a frame arrives or the source ends.

        Returns
        -------
        Grabbed or None
            ``None`` when the wait timed out or the source ended (see
            :attr:`exhausted`).

        Raises
        ------
        PipetrackError
            What the capture thread raised, once its last frame was taken.
        """
        with self._cond:
            if self._slot is None and not self._done:
                self._cond.wait_for(lambda: self._slot is not None or self._done, timeout_s)
            if self._slot is None:
                if self._done and self._error is not None:
                    error, self._error = self._error, None
                    if isinstance(error, PipetrackError):
                        raise error
                    raise PipetrackRuntimeError(
                        f"{self.source.description}: capture failed: {error!r}"
                    ) from error
                return None
            frame, self._slot = self._slot, None
            dropped, self._pending_drops = self._pending_drops, 0
            self.taken += 1
        return Grabbed(frame, dropped)

    def stop(self, *, timeout_s: float = 5.0) -> bool:
        """Ask the capture thread to end and wait for it.

        Parameters
        ----------
        timeout_s
            How long to wait for a read in progress to return.

        Returns
        -------
        bool
            Whether the thread ended (a source stuck in a read may not).
        """
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)
        return not self._thread.is_alive()


class FramePrefetcher:
    """Read a file source ahead on a background thread, keeping every frame in order.

    The offline counterpart of :class:`LatestFrameGrabber`: while frame k is
    analysed, frame k + 1 is being decoded (the overlap of the paper's
    Fig. 11), but nothing is dropped; at most ``depth`` frames wait.

    Parameters
    ----------
    source
        The frame source; the thread iterates it.
    depth
        How many decoded frames may wait (>= 1).
    """

    _END = object()

    def __init__(self, source: FrameSource, *, depth: int = 2) -> None:
        _checks.integer("prefetch depth", depth, low=1)
        self.source = source
        self._queue: queue.Queue[object] = queue.Queue(maxsize=depth)
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self._ended = False
        self._thread = threading.Thread(
            target=self._run, name=f"pipetrack-read:{source.description}", daemon=True
        )

    def start(self) -> FramePrefetcher:
        """Start the reading thread.

        Returns
        -------
        FramePrefetcher
            ``self``.
        """
        self.source.open()
        self._thread.start()
        return self

    def _put(self, item: object) -> bool:
        while not self._stop.is_set():
            try:
                self._queue.put(item, timeout=0.05)
                return True
            except queue.Full:
                continue
        return False

    def _run(self) -> None:
        try:
            for frame in self.source:
                if not self._put(frame):
                    return
        except BaseException as exc:  # handed to the consumer thread by get()
            self._error = exc
        self._put(self._END)

    @property
    def ended(self) -> bool:
        """Whether :meth:`get` has reported the end of the source."""
        return self._ended

    def get(self, timeout_s: float | None = None) -> Frame | None:
        """The next frame, waiting at most ``timeout_s``.

        Parameters
        ----------
        timeout_s
            Longest wait; ``None`` waits for the next frame or the end.

        Returns
        -------
        Frame or None
            ``None`` on a timeout or at the end of the source (see :attr:`ended`).

        Raises
        ------
        PipetrackError
            What the reading thread raised, after the frames before it.
        """
        if self._ended:
            return None
        try:
            item = self._queue.get(timeout=timeout_s)
        except queue.Empty:
            return None
        if item is self._END:
            self._ended = True
            if self._error is not None:
                error, self._error = self._error, None
                if isinstance(error, PipetrackError):
                    raise error
                raise PipetrackRuntimeError(
                    f"{self.source.description}: reading failed: {error!r}"
                ) from error
            return None
        assert isinstance(item, Frame)
        return item

    def stop(self, *, timeout_s: float = 5.0) -> bool:
        """Ask the thread to end, drop frames read ahead, and wait for it.

        Returns
        -------
        bool
            Whether the thread ended.
        """
        self._stop.set()
        while True:
            try:
                self._queue.get_nowait()
            except queue.Empty:
                break
        if self._thread.is_alive():
            self._thread.join(timeout_s)
        return not self._thread.is_alive()

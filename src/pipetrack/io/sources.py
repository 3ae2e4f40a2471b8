"""Frame sources: still images, image sequences, video files, cameras, streams.

Every source has one interface (:class:`FrameSource`): it opens lazily (on
:meth:`~FrameSource.open` or the first iteration, never in the constructor),
yields :class:`~pipetrack.io.frame.Frame` objects, and is a context manager.
A source that cannot be used at all (missing, unreadable, not an image or a
video, a camera that does not open) raises
:class:`~pipetrack.errors.SourceError` naming the path and the reason when
it is opened; a single bad frame inside a sequence or a video becomes a frame
with ``image=None`` and ``error`` set, and the source goes on.

Timestamps come from the container where there is one
(``CAP_PROP_POS_MSEC``), else ``index / fps``, else, for live sources, from
the wall clock (seconds since the source was opened).
"""

from __future__ import annotations

import glob
import math
import os
import socket
import time
import urllib.parse
from abc import ABC, abstractmethod
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, ClassVar, Literal, Self, TypeAlias

import cv2
import numpy as np
import numpy.typing as npt

from pipetrack import _checks
from pipetrack.errors import ConfigError, SourceError
from pipetrack.io.frame import Frame
from pipetrack.io.luma import LUMA_FOURCCS, LumaLevels, apply_levels, fourcc_text, measure_levels
from pipetrack.io.naming import (
    IMAGE_EXTENSIONS,
    TEXT_EXTENSIONS,
    VIDEO_EXTENSIONS,
    natural_sorted,
)

__all__ = [
    "DECODINGS",
    "STREAM_TIMEOUT_S",
    "CameraSource",
    "FrameSource",
    "ImageFileSource",
    "ImageSequenceSource",
    "IterableSource",
    "PacedSource",
    "SourceSpec",
    "StreamSource",
    "VideoFileSource",
    "decode_image_file",
    "open_source",
]

Image = npt.NDArray[np.uint8]
#: What a video file is decoded to: BGR frames, or luma (gray) frames.
Decoding: TypeAlias = Literal["color", "luma"]
#: The values of :data:`Decoding`.
DECODINGS: tuple[Decoding, ...] = ("color", "luma")

_GLOB_CHARS = frozenset("*?[")
_URL_SCHEMES = ("rtsp", "rtsps", "rtmp", "rtmps", "http", "https", "udp", "tcp", "srt", "file")
#: Schemes carried over TCP, with their default ports (a refused connection can be named).
_TCP_PORTS = {
    "rtsp": 554,
    "rtsps": 322,
    "rtmp": 1935,
    "rtmps": 443,
    "http": 80,
    "https": 443,
    "tcp": None,
}

#: How long opening a stream, or one read from it, may take before it counts as
#: unreachable or stalled (seconds). OpenCV's own default is 30 s.
STREAM_TIMEOUT_S = 5.0


def _check_fps(fps: float | None, name: str = "fps") -> float | None:
    if fps is None:
        return None
    return _checks.number(
        name, fps, low=0, low_open=True, expected="a positive number of frames per second"
    )


def _as_bgr(image: npt.NDArray[np.generic]) -> Image:
    """Bring a decoded image to 3-channel BGR uint8 (gray and BGRA are converted)."""
    if image.dtype == np.uint16:
        image = (image.astype(np.uint16) >> 8).astype(np.uint8)
    elif image.dtype != np.uint8:
        as_float = image.astype(np.float64)
        lo, hi = float(as_float.min()), float(as_float.max())
        scale = 255.0 / (hi - lo) if hi > lo else 0.0
        image = ((as_float - lo) * scale).astype(np.uint8)
    array = np.asarray(image, dtype=np.uint8)
    if array.ndim == 2:
        return np.asarray(cv2.cvtColor(array, cv2.COLOR_GRAY2BGR), dtype=np.uint8)
    if array.shape[2] == 4:
        return np.asarray(cv2.cvtColor(array, cv2.COLOR_BGRA2BGR), dtype=np.uint8)
    if array.shape[2] == 1:
        return np.asarray(cv2.cvtColor(array[:, :, 0], cv2.COLOR_GRAY2BGR), dtype=np.uint8)
    return array


def decode_image_file(path: str | os.PathLike[str]) -> Image:
    """Read and decode one image file into a BGR ``uint8`` array.

    Parameters
    ----------
    path
        An image file in any format OpenCV reads (PNG, JPEG, TIFF, BMP, WebP, ...).

    Returns
    -------
    numpy.ndarray
        ``(H, W, 3)`` BGR ``uint8``; gray images are expanded to 3 channels,
        16-bit images are scaled to 8 bits, EXIF orientation is applied.

    Raises
    ------
    SourceError
        Naming the path and the reason: missing, a folder, unreadable, empty,
        or not decodable as an image.
    """
    p = Path(path)
    try:
        data = np.fromfile(p, dtype=np.uint8)
    except FileNotFoundError:
        raise SourceError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise SourceError(f"{p}: is a folder, expected an image file") from None
    except OSError as exc:
        raise SourceError(f"{p}: cannot be read ({exc.strerror or exc})") from None
    if data.size == 0:
        raise SourceError(f"{p}: the file is empty, expected an image")
    image = cv2.imdecode(data, cv2.IMREAD_COLOR)
    if image is None or image.size == 0:
        raise SourceError(
            f"{p}: not a decodable image (corrupt, truncated, or a format OpenCV does not read)"
        )
    return _as_bgr(np.asarray(image))


class FrameSource(ABC):
    """The common interface of every frame source.

    A source is opened lazily, iterated once, and closed; it is a context
    manager. Subclasses implement ``_open``, ``_frames`` and ``_close``.

    Attributes
    ----------
    kind
        ``"image"``, ``"images"``, ``"video"``, ``"camera"``, ``"stream"``,
        ``"iterable"`` or ``"paced"``.
    """

    kind: ClassVar[str] = "source"

    def __init__(self) -> None:
        self._opened = False
        self._closed = False
        self._fps: float | None = None
        self._frame_count: int | None = None
        self._frame_size: tuple[int, int] | None = None

    # -- what a caller may ask -------------------------------------------------
    @property
    @abstractmethod
    def description(self) -> str:
        """The path, URL or device the frames come from."""

    @property
    def live(self) -> bool:
        """Whether frames arrive in real time (cameras, live streams, paced sources)."""
        return False

    @property
    def fps(self) -> float | None:
        """Nominal frame rate (frames per second), or ``None`` when unknown."""
        return self._fps

    @property
    def frame_count(self) -> int | None:
        """Number of frames when known in advance (files), else ``None``."""
        return self._frame_count

    @property
    def frame_size(self) -> tuple[int, int] | None:
        """``(height, width)`` of the frames when known, else ``None``."""
        return self._frame_size

    @property
    def decoded(self) -> Decoding:
        """``"luma"`` for a video decoded straight to gray (:class:`VideoFileSource`),
        else ``"color"``: the images as the source gives them."""
        return "color"

    @property
    def is_open(self) -> bool:
        """Whether :meth:`open` succeeded and :meth:`close` was not called yet."""
        return self._opened and not self._closed

    # -- life cycle ---------------------------------------------------------
    def open(self) -> Self:
        """Open the source (idempotent).

        Returns
        -------
        FrameSource
            ``self``, so ``source.open()`` can be chained.

        Raises
        ------
        SourceError
            If the source cannot be used, naming it and the reason.
        """
        if self._closed:
            raise SourceError(f"{self.description}: the source was closed; open a new one")
        if not self._opened:
            self._open()
            self._opened = True
        return self

    def close(self) -> None:
        """Release the file, camera or stream (idempotent)."""
        if self._opened and not self._closed:
            self._close()
        self._closed = True

    def __enter__(self) -> Self:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __iter__(self) -> Iterator[Frame]:
        self.open()
        return self._frames()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.description!r})"

    # -- for subclasses -----------------------------------------------------
    @abstractmethod
    def _open(self) -> None:
        """Acquire the resource; raise SourceError when it cannot be used."""

    @abstractmethod
    def _frames(self) -> Iterator[Frame]:
        """Yield the frames (called once, after a successful ``_open``)."""

    def _close(self) -> None:  # noqa: B027 - optional hook, nothing to release by default
        """Release the resource."""


class ImageFileSource(FrameSource):
    """One still image as a source of one frame.

    Parameters
    ----------
    path
        The image file. It is decoded when the source is opened, so a missing,
        unreadable or non-image file raises :class:`~pipetrack.errors.SourceError`
        then.
    """

    kind: ClassVar[str] = "image"

    def __init__(self, path: str | os.PathLike[str]) -> None:
        super().__init__()
        self.path = Path(path)
        self._image: Image | None = None
        self._decode_ms = 0.0

    @property
    def description(self) -> str:
        return str(self.path)

    def _open(self) -> None:
        start = time.perf_counter()
        self._image = decode_image_file(self.path)
        self._decode_ms = (time.perf_counter() - start) * 1e3
        self._frame_count = 1
        h, w = self._image.shape[:2]
        self._frame_size = (int(h), int(w))

    def _frames(self) -> Iterator[Frame]:
        image, self._image = self._image, None
        if image is None:
            return
        yield Frame(
            index=0,
            timestamp_s=0.0,
            image=image,
            name=self.path.name,
            capture_s=time.perf_counter(),
            decode_ms=self._decode_ms,
        )


class ImageSequenceSource(FrameSource):
    """Several image files, one frame each, in the given order.

    Parameters
    ----------
    paths
        The image files. They must exist when the source opens (a missing
        file raises :class:`~pipetrack.errors.SourceError`); a file that
        exists but does not decode becomes an error frame and the sequence
        goes on. Use :meth:`from_folder` or :meth:`from_glob` for natural order.
    fps
        Frame rate for the timestamps (``index / fps``) and for an annotated
        video; images carry no time of their own. Default 1 frame per second.
    description
        How to name the source in messages (default: the first path and the count).
    """

    kind: ClassVar[str] = "images"

    def __init__(
        self,
        paths: Sequence[str | os.PathLike[str]],
        *,
        fps: float = 1.0,
        description: str | None = None,
    ) -> None:
        super().__init__()
        self.paths = [Path(p) for p in paths]
        if not self.paths:
            raise SourceError(f"{description or 'image sequence'}: no image files given")
        self._fps = _check_fps(fps)
        self._description = description or (
            str(self.paths[0])
            if len(self.paths) == 1
            else f"{self.paths[0]} and {len(self.paths) - 1} more image(s)"
        )

    @classmethod
    def from_folder(
        cls, folder: str | os.PathLike[str], *, fps: float = 1.0, recursive: bool = False
    ) -> ImageSequenceSource:
        """All image files in a folder (by extension), in natural order.

        Parameters
        ----------
        folder
            The folder; files whose extension is not an image extension
            (``pipetrack.io.IMAGE_EXTENSIONS``) are ignored.
        fps
            See the class.
        recursive
            Also take images from sub-folders.

        Returns
        -------
        ImageSequenceSource

        Raises
        ------
        SourceError
            If the folder does not exist, is not a folder, or holds no image file.
        """
        root = Path(folder)
        if not root.exists():
            raise SourceError(f"{root}: no such folder")
        if not root.is_dir():
            raise SourceError(f"{root}: not a folder")
        candidates = root.rglob("*") if recursive else root.iterdir()
        try:
            files = [p for p in candidates if p.suffix.lower() in IMAGE_EXTENSIONS and p.is_file()]
        except PermissionError as exc:
            raise SourceError(f"{root}: cannot be listed ({exc.strerror or exc})") from None
        if not files:
            raise SourceError(
                f"{root}: the folder holds no image file (looked for "
                f"{', '.join(sorted(IMAGE_EXTENSIONS)[:6])}, ...)"
            )
        return cls(natural_sorted(files), fps=fps, description=str(root))

    @classmethod
    def from_glob(cls, pattern: str, *, fps: float = 1.0) -> ImageSequenceSource:
        """The image files matching a glob pattern (``**`` recurses), in natural order.

        Parameters
        ----------
        pattern
            E.g. ``"dive3/*.jpg"`` or ``"survey/**/frame_*.png"``.
        fps
            See the class.

        Returns
        -------
        ImageSequenceSource

        Raises
        ------
        SourceError
            If no image file matches.
        """
        files = [
            Path(p)
            for p in glob.glob(pattern, recursive=True)
            if Path(p).suffix.lower() in IMAGE_EXTENSIONS and Path(p).is_file()
        ]
        if not files:
            raise SourceError(f"{pattern}: the pattern matches no image file")
        return cls(natural_sorted(files), fps=fps, description=pattern)

    @property
    def description(self) -> str:
        return self._description

    def _open(self) -> None:
        for p in self.paths:
            if not p.exists():
                raise SourceError(f"{p}: no such file")
            if p.is_dir():
                raise SourceError(f"{p}: is a folder, expected an image file")
        self._frame_count = len(self.paths)

    def _frames(self) -> Iterator[Frame]:
        fps = self._fps or 1.0
        for index, path in enumerate(self.paths):
            start = time.perf_counter()
            try:
                image: Image | None = decode_image_file(path)
                error = None
            except SourceError as exc:
                image, error = None, str(exc)
            end = time.perf_counter()
            if image is not None and self._frame_size is None:
                self._frame_size = (int(image.shape[0]), int(image.shape[1]))
            yield Frame(
                index=index,
                timestamp_s=index / fps,
                image=image,
                error=error,
                name=path.name,
                capture_s=end,
                decode_ms=(end - start) * 1e3,
            )


class _CaptureSource(FrameSource):
    """What video files, cameras and streams share: a ``cv2.VideoCapture``.

    A read that fails is retried: failures followed by a good frame become
    one error frame each (a corrupt packet in the middle of a file); failures
    that run up to ``max_consecutive_failures`` end the source. Whether that
    end is an error depends on the source: a file ends silently when it has
    delivered (about) the number of frames its container declares, and with
    one error frame when it stops well short of it (a truncated file); a live
    source that stops delivering ends with one error frame.
    """

    def __init__(self, *, max_consecutive_failures: int) -> None:
        super().__init__()
        _checks.integer("max_consecutive_failures", max_consecutive_failures, low=1)
        self.max_consecutive_failures = max_consecutive_failures
        self._cap: cv2.VideoCapture | None = None
        self._first: tuple[Image, float, float] | None = None
        self._open_s = 0.0
        self._container_clock = True

    @property
    def clock(self) -> Literal["container", "wall"]:
        """Where the timestamps come from: the container or the wall clock."""
        return "container" if self._container_clock else "wall"

    @abstractmethod
    def _capture(self) -> cv2.VideoCapture:
        """Create the capture object (checked for ``isOpened`` by the caller)."""

    @abstractmethod
    def _cannot_open(self) -> SourceError:
        """The error for a capture that does not open."""

    def _read_properties(self, cap: cv2.VideoCapture) -> None:
        fps = cap.get(cv2.CAP_PROP_FPS)
        self._fps = float(fps) if math.isfinite(fps) and 0 < fps < 1000 else self._fps
        count = cap.get(cv2.CAP_PROP_FRAME_COUNT)
        self._frame_count = int(count) if math.isfinite(count) and count > 0 else None
        h = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        w = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        self._frame_size = (h, w) if h > 0 and w > 0 else None

    def _open(self) -> None:
        cap = self._capture()
        if not cap.isOpened():
            cap.release()
            raise self._cannot_open()
        self._open_s = time.perf_counter()
        self._read_properties(cap)
        self._container_clock = self._use_container_clock()
        # Read the first frame now: a file that opens but decodes nothing is unusable.
        for _ in range(self.max_consecutive_failures):
            start = time.perf_counter()
            ok, image = cap.read()
            end = time.perf_counter()
            if ok and image is not None and image.size:
                self._first = (_as_bgr(np.asarray(image)), start, end)
                h, w = image.shape[:2]
                self._frame_size = (int(h), int(w))
                break
        else:
            cap.release()
            raise SourceError(
                f"{self.description}: opened, but no frame could be decoded from it "
                f"({self.max_consecutive_failures} attempts)"
            )
        self._cap = cap

    def _use_container_clock(self) -> bool:
        return True

    def _read(self, cap: cv2.VideoCapture) -> tuple[bool, Any]:
        """One ``cap.read()`` (luma sources override)."""
        return cap.read()

    def _to_image(self, raw: npt.NDArray[np.generic]) -> Image:
        """A decoded picture as the frame's image (BGR; luma sources override)."""
        return _as_bgr(np.asarray(raw))

    def _close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None

    def _timestamp(self, index: int, end_s: float) -> float:
        if self._container_clock and self._cap is not None:
            msec = self._cap.get(cv2.CAP_PROP_POS_MSEC)
            if math.isfinite(msec) and msec >= 0 and (msec > 0 or index == 0):
                return float(msec) / 1e3
            if self._fps:
                return index / self._fps
        return end_s - self._open_s

    def _estimate(self, index: int, last: tuple[int, float] | None) -> float:
        """Timestamp of a frame that failed to decode, from the last good one."""
        if self._container_clock and self._fps and last is not None:
            return last[1] + (index - last[0]) / self._fps
        if self._container_clock and self._fps:
            return index / self._fps
        return time.perf_counter() - self._open_s

    def _ended_normally(self, index: int) -> bool:
        """Whether failing reads at ``index`` are the normal end of the source."""
        if self.live or self._frame_count is None:
            return not self.live
        # Containers estimate their length (mkv, some avi): allow a small shortfall.
        tolerance = max(2, math.ceil(0.01 * self._frame_count))
        return self._frame_count - index <= tolerance

    def _end_message(self, index: int, failures: int) -> str:
        if self._frame_count is not None:
            return (
                f"{self.description}: no frame could be decoded from frame {index} on "
                f"({failures} attempts) although the container declares "
                f"{self._frame_count} frames: the file is truncated or damaged from here"
            )
        return (
            f"{self.description}: no frame for {failures} consecutive reads after frame "
            f"{index - 1}: the {self.kind} stopped delivering frames"
        )

    def _frames(self) -> Iterator[Frame]:
        cap = self._cap
        if cap is None:  # pragma: no cover - _open sets it or raises
            return
        index = 0
        last_good: tuple[int, float] | None = None
        failed: list[tuple[int, float, float, float]] = []  # index, timestamp, end, decode_ms
        first, self._first = self._first, None
        while True:
            if first is not None:
                image: Image | None = first[0]
                start, end = first[1], first[2]
                first = None
            else:
                if self._cap is None:  # closed from outside
                    return
                start = time.perf_counter()
                ok, raw = self._read(cap)
                end = time.perf_counter()
                image = self._to_image(raw) if ok and raw is not None and raw.size else None
            decode_ms = (end - start) * 1e3
            if image is not None:
                for f_index, f_ts, f_end, f_ms in failed:
                    yield Frame(
                        index=f_index,
                        timestamp_s=f_ts,
                        image=None,
                        error=f"{self.description}: frame {f_index} could not be decoded",
                        capture_s=f_end,
                        decode_ms=f_ms,
                    )
                failed.clear()
                timestamp = self._timestamp(index, end)
                last_good = (index, timestamp)
                yield Frame(
                    index=index,
                    timestamp_s=timestamp,
                    image=image,
                    capture_s=end,
                    decode_ms=decode_ms,
                )
                index += 1
                continue
            if not self.live and self._frame_count is not None and index >= self._frame_count:
                break
            failed.append((index, self._estimate(index, last_good), end, decode_ms))
            index += 1
            if len(failed) >= self.max_consecutive_failures:
                break
        if not failed:
            return
        first_failed = failed[0][0]
        if self._ended_normally(first_failed):
            return
        yield Frame(
            index=first_failed,
            timestamp_s=failed[0][1],
            image=None,
            error=self._end_message(first_failed, len(failed)),
            capture_s=failed[-1][2],
            decode_ms=sum(f[3] for f in failed),
        )


def _read_plane(cap: cv2.VideoCapture) -> tuple[bool, Any]:
    """``cap.read()`` with ``CAP_PROP_CONVERT_RGB`` off, without the backend's warning.

    OpenCV's FFmpeg backend warns (once, at the first read whose log level
    lets it through) that it hands over a YUV picture's first plane as
    8UC1. That plane is what is asked for, so the read runs with OpenCV's log
    level at most ``ERROR``, restored after it.
    """
    log = cv2.utils.logging
    level = log.getLogLevel()
    if level > log.LOG_LEVEL_ERROR:
        log.setLogLevel(log.LOG_LEVEL_ERROR)
    try:
        return cap.read()
    finally:
        if level > log.LOG_LEVEL_ERROR:
            log.setLogLevel(level)


class VideoFileSource(_CaptureSource):
    """A video file, in any format the OpenCV wheel decodes (mp4, avi, mkv, mov, ...).

    Parameters
    ----------
    path
        The video file.
    fps
        Frame rate to assume when the container states none (default: unknown).
    max_consecutive_failures
        How many failing reads in a row end the video (see :class:`FrameSource`
        notes on corrupt and truncated files).
    decode
        ``"color"`` (default): BGR frames. ``"luma"``: gray ``(H, W)`` frames
        straight from the decoder's luma plane, without the conversion to BGR
        and back (:mod:`pipetrack.io.luma`), for perception that works on gray
        only; a video whose luma cannot stand in for gray (10-bit, or a flat
        first frame) is decoded to BGR as usual. :attr:`decoded` says which.

    Notes
    -----
    Timestamps are the container's (``CAP_PROP_POS_MSEC``). A packet that
    does not decode becomes an error frame and the video goes on; a file that
    stops short of the frame count its container declares (by more than 1 %
    or 2 frames, the slack for containers that estimate their length) ends
    with one error frame.

    With ``decode="luma"``, opening decodes the first frame twice (once to
    BGR) to measure the line from the decoder's luma to gray
    (:func:`pipetrack.io.luma.measure_levels`); every frame is then mapped by
    it, within one gray level of what the BGR path gives.
    """

    kind: ClassVar[str] = "video"

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        fps: float | None = None,
        max_consecutive_failures: int = 8,
        decode: Decoding = "color",
    ) -> None:
        super().__init__(max_consecutive_failures=max_consecutive_failures)
        _checks.choice("decode", decode, DECODINGS)
        self.path = Path(path)
        self._fps = _check_fps(fps)
        self.decode = decode
        self._levels: LumaLevels | None = None

    @property
    def decoded(self) -> Decoding:
        """What the frames hold: ``"luma"`` once a luma decoding is open, else ``"color"``."""
        return "luma" if self._levels is not None else "color"

    @property
    def levels(self) -> LumaLevels | None:
        """The measured luma-to-gray line of a luma decoding, else ``None``."""
        return self._levels

    def _open(self) -> None:
        super()._open()  # the BGR capture, with its first frame
        if self.decode == "luma":
            self._switch_to_luma()

    def _switch_to_luma(self) -> None:
        """Reopen the file for luma when its first frame shows luma can stand in for gray."""
        if self._first is None or self._cap is None:  # pragma: no cover - _open set both
            return
        cap = self._capture()
        if (
            not cap.isOpened()
            or fourcc_text(cap.get(cv2.CAP_PROP_CODEC_PIXEL_FORMAT)) not in LUMA_FOURCCS
        ):
            cap.release()
            return
        cap.set(cv2.CAP_PROP_CONVERT_RGB, 0)
        start = time.perf_counter()
        ok, raw = _read_plane(cap)
        end = time.perf_counter()
        levels = None
        if ok and raw is not None and raw.ndim == 2 and raw.dtype == np.uint8:
            levels = measure_levels(raw, self._first[0])
        if levels is None:
            cap.release()
            return
        self._cap.release()
        self._cap, self._levels = cap, levels
        self._first = (apply_levels(np.ascontiguousarray(raw), levels), start, end)

    def _read(self, cap: cv2.VideoCapture) -> tuple[bool, Any]:
        return cap.read() if self._levels is None else _read_plane(cap)

    def _to_image(self, raw: npt.NDArray[np.generic]) -> Image:
        if self._levels is None:
            return _as_bgr(np.asarray(raw))
        luma = np.asarray(raw)
        if luma.ndim == 3:  # pragma: no cover - a backend that ignores CONVERT_RGB mid-file
            luma = cv2.cvtColor(_as_bgr(luma), cv2.COLOR_BGR2GRAY)
        if luma.dtype != np.uint8 or not luma.flags.c_contiguous or not luma.flags.writeable:
            luma = np.ascontiguousarray(luma, dtype=np.uint8).copy()
        # each read returns a new array: the gray can overwrite it
        return apply_levels(luma, self._levels, in_place=True)

    @property
    def description(self) -> str:
        return str(self.path)

    def _capture(self) -> cv2.VideoCapture:
        if not self.path.exists():
            raise SourceError(f"{self.path}: no such file")
        if self.path.is_dir():
            raise SourceError(f"{self.path}: is a folder, expected a video file")
        if not os.access(self.path, os.R_OK):
            raise SourceError(f"{self.path}: cannot be read (permission denied)")
        if self.path.stat().st_size == 0:
            raise SourceError(f"{self.path}: the file is empty, expected a video")
        if self.path.suffix.lower() in TEXT_EXTENSIONS:
            raise SourceError(
                f"{self.path}: a text file ({self.path.suffix}), expected an image or a video"
            )
        return cv2.VideoCapture(str(self.path), cv2.CAP_FFMPEG)

    def _cannot_open(self) -> SourceError:
        return SourceError(
            f"{self.path}: OpenCV cannot open it as a video: not an image or video file, "
            "a codec the OpenCV wheel lacks, or a damaged file (an .mp4 cut short loses "
            "its index)"
        )


class CameraSource(_CaptureSource):
    """A camera device (``/dev/video<index>`` on Linux), read live.

    Parameters
    ----------
    index
        The device index OpenCV opens (0 is the first camera).
    width, height
        Capture size to request from the driver, or ``None`` for its default.
    fps
        Frame rate to request from the driver, or ``None``.
    max_consecutive_failures
        How many failing reads in a row mean the camera is gone.

    Notes
    -----
    Timestamps are the wall-clock time since the camera was opened.
    """

    kind: ClassVar[str] = "camera"

    def __init__(
        self,
        index: int,
        *,
        width: int | None = None,
        height: int | None = None,
        fps: float | None = None,
        max_consecutive_failures: int = 25,
    ) -> None:
        super().__init__(max_consecutive_failures=max_consecutive_failures)
        if not (isinstance(index, int) and index >= 0):
            raise ConfigError(f"camera index: expected an integer >= 0, got {index!r}")
        self.index = index
        self.width = width
        self.height = height
        self._requested_fps = _check_fps(fps)

    @property
    def description(self) -> str:
        return f"camera {self.index}"

    @property
    def live(self) -> bool:
        return True

    def _use_container_clock(self) -> bool:
        return False

    def _capture(self) -> cv2.VideoCapture:
        cap = cv2.VideoCapture(self.index)
        if cap.isOpened():
            if self.width:
                cap.set(cv2.CAP_PROP_FRAME_WIDTH, self.width)
            if self.height:
                cap.set(cv2.CAP_PROP_FRAME_HEIGHT, self.height)
            if self._requested_fps:
                cap.set(cv2.CAP_PROP_FPS, self._requested_fps)
        return cap

    def _read_properties(self, cap: cv2.VideoCapture) -> None:
        super()._read_properties(cap)
        self._frame_count = None

    def _cannot_open(self) -> SourceError:
        return SourceError(
            f"camera {self.index}: the device could not be opened (no such camera, "
            "in use by another program, or no permission)"
        )


class StreamSource(_CaptureSource):
    """A network stream OpenCV's FFmpeg backend opens (rtsp, http(s), udp, rtmp, ...).

    Parameters
    ----------
    url
        The stream URL, e.g. ``rtsp://192.168.2.2:8554/cam``.
    clock
        ``"auto"`` uses the container's timestamps when the stream declares a
        length (a file served over HTTP) and the wall clock otherwise (a live
        feed); ``"container"`` or ``"wall"`` force one.
    max_consecutive_failures
        How many failing reads in a row end the stream.
    timeout_s
        How long opening the stream, and each read, may take (FFmpeg's
        ``CAP_PROP_OPEN_TIMEOUT_MSEC`` and ``CAP_PROP_READ_TIMEOUT_MSEC``);
        default :data:`STREAM_TIMEOUT_S`.

    Notes
    -----
    A stream that does not open raises :class:`~pipetrack.errors.SourceError`
    saying why when that can be told: no answer within ``timeout_s``, a host
    name that does not resolve, a connection refused (nothing listens on that
    port), or a server that answered but whose stream OpenCV could not open.
    To tell these apart, one plain TCP connection is tried after a failure.
    """

    kind: ClassVar[str] = "stream"

    def __init__(
        self,
        url: str,
        *,
        clock: Literal["auto", "container", "wall"] = "auto",
        max_consecutive_failures: int = 25,
        timeout_s: float = STREAM_TIMEOUT_S,
    ) -> None:
        super().__init__(max_consecutive_failures=max_consecutive_failures)
        if clock not in ("auto", "container", "wall"):
            raise ConfigError(f"clock: expected 'auto', 'container' or 'wall', got {clock!r}")
        if not (
            isinstance(timeout_s, int | float)
            and not isinstance(timeout_s, bool)
            and math.isfinite(timeout_s)
            and timeout_s > 0
        ):
            raise ConfigError(
                f"timeout_s: expected a positive number of seconds, got {timeout_s!r}"
            )
        self.url = url
        self.clock_mode = clock
        self.timeout_s = float(timeout_s)
        self._open_took_s = 0.0

    @property
    def description(self) -> str:
        return self.url

    @property
    def live(self) -> bool:
        return self._frame_count is None

    def _use_container_clock(self) -> bool:
        if self.clock_mode == "auto":
            return self._frame_count is not None
        return self.clock_mode == "container"

    def _capture(self) -> cv2.VideoCapture:
        timeout_ms = max(1, round(self.timeout_s * 1e3))
        params = [
            cv2.CAP_PROP_OPEN_TIMEOUT_MSEC,
            timeout_ms,
            cv2.CAP_PROP_READ_TIMEOUT_MSEC,
            timeout_ms,
        ]
        start = time.perf_counter()
        cap = cv2.VideoCapture(self.url, cv2.CAP_FFMPEG, params)
        self._open_took_s = time.perf_counter() - start
        return cap

    def _cannot_open(self) -> SourceError:
        prefix = f"{self.url}: the stream could not be opened"
        if self._open_took_s >= 0.9 * self.timeout_s:
            return SourceError(
                f"{prefix}: no answer within {self.timeout_s:g} s (the host is down or "
                "unreachable, or sends nothing on that address)"
            )
        why = _tcp_diagnosis(self.url, timeout_s=min(1.0, self.timeout_s))
        if why is not None:
            return SourceError(f"{prefix}: {why}")
        return SourceError(
            f"{prefix} (wrong path, or a protocol or codec OpenCV's FFmpeg backend does not "
            "handle)"
        )


def _tcp_diagnosis(url: str, *, timeout_s: float) -> str | None:
    """Why a TCP-carried stream did not open, from one plain connection; ``None``: unknown."""
    parts = urllib.parse.urlsplit(url)
    scheme = parts.scheme.lower()
    if scheme not in _TCP_PORTS or not parts.hostname:
        return None
    try:
        port = parts.port or _TCP_PORTS[scheme]
    except ValueError:
        return f"the port in {parts.netloc!r} is not a number"
    if port is None:
        return None
    where = f"{parts.hostname}:{port}"
    try:
        with socket.create_connection((parts.hostname, port), timeout=timeout_s):
            pass
    except socket.gaierror:
        return f"host {parts.hostname!r} not found (no such name)"
    except ConnectionRefusedError:
        return (
            f"connection refused by {where} (nothing listens on that port: a wrong port, "
            "or the camera or server is not running)"
        )
    except TimeoutError:
        return f"no answer from {where} (the host is down or unreachable)"
    except OSError as exc:
        return f"{where}: {exc.strerror or exc}"
    return (
        f"{where} accepted the connection, but OpenCV's FFmpeg backend could not open the "
        f"stream (a wrong path, or a protocol or codec it does not handle)"
    )


class IterableSource(FrameSource):
    """Frames from any Python iterable of images (a generator, a list, a simulator).

    Parameters
    ----------
    items
        Images (``(H, W)`` or ``(H, W, 3)`` ``uint8`` arrays), ``None`` for a
        frame that could not be produced, or ready-made :class:`Frame` objects
        (passed through unchanged).
    fps
        Frame rate for ``index / fps`` timestamps; ``None`` stamps frames with
        the wall-clock time since the source opened.
    live
        Whether the iterable produces frames in real time (a camera-like
        generator); real-time analysis then drops stale frames.
    description
        How to name the source in messages.
    """

    kind: ClassVar[str] = "iterable"

    def __init__(
        self,
        items: Iterable[npt.NDArray[np.generic] | Frame | None],
        *,
        fps: float | None = None,
        live: bool = False,
        description: str = "<iterable>",
    ) -> None:
        super().__init__()
        self._items = items
        self._fps = _check_fps(fps)
        self._live = bool(live)
        self._description = description
        if isinstance(items, Sequence):
            self._frame_count = len(items)

    @property
    def description(self) -> str:
        return self._description

    @property
    def live(self) -> bool:
        return self._live

    def _open(self) -> None:
        self._open_s = time.perf_counter()

    def _frames(self) -> Iterator[Frame]:
        iterator = iter(self._items)
        index = 0
        while True:
            start = time.perf_counter()
            try:
                item = next(iterator)
            except StopIteration:
                return
            end = time.perf_counter()
            if isinstance(item, Frame):
                yield item
                index = item.index + 1
                continue
            timestamp = index / self._fps if self._fps else end - self._open_s
            if item is None:
                yield Frame(
                    index,
                    timestamp,
                    None,
                    error=f"{self._description}: frame {index} is missing (None)",
                    capture_s=end,
                )
            else:
                array = np.asarray(item)
                if array.dtype != np.uint8 or array.ndim not in (2, 3):
                    yield Frame(
                        index,
                        timestamp,
                        None,
                        error=(
                            f"{self._description}: frame {index} has shape {array.shape} "
                            f"and dtype {array.dtype}, expected a uint8 (H, W) or (H, W, 3) image"
                        ),
                        capture_s=end,
                    )
                else:
                    image = _as_bgr(array)
                    if self._frame_size is None:
                        self._frame_size = (int(image.shape[0]), int(image.shape[1]))
                    yield Frame(
                        index, timestamp, image, capture_s=end, decode_ms=(end - start) * 1e3
                    )
            index += 1


class PacedSource(FrameSource):
    """Release another source's frames no faster than a frame rate: a simulated camera.

    Parameters
    ----------
    inner
        The source to pace (typically a video file).
    fps
        Frames per second to release; ``None`` uses the inner source's rate.

    Notes
    -----
    Frames keep their own timestamps; ``capture_s`` is the moment a frame is
    released, so latency is measured as for a camera. Used by real-time
    analysis of files and by tests that need a camera without one.
    """

    kind: ClassVar[str] = "paced"

    def __init__(self, inner: FrameSource, *, fps: float | None = None) -> None:
        super().__init__()
        self.inner = inner
        self._requested = _check_fps(fps)

    @property
    def description(self) -> str:
        return self.inner.description

    @property
    def live(self) -> bool:
        return True

    @property
    def fps(self) -> float | None:
        return self._fps

    @property
    def frame_count(self) -> int | None:
        return self.inner.frame_count

    @property
    def decoded(self) -> Decoding:
        return self.inner.decoded

    @property
    def frame_size(self) -> tuple[int, int] | None:
        return self.inner.frame_size

    def _open(self) -> None:
        self.inner.open()
        self._fps = self._requested or self.inner.fps
        if self._fps is None:
            raise ConfigError(
                f"{self.inner.description}: PacedSource needs a frame rate: the source "
                "states none, pass fps="
            )

    def _close(self) -> None:
        self.inner.close()

    def _frames(self) -> Iterator[Frame]:
        period = 1.0 / (self._fps or 1.0)
        start = time.perf_counter()
        for k, frame in enumerate(self.inner):
            due = start + k * period
            wait = due - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            yield Frame(
                index=frame.index,
                timestamp_s=frame.timestamp_s,
                image=frame.image,
                error=frame.error,
                name=frame.name,
                capture_s=time.perf_counter(),
                decode_ms=frame.decode_ms,
            )


#: Everything :func:`open_source` accepts.
SourceSpec: TypeAlias = (
    str
    | os.PathLike[str]
    | int
    | Sequence[str | os.PathLike[str]]
    | FrameSource
    | Iterable[npt.NDArray[np.generic] | Frame | None]
)


def _images_not_paths(spec: object) -> bool:
    """Whether ``spec`` is a Python iterable of images (arrays, frames, ``None``), not paths.

    A list or tuple is one if any item is not a path; other iterables
    (generators, iterators) always are, and are read once, by the source.
    """
    if isinstance(spec, str | bytes | os.PathLike) or not isinstance(spec, Iterable):
        return False
    if isinstance(spec, np.ndarray):
        raise ConfigError(
            "source: expected a list or an iterable of images ([image] for one), "
            f"got a numpy array of shape {spec.shape}"
        )
    if not isinstance(spec, Sequence):
        return True
    paths = [isinstance(item, str | os.PathLike) for item in spec]
    if all(paths):
        return False
    if any(paths):
        raise SourceError("source: a list holds both paths and images; expected one or the other")
    return True


def _looks_like_url(text: str) -> bool:
    scheme, sep, _ = text.partition("://")
    return bool(sep) and scheme.lower() in _URL_SCHEMES


def open_source(
    spec: SourceSpec,
    *,
    fps: float | None = None,
    timeout_s: float | None = None,
    decode: Decoding = "color",
) -> FrameSource:
    """Build the right :class:`FrameSource` for a path, pattern, URL or camera index.

    The source is not opened yet (that happens on ``open()`` or iteration),
    but paths are checked now so a missing file fails early.

    Parameters
    ----------
    spec
        - a :class:`FrameSource`: returned unchanged;
        - an ``int``, or a string of digits that is not an existing file: a camera index;
        - ``bag:PATH[:TOPIC]``: the images of a ROS 1 or ROS 2 bag
          (:class:`pipetrack.io.bag.BagSource`);
        - ``scheme://...`` (rtsp, http, https, udp, tcp, rtmp, srt, file): a stream;
        - a folder: its image files in natural order;
        - a string with ``*``, ``?`` or ``[`` that is not an existing file: a glob
          of image files;
        - an image file (by extension, else by content): one frame;
        - any other file: a video;
        - a list of paths: one path as above, several image files as a sequence;
        - a list of images (arrays, :class:`Frame` objects, ``None`` for a
          missing frame) or any other iterable of them (a generator): an
          :class:`IterableSource` with ``fps``.
    fps
        Frame rate of image sequences (default 1), or of a video whose
        container states none.
    timeout_s
        Streams: how long opening and each read may take (``None``:
        :data:`STREAM_TIMEOUT_S`); other sources ignore it.
    decode
        Video files: ``"color"`` (default, BGR frames) or ``"luma"`` (gray
        frames from the decoder's luma, see :class:`VideoFileSource`); other
        sources give BGR frames either way.

    Returns
    -------
    FrameSource

    Raises
    ------
    SourceError
        If a path does not exist, a folder or pattern holds no image, or a
        list mixes videos with images, or paths with images.
    ConfigError
        If ``fps`` or ``timeout_s`` is not a positive number, or ``spec`` is
        a numpy array (a list of images is expected).
    """
    rate = _check_fps(fps)
    _checks.choice("decode", decode, DECODINGS)
    image_fps = rate or 1.0
    if isinstance(spec, FrameSource):
        return spec
    if isinstance(spec, bool):
        raise ConfigError(f"source: expected a path, URL or camera index, got {spec!r}")
    if isinstance(spec, int):
        return CameraSource(spec)
    if _images_not_paths(spec):
        return IterableSource(spec, fps=rate)  # type: ignore[arg-type]  # checked above
    if isinstance(spec, Sequence) and not isinstance(spec, str):
        return _open_list(
            list(spec), fps=fps, timeout_s=timeout_s, image_fps=image_fps, decode=decode
        )
    if not isinstance(spec, str | os.PathLike):
        raise ConfigError(
            "source: expected a path, URL, camera index, or a list or iterable of images, "
            f"got a {type(spec).__name__}"
        )
    return _open_text(
        os.fspath(spec), rate=rate, image_fps=image_fps, timeout_s=timeout_s, decode=decode
    )


def _open_list(
    items: list[Any],
    *,
    fps: float | None,
    timeout_s: float | None,
    image_fps: float,
    decode: Decoding,
) -> FrameSource:
    """One source from a list: its only entry, or a sequence of image files."""
    if not items:
        raise SourceError("source: no path given")
    if len(items) == 1:
        return open_source(items[0], fps=fps, timeout_s=timeout_s, decode=decode)
    paths = [Path(p) for p in items]
    for p in paths:
        if not p.exists():
            raise SourceError(f"{p}: no such file")
        not_image = p.suffix.lower() not in IMAGE_EXTENSIONS
        if p.is_dir() or (not_image and not cv2.haveImageReader(str(p))):
            raise SourceError(
                f"{p}: several sources can only be image files "
                "(give one video, folder, pattern, camera or stream at a time)"
            )
    return ImageSequenceSource(paths, fps=image_fps)


def _open_text(
    text: str, *, rate: float | None, image_fps: float, timeout_s: float | None, decode: Decoding
) -> FrameSource:
    """One source from a path, pattern, camera index, URL or ``bag:`` spec."""
    if text.startswith("bag:"):  # a ROS bag: pipetrack.io.bag (issue 23)
        from pipetrack.io.bag import BagSource

        return BagSource.from_spec(text)
    if _looks_like_url(text):
        if timeout_s is None:
            return StreamSource(text)
        return StreamSource(text, timeout_s=timeout_s)
    path = Path(text)
    if not path.exists():
        if text.isdigit():
            return CameraSource(int(text))
        if _GLOB_CHARS & set(text):
            return ImageSequenceSource.from_glob(text, fps=image_fps)
        raise SourceError(f"{path}: no such file or folder")
    if path.is_dir():
        return ImageSequenceSource.from_folder(path, fps=image_fps)
    suffix = path.suffix.lower()
    if suffix in IMAGE_EXTENSIONS:
        return ImageFileSource(path)
    if suffix not in VIDEO_EXTENSIONS and os.access(path, os.R_OK) and cv2.haveImageReader(text):
        return ImageFileSource(path)
    return VideoFileSource(path, fps=rate, decode=decode)

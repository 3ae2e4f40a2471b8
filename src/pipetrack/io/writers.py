"""Writers: per-frame records (JSON Lines, CSV) and images (a folder, a video file).

Record writers flush every line as soon as it is written, so a reader (or a
crash) never sees half a record. Image writers never leave a half-written
file at the final path: images are written to a temporary name and renamed,
and a video is written under a temporary name and moved into place when it
is closed (finalised). All writers are context managers.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO

import cv2
import numpy as np
import numpy.typing as npt

from pipetrack.errors import ConfigError, PipetrackError
from pipetrack.io.closing import Closing
from pipetrack.io.naming import IMAGE_EXTENSIONS, VIDEO_EXTENSIONS

__all__ = [
    "VIDEO_WRITER_CODECS",
    "CsvWriter",
    "ImageFolderWriter",
    "JsonlWriter",
    "OutputClosedError",
    "OutputError",
    "VideoFileWriter",
    "json_ready",
    "open_image_writer",
]

#: Video container extension -> FourCC the OpenCV wheel can encode.
VIDEO_WRITER_CODECS: dict[str, str] = {
    ".mp4": "mp4v",
    ".m4v": "mp4v",
    ".mov": "mp4v",
    ".mkv": "mp4v",
    ".avi": "MJPG",
}


class OutputError(PipetrackError, OSError):
    """An output file or folder cannot be created or written."""


class OutputClosedError(OutputError):
    """The reader of a pipe (``pipetrack analyze -o - | head``) closed it."""


def json_ready(value: object) -> object:
    """Convert a value into plain JSON types (NumPy scalars and arrays, tuples).

    Parameters
    ----------
    value
        Any nesting of dicts, lists, tuples, NumPy arrays and scalars.

    Returns
    -------
    object
        The same data as ``dict``/``list``/``float``/``int``/``bool``/``str``/``None``;
        non-finite floats become ``None`` (JSON has no NaN).
    """
    if isinstance(value, Mapping):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        f = float(value)
        return f if math.isfinite(f) else None
    return value


class _TextTarget:
    """A text file opened for writing, or stdout for ``"-"``."""

    def __init__(self, target: str | os.PathLike[str] | IO[str]) -> None:
        self._owned = False
        if not isinstance(target, str | os.PathLike):
            self.name = str(getattr(target, "name", "<stream>"))
            self.stream: IO[str] = target
            return
        text = os.fspath(target)
        if text == "-":
            self.name = "<stdout>"
            self.stream = sys.stdout
            return
        path = Path(text)
        self.name = str(path)
        if path.is_dir():
            raise OutputError(f"{path}: is a folder, expected a file to write")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self.stream = open(path, "w", encoding="utf-8", newline="")  # noqa: SIM115
        except OSError as exc:
            raise OutputError(f"{path}: cannot be written ({exc.strerror or exc})") from None
        self._owned = True

    def write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except BrokenPipeError:
            raise OutputClosedError(f"{self.name}: the reader closed the pipe") from None
        except OSError as exc:
            raise OutputError(f"{self.name}: write failed ({exc.strerror or exc})") from None

    def close(self) -> None:
        if self._owned:
            self.stream.close()
        else:
            with contextlib.suppress(OSError, ValueError):
                self.stream.flush()


class JsonlWriter(Closing):
    """Write one JSON object per line, flushed after each line.

    Parameters
    ----------
    target
        A file path, ``"-"`` for standard output, or an open text stream.

    Raises
    ------
    OutputError
        If the file cannot be created.
    """

    def __init__(self, target: str | os.PathLike[str] | IO[str]) -> None:
        self._out = _TextTarget(target)
        self.count = 0

    @property
    def name(self) -> str:
        """The file written (``<stdout>`` for standard output)."""
        return self._out.name

    def write(self, record: Mapping[str, object]) -> None:
        """Write one record as one line.

        Parameters
        ----------
        record
            JSON-serialisable mapping (NumPy values are converted).
        """
        line = json.dumps(json_ready(record), allow_nan=False, separators=(",", ":"))
        self._out.write(line + "\n")
        self.count += 1

    def close(self) -> None:
        """Flush and close the file (standard output is only flushed)."""
        self._out.close()


class CsvWriter(Closing):
    """Write rows of scalars as CSV with a fixed header, flushed after each row.

    Parameters
    ----------
    target
        A file path, ``"-"`` for standard output, or an open text stream.
    fieldnames
        The columns, in order; a row with another key raises ``ConfigError``.

    Notes
    -----
    ``None`` is written as an empty cell, floats with ``repr`` precision; rows end
    with CRLF (RFC 4180), so a text cell with a line break survives a round trip.
    """

    def __init__(
        self, target: str | os.PathLike[str] | IO[str], *, fieldnames: Sequence[str]
    ) -> None:
        if not fieldnames:
            raise ConfigError("fieldnames: got an empty list, expected at least one column")
        self.fieldnames = list(fieldnames)
        self._out = _TextTarget(target)
        self._buffer = io.StringIO()
        self._csv = csv.DictWriter(
            self._buffer, fieldnames=self.fieldnames, extrasaction="raise", lineterminator="\r\n"
        )
        self._csv.writeheader()
        self._emit()
        self.count = 0

    @property
    def name(self) -> str:
        """The file written."""
        return self._out.name

    def _emit(self) -> None:
        self._out.write(self._buffer.getvalue())
        self._buffer.seek(0)
        self._buffer.truncate()

    def write(self, row: Mapping[str, object]) -> None:
        """Write one row.

        Parameters
        ----------
        row
            Column -> scalar; missing columns are left empty.

        Raises
        ------
        ConfigError
            If the row has a column that is not in ``fieldnames``.
        """
        extra = set(row) - set(self.fieldnames)
        if extra:
            raise ConfigError(
                f"CSV row: columns {sorted(extra)} are not in the header {self.fieldnames}"
            )
        cells = {k: ("" if v is None else json_ready(v)) for k, v in row.items()}
        self._csv.writerow(cells)
        self._emit()
        self.count += 1

    def close(self) -> None:
        """Flush and close the file."""
        self._out.close()


def _fit(image: npt.NDArray[np.uint8], size_hw: tuple[int, int]) -> npt.NDArray[np.uint8]:
    if image.shape[:2] == size_hw:
        return image
    h, w = size_hw
    return np.asarray(cv2.resize(image, (w, h), interpolation=cv2.INTER_AREA), dtype=np.uint8)


def _bgr(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    if image.ndim == 2:
        return np.asarray(cv2.cvtColor(image, cv2.COLOR_GRAY2BGR), dtype=np.uint8)
    return image


class ImageFolderWriter(Closing):
    """Write images into a folder, one file per frame.

    Parameters
    ----------
    folder
        Created (with parents) if missing.
    pattern
        File name pattern with an ``{index}`` field; its extension picks the
        format (``.png`` by default, ``.jpg`` is smaller).

    Raises
    ------
    OutputError
        If the folder cannot be created.
    ConfigError
        If the pattern has no ``{index}`` field or no image extension.
    """

    def __init__(
        self, folder: str | os.PathLike[str], *, pattern: str = "frame_{index:06d}.png"
    ) -> None:
        self.folder = Path(folder)
        if "{index" not in pattern:
            raise ConfigError(f"pattern: got {pattern!r}, expected an {{index}} field in it")
        self.extension = Path(pattern).suffix.lower()
        if self.extension not in IMAGE_EXTENSIONS:
            raise ConfigError(
                f"pattern: got extension {self.extension!r}, expected an image extension "
                "such as .png or .jpg"
            )
        self.pattern = pattern
        if self.folder.exists() and not self.folder.is_dir():
            raise OutputError(f"{self.folder}: exists and is not a folder")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(
                f"{self.folder}: cannot be created ({exc.strerror or exc})"
            ) from None
        self.count = 0

    @property
    def name(self) -> str:
        """The folder written."""
        return str(self.folder)

    def write(self, image: npt.NDArray[np.uint8], *, index: int) -> Path:
        """Write one image as ``pattern.format(index=index)``.

        Parameters
        ----------
        image
            BGR or gray ``uint8`` image.
        index
            The frame index for the file name.

        Returns
        -------
        pathlib.Path
            The file written.
        """
        path = self.folder / self.pattern.format(index=index)
        ok, encoded = cv2.imencode(self.extension, _bgr(image))
        if not ok:
            raise OutputError(f"{path}: OpenCV could not encode the image as {self.extension}")
        partial = path.with_name(f".{path.name}.partial")
        try:
            np.asarray(encoded).tofile(partial)
            os.replace(partial, path)
        except OSError as exc:
            raise OutputError(f"{path}: cannot be written ({exc.strerror or exc})") from None
        self.count += 1
        return path

    def close(self) -> None:
        """Nothing to finalise (every image is complete when written)."""


class VideoFileWriter(Closing):
    """Write images as a video file (mp4v in .mp4/.mov/.mkv, MJPG in .avi).

    The file is opened at the first frame, with that frame's size; later
    frames of another size are resized to it. It is written under a
    temporary name next to the target and moved into place by :meth:`close`,
    which finalises the container, so the target path only ever holds a
    complete, playable video.

    Parameters
    ----------
    path
        The video file to write.
    fps
        Frame rate of the video (use the source's, so time runs as in the source).
    fourcc
        Four-character codec code; ``None`` picks it from the extension
        (:data:`VIDEO_WRITER_CODECS`). The OpenCV wheel encodes mp4v and MJPG,
        not H.264.

    Raises
    ------
    ConfigError
        If the extension has no known codec or ``fps`` is not positive.
    OutputError
        If the folder cannot be created or OpenCV cannot open the writer.
    """

    def __init__(
        self, path: str | os.PathLike[str], *, fps: float, fourcc: str | None = None
    ) -> None:
        self.path = Path(path)
        suffix = self.path.suffix.lower()
        if fourcc is None:
            if suffix not in VIDEO_WRITER_CODECS:
                raise ConfigError(
                    f"{self.path}: extension {suffix!r} has no video codec here, expected one "
                    f"of {', '.join(sorted(VIDEO_WRITER_CODECS))}"
                )
            fourcc = VIDEO_WRITER_CODECS[suffix]
        if len(fourcc) != 4:
            raise ConfigError(f"fourcc: got {fourcc!r}, expected four characters like 'mp4v'")
        if not (math.isfinite(fps) and fps > 0):
            raise ConfigError(f"fps: got {fps!r}, expected a positive frame rate")
        self.fps = float(fps)
        self.fourcc = fourcc
        if self.path.is_dir():
            raise OutputError(f"{self.path}: is a folder, expected a video file to write")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(
                f"{self.path.parent}: cannot be created ({exc.strerror or exc})"
            ) from None
        self.partial_path = self.path.with_name(f".{self.path.stem}.partial{suffix}")
        self._writer: cv2.VideoWriter | None = None
        self.frame_size: tuple[int, int] | None = None
        self.count = 0
        self._closed = False

    @property
    def name(self) -> str:
        """The video file written."""
        return str(self.path)

    def write(self, image: npt.NDArray[np.uint8], *, index: int | None = None) -> None:
        """Append one frame.

        Parameters
        ----------
        image
            BGR or gray ``uint8`` image.
        index
            Unused (frames are appended in order); accepted so image writers
            are interchangeable.
        """
        if self._closed:
            raise OutputError(f"{self.path}: the video was already closed")
        frame = _bgr(image)
        if self._writer is None:
            h, w = frame.shape[:2]
            writer = cv2.VideoWriter(
                str(self.partial_path), cv2.VideoWriter.fourcc(*self.fourcc), self.fps, (w, h)
            )
            if not writer.isOpened():
                raise OutputError(
                    f"{self.path}: OpenCV cannot write {self.fourcc!r} video of {w}x{h} here"
                )
            self._writer = writer
            self.frame_size = (int(h), int(w))
        assert self.frame_size is not None
        self._writer.write(_fit(frame, self.frame_size))
        self.count += 1

    def close(self) -> None:
        """Finalise the container and move the video to its path (idempotent)."""
        if self._closed:
            return
        self._closed = True
        if self._writer is None:
            return
        self._writer.release()
        self._writer = None
        try:
            os.replace(self.partial_path, self.path)
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot be written ({exc.strerror or exc})") from None


def open_image_writer(
    target: str | os.PathLike[str], *, fps: float
) -> ImageFolderWriter | VideoFileWriter:
    """A video writer for a video file name, else an image-folder writer.

    Parameters
    ----------
    target
        ``out.mp4``, ``out.avi``, ... for a video; a folder (existing, or a
        name without an image extension) for one image per frame.
    fps
        Frame rate of a video.

    Returns
    -------
    ImageFolderWriter or VideoFileWriter

    Raises
    ------
    ConfigError
        If the target names a single image file (``out.png``).
    """
    path = Path(target)
    suffix = path.suffix.lower()
    if suffix in VIDEO_WRITER_CODECS:
        return VideoFileWriter(path, fps=fps)
    if suffix in IMAGE_EXTENSIONS or suffix in VIDEO_EXTENSIONS:
        raise ConfigError(
            f"{path}: annotated output must be a folder or a video file with one of "
            f"{', '.join(sorted(VIDEO_WRITER_CODECS))} (the codecs OpenCV writes here)"
        )
    return ImageFolderWriter(path)

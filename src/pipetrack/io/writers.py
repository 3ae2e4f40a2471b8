"""Writers: per-frame records (JSON Lines, CSV) and images (a folder, a video file).

Record writers flush every line as soon as it is written, so a reader (or a
crash) never sees half a record. Image writers never leave a half-written
file at the final path: images are written to a temporary name and renamed,
and a video is written under a temporary name and moved into place when it
is closed (finalised). All writers are context managers.

Every writer records the files and folders it created (:class:`CreatedPaths`)
and can :meth:`discard` them after a failed run, leaving files that existed
before untouched; :func:`check_output_file` checks that a file can be
written without writing it. A run that fails on its arguments can thus
leave nothing behind.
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
from typing import IO, TYPE_CHECKING, Literal

import cv2
import numpy as np
import numpy.typing as npt

from pipetrack import _checks
from pipetrack.errors import ConfigError, PipetrackError
from pipetrack.io.closing import Closing
from pipetrack.io.naming import IMAGE_EXTENSIONS, VIDEO_EXTENSIONS

if TYPE_CHECKING:
    from pipetrack.io.h264 import H264VideoWriter

__all__ = [
    "DEFAULT_VIDEO_CODEC",
    "VIDEO_CODECS",
    "VIDEO_WRITER_CODECS",
    "CreatedPaths",
    "CsvWriter",
    "ImageFileWriter",
    "ImageFolderWriter",
    "JsonlWriter",
    "OutputClosedError",
    "OutputError",
    "VideoCodec",
    "VideoFileWriter",
    "check_output_file",
    "json_ready",
    "open_image_writer",
    "open_video_writer",
    "video_codec_for",
]

#: Video container extension -> FourCC the OpenCV wheel can encode.
VIDEO_WRITER_CODECS: dict[str, str] = {
    ".mp4": "mp4v",
    ".m4v": "mp4v",
    ".mov": "mp4v",
    ".mkv": "mp4v",
    ".avi": "MJPG",
}

#: Codec of an annotated video: ``auto`` (H.264 when ``pipetrack[video]`` is
#: installed and the container holds it, else OpenCV's codec of the extension),
#: ``h264`` (libx264 through imageio-ffmpeg's ffmpeg), ``mp4v`` (OpenCV's MPEG-4).
VideoCodec = Literal["auto", "h264", "mp4v"]

#: The values of :data:`VideoCodec`.
VIDEO_CODECS: tuple[VideoCodec, ...] = ("auto", "h264", "mp4v")
#: The codec when none is asked for (the library's and the CLI's default).
DEFAULT_VIDEO_CODEC: VideoCodec = "auto"


#: Image extensions an annotated frame keeps when it is named after its source
#: file (formats that hold a colour picture); other names get ``.png``.
_COLOUR_IMAGE_EXTENSIONS = frozenset(
    {".png", ".jpg", ".jpeg", ".jpe", ".bmp", ".dib", ".tif", ".tiff", ".webp"}
)


class OutputError(PipetrackError, OSError):
    """An output file or folder cannot be created or written."""


class OutputClosedError(OutputError):
    """The reader of a pipe (``pipetrack analyze -o - | head``) closed it."""


class CreatedPaths:
    """The files and folders a writer created, so a failed run can remove them.

    Only what did not exist before is recorded, so :meth:`remove` never
    deletes a file or folder the user had.

    Attributes
    ----------
    paths
        Created files and folders, in the order they were created.
    """

    def __init__(self) -> None:
        self.paths: list[Path] = []

    def make_parents(self, path: Path) -> None:
        """Create the missing folders above ``path``, recording each.

        Parameters
        ----------
        path
            A file about to be written.

        Raises
        ------
        OutputError
            If a folder cannot be created.
        """
        self.make_folder(path.parent)

    def make_folder(self, folder: Path) -> None:
        """Create ``folder`` and its missing parents, recording each.

        Parameters
        ----------
        folder
            The folder wanted; nothing is recorded if it exists.

        Raises
        ------
        OutputError
            If a folder cannot be created, or a file is in the way.
        """
        missing = []
        at = folder
        while not at.exists() and at != at.parent:
            missing.append(at)
            at = at.parent
        for folder_path in reversed(missing):
            try:
                folder_path.mkdir()
            except FileExistsError:
                if not folder_path.is_dir():
                    raise OutputError(f"{folder_path}: exists and is not a folder") from None
                continue
            except OSError as exc:
                raise OutputError(
                    f"{folder_path}: cannot be created ({exc.strerror or exc})"
                ) from None
            self.paths.append(folder_path)

    def add(self, path: Path) -> None:
        """Record a file that did not exist before this run.

        Parameters
        ----------
        path
            The file just created.
        """
        self.paths.append(path)

    def remove(self) -> None:
        """Remove the recorded files, then the recorded folders if empty (newest first).

        Never raises: what cannot be removed is left.
        """
        for path in reversed(self.paths):
            with contextlib.suppress(OSError):
                if path.is_dir() and not path.is_symlink():
                    path.rmdir()  # only if empty: never files this run did not write
                else:
                    path.unlink()
        self.paths.clear()


def _partial_path(path: Path) -> Path:
    """The temporary name a file is written under before it is renamed into place."""
    return path.with_name(f".{path.name}.partial")


def check_output_file(path: str | os.PathLike[str]) -> CreatedPaths:
    """Check that a file can be written at ``path``, without writing it.

    Missing parent folders are created (and returned, so a failed run can
    remove them); a temporary file is created next to the target and
    removed; an existing file at ``path`` is not touched.

    Parameters
    ----------
    path
        The file a run will write at its end (a summary, say).

    Returns
    -------
    CreatedPaths
        The folders created.

    Raises
    ------
    OutputError
        If ``path`` is a folder or the file cannot be created there.
    """
    target = Path(path)
    if target.is_dir():
        raise OutputError(f"{target}: is a folder, expected a file to write")
    created = CreatedPaths()
    try:
        created.make_parents(target)
        probe = _partial_path(target)
        try:
            probe.touch()
            probe.unlink()
        except OSError as exc:
            raise OutputError(f"{target}: cannot be written ({exc.strerror or exc})") from None
    except BaseException:
        created.remove()
        raise
    return created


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
        self.created = CreatedPaths()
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
        existed = path.exists()
        try:
            self.created.make_parents(path)
            self.stream = open(path, "w", encoding="utf-8", newline="")  # noqa: SIM115
        except OSError as exc:
            self.created.remove()
            if isinstance(exc, OutputError):
                raise
            raise OutputError(f"{path}: cannot be written ({exc.strerror or exc})") from None
        if not existed:
            self.created.add(path)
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

    def discard(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.close()
        self.created.remove()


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

    def discard(self) -> None:
        """Close, and remove the file if this writer created it (after a failed run)."""
        self._out.discard()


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

    def discard(self) -> None:
        """Close, and remove the file if this writer created it (after a failed run)."""
        self._out.discard()


def _fit(image: npt.NDArray[np.uint8], size_hw: tuple[int, int]) -> npt.NDArray[np.uint8]:
    if image.shape[:2] == size_hw:
        return image
    h, w = size_hw
    return np.asarray(cv2.resize(image, (w, h), interpolation=cv2.INTER_AREA), dtype=np.uint8)


def _bgr(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    if image.ndim == 2:
        return np.asarray(cv2.cvtColor(image, cv2.COLOR_GRAY2BGR), dtype=np.uint8)
    return image


def _write_image_file(path: Path, image: npt.NDArray[np.uint8]) -> None:
    """Encode ``image`` by the extension of ``path`` and put it there atomically."""
    ok, encoded = cv2.imencode(path.suffix.lower(), _bgr(image))
    if not ok:
        raise OutputError(f"{path}: OpenCV could not encode the image as {path.suffix}")
    partial = _partial_path(path)
    try:
        np.asarray(encoded).tofile(partial)
        os.replace(partial, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            partial.unlink()
        raise OutputError(f"{path}: cannot be written ({exc.strerror or exc})") from None


class ImageFolderWriter(Closing):
    """Write images into a folder, one file per frame.

    Parameters
    ----------
    folder
        Created (with parents) if missing.
    pattern
        File name pattern with an ``{index}`` field, for frames without a
        name of their own (video frames); its extension picks the format
        (``.png`` by default, ``.jpg`` is smaller).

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
            raise ConfigError(f"pattern: expected an {{index}} field in it, got {pattern!r}")
        self.extension = Path(pattern).suffix.lower()
        if self.extension not in IMAGE_EXTENSIONS:
            raise ConfigError(
                f"pattern: got extension {self.extension!r}, expected an image extension "
                "such as .png or .jpg"
            )
        self.pattern = pattern
        if self.folder.exists() and not self.folder.is_dir():
            raise OutputError(f"{self.folder}: exists and is not a folder")
        self.created = CreatedPaths()
        self.created.make_folder(self.folder)
        self._names: set[str] = set()
        self.count = 0

    @property
    def name(self) -> str:
        """The folder written."""
        return str(self.folder)

    def _file_name(self, index: int, name: str | None) -> str:
        if name is None:
            file_name = self.pattern.format(index=index)
        else:
            own = Path(name)  # its name only: never a path out of the folder
            ext = own.suffix.lower()
            file_name = own.name if ext in _COLOUR_IMAGE_EXTENSIONS else f"{own.stem}.png"
            if file_name in self._names:  # same name from two folders of a glob
                file_name = f"{Path(file_name).stem}_{index:06d}{Path(file_name).suffix}"
        self._names.add(file_name)
        return file_name

    def write(self, image: npt.NDArray[np.uint8], *, index: int, name: str | None = None) -> Path:
        """Write one image, named after its source file or by ``pattern``.

        Parameters
        ----------
        image
            BGR or gray ``uint8`` image.
        index
            The frame index, for ``pattern``.
        name
            The source file's name (image sources): the image is written
            under that name, in that format when it holds colour (PNG,
            JPEG, BMP, TIFF, WebP), else as ``stem.png``; a name already
            written in this run gets ``_<index>`` added. ``None`` uses
            ``pattern.format(index=index)``.

        Returns
        -------
        pathlib.Path
            The file written.
        """
        path = self.folder / self._file_name(index, name)
        existed = path.exists()
        _write_image_file(path, image)
        if not existed:
            self.created.add(path)
        self.count += 1
        return path

    def close(self) -> None:
        """Nothing to finalise (every image is complete when written)."""

    def discard(self) -> None:
        """Remove the images this writer created, and the folder if it created it."""
        self.created.remove()


class ImageFileWriter(Closing):
    """Write one image (one frame) to a file: ``analyze still.png --annotate out.png``.

    Parameters
    ----------
    path
        The image file; its extension picks the format (``.png``, ``.jpg``, ...).

    Raises
    ------
    ConfigError
        If the extension is not an image format OpenCV writes.
    OutputError
        If the path is a folder or its folder cannot be created.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        if self.path.suffix.lower() not in IMAGE_EXTENSIONS or not cv2.haveImageWriter(
            str(self.path)
        ):
            raise ConfigError(
                f"{self.path}: expected an image file name OpenCV writes (.png, .jpg, ...)"
            )
        if self.path.is_dir():
            raise OutputError(f"{self.path}: is a folder, expected an image file to write")
        self.created = CreatedPaths()
        self.created.make_parents(self.path)
        self.count = 0

    @property
    def name(self) -> str:
        """The image file written."""
        return str(self.path)

    def write(
        self, image: npt.NDArray[np.uint8], *, index: int | None = None, name: str | None = None
    ) -> Path:
        """Write the image (once).

        Parameters
        ----------
        image
            BGR or gray ``uint8`` image.
        index, name
            Unused; accepted so image writers are interchangeable.

        Returns
        -------
        pathlib.Path
            The file written.

        Raises
        ------
        OutputError
            On a second image: one file holds one frame.
        """
        if self.count:
            raise OutputError(
                f"{self.path}: one image file holds one frame; got a second (write into "
                "a folder or a video file instead)"
            )
        existed = self.path.exists()
        _write_image_file(self.path, image)
        if not existed:
            self.created.add(self.path)
        self.count += 1
        return self.path

    def close(self) -> None:
        """Nothing to finalise (the image is complete when written)."""

    def discard(self) -> None:
        """Remove the image if this writer created it."""
        self.created.remove()


class VideoFileWriter(Closing):
    """Write images as a video file (mp4v in .mp4/.mov/.mkv, MJPG in .avi).

    The file is opened at the first frame, with that frame's size; later
    frames of another size are resized to it. It is written under a
    temporary name next to the target and moved into place by :meth:`close`,
    which finalises the container, so the target path only ever holds a
    complete, playable video. The constructor checks that OpenCV can write
    such a video there (it opens and removes a small one under the
    temporary name), so a bad target fails before any frame is analysed.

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
            raise ConfigError(f"fourcc: expected four characters like 'mp4v', got {fourcc!r}")
        if not (math.isfinite(fps) and fps > 0):
            raise ConfigError(f"fps: expected a positive frame rate, got {fps!r}")
        self.fps = float(fps)
        self.fourcc = fourcc
        if self.path.is_dir():
            raise OutputError(f"{self.path}: is a folder, expected a video file to write")
        self.created = CreatedPaths()
        self._existed = self.path.exists()
        self.partial_path = self.path.with_name(f".{self.path.stem}.partial{suffix}")
        self._writer: cv2.VideoWriter | None = None
        self.frame_size: tuple[int, int] | None = None
        self.count = 0
        self._closed = False
        self.created.make_parents(self.path)
        try:
            self._probe()
        except BaseException:
            self.created.remove()
            raise

    def _open_writer(self, w: int, h: int) -> cv2.VideoWriter:
        writer = cv2.VideoWriter(
            str(self.partial_path), cv2.VideoWriter.fourcc(*self.fourcc), self.fps, (w, h)
        )
        if not writer.isOpened():
            writer.release()
            with contextlib.suppress(OSError):
                self.partial_path.unlink()
            raise OutputError(
                f"{self.path}: OpenCV cannot write {self.fourcc!r} video of {w}x{h} here"
            )
        return writer

    def _probe(self) -> None:
        """Create and remove a small video under the temporary name: can we write here?"""
        try:
            self.partial_path.touch()
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot be written ({exc.strerror or exc})") from None
        writer = cv2.VideoWriter(
            str(self.partial_path), cv2.VideoWriter.fourcc(*self.fourcc), self.fps, (64, 48)
        )
        opened = writer.isOpened()
        writer.release()
        with contextlib.suppress(OSError):
            self.partial_path.unlink()
        if not opened:
            raise OutputError(
                f"{self.path}: OpenCV cannot write {self.fourcc!r} video there (the file "
                "system refuses it, or this OpenCV build lacks the codec)"
            )

    @property
    def name(self) -> str:
        """The video file written."""
        return str(self.path)

    def write(
        self, image: npt.NDArray[np.uint8], *, index: int | None = None, name: str | None = None
    ) -> None:
        """Append one frame.

        Parameters
        ----------
        image
            BGR or gray ``uint8`` image.
        index, name
            Unused (frames are appended in order); accepted so image writers
            are interchangeable.
        """
        if self._closed:
            raise OutputError(f"{self.path}: the video was already closed")
        frame = _bgr(image)
        if self._writer is None:
            h, w = frame.shape[:2]
            self._writer = self._open_writer(w, h)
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
        if not self._existed:
            self.created.add(self.path)

    def discard(self) -> None:
        """Drop the video (after a failed run): remove what this writer created."""
        self._closed = True
        if self._writer is not None:
            self._writer.release()
            self._writer = None
        with contextlib.suppress(OSError):
            self.partial_path.unlink()
        self.created.remove()


def video_codec_for(path: str | os.PathLike[str], codec: VideoCodec = DEFAULT_VIDEO_CODEC) -> str:
    """The codec a video at ``path`` is written with: ``"h264"`` or an OpenCV FourCC.

    Parameters
    ----------
    path
        The video file; its extension is one of :data:`VIDEO_WRITER_CODECS`.
    codec
        ``"auto"``: ``"h264"`` if imageio-ffmpeg is installed and the
        extension is an H.264 container (``.mp4``, ``.m4v``, ``.mov``,
        ``.mkv``), else OpenCV's codec of the extension (``mp4v``; ``MJPG``
        for ``.avi``). ``"h264"`` and ``"mp4v"`` are taken as asked.

    Returns
    -------
    str
        ``"h264"``, ``"mp4v"`` or ``"MJPG"``.

    Raises
    ------
    ConfigError
        If ``codec`` is unknown, or ``"h264"`` is asked for a container that
        does not hold it here (``.avi``).
    MissingDependencyError
        If ``"h264"`` is asked and imageio-ffmpeg is not installed.
    """
    from pipetrack.io import h264

    _checks.choice("video_codec", codec, VIDEO_CODECS)
    suffix = Path(path).suffix.lower()
    if codec == "mp4v":
        return "mp4v"
    if codec == "h264":
        if suffix not in h264.H264_CONTAINERS:
            raise ConfigError(
                f"{path}: H.264 video goes into one of "
                f"{', '.join(sorted(h264.H264_CONTAINERS))}, got {suffix!r}"
            )
        h264.import_imageio_ffmpeg()  # MissingDependencyError naming pipetrack[video]
        return "h264"
    if suffix in h264.H264_CONTAINERS:
        try:
            h264.import_imageio_ffmpeg()
        except ImportError:
            pass  # no pipetrack[video]: OpenCV's codec
        else:
            return "h264"
    return VIDEO_WRITER_CODECS.get(suffix, "mp4v")


def open_video_writer(
    path: str | os.PathLike[str], *, fps: float, codec: VideoCodec = DEFAULT_VIDEO_CODEC
) -> VideoFileWriter | H264VideoWriter:
    """A video writer for ``path`` with the codec :func:`video_codec_for` picks.

    Parameters
    ----------
    path
        The video file (an extension of :data:`VIDEO_WRITER_CODECS`).
    fps
        Frame rate of the video.
    codec
        ``"auto"``, ``"h264"`` or ``"mp4v"`` (:data:`VideoCodec`).

    Returns
    -------
    VideoFileWriter or H264VideoWriter

    Raises
    ------
    ConfigError, MissingDependencyError, OutputError
        As :func:`video_codec_for` and the writers raise them.
    """
    chosen = video_codec_for(path, codec)
    if chosen == "h264":
        from pipetrack.io.h264 import H264VideoWriter

        return H264VideoWriter(path, fps=fps)
    return VideoFileWriter(path, fps=fps, fourcc=chosen)


def open_image_writer(
    target: str | os.PathLike[str],
    *,
    fps: float,
    frame_count: int | None = None,
    video_codec: VideoCodec = DEFAULT_VIDEO_CODEC,
) -> ImageFolderWriter | ImageFileWriter | VideoFileWriter | H264VideoWriter:
    """A writer for annotated frames, chosen by the target's name.

    Parameters
    ----------
    target
        ``out.mp4``, ``out.avi``, ... for a video; ``out.png``, ``out.jpg``,
        ... for a single image; a folder (existing, or a name without an
        image or video extension) for one image per frame.
    fps
        Frame rate of a video.
    frame_count
        How many frames will be written, if known. A single image file holds
        one, so it is refused unless ``frame_count`` is 1.
    video_codec
        The codec of a video (:func:`video_codec_for`): ``"auto"`` (H.264
        when ``pipetrack[video]`` is installed, else mp4v), ``"h264"`` or
        ``"mp4v"``. Unused for images.

    Returns
    -------
    ImageFolderWriter, ImageFileWriter, VideoFileWriter or H264VideoWriter

    Raises
    ------
    ConfigError
        If the target names a video format OpenCV does not write here, or a
        single image file for more than one frame (or an unknown number).
    MissingDependencyError
        If ``video_codec="h264"`` and imageio-ffmpeg is not installed.
    """
    _checks.choice("video_codec", video_codec, VIDEO_CODECS)
    path = Path(target)
    suffix = path.suffix.lower()
    if suffix in VIDEO_WRITER_CODECS:
        return open_video_writer(path, fps=fps, codec=video_codec)
    if suffix in IMAGE_EXTENSIONS and not path.is_dir():
        if frame_count != 1:
            count = "an unknown number of" if frame_count is None else f"{frame_count}"
            raise ConfigError(
                f"{path}: a single image file holds one annotated frame, but {count} "
                "frames will be written: give a folder or a video file (.mp4, .avi), or "
                "analyse one frame only (max_frames=1, --max-frames 1)"
            )
        return ImageFileWriter(path)
    if suffix in VIDEO_EXTENSIONS:
        raise ConfigError(
            f"{path}: annotated output must be a folder, an image or a video file with one "
            f"of {', '.join(sorted(VIDEO_WRITER_CODECS))} (the containers written here)"
        )
    return ImageFolderWriter(path)

"""H.264 video through the ffmpeg that ``imageio-ffmpeg`` ships (the ``[video]`` extra).

OpenCV's pip wheels have no H.264 encoder (for licensing reasons), and their
MPEG-4 part 2 (``mp4v``) encoder runs single-threaded on the caller's core
at about 23 ms per 1080p frame. :class:`H264VideoWriter` instead pipes raw
frames into a separate ffmpeg process (``libx264``), which encodes on its
own threads while the analysis goes on: writing to the pipe releases the
GIL, and the encoder is another process. See ``docs/analyze.md``
(Video codecs) for the measurements behind :data:`H264_PRESET` and
:data:`H264_QP`.

Frames are converted to I420 (YUV 4:2:0, BT.601 limited range, as OpenCV
converts and as ffmpeg decodes untagged video) here, with OpenCV, and sent
as ``-f rawvideo -pix_fmt yuv420p``: half the bytes of BGR through the pipe
and no conversion in ffmpeg, which measured 40 % less encoder CPU.
"""

from __future__ import annotations

import contextlib
import math
import os
import subprocess
import tempfile
from pathlib import Path
from types import ModuleType
from typing import IO

import cv2
import numpy as np
import numpy.typing as npt

from pipetrack.errors import ConfigError, MissingDependencyError
from pipetrack.io.closing import Closing
from pipetrack.io.writers import CreatedPaths, OutputError, _bgr, _fit

__all__ = [
    "H264_CONTAINERS",
    "H264_PRESET",
    "H264_QP",
    "H264VideoWriter",
    "ffmpeg_executable",
    "import_imageio_ffmpeg",
]

#: Containers the H.264 writer fills (ffmpeg picks the muxer by the extension).
H264_CONTAINERS: frozenset[str] = frozenset({".mp4", ".m4v", ".mov", ".mkv"})

#: libx264 preset: ``ultrafast`` (measured: ``superfast`` costs 2-3 x its encoder CPU
#: on 1080p frames, see docs/analyze.md).
H264_PRESET = "ultrafast"

#: libx264 constant quantiser of the P frames (0 lossless .. 51; I frames get a
#: lower one). Measured against CRF 28 on annotated 1080p frames: a third less
#: encoder CPU, 20 % fewer bytes, 0.2 dB less PSNR (docs/analyze.md).
H264_QP = 31


def import_imageio_ffmpeg() -> ModuleType:
    """``imageio_ffmpeg``, or a :class:`MissingDependencyError` naming the extra.

    Returns
    -------
    module
        The ``imageio_ffmpeg`` module.

    Raises
    ------
    MissingDependencyError
        If it is not installed.
    """
    try:
        import imageio_ffmpeg
    except ImportError as exc:
        raise MissingDependencyError(
            "H.264 video needs imageio-ffmpeg: install pipetrack[video] "
            "(pip install 'pipetrack[video]'), or choose the mp4v codec"
        ) from exc
    module: ModuleType = imageio_ffmpeg
    return module


def ffmpeg_executable() -> str:
    """The path of imageio-ffmpeg's ffmpeg (or of ``IMAGEIO_FFMPEG_EXE``, if set).

    Returns
    -------
    str
        An executable ffmpeg.

    Raises
    ------
    MissingDependencyError
        If imageio-ffmpeg is not installed.
    OutputError
        If it finds no ffmpeg binary.
    """
    module = import_imageio_ffmpeg()
    try:
        return str(module.get_ffmpeg_exe())
    except RuntimeError as exc:  # imageio-ffmpeg found no binary for this platform
        raise OutputError(f"imageio-ffmpeg: {exc}") from None


def _last_line(log: IO[bytes]) -> str:
    """The last non-empty line ffmpeg wrote to its log (``""`` if none)."""
    log.flush()
    log.seek(0)
    lines = [ln.strip() for ln in log.read().decode("utf-8", "replace").splitlines()]
    lines = [ln for ln in lines if ln]
    return lines[-1] if lines else ""


class H264VideoWriter(Closing):
    """Write images as an H.264 video (``.mp4``, ``.m4v``, ``.mov``, ``.mkv``) with ffmpeg.

    Like :class:`~pipetrack.io.VideoFileWriter`: the video gets the first
    frame's size (later frames of another size are resized to it), is written
    under a temporary name next to the target and moved into place by
    :meth:`close`. The ffmpeg process starts at the first frame, in its own
    process group, so a Ctrl-C at the terminal reaches only pipetrack, which
    then closes the video with every frame written; if pipetrack itself
    dies, ffmpeg reads the end of its input and still finalises the
    temporary file.

    Parameters
    ----------
    path
        The video file to write.
    fps
        Frame rate of the video (use the source's).
    qp
        libx264's constant quantiser, 0 (lossless) to 51.
    preset
        libx264's speed preset (``ultrafast`` ... ``veryslow``).

    Raises
    ------
    MissingDependencyError
        If imageio-ffmpeg (``pipetrack[video]``) is not installed.
    ConfigError
        If the extension is not one of :data:`H264_CONTAINERS`, or ``fps``
        or ``qp`` is out of range.
    OutputError
        If the folder cannot be created or the file cannot be written there.

    Notes
    -----
    4:2:0 video needs an even width and height: a frame of odd size is
    padded by repeating its last row or column, so the video is one pixel
    taller or wider than the frames (``video_size``), never scaled.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        fps: float,
        qp: int = H264_QP,
        preset: str = H264_PRESET,
    ) -> None:
        self.path = Path(path)
        suffix = self.path.suffix.lower()
        if suffix not in H264_CONTAINERS:
            raise ConfigError(
                f"{self.path}: H.264 video goes into one of "
                f"{', '.join(sorted(H264_CONTAINERS))}, got {suffix!r}"
            )
        if not (math.isfinite(fps) and fps > 0):
            raise ConfigError(f"fps: expected a positive frame rate, got {fps!r}")
        if not (isinstance(qp, int) and 0 <= qp <= 51):
            raise ConfigError(f"qp: expected an integer from 0 to 51, got {qp!r}")
        self.executable = ffmpeg_executable()
        self.fps = float(fps)
        self.qp = qp
        self.preset = preset
        if self.path.is_dir():
            raise OutputError(f"{self.path}: is a folder, expected a video file to write")
        self.created = CreatedPaths()
        self._existed = self.path.exists()
        self.partial_path = self.path.with_name(f".{self.path.stem}.partial{suffix}")
        self._process: subprocess.Popen[bytes] | None = None
        self._log: IO[bytes] | None = None
        self.frame_size: tuple[int, int] | None = None
        self.video_size: tuple[int, int] | None = None
        self._yuv: npt.NDArray[np.uint8] | None = None  # the I420 buffer, reused per frame
        self.count = 0
        self._closed = False
        self.created.make_parents(self.path)
        try:
            self.partial_path.touch()
            self.partial_path.unlink()
        except OSError as exc:
            self.created.remove()
            raise OutputError(f"{self.path}: cannot be written ({exc.strerror or exc})") from None

    @property
    def name(self) -> str:
        """The video file written."""
        return str(self.path)

    @property
    def process_id(self) -> int | None:
        """ffmpeg's process id from the first frame on (``None`` before, and after discard)."""
        return None if self._process is None else self._process.pid

    def _command(self, width: int, height: int) -> list[str]:
        return [
            self.executable,
            "-hide_banner",
            "-loglevel",
            "error",
            "-y",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "yuv420p",
            "-s",
            f"{width}x{height}",
            "-r",
            repr(self.fps),
            "-i",
            "-",
            "-an",
            "-c:v",
            "libx264",
            "-preset",
            self.preset,
            "-qp",
            str(self.qp),
            "-pix_fmt",
            "yuv420p",
            # what OpenCV's BGR -> I420 conversion computes: BT.601, limited range
            "-colorspace",
            "smpte170m",
            "-color_range",
            "tv",
            str(self.partial_path),
        ]

    def _start(self, width: int, height: int) -> subprocess.Popen[bytes]:
        self._log = tempfile.TemporaryFile()  # noqa: SIM115  # open while ffmpeg runs
        try:
            return subprocess.Popen(
                self._command(width, height),
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=self._log,
                process_group=0,  # a terminal's Ctrl-C is pipetrack's to handle
            )
        except OSError as exc:
            raise OutputError(
                f"{self.path}: cannot start ffmpeg {self.executable} ({exc.strerror or exc})"
            ) from None

    def _failure(self, what: str) -> OutputError:
        """The one-line error of an ffmpeg that failed (its exit code, its last log line)."""
        process = self._process
        code = None if process is None else process.wait()
        said = "" if self._log is None else _last_line(self._log)
        detail = f": {said}" if said else ""
        return OutputError(f"{self.path}: ffmpeg {what} (exit code {code}){detail}")

    def _i420(self, image: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
        """The frame, fitted to the video's size, padded to even and as I420 bytes."""
        assert self.frame_size is not None
        assert self.video_size is not None
        frame = _fit(_bgr(image), self.frame_size)
        pad_rows = self.video_size[0] - self.frame_size[0]
        pad_cols = self.video_size[1] - self.frame_size[1]
        if pad_rows or pad_cols:
            frame = np.asarray(
                cv2.copyMakeBorder(frame, 0, pad_rows, 0, pad_cols, cv2.BORDER_REPLICATE),
                dtype=np.uint8,
            )
        rows, cols = self.video_size
        if self._yuv is None:  # one buffer: the pipe has taken its bytes when write() returns
            self._yuv = np.empty((rows * 3 // 2, cols), np.uint8)
        return np.asarray(cv2.cvtColor(frame, cv2.COLOR_BGR2YUV_I420, dst=self._yuv))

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

        Raises
        ------
        OutputError
            If the video was closed, or ffmpeg ended (its last message is given).
        """
        if self._closed:
            raise OutputError(f"{self.path}: the video was already closed")
        if self._process is None:
            h, w = int(image.shape[0]), int(image.shape[1])
            self.frame_size = (h, w)
            self.video_size = (h + h % 2, w + w % 2)
            self._process = self._start(self.video_size[1], self.video_size[0])
        data = self._i420(image)
        stdin = self._process.stdin
        assert stdin is not None
        try:
            stdin.write(data.data)  # contiguous, as cv2.cvtColor returns it
        except OSError:  # BrokenPipeError: ffmpeg ended
            self._closed = True  # nothing to finalise; discard() removes what is left
            with contextlib.suppress(OSError):
                stdin.close()
            error = self._failure("stopped taking frames")
            self._close_log()
            raise error from None
        self.count += 1

    def close(self) -> None:
        """Finish the video (ffmpeg finalises the container) and move it to its path.

        Idempotent.

        Raises
        ------
        OutputError
            If ffmpeg failed or the video cannot be moved into place.
        """
        if self._closed:
            return
        self._closed = True
        process = self._process
        if process is None:
            return
        try:
            assert process.stdin is not None
            with contextlib.suppress(OSError):  # ffmpeg already gone: its exit code says why
                process.stdin.close()
            if process.wait() != 0:
                raise self._failure("failed")
            try:
                os.replace(self.partial_path, self.path)
            except OSError as exc:
                raise OutputError(
                    f"{self.path}: cannot be written ({exc.strerror or exc})"
                ) from None
        finally:
            self._close_log()
        if not self._existed:
            self.created.add(self.path)

    def _close_log(self) -> None:
        if self._log is not None:
            self._log.close()
            self._log = None

    def discard(self) -> None:
        """Drop the video (after a failed run): stop ffmpeg, remove what this writer created."""
        self._closed = True
        process, self._process = self._process, None
        if process is not None:
            process.kill()
            with contextlib.suppress(OSError):
                if process.stdin is not None:
                    process.stdin.close()
            process.wait()
        self._close_log()
        with contextlib.suppress(OSError):
            self.partial_path.unlink()
        self.created.remove()

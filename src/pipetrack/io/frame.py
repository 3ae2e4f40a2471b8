"""The unit every frame source yields: :class:`Frame`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["Frame"]


@dataclass(frozen=True, slots=True, eq=False)
class Frame:
    """One frame read from a source, or the record that it could not be read.

    Attributes
    ----------
    index
        0-based position of the frame in the source (a frame that failed to
        decode keeps its place, so indices have no gaps).
    timestamp_s
        Time of the frame in seconds: from the container where there is one
        (``CAP_PROP_POS_MSEC``), else ``index / fps``, else (live sources) the
        wall-clock time since the source was opened.
    image
        The decoded image (BGR ``uint8``, ``(H, W, 3)``; gray ``(H, W)`` from
        a video decoded to luma, see :class:`~pipetrack.io.VideoFileSource`),
        or ``None`` when the frame could not be read.
    error
        Why the frame could not be read, or ``None``.
    name
        The file the frame came from (image sources), else ``None``.
    capture_s
        ``time.perf_counter()`` when the read returned: the start of the
        capture-to-decision latency.
    decode_ms
        Time the source spent reading and decoding this frame, in milliseconds.
    """

    index: int
    timestamp_s: float
    image: npt.NDArray[np.uint8] | None
    error: str | None = None
    name: str | None = None
    capture_s: float = 0.0
    decode_ms: float = 0.0

    @property
    def ok(self) -> bool:
        """Whether the frame carries an image."""
        return self.image is not None

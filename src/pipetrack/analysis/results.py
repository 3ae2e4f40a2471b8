"""Per-frame results of an analysis run and their annotated images."""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np
import numpy.typing as npt

from pipetrack.analysis.records import FrameRecord, Status
from pipetrack.io.frame import Frame
from pipetrack.vision.image import checked_out

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from pipetrack.steering import Decision
    from pipetrack.vision import Perception

__all__ = ["FrameResult", "error_image", "make_record"]

Image = npt.NDArray[np.uint8]


def _round(value: float | None, digits: int) -> float | None:
    if value is None:
        return None
    f = float(value)
    return round(f, digits) if math.isfinite(f) else None


def _end_points(value: object) -> tuple[tuple[float, float], tuple[float, float]] | None:
    if value is None:
        return None
    near, far = np.asarray(value, dtype=np.float64).reshape(2, 2)
    return (
        (round(float(near[0]), 2), round(float(near[1]), 2)),
        (round(float(far[0]), 2), round(float(far[1]), 2)),
    )


def make_record(
    frame: Frame,
    *,
    perception: Perception | None = None,
    decision: Decision | None = None,
    error: str | None = None,
    timings_ms: Mapping[str, float] | None = None,
    dropped_before: int = 0,
) -> FrameRecord:
    """Build the :class:`FrameRecord` of one frame.

    Parameters
    ----------
    frame
        The frame.
    perception, decision
        Perception's and the controller's results; both ``None`` for an
        error record.
    error
        The error message of a frame that could not be read or analysed
        (defaults to ``frame.error``).
    timings_ms
        Stage timings in milliseconds (rounded to 1 microsecond here).
    dropped_before
        Stale frames dropped before this one (real-time mode).

    Returns
    -------
    FrameRecord
        Values rounded: features 6 decimals, set points 4, timestamps 6,
        end points 2 (pixels), direction 3 (degrees).
    """
    timings = {k: round(float(v), 3) for k, v in (timings_ms or {}).items() if math.isfinite(v)}
    timestamp = _round(frame.timestamp_s, 6) or 0.0
    if perception is None or decision is None:
        return FrameRecord(
            index=frame.index,
            timestamp_s=timestamp,
            status="error",
            error=error or frame.error or "frame could not be analysed",
            name=frame.name,
            dropped_before=dropped_before,
            timings_ms=timings,
        )
    features = np.asarray(perception.features, dtype=np.float64)
    band = perception.band
    status: Status = perception.status
    return FrameRecord(
        index=frame.index,
        timestamp_s=timestamp,
        status=status,
        reason=str(perception.reason) or None,
        name=frame.name,
        band=(int(band[0]), int(band[1])),
        polarity=str(perception.polarity),
        features=tuple(map(tuple, np.round(features, 6).tolist())),
        visible=tuple(np.asarray(perception.visible, dtype=bool).tolist()),
        set_points=tuple(np.round(np.asarray(decision.set_points, dtype=np.float64), 4).tolist()),
        set_point=round(float(decision.set_point), 4),
        mode=str(decision.mode),
        end_points=_end_points(perception.end_points),
        direction_deg=_round(perception.direction_deg, 3),
        dropped_before=dropped_before,
        timings_ms=timings,
    )


def error_image(size_hw: tuple[int, int], message: str, *, index: int | None = None) -> Image:
    """A dark placeholder image saying why a frame is missing.

    Parameters
    ----------
    size_hw
        ``(height, width)`` of the placeholder (the source's frame size).
    message
        The error, wrapped over several lines.
    index
        The frame index to show, if any.

    Returns
    -------
    numpy.ndarray
        BGR ``uint8`` image.
    """
    h, w = size_hw
    image = np.full((h, w, 3), 40, dtype=np.uint8)
    scale = max(0.35, min(1.0, w / 900))
    thickness = 1 if scale < 0.7 else 2
    title = "ERROR" if index is None else f"frame {index}: ERROR"
    lines = [title]
    words = message.split()
    per_line = max(10, int(w / (11 * scale)))
    current = ""
    for word in words:
        if current and len(current) + 1 + len(word) > per_line:
            lines.append(current)
            current = word
        else:
            current = f"{current} {word}".strip()
    if current:
        lines.append(current)
    step = int(30 * scale) + 6
    for k, line in enumerate(lines[: max(1, (h - 20) // step)]):
        color = (60, 60, 255) if k == 0 else (220, 220, 220)
        org = (10, 20 + step * (k + 1) - step // 2)
        cv2.putText(
            image, line, org, cv2.FONT_HERSHEY_SIMPLEX, scale, color, thickness, cv2.LINE_AA
        )
    return image


@dataclass(frozen=True, slots=True, eq=False)
class FrameResult:
    """What :func:`pipetrack.analysis.analyze` yields for each frame.

    Attributes
    ----------
    frame
        The frame as read (its ``image`` is ``None`` for unreadable frames).
    record
        The plain record written to JSON Lines / CSV.
    perception
        Perception's result, or ``None`` for an error frame.
    decision
        The steering controller's decision, or ``None`` for an error frame.
    """

    frame: Frame
    record: FrameRecord
    perception: Perception | None = None
    decision: Decision | None = None

    @property
    def index(self) -> int:
        """Frame index in the source."""
        return self.record.index

    @property
    def timestamp_s(self) -> float:
        """Frame time in seconds."""
        return self.record.timestamp_s

    @property
    def status(self) -> Status:
        """``"found"``, ``"lost"``, ``"low_confidence"`` or ``"error"``."""
        return self.record.status

    @property
    def ok(self) -> bool:
        """Whether the frame was analysed."""
        return self.record.ok

    @property
    def error(self) -> str | None:
        """Why the frame could not be analysed, else ``None``."""
        return self.record.error

    @property
    def set_point(self) -> float | None:
        """The set point to apply now (``None`` for an error frame)."""
        return self.record.set_point

    @property
    def set_points(self) -> tuple[float, ...] | None:
        """The 5 set points, bottom segment first (``None`` for an error frame)."""
        return self.record.set_points

    def to_dict(self) -> dict[str, object]:
        """The record as a JSON-ready dict (see :class:`FrameRecord`)."""
        return self.record.to_dict()

    def annotate(self, *, size_hw: tuple[int, int] | None = None) -> Image:
        """Deprecated name of :meth:`overlay` (the name :class:`pipetrack.vision.Perception` uses).

        Parameters
        ----------
        size_hw
            See :meth:`overlay`.

        Returns
        -------
        numpy.ndarray
        """
        warnings.warn(
            "FrameResult.annotate() is deprecated; use FrameResult.overlay()",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.overlay(size_hw=size_hw)

    def plot(self, *, ax: Any = None) -> Figure:
        """The :meth:`overlay` in a figure (:func:`pipetrack.plots.analysis.plot_image`).

        Parameters
        ----------
        ax
            Axes to draw on; ``None`` makes a new figure.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from pipetrack.plots.analysis import plot_image

        return plot_image(self.overlay(), title=f"frame {self.index}: {self.status}", ax=ax)

    def overlay(
        self, *, size_hw: tuple[int, int] | None = None, out: Image | None = None
    ) -> Image:
        """The frame with perception's overlay, set-point arrows and a caption.

        Parameters
        ----------
        size_hw
            Size of the placeholder drawn for an error frame (default: the
            frame's own size, else ``out``'s, else 480 x 640).
        out
            A C-contiguous BGR ``uint8`` ``(H, W, 3)`` array of the picture's
            size to draw in, as NumPy's ``out`` (a writer of many frames
            reuses one); ``None`` draws on a new array.

        Returns
        -------
        numpy.ndarray
            BGR ``uint8`` image the size of the input frame (``out`` when given).

        Raises
        ------
        ImageError
            If ``out`` is not a writable C-contiguous uint8 array of the
            picture's size with 3 channels.
        """
        if self.perception is None or self.decision is None or self.frame.image is None:
            if self.frame.image is not None:
                size_hw = (int(self.frame.image.shape[0]), int(self.frame.image.shape[1]))
            elif size_hw is None and out is not None:
                size_hw = (int(out.shape[0]), int(out.shape[1]))
            placeholder = error_image(
                size_hw or (480, 640), self.error or "frame missing", index=self.index
            )
            if out is None:
                return placeholder
            np.copyto(checked_out(out, placeholder.shape[:2]), placeholder)
            return out
        image = np.asarray(
            self.perception.overlay(
                self.frame.image,
                set_points=[float(v) for v in self.decision.set_points],
                out=out,
            ),
            dtype=np.uint8,
        )
        caption = (
            f"#{self.index}  t={self.timestamp_s:.2f}s  set={self.decision.set_point:.1f}  "
            f"{self.decision.mode}"
        )
        h, w = image.shape[:2]
        scale = max(0.35, min(0.8, w / 1200))
        font = cv2.FONT_HERSHEY_SIMPLEX
        (text_w, text_h), base = cv2.getTextSize(caption, font, scale, 1)
        top = max(0, h - text_h - base - 8)
        box = image[top:h, 0 : min(w, text_w + 12)]
        box[...] = (box * 0.35).astype(np.uint8)  # darken behind the caption
        cv2.putText(
            image, caption, (6, h - base - 4), font, scale, (255, 255, 255), 1, cv2.LINE_AA
        )
        return image

"""The overlay drawing as it was before issue 24, kept as the reference of its test.

A verbatim copy of ``draw_overlay`` (and its helpers) from
``src/pipetrack/vision/overlay.py`` at commit 22a11a0, where the pipe's tint
was blended over the whole frame (``cv2.addWeighted`` of the frame and a
frame-sized tint, then ``canvas[mask] = blended[mask]``), with one change:
the colour order is read from ``perception.options.input`` since the options
were grouped (issue 20). Issue 24 blends
only inside the mask's bounding box; ``test_vision_overlay_identical.py``
checks that every pixel stays the same. Not part of the package.
"""

# ruff: noqa
# mypy: ignore-errors
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import cv2
import numpy as np

from pipetrack.errors import ConfigError, ImageError
from pipetrack.vision.image import validate_image

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.vision.perceive import Perception

__all__ = ["reference_draw_overlay"]

#: Colour laid on the pipeline pixels (BGR).
PIPE_TINT_BGR = (0, 170, 255)
_GRID_BGR = (255, 255, 255)
_HALF_BGR = (170, 170, 170)
_TEXT_BGR = (255, 255, 255)
_AXIS_BGR = (255, 255, 0)
_ARROW_BGR = (60, 255, 60)
_STATUS_BGR = {"found": (80, 255, 80), "low_confidence": (0, 215, 255), "lost": (60, 60, 255)}


def to_bgr8(image: np.ndarray, *, color_order: str = "bgr") -> np.ndarray:
    """An accepted image as BGR uint8 for drawing (same fixed mappings as ``to_gray``).

    Parameters
    ----------
    image
        Any image :func:`~pipetrack.vision.image.validate_image` accepts.
    color_order
        ``"bgr"`` or ``"rgb"``.

    Returns
    -------
    numpy.ndarray
        A new (H, W, 3) uint8 array.
    """
    arr = validate_image(image)
    if arr.dtype == np.uint16:
        arr = np.rint(arr.astype(np.float32) / np.float32(257.0)).astype(np.uint8)
    elif arr.dtype.kind == "f":
        arr = np.rint(arr.astype(np.float32) * np.float32(255.0)).astype(np.uint8)
    if arr.ndim == 2 or arr.shape[2] == 1:
        return cv2.cvtColor(np.ascontiguousarray(arr.reshape(arr.shape[:2])), cv2.COLOR_GRAY2BGR)
    if arr.shape[2] == 4:
        code = cv2.COLOR_BGRA2BGR if color_order == "bgr" else cv2.COLOR_RGBA2BGR
        return cv2.cvtColor(np.ascontiguousarray(arr), code)
    if color_order == "rgb":
        return cv2.cvtColor(np.ascontiguousarray(arr), cv2.COLOR_RGB2BGR)
    return np.array(arr, dtype=np.uint8, copy=True)


def _put(
    img: np.ndarray,
    text: str,
    org: tuple[int, int],
    scale: float,
    colour: tuple[int, ...],
    thick: int,
) -> None:
    """Text on a filled black box (``org`` is the bottom-left of the text)."""
    (w, h), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, thick)
    x, y = org
    cv2.rectangle(img, (x - 2, y - h - 2), (x + w + 2, y + base), (0, 0, 0), -1)
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, colour, thick, cv2.LINE_AA)


def reference_draw_overlay(
    perception: Perception,
    image: np.ndarray | None = None,
    *,
    set_points: Sequence[float] | np.ndarray | None = None,
) -> np.ndarray:
    """Draw ``perception`` on ``image`` (or on its mask when ``image`` is ``None``).

    Parameters
    ----------
    perception
        The result of :func:`~pipetrack.vision.perceive`.
    image
        The perceived frame, of shape ``perception.image_shape`` (any accepted
        dtype and channel count; colour order from the perception's options).
        ``None`` draws on the mask: pipe light gray on black.
    set_points
        One value per segment in [0, 180], bottom segment first, drawn as
        arrows from the segment's centre: 90 points straight up, 0 full left,
        180 full right.

    Returns
    -------
    numpy.ndarray
        A new BGR uint8 (H, W, 3) image.

    Raises
    ------
    ImageError
        If ``image`` does not have the perceived frame's size.
    ConfigError
        If ``set_points`` does not hold one finite value in [0, 180] per
        segment.
    """
    rows, cols = perception.image_shape
    mask = perception.mask
    if image is None:
        canvas = np.zeros((rows, cols, 3), np.uint8)
        canvas[mask] = (200, 200, 200)
    else:
        canvas = to_bgr8(image, color_order=perception.options.input.color_order)
        if canvas.shape[:2] != (rows, cols):
            raise ImageError(
                f"image: shape {canvas.shape[:2]} differs from the perceived frame {(rows, cols)}"
            )
    n = perception.features.shape[0]
    points: np.ndarray | None = None
    if set_points is not None:
        points = np.asarray(set_points, dtype=np.float64).ravel()
        if (
            points.size != n
            or not np.all(np.isfinite(points))
            or np.any((points < 0) | (points > 180))
        ):
            raise ConfigError(
                f"set_points: expected {n} finite values in [0, 180], got {set_points!r}"
            )

    # Pipeline tint: constant colour added where the mask is (Fig. 3).
    tint = np.empty_like(canvas)
    tint[:] = PIPE_TINT_BGR
    blended = cv2.addWeighted(canvas, 0.5, tint, 0.5, 0.0)
    canvas[mask] = blended[mask]

    r0, r1, c0, c1 = perception.picture
    width = c1 - c0
    thick = max(1, round(cols / 640))
    font = 0.4 * cols / 640
    centre_col = c0 + width // 2
    if (r0, r1, c0, c1) != (0, rows, 0, cols):
        cv2.rectangle(canvas, (c0, r0), (c1 - 1, r1 - 1), (0, 0, 255), thick)
    edges = perception.segment_edges
    for j, edge in enumerate(edges):
        y = round(min(edge, rows - 1))
        colour = _GRID_BGR if j % 2 == 0 else _HALF_BGR
        cv2.line(canvas, (c0, y), (c1 - 1, y), colour, thick if j % 2 == 0 else 1)
    cv2.line(canvas, (centre_col, r0), (centre_col, r1 - 1), _GRID_BGR, thick)

    feats = perception.features
    for k in range(n):
        bottom, middle, top = edges[2 * k], edges[2 * k + 1], edges[2 * k + 2]
        # labels at the bottom-left of their cells, clear of the status banner
        cells = (
            (feats[k, 0], c0, middle),  # x1 upper-left
            (feats[k, 1], centre_col, middle),  # x2 upper-right
            (feats[k, 2], c0, bottom),  # x3 lower-left
            (feats[k, 3], centre_col, bottom),  # x4 lower-right
        )
        for idx, (value, x, y) in enumerate(cells, start=1):
            org = (int(x) + 5, min(round(y), rows) - 5)
            _put(canvas, f"x{idx} {value:.2f}", org, font, _TEXT_BGR, 1)
        for value, y_lo, y_hi, label in (
            (feats[k, 4], top, middle, "x5"),
            (feats[k, 5], middle, bottom, "x6"),
        ):
            x = round(c0 + value * width)
            y = round((y_lo + y_hi) / 2)
            cv2.drawMarker(
                canvas,
                (x, y),
                _AXIS_BGR,
                cv2.MARKER_TRIANGLE_UP,
                max(6, int(12 * font / 0.4)),
                thick,
            )
            _put(canvas, f"{label} {value:.2f}", (x + 6, y + 4), font, _AXIS_BGR, 1)
        if points is not None:
            length = 0.8 * (bottom - top)
            angle = math.radians(points[k] - 90.0)
            start = (centre_col, round(bottom - 0.1 * (bottom - top)))
            end = (
                round(start[0] + length * math.sin(angle)),
                round(start[1] - length * math.cos(angle)),
            )
            cv2.arrowedLine(canvas, start, end, _ARROW_BGR, thick + 1, cv2.LINE_AA, tipLength=0.25)

    if perception.end_points is not None:
        near, far = perception.end_points
        p_near = (round(near[1]), round(near[0]))
        p_far = (round(far[1]), round(far[0]))
        cv2.line(canvas, p_near, p_far, _AXIS_BGR, thick, cv2.LINE_AA)
        cv2.circle(canvas, p_near, 4 * thick, _AXIS_BGR, -1, cv2.LINE_AA)
        cv2.circle(canvas, p_far, 4 * thick, _AXIS_BGR, thick, cv2.LINE_AA)

    t1, t2 = perception.band
    direction = "-" if perception.direction_deg is None else f"{perception.direction_deg:+.1f} deg"
    status = perception.status
    line1 = (
        f"{status} | {perception.polarity} pipe | band ({t1}, {t2}] {perception.band_on} | "
        f"dir {direction} | {perception.timings_ms['total']:.2f} ms"
    )
    line_px = int(18 * font / 0.4)
    _put(canvas, line1, (c0 + 4, r0 + line_px), font, _STATUS_BGR[status], 1)
    if perception.reason:
        _put(canvas, perception.reason, (c0 + 4, r0 + 2 * line_px), font, _TEXT_BGR, 1)
    return canvas

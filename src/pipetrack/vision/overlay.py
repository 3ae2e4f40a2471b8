"""Draw a :class:`~pipetrack.vision.Perception` on its frame (OpenCV drawing only).

The picture follows the paper's Figs. 2-4: the segment grid (5 segments,
bottom to top, each split into upper and lower halves and left and right
quarters), the pipeline tinted with a constant colour (the paper's "mask ...
image addition"), the per-sub-segment areas x1..x4 written in their cells,
the positions x5 and x6 as ticks on their half's middle row, the fitted axis
with its near and far end points, the status line, and optionally the set
points as arrows (90 = straight up, 0 = full left, 180 = full right).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import TYPE_CHECKING, NamedTuple

import cv2
import numpy as np

from pipetrack.errors import ConfigError, ImageError
from pipetrack.vision.image import checked_out, validate_image

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.vision.perceive import Perception

__all__ = ["PIPE_TINT_BGR", "draw_overlay", "to_bgr8"]

#: Colour laid on the pipeline pixels (BGR).
PIPE_TINT_BGR = (0, 170, 255)
_GRID_BGR = (255, 255, 255)
_HALF_BGR = (170, 170, 170)
_TEXT_BGR = (255, 255, 255)
_AXIS_BGR = (255, 255, 0)
_ARROW_BGR = (60, 255, 60)
_STATUS_BGR = {"found": (80, 255, 80), "low_confidence": (0, 215, 255), "lost": (60, 60, 255)}


def to_bgr8(
    image: np.ndarray, *, color_order: str = "bgr", out: np.ndarray | None = None
) -> np.ndarray:
    """An accepted image as BGR uint8 for drawing (same fixed mappings as ``to_gray``).

    Parameters
    ----------
    image
        Any image :func:`~pipetrack.vision.image.validate_image` accepts.
    color_order
        ``"bgr"`` or ``"rgb"``.
    out
        A writable C-contiguous uint8 ``(H, W, 3)`` array of the image's size
        to write into (checked by the caller); ``None``: a new array.

    Returns
    -------
    numpy.ndarray
        The (H, W, 3) uint8 array: ``out`` when given, else a new one.
    """
    arr = validate_image(image)
    if arr.dtype == np.uint16:
        arr = np.rint(arr.astype(np.float32) / np.float32(257.0)).astype(np.uint8)
    elif arr.dtype.kind == "f":
        arr = np.rint(arr.astype(np.float32) * np.float32(255.0)).astype(np.uint8)
    if arr.ndim == 2 or arr.shape[2] == 1:
        gray = np.ascontiguousarray(arr.reshape(arr.shape[:2]))
        return np.asarray(cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR, dst=out))
    if arr.shape[2] == 4:
        code = cv2.COLOR_BGRA2BGR if color_order == "bgr" else cv2.COLOR_RGBA2BGR
        return np.asarray(cv2.cvtColor(np.ascontiguousarray(arr), code, dst=out))
    if color_order == "rgb":
        return np.asarray(cv2.cvtColor(np.ascontiguousarray(arr), cv2.COLOR_RGB2BGR, dst=out))
    if out is None:
        return np.array(arr, dtype=np.uint8, copy=True)
    np.copyto(out, arr)
    return out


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


def _put_label(
    img: np.ndarray,
    text: str,
    org: tuple[int, int],
    scale: float,
    colour: tuple[int, int, int],
) -> None:
    """:func:`_put` (thickness 1) for short labels that recur, pasted from a cache.

    ``_put`` overwrites its whole box with black and draws the text inside
    it (its anti-aliased edges stay within the 2-pixel margin), so the box's
    pixels depend only on the text, scale and colour: where the box lies
    inside the image, pasting the label once drawn on black gives the same
    pixels. Near an edge, where OpenCV clips, the label is drawn.
    """
    sprite, text_h = _label_sprite(text, scale, colour)
    x, y = org
    top, left = y - text_h - 2, x - 2
    rows, cols = img.shape[:2]
    if top < 0 or left < 0 or top + sprite.shape[0] > rows or left + sprite.shape[1] > cols:
        _put(img, text, org, scale, colour, 1)
        return
    img[top : top + sprite.shape[0], left : left + sprite.shape[1]] = sprite


@lru_cache(maxsize=1024)
def _label_sprite(text: str, scale: float, colour: tuple[int, int, int]) -> tuple[np.ndarray, int]:
    """The box :func:`_put` draws for ``text`` (thickness 1), read-only, and the text's height.

    At most 1024 labels are kept (the segment labels ``x1 0.00`` ..
    ``x6 1.00`` are 606 strings; about 12 kB each at 1080p).
    """
    (w, h), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    sprite = np.zeros((h + base + 3, w + 5, 3), np.uint8)
    cv2.putText(sprite, text, (2, h + 2), cv2.FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv2.LINE_AA)
    sprite.flags.writeable = False
    return sprite, h


def _tint_pipe(canvas: np.ndarray, perception: Perception) -> None:
    """Blend :data:`PIPE_TINT_BGR` half-way into ``canvas`` on the pipe (Fig. 3), in place.

    ``cv2.addWeighted`` of the canvas and the tint, within the mask's
    bounding box only (:attr:`~pipetrack.vision.Perception.mask_box`): each
    pixel is blended on its own, so the result is the same as blending the
    whole frame and keeping the masked pixels, at the cost of the pipe's box
    instead of the frame.
    """
    found = perception.mask_box
    if found is None:
        return
    box, crop = found
    roi = np.ascontiguousarray(canvas[box])
    blended = cv2.addWeighted(roi, 0.5, _tint_frame(*canvas.shape[:2])[box], 0.5, 0.0)
    cv2.copyTo(blended, np.ascontiguousarray(crop).view(np.uint8), roi)
    canvas[box] = roi


@lru_cache(maxsize=2)
def _tint_frame(rows: int, cols: int) -> np.ndarray:
    """A read-only frame filled with :data:`PIPE_TINT_BGR` (made once per frame size)."""
    tint = np.empty((rows, cols, 3), np.uint8)
    tint[:] = PIPE_TINT_BGR
    tint.flags.writeable = False
    return tint


def draw_overlay(
    perception: Perception,
    image: np.ndarray | None = None,
    *,
    set_points: Sequence[float] | np.ndarray | None = None,
    out: np.ndarray | None = None,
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
    out
        A C-contiguous BGR ``uint8`` array of shape ``(H, W, 3)`` to draw in
        (the frame is copied into it first), as NumPy's ``out``: a writer
        drawing every frame of a video reuses one buffer instead of
        allocating a frame each time. ``None`` draws on a new array.

    Returns
    -------
    numpy.ndarray
        The BGR uint8 (H, W, 3) image: ``out`` when given, else a new array.

    Raises
    ------
    ImageError
        If ``image`` does not have the perceived frame's size, or ``out`` is
        not a writable C-contiguous uint8 array of the frame's size with
        3 channels.
    ConfigError
        If ``set_points`` does not hold one finite value in [0, 180] per
        segment.
    """
    points = _checked_set_points(perception, set_points)
    canvas = _base_canvas(
        perception, image, None if out is None else checked_out(out, perception.image_shape)
    )
    _tint_pipe(canvas, perception)
    style = _style(perception)
    _draw_grid(canvas, perception, style)
    for k in range(perception.features.shape[0]):
        _draw_segment(canvas, perception, k, None if points is None else float(points[k]), style)
    _draw_end_points(canvas, perception, style)
    _draw_status(canvas, perception, style)
    return canvas


class _Style(NamedTuple):
    """Line thickness, font scale and the picture's columns of one overlay."""

    thick: int
    font: float
    c0: int
    width: int
    centre_col: int


def _style(perception: Perception) -> _Style:
    """Sizes scaled to the frame width and the picture's column span."""
    cols = perception.image_shape[1]
    _, _, c0, c1 = perception.picture
    width = c1 - c0
    return _Style(
        thick=max(1, round(cols / 640)),
        font=0.4 * cols / 640,
        c0=c0,
        width=width,
        centre_col=c0 + width // 2,
    )


def _base_canvas(
    perception: Perception, image: np.ndarray | None, out: np.ndarray | None
) -> np.ndarray:
    """A BGR copy of ``image`` (in ``out`` when given), or the mask light gray on black."""
    rows, cols = perception.image_shape
    if image is None:
        canvas = np.empty((rows, cols, 3), np.uint8) if out is None else out
        canvas.fill(0)
        found = perception.mask_box
        if found is not None:
            box, crop = found
            canvas[box][crop] = (200, 200, 200)
        return canvas
    arr = validate_image(image)
    if arr.shape[:2] != (rows, cols):
        raise ImageError(
            f"image: shape {arr.shape[:2]} differs from the perceived frame {(rows, cols)}"
        )
    return to_bgr8(arr, color_order=perception.options.input.color_order, out=out)


def _checked_set_points(
    perception: Perception, set_points: Sequence[float] | np.ndarray | None
) -> np.ndarray | None:
    """``set_points`` as a float array, one finite value in [0, 180] per segment."""
    if set_points is None:
        return None
    n = perception.features.shape[0]
    points = np.asarray(set_points, dtype=np.float64).ravel()
    if (
        points.size != n
        or not np.all(np.isfinite(points))
        or np.any((points < 0) | (points > 180))
    ):
        raise ConfigError(
            f"set_points: expected {n} finite values in [0, 180], got {set_points!r}"
        )
    return points


def _draw_grid(canvas: np.ndarray, perception: Perception, style: _Style) -> None:
    """The picture's frame, the segment and half-segment lines and the centre line."""
    rows, cols = perception.image_shape
    r0, r1, c0, c1 = perception.picture
    thick = style.thick
    if (r0, r1, c0, c1) != (0, rows, 0, cols):
        cv2.rectangle(canvas, (c0, r0), (c1 - 1, r1 - 1), (0, 0, 255), thick)
    for j, edge in enumerate(perception.segment_edges):
        y = round(min(edge, rows - 1))
        colour = _GRID_BGR if j % 2 == 0 else _HALF_BGR
        cv2.line(canvas, (c0, y), (c1 - 1, y), colour, thick if j % 2 == 0 else 1)
    cv2.line(canvas, (style.centre_col, r0), (style.centre_col, r1 - 1), _GRID_BGR, thick)


def _draw_segment(
    canvas: np.ndarray, perception: Perception, k: int, point: float | None, style: _Style
) -> None:
    """Segment ``k``'s features x1..x6 and, when given, its set-point arrow."""
    rows = perception.image_shape[0]
    edges = perception.segment_edges
    feats = perception.features
    c0, centre_col, thick, font = style.c0, style.centre_col, style.thick, style.font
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
        _put_label(canvas, f"x{idx} {value:.2f}", org, font, _TEXT_BGR)
    for value, y_lo, y_hi, label in (
        (feats[k, 4], top, middle, "x5"),
        (feats[k, 5], middle, bottom, "x6"),
    ):
        x = round(c0 + value * style.width)
        y = round((y_lo + y_hi) / 2)
        cv2.drawMarker(
            canvas,
            (x, y),
            _AXIS_BGR,
            cv2.MARKER_TRIANGLE_UP,
            max(6, int(12 * font / 0.4)),
            thick,
        )
        _put_label(canvas, f"{label} {value:.2f}", (x + 6, y + 4), font, _AXIS_BGR)
    if point is not None:
        length = 0.8 * (bottom - top)
        angle = math.radians(point - 90.0)
        start = (centre_col, round(bottom - 0.1 * (bottom - top)))
        end = (
            round(start[0] + length * math.sin(angle)),
            round(start[1] - length * math.cos(angle)),
        )
        cv2.arrowedLine(canvas, start, end, _ARROW_BGR, thick + 1, cv2.LINE_AA, tipLength=0.25)


def _draw_end_points(canvas: np.ndarray, perception: Perception, style: _Style) -> None:
    """The line from the pipe's near end (filled dot) to its far end (ring), if found."""
    if perception.end_points is None:
        return
    thick = style.thick
    near, far = perception.end_points
    p_near = (round(near[1]), round(near[0]))
    p_far = (round(far[1]), round(far[0]))
    cv2.line(canvas, p_near, p_far, _AXIS_BGR, thick, cv2.LINE_AA)
    cv2.circle(canvas, p_near, 4 * thick, _AXIS_BGR, -1, cv2.LINE_AA)
    cv2.circle(canvas, p_far, 4 * thick, _AXIS_BGR, thick, cv2.LINE_AA)


def _draw_status(canvas: np.ndarray, perception: Perception, style: _Style) -> None:
    """The status banner at the picture's top-left and the reason below it."""
    r0 = perception.picture[0]
    c0, font = style.c0, style.font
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

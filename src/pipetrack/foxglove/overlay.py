"""Perception's overlay as image annotations: what :func:`pipetrack.vision.draw_overlay` draws.

The same picture as the annotated frames of ``pipetrack analyze --annotate``
(the paper's Figs. 2-4), but as shapes Foxglove draws over the camera image,
so the image itself stays as captured: the segment grid (full lines between
segments, thin lines between their halves, the centre column), the
positions x5 and x6 of every segment as points, the fitted axis from the
near to the far end point, the set points as arrows, and a status line.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from pipetrack.foxglove.writer import Label, Shape

__all__ = ["STATUS_RGBA", "overlay_annotations"]

_GRID = (1.0, 1.0, 1.0, 0.9)
_HALF = (0.67, 0.67, 0.67, 0.8)
_AXIS = (0.0, 1.0, 1.0, 1.0)
_ARROW = (0.24, 1.0, 0.24, 1.0)
#: Colour of the status line per perception status.
STATUS_RGBA = {
    "found": (0.31, 1.0, 0.31, 1.0),
    "low_confidence": (1.0, 0.84, 0.0, 1.0),
    "lost": (1.0, 0.24, 0.24, 1.0),
    "error": (1.0, 0.24, 0.24, 1.0),
}


def overlay_annotations(
    perception: Any, *, set_points: Sequence[float] | None = None, caption: str = ""
) -> tuple[list[Shape], list[Label]]:
    """The shapes and labels of a perception's overlay.

    Parameters
    ----------
    perception
        A :class:`pipetrack.vision.Perception` (``picture``, ``segment_edges``,
        ``features``, ``end_points``, ``status``, ``reason``, ``image_shape``).
    set_points
        One per segment in [0, 180] (bottom first), drawn as arrows from the
        segment's centre as the annotated frames draw them.
    caption
        Text before the status on the status line.

    Returns
    -------
    tuple
        ``(shapes, labels)`` for :meth:`pipetrack.foxglove.McapWriter.write_annotations`.
    """
    rows, cols = perception.image_shape
    r0, r1, c0, c1 = perception.picture
    centre = c0 + (c1 - c0) // 2
    width = c1 - c0
    edges = [float(min(e, rows - 1)) for e in perception.segment_edges]
    full: list[list[float]] = []
    half: list[list[float]] = []
    for j, y in enumerate(edges):
        (full if j % 2 == 0 else half).extend([[c0, y], [c1 - 1, y]])
    full.extend([[centre, r0], [centre, r1 - 1]])
    thick = max(1.0, cols / 640)
    shapes = [
        Shape("line_list", full, _GRID, thick),
        Shape("line_list", half, _HALF, 1.0),
    ]
    feats = np.asarray(perception.features, dtype=np.float64)
    n = feats.shape[0]
    positions = []
    for k in range(n):
        bottom, middle, top = edges[2 * k], edges[2 * k + 1], edges[2 * k + 2]
        positions.append([c0 + feats[k, 4] * width, (top + middle) / 2])
        positions.append([c0 + feats[k, 5] * width, (middle + bottom) / 2])
    shapes.append(Shape("points", positions, _AXIS, 4 * thick))
    if perception.end_points is not None:
        (nr, nc), (fr, fc) = perception.end_points
        shapes.append(Shape("line_strip", [[nc, nr], [fc, fr]], _AXIS, thick))
    if set_points is not None:
        arrows: list[list[float]] = []
        for k, value in enumerate(list(set_points)[:n]):
            bottom, top = edges[2 * k], edges[2 * k + 2]
            length = 0.8 * (bottom - top)
            angle = math.radians(float(value) - 90.0)
            sx, sy = float(centre), bottom - 0.1 * (bottom - top)
            ex, ey = sx + length * math.sin(angle), sy - length * math.cos(angle)
            # the shaft and two barbs a quarter of its length
            barb = 0.25 * length
            arrows.extend([[sx, sy], [ex, ey]])
            for side in (-1.0, 1.0):
                a = angle + math.pi + side * math.radians(25)
                arrows.extend([[ex, ey], [ex + barb * math.sin(a), ey - barb * math.cos(a)]])
        shapes.append(Shape("line_list", arrows, _ARROW, thick + 1))
    status = str(perception.status)
    text = f"{caption}  {status}" if caption else status
    if perception.reason:
        text += f": {perception.reason}"
    labels = [Label(6.0, 6.0, text, STATUS_RGBA.get(status, _GRID), max(10.0, 12 * cols / 640))]
    return shapes, labels

"""Regions: letterbox bars, 8-connected labelling, the kept region, shape checks.

Letterbox and pillarbox bars (near-black rows at the top and bottom, columns
at the sides) are found first and cut off: everything downstream works on
the *picture* inside them, so a bar can never become the pipeline, and the
segments and positions are relative to the picture.

Labelling follows the paper (8-connectivity, the largest region is the
pipeline) with two documented departures that keep it fast and robust:

* it runs on the mask OR-pooled by ``label_downscale`` (1, 2, 4 or 8) with
  OpenCV's BBDT algorithm; the kept region is the set of working-resolution
  mask pixels inside the chosen pooled region, so regions separated by a gap
  smaller than about ``label_downscale`` pixels count as one
  (``label_downscale=1`` labels at full working resolution, exactly);
* with ``shape_checks=True`` the regions are tried from the largest down and
  the first that is pipe-like is kept: area at least ``min_area_frac`` of the
  picture and elongation (ratio of the principal axes, from the second
  moments) at least ``min_elongation``. Text overlays, fish, hot spots and
  speckle fail one or the other.

And one that goes beyond the paper: with ``join_collinear=True`` (default)
the regions that *continue* the kept one along its axis are joined to it. A
pipe broken by a weed-covered or silted stretch, a pale patch or a buried
gap then keeps its far part; with the largest region alone, the far
segments saw nothing. A region is joined when it is at least
:data:`JOIN_MIN_AREA_FRAC` of the kept one's area, its centroid lies beyond
the kept region along the kept one's principal axis (past
:data:`JOIN_BEYOND` of its half-length) and off that axis by at most
``1.5`` kept widths plus :data:`JOIN_SPREAD` times its distance along it
(room for a bend), it is elongated itself (:data:`JOIN_MIN_ELONGATION`) and its axis
is within :data:`JOIN_MAX_ANGLE_DEG` of the kept one's. Speckle, stones
and fish are blobs; weeds and shadows beside the pipe are not beyond it;
an elongated object beyond it and in line is joined, as a pipe's
continuation would be.

A region cut by the picture's edge (its bounding box touches the edge) may
be a pipe's continuation that leaves the picture before it can look
elongated: the far stretch beyond a buried gap, of which only the last
rows below the picture's top are seen. Such a region is joined without the
elongation and angle checks when it lies on the kept region's axis (its
centroid within :data:`JOIN_EDGE_MAX_ACROSS` kept widths of it, beyond the
kept region as above) and is no wider than :data:`JOIN_EDGE_MAX_WIDTH`
kept widths (a stone or a patch of weed at the edge is wider or off the
axis).

:func:`grow_far_end` then extends the kept region beyond its far end (its
top row) into a weaker mask, as a hysteresis threshold does: the pipe's far
stretch fades with range in turbid water and in the dark end of a lamp's
lobe, and the global threshold loses it while the eye still follows it.
Only components of the weak mask (opened and closed like the mask) that
meet the kept region in its top rows join, and only their pixels above the
top row: the sides and the near end are not touched, so seabed texture
beside the pipe cannot join. A region whose top rows touch the picture's
side does not grow (the pipe leaves the picture there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import cv2
import numpy as np

from pipetrack import _checks
from pipetrack._frozen import stored
from pipetrack.vision.morphology import filter_mask

__all__ = [
    "GROW_OVERLAP_FRAC",
    "JOIN_BEYOND",
    "JOIN_EDGE_MAX_ACROSS",
    "JOIN_EDGE_MAX_WIDTH",
    "JOIN_MAX_ANGLE_DEG",
    "JOIN_MIN_AREA_FRAC",
    "JOIN_MIN_ELONGATION",
    "JOIN_SPREAD",
    "LABEL_DOWNSCALES",
    "ComponentStats",
    "Picture",
    "far_end_rows",
    "find_picture",
    "grow_far_end",
    "select_region",
    "upsample_binary",
]

#: Accepted values of ``label_downscale``.
LABEL_DOWNSCALES = (1, 2, 4, 8)
#: :func:`grow_far_end`: a weak component joins when it meets the kept region
#: in its top rows, this fraction of the picture's height (at least 2 rows).
GROW_OVERLAP_FRAC = 1 / 30
_BAR_LEVEL = 24  # gray level at or below which a pixel counts as bar-black
_BAR_FRACTION = 0.9  # a bar row/column has at least this fraction of black pixels
_BAR_MAX_FRACTION = 0.4  # a bar covers at most this fraction of the frame, per side
_MAX_CANDIDATES = 6  # regions tried by the shape checks, largest first
#: A joined region has at least this fraction of the kept region's area.
JOIN_MIN_AREA_FRAC = 0.05
#: ... its centroid is past this fraction of the kept region's half-length along its axis,
JOIN_BEYOND = 0.8
#: ... off the axis by at most 1.5 kept widths plus this fraction of the distance along it,
JOIN_SPREAD = 0.25
#: ... it is elongated (ratio of its principal axes at least this),
JOIN_MIN_ELONGATION = 2.0
#: ... and its axis is within this angle of the kept one's.
JOIN_MAX_ANGLE_DEG = 25.0
#: A region cut by the picture's edge is joined without the last two checks when its
#: centroid is within this many kept widths of the kept one's axis ...
JOIN_EDGE_MAX_ACROSS = 1.0
#: ... and its own width is at most this many kept widths.
JOIN_EDGE_MAX_WIDTH = 1.5
_UINT = {1: np.uint8, 2: np.uint16, 4: np.uint32, 8: np.uint64}
_SPREAD = {1: 1, 2: 0x0101, 4: 0x01010101, 8: 0x0101010101010101}


@dataclass(frozen=True)
class Picture:
    """The picture inside letterbox or pillarbox bars, in working pixels.

    Attributes
    ----------
    row0, row1, col0, col1
        Half-open bounds: the picture is ``image[row0:row1, col0:col1]``.
    """

    row0: int
    row1: int
    col0: int
    col1: int

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the picture."""
        return self.row1 - self.row0, self.col1 - self.col0

    @property
    def is_full(self) -> bool:
        """True when no bar was found."""
        return self.row0 == 0 and self.col0 == 0


@dataclass(frozen=True)
class ComponentStats:
    """Statistics of the labelled regions of one frame.

    Attributes
    ----------
    n_regions
        Regions found by the labelling (after morphology, inside the picture).
    kept_area_px
        Area of the kept region in input pixels (0 when nothing is kept).
    kept_area_frac
        The same as a fraction of the picture.
    second_area_frac
        Area of the largest other region, as a fraction of the picture (a
        second pipe, a distractor); 0 when there is none.
    elongation
        Ratio of the principal axes of the kept region (``nan`` when none).
    bbox
        ``(row0, col0, row1, col1)`` of the kept region in input pixels,
        half-open; ``None`` when nothing is kept.
    rejected
        Why larger regions were passed over by the shape checks (one string
        each), or why nothing was kept.
    label_downscale
        The pooling factor of the labelling.
    joined
        Regions joined to the kept one as its continuation (``join_collinear``).
    grown_px
        Working-resolution pixels :func:`grow_far_end` added beyond the kept
        region's far end (0 when it did not grow).
    """

    n_regions: int
    kept_area_px: float
    kept_area_frac: float
    second_area_frac: float
    elongation: float
    bbox: tuple[int, int, int, int] | None
    rejected: tuple[str, ...]
    label_downscale: int
    joined: int = 0
    grown_px: int = 0


def _bar_extent(dark_frac: np.ndarray) -> tuple[int, int]:
    """Lengths of the runs of bar lines at the start and at the end of ``dark_frac``."""
    n = dark_frac.size
    limit = int(n * _BAR_MAX_FRACTION)
    is_bar = dark_frac >= _BAR_FRACTION
    head = n if bool(is_bar.all()) else int(np.argmin(is_bar))
    tail = n if bool(is_bar.all()) else int(np.argmin(is_bar[::-1]))
    return (head if head <= limit else 0), (tail if tail <= limit else 0)


def find_picture(gray: np.ndarray) -> Picture:
    """Find letterbox (top, bottom) and pillarbox (left, right) bars.

    A bar is a run of rows (columns) from the frame's edge in which at least
    90 % of the pixels are at or below gray level 24 (video black is 16), at
    most 40 % of the frame per side. A frame that is black all over has no
    bars (the picture is the whole frame).

    Parameters
    ----------
    gray
        uint8 (H, W) working image.

    Returns
    -------
    Picture
        The bounds of the picture.
    """
    rows, cols = gray.shape
    # Fast exit: a bar starts at an edge line, so no black edge line, no bar.
    lines = np.concatenate((gray[0], gray[-1], gray[:, 0], gray[:, -1]))
    if int(lines.min()) > _BAR_LEVEL:  # not one dark edge pixel (most frames)
        return Picture(0, rows, 0, cols)
    dark_counts = np.add.reduceat(lines <= _BAR_LEVEL, (0, cols, 2 * cols, 2 * cols + rows))
    need = _BAR_FRACTION * np.array((cols, cols, rows, rows))
    if not bool((dark_counts >= need).any()):
        return Picture(0, rows, 0, cols)
    dark = cv2.threshold(gray, _BAR_LEVEL, 1, cv2.THRESH_BINARY_INV)[1]
    row_frac = cv2.reduce(dark, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel() / cols
    top, bottom = _bar_extent(row_frac)
    if top + bottom >= rows - 8:
        top = bottom = 0
    inner = dark[top : rows - bottom]
    col_frac = cv2.reduce(inner, 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel() / inner.shape[0]
    left, right = _bar_extent(col_frac)
    if left + right >= cols - 8:
        left = right = 0
    return Picture(top, rows - bottom, left, cols - right)


def upsample_binary(cells: np.ndarray, factor: int) -> np.ndarray:
    """Repeat every element of a uint8 array ``factor`` times along both axes.

    Parameters
    ----------
    cells
        uint8 (h, w) array.
    factor
        1, 2, 4 or 8.

    Returns
    -------
    numpy.ndarray
        uint8 (h * factor, w * factor), C-contiguous.
    """
    if factor == 1:
        return cells
    wide = cells.astype(_UINT[factor]) * _UINT[factor](_SPREAD[factor])
    spread = np.ascontiguousarray(wide).view(np.uint8)
    return np.repeat(spread, factor, axis=0)


def _pool(mask: np.ndarray, factor: int) -> np.ndarray:
    """OR-pool a 0/255 mask by ``factor`` (a cell is non-zero iff any pixel is).

    The rows are merged by the maximum of the ``factor`` interleaved row
    views (rows k, k + factor, ...), then every ``factor`` bytes of a merged
    row are read as one unsigned integer, non-zero iff one of them is: the
    cells are 0/1 (``factor = 1`` returns the mask itself).
    """
    if factor == 1:
        return mask
    rows, cols = mask.shape
    pad_r, pad_c = (-rows) % factor, (-cols) % factor
    if pad_r or pad_c:
        mask = cv2.copyMakeBorder(mask, 0, pad_r, 0, pad_c, cv2.BORDER_CONSTANT, value=0)
    merged = cv2.max(mask[0::factor], mask[1::factor])
    for k in range(2, factor):
        cv2.max(merged, mask[k::factor], dst=merged)
    cells: np.ndarray = (merged.view(_UINT[factor]) != 0).view(np.uint8)
    return cells


class _Shape(NamedTuple):
    """Second-moment shape of a 0/1 region, in its array's (col, row) frame."""

    col: float  # centroid
    row: float
    angle: float  # principal axis, radians from the +col direction
    major: float  # variances along and across the principal axis
    minor: float

    @property
    def elongation(self) -> float:
        """Ratio of the principal axes (1 for a disc, large for a line)."""
        # A one-cell-wide line has minor 0; the cell itself has variance 1/12.
        return math.sqrt((self.major + 1 / 12) / (max(self.minor, 0.0) + 1 / 12))

    @property
    def width(self) -> float:
        """Width across the principal axis, of a uniform bar with this variance (>= 1 cell)."""
        return math.sqrt(12.0 * max(self.minor, 1 / 12))


def _shape(region: np.ndarray) -> _Shape | None:
    """The :class:`_Shape` of a 0/1 region, or None if it is empty."""
    # The region is 0/1, so the plain moments are the binary ones (and
    # several times cheaper to get from OpenCV).
    m = cv2.moments(region)
    if m["m00"] <= 0:
        return None
    a, b, c = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
    root = math.sqrt(max((a - b) ** 2 + 4 * c * c, 0.0))
    return _Shape(
        m["m10"] / m["m00"],
        m["m01"] / m["m00"],
        0.5 * math.atan2(2 * c, a - b),
        (a + b + root) / 2,
        (a + b - root) / 2,
    )


def _elongation(region: np.ndarray) -> float:
    """Ratio of the principal axes of a 0/1 region (1 for a disc, inf for a line)."""
    shape = _shape(region)
    return math.nan if shape is None else shape.elongation


def _continuations(
    labels: np.ndarray, stats: np.ndarray, chosen: int, cells: np.ndarray
) -> list[int]:
    """Labels of the regions that continue region ``chosen`` along its axis.

    ``cells`` is the chosen region's 0/1 cells in its bounding box; the
    criteria are the module docstring's (``JOIN_*``).
    """
    areas = stats[:, cv2.CC_STAT_AREA]
    min_area = max(JOIN_MIN_AREA_FRAC * float(areas[chosen]), 2.0)
    candidates = [
        j for j in range(1, stats.shape[0]) if j != chosen and float(areas[j]) >= min_area
    ]
    if not candidates:
        return []
    base = _shape(cells)
    if base is None:  # pragma: no cover - the chosen region is never empty
        return []
    rows, cols = labels.shape
    x0, y0 = stats[chosen, 0], stats[chosen, 1]
    col, row = base.col + x0, base.row + y0
    along_u = (math.cos(base.angle), math.sin(base.angle))
    half_length = math.sqrt(3.0 * max(base.major, 0.0))  # of a uniform bar
    width = base.width
    joined = []
    for j in candidates:
        x, y, w, h = stats[j, :4].tolist()
        shape = _shape((labels[y : y + h, x : x + w] == j).view(np.uint8))
        if shape is None:  # pragma: no cover - a labelled region is never empty
            continue
        dc, dr = shape.col + x - col, shape.row + y - row
        along = dc * along_u[0] + dr * along_u[1]
        across = abs(-dc * along_u[1] + dr * along_u[0])
        if abs(along) < JOIN_BEYOND * half_length:
            continue  # beside the kept region, not beyond it
        if across > 1.5 * width + JOIN_SPREAD * abs(along):
            continue
        if shape.elongation < JOIN_MIN_ELONGATION:
            cut_by_edge = x == 0 or y == 0 or x + w == cols or y + h == rows
            if (
                cut_by_edge
                and across <= JOIN_EDGE_MAX_ACROSS * width
                and shape.width <= JOIN_EDGE_MAX_WIDTH * width
            ):
                joined.append(j)  # a continuation leaving the picture (module docstring)
            continue  # else a blob: speckle, a stone, a fish
        turn = abs((shape.angle - base.angle + math.pi / 2) % math.pi - math.pi / 2)
        if math.degrees(turn) > JOIN_MAX_ANGLE_DEG:
            continue
        joined.append(j)
    return joined


def _label(pooled: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """8-connected BBDT labels of ``pooled`` and OpenCV's statistics of the regions.

    The labelling without statistics costs a fraction of the one with them
    in this OpenCV build (issue 24: 6 against 30 us on a 45 x 80 pooled
    720p mask), and most frames hold one region, whose statistics are the
    bounding box and the count of the non-zero cells. Only with two or more
    regions is OpenCV's labelling with statistics run (the same labels).
    Row 0 (the background) is left zero: nothing reads it.
    """
    n, labels = cv2.connectedComponentsWithAlgorithm(pooled, 8, cv2.CV_32S, cv2.CCL_BBDT)
    if n > 2:
        n, labels, stats, _ = cv2.connectedComponentsWithStatsWithAlgorithm(
            pooled, 8, cv2.CV_32S, cv2.CCL_BBDT
        )
        return n, labels, stats
    stats = np.zeros((n, 5), np.int32)
    if n == 2:
        stats[1, :4] = cv2.boundingRect(pooled)
        stats[1, cv2.CC_STAT_AREA] = cv2.countNonZero(pooled)
    return n, labels, stats


def validate_label_downscale(value: object) -> int:
    """Check ``label_downscale`` (1, 2, 4 or 8) and return it.

    Parameters
    ----------
    value
        The candidate factor.

    Returns
    -------
    int
        The factor.

    Raises
    ------
    ConfigError
        If ``value`` is not one of :data:`LABEL_DOWNSCALES`.
    """
    expected = "one of " + ", ".join(map(str, LABEL_DOWNSCALES))
    n = _checks.integer("label_downscale", value, expected=expected)
    return int(_checks.choice("label_downscale", n, LABEL_DOWNSCALES, expected=expected))


def select_region(  # over 80 lines: 29 are the docstring; stages share labels and box state
    mask: np.ndarray,
    *,
    label_downscale: int = 4,
    shape_checks: bool = True,
    min_area_frac: float = 0.005,
    min_elongation: float = 1.6,
    area_scale: float = 1.0,
    join_collinear: bool = True,
) -> tuple[np.ndarray, ComponentStats]:
    """Label ``mask`` by 8-connectivity and keep the pipeline region.

    Parameters
    ----------
    mask
        uint8 (H, W) 0/255 mask of the picture (bars already cut off).
    label_downscale
        OR-pooling factor before labelling (1, 2, 4 or 8).
    shape_checks
        Try regions from the largest down and keep the first pipe-like one;
        ``False`` keeps the largest, as the paper does.
    min_area_frac
        Smallest pipe area as a fraction of the picture.
    min_elongation
        Smallest ratio of the principal axes of a pipe.
    area_scale
        Input pixels per working pixel, squared (for ``kept_area_px``).
    join_collinear
        Also keep the regions that continue the kept one along its axis (the
        module docstring); ``False`` keeps one region, as the paper does.

    Returns
    -------
    tuple
        ``(kept, stats)``: the kept region as a uint8 0/1 (H, W) array (all
        zero when nothing is kept) and its :class:`ComponentStats`, whose
        ``bbox`` is in the pixels of ``mask`` here (``perceive`` converts it to
        input pixels).
    """
    rows, cols = mask.shape
    picture_px = float(rows * cols)
    f = label_downscale
    pooled = _pool(mask, f)
    n, labels, stats = _label(pooled)
    n_regions = n - 1
    kept = np.zeros((rows, cols), np.uint8)
    if n_regions == 0:
        return kept, ComponentStats(0, 0.0, 0.0, 0.0, math.nan, None, ("no region",), f)
    areas = stats[1:, cv2.CC_STAT_AREA]
    if shape_checks and n_regions > 1:
        order = (np.argsort(-areas, kind="stable")[:_MAX_CANDIDATES] + 1).tolist()
    else:
        order = [int(np.argmax(areas)) + 1] if n_regions > 1 else [1]
    cell_px = float(f * f)
    rejected: list[str] = []
    chosen = -1
    chosen_elong = math.nan
    cells = np.zeros((0, 0), np.uint8)  # the chosen region's cells in its bounding box
    x = y = w = h = 0
    for label in order:
        x, y, w, h = stats[label, :4].tolist()
        if n_regions == 1 and f > 1:  # the pooled cells are the region's, 0/1 already
            region = pooled[y : y + h, x : x + w]
        else:
            region = (labels[y : y + h, x : x + w] == label).view(np.uint8)
        elong = _elongation(region)
        area_frac = min(float(areas[label - 1]) * cell_px / picture_px, 1.0)
        if not shape_checks:
            chosen, chosen_elong, cells = label, elong, region
            break
        if area_frac < min_area_frac:
            rejected.append(f"area {area_frac:.2%} < min_area_frac {min_area_frac:.2%}")
            break  # the rest are smaller still
        if not elong >= min_elongation:
            rejected.append(f"elongation {elong:.2f} < min_elongation {min_elongation:.2f}")
            continue
        chosen, chosen_elong, cells = label, elong, region
        break
    if chosen < 0:
        return kept, ComponentStats(
            n_regions, 0.0, 0.0, 0.0, math.nan, None, tuple(rejected) or ("no region",), f
        )
    joined = (
        _continuations(labels, stats, chosen, cells) if join_collinear and n_regions > 1 else []
    )
    if joined:
        keep = [chosen, *joined]
        x1 = max(int(stats[j, 0] + stats[j, 2]) for j in keep)
        y1 = max(int(stats[j, 1] + stats[j, 3]) for j in keep)
        x = min(int(stats[j, 0]) for j in keep)
        y = min(int(stats[j, 1]) for j in keep)
        w, h = x1 - x, y1 - y
        cells = np.isin(labels[y:y1, x:x1], keep).view(np.uint8)
    r0, c0 = y * f, x * f  # x, y, w, h: the kept cells' box (the loop's last, or the union)
    r1, c1 = min((y + h) * f, rows), min((x + w) * f, cols)
    # 255 & 1 = 1: the 0/1 cells select the 0/255 mask pixels as 0/1.
    sub = kept[r0:r1, c0:c1]
    if n_regions == 1:  # every mask pixel is in the one region's cells
        np.bitwise_and(mask[r0:r1, c0:c1], 1, out=sub)
    else:
        up = upsample_binary(cells, f)[: r1 - r0, : c1 - c0]
        cv2.bitwise_and(mask[r0:r1, c0:c1], np.ascontiguousarray(up), dst=sub)
    kept_px = float(cv2.countNonZero(sub))
    if kept_px == 0:  # pragma: no cover - a pooled cell always holds a mask pixel
        return kept, ComponentStats(n_regions, 0.0, 0.0, 0.0, math.nan, None, ("empty",), f)
    if n_regions > 1:
        rest = areas.copy()
        rest[chosen - 1] = 0
        for j in joined:
            rest[j - 1] = 0
        second = min(float(rest.max()) * cell_px / picture_px, 1.0)
    else:
        second = 0.0
    bx, by, bw, bh = cv2.boundingRect(sub)
    bbox = (r0 + by, c0 + bx, r0 + by + bh, c0 + bx + bw)
    return kept, stored(  # ComponentStats(...), for a third of its cost per frame
        ComponentStats,
        n_regions=n_regions,
        kept_area_px=kept_px * area_scale,
        kept_area_frac=kept_px / picture_px,
        second_area_frac=second,
        elongation=chosen_elong,
        bbox=bbox,
        rejected=tuple(rejected),
        label_downscale=f,
        joined=len(joined),
    )


def far_end_rows(kept: np.ndarray, stats: ComponentStats) -> int | None:
    """Where :func:`grow_far_end` would label down to, or ``None`` if it cannot grow.

    Parameters
    ----------
    kept, stats
        The kept region and its statistics (:func:`select_region`).

    Returns
    -------
    int or None
        The end row (exclusive) of the kept region's top rows; ``None`` when
        nothing is kept, the region reaches the picture's top, or it touches
        the picture's left or right edge in its top rows.
    """
    if stats.bbox is None:
        return None
    r0, _, r1, _ = stats.bbox
    if r0 == 0:
        return None
    rows, cols = kept.shape
    r_end = min(r0 + max(2, round(rows * GROW_OVERLAP_FRAC)), r1)
    top = kept[r0:r_end]
    if top[:, 0].any() or top[:, cols - 1].any():  # the pipe leaves by the side there
        return None
    return int(r_end)


def grow_far_end(  # over 80 lines: 34 are the docstring of 9 parameters
    kept: np.ndarray,
    stats: ComponentStats,
    weak: np.ndarray,
    *,
    open_px: int = 3,
    close_px: int = 3,
    area_scale: float = 1.0,
) -> tuple[np.ndarray, ComponentStats]:
    """Grow the kept region beyond its far end into a weaker mask (hysteresis).

    The weak mask is opened, closed and labelled (8-connected) from the
    picture's top down through the kept region's top rows
    (:data:`GROW_OVERLAP_FRAC` of the picture's height, at least 2 rows); the
    components that meet the kept region in those rows join it with their
    pixels above its top row. Nothing grows when the kept region touches the
    picture's left or right edge in those rows: its far end is where the pipe
    leaves the picture, and what lies above is seabed.

    Parameters
    ----------
    kept
        uint8 (H, W) 0/1 mask of the kept region (:func:`select_region`).
    stats
        Its statistics; nothing grows when ``stats.bbox`` is ``None`` or the
        region already reaches the picture's top.
    weak
        uint8 0/255 mask at the weaker threshold
        (:func:`pipetrack.vision.threshold.level_mask` of
        :attr:`~pipetrack.vision.threshold.Threshold.weak_level`), as wide as
        ``kept`` and at least :func:`far_end_rows` rows high (only those
        rows are used).
    open_px, close_px
        Kernels of :func:`pipetrack.vision.morphology.filter_mask` for ``weak``.
    area_scale
        Input pixels per working pixel (as for :func:`select_region`).

    Returns
    -------
    tuple
        ``(kept, stats)``: the grown 0/1 mask (a new array when it grew) and
        its statistics (bounding box, area, ``grown_px``).
    """
    r_end = far_end_rows(kept, stats)
    if r_end is None or stats.bbox is None:
        return kept, stats
    if weak.ndim != 2 or weak.shape[1] != kept.shape[1] or weak.shape[0] < r_end:
        return kept, stats
    r0, c0, r1, c1 = stats.bbox
    rows, cols = kept.shape
    strip = filter_mask(weak[:r_end], open_px=open_px, close_px=close_px)
    n_labels, raw_labels = cv2.connectedComponents(strip, connectivity=8)
    if n_labels <= 1:
        return kept, stats
    labels = np.asarray(raw_labels, dtype=np.intp)
    meet = labels[r0:r_end][kept[r0:r_end] > 0]
    ids = np.unique(meet[meet > 0])
    if ids.size == 0:
        return kept, stats
    joins = np.zeros(n_labels, bool)
    joins[ids] = True
    above = joins[labels[:r0]]
    added = int(np.count_nonzero(above))
    if added == 0:
        return kept, stats
    grown = kept.copy()
    grown[:r0][above] = 1
    grown_rows = np.flatnonzero(above.any(axis=1))
    grown_cols = np.flatnonzero(above.any(axis=0))
    bbox = (
        int(grown_rows[0]),
        min(c0, int(grown_cols[0])),
        r1,
        max(c1, int(grown_cols[-1]) + 1),
    )
    kept_px = stats.kept_area_px / area_scale + added
    return grown, replace(
        stats,
        bbox=bbox,
        kept_area_px=kept_px * area_scale,
        kept_area_frac=kept_px / float(rows * cols),
        grown_px=stats.grown_px + added,
    )

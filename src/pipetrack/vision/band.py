"""A pipe mask straightened into the band between its two edges, snapped to the image's edges.

A pipe seen from a vehicle is, over one frame, a band between two straight
edges (the classical trackers' model: Ortiz et al.; Balasuriya and Ura;
``docs/vision.md``, *The line method*). A segmenter's mask finds *where* the
pipe is, but its boundary wanders: it spills onto shaded seabed beside the
pipe and onto fouled things next to it. :func:`fit_band` replaces such a
mask by the band that explains it, in named stages:

:func:`principal_frame`
    the mask's centre and principal axis from its image moments
    (``cv2.moments``): each pixel's coordinate ``s`` along the axis and
    ``t`` across it;
:func:`edge_points`
    per slice of ``s``, a low and a high percentile of ``t``: points on the
    band's two edges that ignore the slice's few outliers;
:func:`fit_edge`
    a straight line ``t = slope s + offset`` through each edge's points
    with OpenCV's Huber M-estimator (``cv2.fitLine``, ``DIST_HUBER``), so a
    stretch of spill does not drag it;
:func:`snap_edge`
    each line moved, within a small range of slope and offset, to where the
    picture's gradient across it is strongest along its length: the
    pipe's real silhouette, which the network's coarse output blurs;
:func:`grow_ends`
    the mask's extent along the axis, grown where the segmenter stopped
    short of the pipe (its far end fading into the water): slice by slice
    while the band's inside keeps its contrast with the seabed on both sides;
:func:`trim_ends`
    that extent without ends whose inside does not look like the rest of
    the band and no longer stands out from the seabed: where the mask runs
    on over an occluder (the vehicle's own frame in view, a housing);
:func:`band_polygon`
    the quadrilateral between the two lines over that extent.

A mask the band does not explain (its IoU with the unsnapped band below
``min_agreement``: a curving cable, a blob) is left as it is
(:func:`fit_band` returns ``None``).

Provenance: the defaults were chosen on the realset ``dev`` split with the
shipped segmenter (``benchmarks/bench_real.py``, ``docs/vision.md``, *The
learned method*), the ends' also on our own scenes and the simulator's
development suite ``train-select``; the ``test`` split only reports.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np

from pipetrack import _checks
from pipetrack.errors import ImageError

__all__ = [
    "BandOptions",
    "EdgeLine",
    "Frame",
    "band_polygon",
    "edge_points",
    "fit_band",
    "fit_edge",
    "grow_ends",
    "principal_frame",
    "snap_edge",
    "trim_ends",
]


@dataclass(frozen=True)
class BandOptions:
    """How :func:`fit_band` straightens a mask.

    Attributes
    ----------
    straighten
        Replace the learned method's kept region by its band (``False``:
        keep the network's mask as it is). Default ``True``.
    n_slices
        Slices of the mask along its axis in :func:`edge_points`. Default 24.
    edge_percentile
        Percentile of ``t`` taken as the low edge in each slice (``100 -``
        it for the high edge). Default 2.
    min_agreement
        Least IoU of the mask with the unsnapped band for the band to
        replace it. Default 0.6.
    snap_slope
        Largest change of an edge's slope (``dt / ds``) tried by
        :func:`snap_edge`; 0 switches snapping off. Default 0.12.
    snap_offset_frac
        Largest shift of an edge tried, as a fraction of the band's median
        width. Default 0.25.
    snap_blur_frac
        Gaussian blur before the gradient, as a fraction of the picture's
        width. Default 0.01.
    fit_width_px
        The band is fitted on the mask and picture shrunk (area averaging)
        to at most this width, and drawn back at full size: the edges'
        precision is a fraction of this width, the cost does not grow with
        the working picture. Default 160.
    end_mads
        :func:`trim_ends`: an end slice of the band is cut when its
        (nearest-rank) median gray lies more than this many robust standard deviations from the
        band's; 0 keeps the mask's whole length. Default 3, the usual cut of
        the median-absolute-deviation rule (Hampel's identifier; Leys et
        al. 2013, J. Exp. Soc. Psychol. 49(4), discuss 2.5 to 3). On the
        realset dev images 2 to 4 gave the same judgements.
    end_floor_frac
        The least robust standard deviation :func:`trim_ends` uses, as a
        fraction of the band's median gray: with the default 3, an end is
        cut only where its level differs from the band's by more than 0.6
        of it, so a gradual fall of the light along the pipe is kept.
        Default 0.2, chosen on realset dev and our own scenes (dev: the
        same judgements from 0.15 to 0.2, none trimmed at 0.3; scenes: no
        proud pipe's IoU lower by more than 0.02 at 0.2).
    grow_frac
        :func:`grow_ends`: the band is extended along its axis, slice by
        slice, while the contrast of its inside with its two flanks keeps
        its sign and at least this fraction of the band's own; 0 never
        grows it. Default 0.5 ("half the contrast"; on realset dev 0.3 to
        0.7 gave the same judgements).
    """

    straighten: bool = True
    n_slices: int = 24
    edge_percentile: float = 2.0
    min_agreement: float = 0.6
    snap_slope: float = 0.12
    snap_offset_frac: float = 0.25
    snap_blur_frac: float = 0.01
    fit_width_px: int = 160
    end_mads: float = 3.0
    end_floor_frac: float = 0.2
    grow_frac: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "straighten", _checks.flag("straighten", self.straighten))
        for name, least in (("n_slices", 4), ("fit_width_px", 32)):
            object.__setattr__(self, name, _checks.integer(name, getattr(self, name), low=least))
        for name, low, high in (
            ("edge_percentile", 0.0, 25.0),
            ("min_agreement", 0.0, 1.0),
            ("snap_slope", 0.0, 1.0),
            ("snap_offset_frac", 0.0, 1.0),
            ("snap_blur_frac", 0.0, 0.1),
            ("end_mads", 0.0, 10.0),
            ("end_floor_frac", 0.0, 1.0),
            ("grow_frac", 0.0, 1.0),
        ):
            object.__setattr__(self, name, _checks.number(name, getattr(self, name),
                                                          low=low, high=high))  # fmt: skip


class Frame(NamedTuple):
    """A mask's principal frame: image ``(x, y)`` centre, unit axis and unit normal."""

    centre: np.ndarray
    axis: np.ndarray
    normal: np.ndarray


class EdgeLine(NamedTuple):
    """An edge ``t = slope * s + offset`` in a :class:`Frame`'s coordinates (pixels)."""

    slope: float
    offset: float

    def at(self, s: np.ndarray) -> np.ndarray:
        """``t`` of the line at ``s``."""
        return np.asarray(self.slope * s + self.offset, np.float64)


def principal_frame(mask: np.ndarray) -> tuple[Frame, np.ndarray, np.ndarray]:
    """The mask's centroid and principal axis, and each mask pixel's ``(s, t)``.

    Parameters
    ----------
    mask
        bool ``(rows, cols)`` with at least one pixel.

    Returns
    -------
    tuple
        The :class:`Frame` and float64 ``s`` (along the axis) and ``t``
        (across it) of the mask's pixels, in pixels from the centroid.
    """
    m = cv2.moments(mask.view(np.uint8), binaryImage=True)
    centre = np.array([m["m10"] / m["m00"], m["m01"] / m["m00"]])
    angle = 0.5 * np.arctan2(2.0 * m["mu11"], m["mu20"] - m["mu02"])
    axis = np.array([np.cos(angle), np.sin(angle)])
    normal = np.array([-axis[1], axis[0]])
    ys, xs = np.nonzero(mask)
    dx, dy = xs - centre[0], ys - centre[1]
    s = dx * axis[0] + dy * axis[1]
    return Frame(centre, axis, normal), s, dx * normal[0] + dy * normal[1]


def edge_points(
    s: np.ndarray, t: np.ndarray, *, n_slices: int, percentile: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per slice of ``s``: its middle and the ``percentile`` and ``100 - percentile`` of ``t``.

    The percentiles are nearest-rank (a pixel's own ``t``); slices with
    fewer than 3 pixels are skipped. Returns float64 ``s_mid``, ``t_low``
    and ``t_high`` of equal length.
    """
    edges = np.linspace(s.min(), s.max(), n_slices + 1)
    which = np.clip(np.searchsorted(edges, s, side="right") - 1, 0, n_slices - 1)
    order = np.lexsort((t, which))  # by slice, then by t within it
    starts = np.searchsorted(which[order], np.arange(n_slices + 1))
    counts = np.diff(starts)
    keep = counts >= 3
    first, n = starts[:-1][keep], counts[keep]
    q = percentile / 100.0
    low = t[order[first + np.rint(q * (n - 1)).astype(np.intp)]]
    high = t[order[first + np.rint((1.0 - q) * (n - 1)).astype(np.intp)]]
    mids = 0.5 * (edges[:-1] + edges[1:])[keep]
    return mids, low, high


def fit_edge(s: np.ndarray, t: np.ndarray) -> EdgeLine:
    """The line ``t = slope s + offset`` through the points, Huber-robust (``cv2.fitLine``)."""
    pts = np.stack([s, t], 1).astype(np.float32)
    vx, vy, x0, y0 = (float(v) for v in cv2.fitLine(pts, cv2.DIST_HUBER, 0, 0.01, 0.01).ravel())
    if abs(vx) < 1e-6:  # a line across the axis: not an edge along it
        return EdgeLine(0.0, float(np.median(t)))
    slope = vy / vx
    return EdgeLine(slope, y0 - slope * x0)


def _gradient(gray: np.ndarray, blur_px: float) -> tuple[np.ndarray, np.ndarray]:
    g = np.asarray(gray, np.float32)
    if blur_px > 0:
        g = np.asarray(cv2.GaussianBlur(g, (0, 0), blur_px))
    return cv2.Sobel(g, cv2.CV_32F, 1, 0), cv2.Sobel(g, cv2.CV_32F, 0, 1)


def snap_edge(
    grad: tuple[np.ndarray, np.ndarray],
    frame: Frame,
    line: EdgeLine,
    s_range: tuple[float, float],
    *,
    max_slope: float,
    max_offset_px: float,
    n_steps: tuple[int, int] = (13, 17),
    n_samples: int = 64,
) -> EdgeLine:
    """The line near ``line`` along which the gradient across it is strongest.

    Tries ``n_steps`` slopes within ``+-max_slope`` and offsets within
    ``+-max_offset_px`` of ``line``; each candidate's score is the mean
    absolute gradient component along its normal over ``n_samples`` points
    between ``s_range`` that fall inside the picture. ``line`` itself is
    among the candidates, so the answer is never worse by that score.
    """
    gx, gy = grad
    rows, cols = gx.shape
    dk = np.linspace(-max_slope, max_slope, n_steps[0])[:, None, None]
    db = np.linspace(-max_offset_px, max_offset_px, n_steps[1])[None, :, None]
    s = np.linspace(s_range[0], s_range[1], n_samples)[None, None, :]
    k = line.slope + dk
    t = k * s + (line.offset + db)
    x = frame.centre[0] + s * frame.axis[0] + t * frame.normal[0]
    y = frame.centre[1] + s * frame.axis[1] + t * frame.normal[1]
    inside = (x >= 0) & (x <= cols - 1) & (y >= 0) & (y <= rows - 1)
    flat_x = x.reshape(1, -1).astype(np.float32)
    flat_y = y.reshape(1, -1).astype(np.float32)
    sx = cv2.remap(gx, flat_x, flat_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    sy = cv2.remap(gy, flat_x, flat_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    sx, sy = sx.reshape(x.shape), sy.reshape(x.shape)
    # the line's normal in the image: n - k d, normalised
    nx = frame.normal[0] - k * frame.axis[0]
    ny = frame.normal[1] - k * frame.axis[1]
    norm = np.hypot(nx, ny)
    across = np.abs(sx * (nx / norm) + sy * (ny / norm))
    count = inside.sum(axis=2)
    score = np.where(count >= n_samples // 4, (across * inside).sum(axis=2) / np.maximum(count, 1),
                     -np.inf)  # fmt: skip
    i, j = np.unravel_index(int(np.argmax(score)), score.shape)
    if not np.isfinite(score[i, j]):
        return line
    return EdgeLine(float(line.slope + dk[i, 0, 0]), float(line.offset + db[0, j, 0]))


def band_polygon(
    frame: Frame, low: EdgeLine, high: EdgeLine, s_range: tuple[float, float]
) -> np.ndarray:
    """The band's four corners, float64 ``(4, 2)`` image ``(x, y)``, in order around it."""
    s = np.array([s_range[0], s_range[1], s_range[1], s_range[0]])
    t = np.array([low.at(s[0]), low.at(s[1]), high.at(s[2]), high.at(s[3])])
    corners = frame.centre[None, :] + s[:, None] * frame.axis[None, :] + t[:, None] * frame.normal
    return np.asarray(corners, np.float64)


_SHIFT = 4  # fractional bits of the polygon's corners (1/16 px)


def _fill(shape: tuple[int, int], corners: np.ndarray) -> np.ndarray:
    out = np.zeros(shape, np.uint8)
    cv2.fillPoly(out, [np.rint(corners * (1 << _SHIFT)).astype(np.int32)], 1, cv2.LINE_8, _SHIFT)
    return out.view(bool)


def _shrunk(
    mask: np.ndarray, gray: np.ndarray, width_px: int
) -> tuple[np.ndarray, np.ndarray, float]:
    """The mask and picture at most ``width_px`` wide (area averaging) and the factor."""
    rows, cols = mask.shape
    if cols <= width_px:
        return mask, gray, 1.0
    size = (width_px, max(1, round(rows * width_px / cols)))
    small = cv2.resize(mask.view(np.uint8) * np.uint8(255), size, interpolation=cv2.INTER_AREA)
    g = cv2.resize(gray, size, interpolation=cv2.INTER_AREA)
    return small >= 128, g, cols / width_px


def _band_corners(mask: np.ndarray, gray: np.ndarray, o: BandOptions) -> np.ndarray | None:
    """The band's corners on ``mask`` (see :func:`fit_band`), or ``None``."""
    if np.count_nonzero(mask) < 20:
        return None
    frame, s, t = principal_frame(mask)
    mids, lows, highs = edge_points(s, t, n_slices=o.n_slices, percentile=o.edge_percentile)
    if mids.size < 4:
        return None
    low, high = fit_edge(mids, lows), fit_edge(mids, highs)
    s_range = (float(s.min()), float(s.max()))
    corners = band_polygon(frame, low, high, s_range)
    band = _fill(mask.shape, corners)
    union = np.count_nonzero(band | mask)
    if union == 0 or np.count_nonzero(band & mask) / union < o.min_agreement:
        return None
    if o.snap_slope > 0 or o.snap_offset_frac > 0:
        grad = _gradient(gray, o.snap_blur_frac * mask.shape[1])
        shift = o.snap_offset_frac * float(np.median(highs - lows))
        new_low = snap_edge(grad, frame, low, s_range, max_slope=o.snap_slope, max_offset_px=shift)
        new_high = snap_edge(grad, frame, high, s_range, max_slope=o.snap_slope,
                             max_offset_px=shift)  # fmt: skip
        # a gradient peaks between the last pixel in and the first out: the
        # band's pixel centres lie half a pixel inside it, as the mask's do
        new_low = EdgeLine(new_low.slope, new_low.offset + 0.5 * np.hypot(1.0, new_low.slope))
        new_high = EdgeLine(new_high.slope, new_high.offset - 0.5 * np.hypot(1.0, new_high.slope))
        ends = np.array(s_range)
        if np.all(new_high.at(ends) > new_low.at(ends)):  # the edges must not cross
            low, high = new_low, new_high
            corners = band_polygon(frame, new_low, new_high, s_range)
    extent = _extent(gray, frame, low, high, s_range, o)
    return corners if extent == s_range else band_polygon(frame, low, high, extent)


def _extent(
    gray: np.ndarray,
    frame: Frame,
    low: EdgeLine,
    high: EdgeLine,
    s_range: tuple[float, float],
    o: BandOptions,
) -> tuple[float, float]:
    """The band's extent: grown where the pipe goes on (:func:`grow_ends`), then its ends
    cut where they stop looking like it (:func:`trim_ends`)."""
    held = None
    if o.grow_frac > 0:
        held = _contrast_held(gray, frame, low, high, s_range, n_slices=o.n_slices,
                              frac=o.grow_frac)  # fmt: skip
        grown = s_range if held is None else _walk_out(held, s_range, n_slices=o.n_slices)
        if grown != s_range:  # the slices' grid moved with the extent: measure it again
            s_range = grown
            held = _contrast_held(gray, frame, low, high, s_range, n_slices=o.n_slices,
                                  frac=o.grow_frac)  # fmt: skip
    if o.end_mads > 0:
        band = _fill(gray.shape, band_polygon(frame, low, high, s_range))
        keep = None
        if held is not None:  # a slice that keeps the band's contrast with the seabed stays
            holds, k0, _ = held
            keep = np.zeros(o.n_slices, bool)  # the band's own slices, 0 at s_range[0]
            mine = holds[-k0 : -k0 + o.n_slices]
            keep[: mine.size] = mine
        s_range = trim_ends(gray, band, frame, s_range, n_slices=o.n_slices, mads=o.end_mads,
                            floor_frac=o.end_floor_frac, keep=keep)  # fmt: skip
    return s_range


def _holds_contrast(contrast: np.ndarray, k0: int, *, n_slices: int, frac: float) -> np.ndarray:
    """Per slice of all ``contrast`` (slice ``j`` is the band's ``j + k0``): whether it keeps
    the sign of the band's own contrast (the median over its ``n_slices`` slices) and at
    least ``frac`` of its size; all ``False`` when the band's contrast is under 0.01."""
    own = np.arange(contrast.size) + k0
    mine = (own >= 0) & (own < n_slices) & np.isfinite(contrast)
    if np.count_nonzero(mine) < 4:
        return np.zeros(contrast.size, bool)
    c0 = float(np.median(contrast[mine]))
    if abs(c0) < 0.01:
        return np.zeros(contrast.size, bool)
    with np.errstate(invalid="ignore"):
        same_sign = np.sign(contrast) == np.sign(c0)
        return np.asarray(np.isfinite(contrast) & same_sign & (np.abs(contrast) >= frac * abs(c0)))


def _nearest_rank_medians(values: np.ndarray, which: np.ndarray, n: int) -> np.ndarray:
    """Per bin ``0..n-1`` of ``which``: the nearest-rank median of ``values`` (the lower
    middle of an even count; NaN for a bin of fewer than 3), in one sort for all bins."""
    order = np.lexsort((values, which))
    starts = np.searchsorted(which[order], np.arange(n + 1))
    counts = np.diff(starts)
    out = np.full(n, np.nan)
    held = counts >= 3
    out[held] = values[order[starts[:-1][held] + (counts[held] - 1) // 2]]
    return out


def _slice_contrast(
    gray: np.ndarray, frame: Frame, low: EdgeLine, high: EdgeLine, *, s0: float, length: float
) -> tuple[np.ndarray, int]:
    """Per slice of the whole picture along the axis (``length`` long, from ``s0``), the
    contrast ``(inside - flank) / (inside + flank + 1)`` of the median gray between the two
    lines and that of the flanks beside them (as wide as the band), on every second pixel
    each way; and the index of the first slice (may be < 0)."""
    rows, cols = gray.shape
    ys, xs = np.mgrid[0:rows:2, 0:cols:2]
    ys, xs = ys.ravel(), xs.ravel()
    dx, dy = xs - frame.centre[0], ys - frame.centre[1]
    s = dx * frame.axis[0] + dy * frame.axis[1]
    t = dx * frame.normal[0] + dy * frame.normal[1]
    lo, hi = low.at(s), high.at(s)
    width = np.maximum(hi - lo, 1.0)
    k = np.floor((s - s0) / length).astype(np.intp)
    k0 = int(k.min())
    n = int(k.max()) - k0 + 1
    which = k - k0
    values = gray[ys, xs].astype(np.float64)
    parts = ((t >= lo) & (t <= hi), (t < lo) & (t >= lo - width), (t > hi) & (t <= hi + width))
    inside, left, right = (_nearest_rank_medians(values[p], which[p], n) for p in parts)
    flank = np.where(np.isnan(left), right, np.where(np.isnan(right), left, 0.5 * (left + right)))
    # Michelson's contrast: a shadow or a lamp's fall-off scales the pipe and the seabed
    # beside it alike and leaves it; an occluder or bare seabed brings it to zero
    return (inside - flank) / (inside + flank + 1.0), k0


def grow_ends(
    gray: np.ndarray,
    frame: Frame,
    low: EdgeLine,
    high: EdgeLine,
    s_range: tuple[float, float],
    *,
    n_slices: int,
    frac: float,
) -> tuple[float, float]:
    """The band's extent along its axis, grown where its inside keeps its contrast with its flanks.

    A segmenter may stop short of the pipe where it fades into the water's
    veiling light. Beyond each end of ``s_range``, slice by slice (the
    length of ``n_slices`` slices of it), on every second pixel each way:
    the median gray inside the band's two lines carried on, and on its two
    flanks (strips as wide as the band beside each line), and their
    Michelson contrast ``(inside - flank) / (inside + flank + 1)``, which a
    shadow or the lamp's fall-off leaves as it is. The band grows while that
    contrast has the sign of the band's own (the median over its slices)
    and at least ``frac`` of its size, up to the picture's edge; a slice
    with no pixels or no flank ends it.

    Parameters
    ----------
    gray
        uint8 ``(rows, cols)``: the picture.
    frame
        The band's axis (:func:`principal_frame`).
    low, high
        The band's edges.
    s_range
        Its extent along the axis.
    n_slices
        Slices of that extent (their length is the step).
    frac
        The least share of the band's contrast a slice must keep.

    Returns
    -------
    tuple of float
        The grown extent (``s_range`` itself when no slice qualifies, the
        band has fewer than four measured slices or a contrast under 0.01).
    """
    held = _contrast_held(gray, frame, low, high, s_range, n_slices=n_slices, frac=frac)
    return s_range if held is None else _walk_out(held, s_range, n_slices=n_slices)


_Held = tuple[np.ndarray, int, float]  # per slice whether it holds, the first slice, the length


def _contrast_held(
    gray: np.ndarray,
    frame: Frame,
    low: EdgeLine,
    high: EdgeLine,
    s_range: tuple[float, float],
    *,
    n_slices: int,
    frac: float,
) -> _Held | None:
    """:func:`_holds_contrast` on the slices of ``s_range``'s grid, with the grid's first
    index and slice length; ``None`` for an empty extent."""
    length = (s_range[1] - s_range[0]) / n_slices
    if length <= 0:
        return None
    contrast, k0 = _slice_contrast(gray, frame, low, high, s0=s_range[0], length=length)
    return _holds_contrast(contrast, k0, n_slices=n_slices, frac=frac), k0, length


def _walk_out(held: _Held, s_range: tuple[float, float], *, n_slices: int) -> tuple[float, float]:
    """``s_range`` grown slice by slice at both ends while the slices hold."""
    ok, k0, length = held
    n = ok.size
    if not ok.any():
        return s_range
    top = n_slices - 1 - k0
    while top + 1 < n and ok[top + 1]:
        top += 1
    bottom = -k0
    while bottom - 1 >= 0 and ok[bottom - 1]:
        bottom -= 1
    return (
        float(s_range[0] + (bottom + k0) * length),
        float(s_range[0] + (top + k0 + 1) * length),
    )


def trim_ends(
    gray: np.ndarray,
    band: np.ndarray,
    frame: Frame,
    s_range: tuple[float, float],
    *,
    n_slices: int,
    mads: float,
    floor_frac: float,
    keep: np.ndarray | None = None,
) -> tuple[float, float]:
    """The band's extent along its axis without ends that do not look like the rest of it.

    A pipe looks alike along its length over one frame; where a segmenter's
    mask runs on over an occluder (the vehicle's own frame in view, a
    housing, a flange), the band's inside changes at once. Per slice along
    the axis, the median gray of the band's pixels (every second one each
    way); the slices at either
    end whose median lies more than ``mads`` robust standard deviations
    (1.4826 x the median absolute deviation of the slice medians, at least
    ``floor_frac`` x their median) from the median of all slices are cut,
    up to the first slice that does not, or that ``keep`` marks: a slice
    darker or lighter than the rest but still standing out from the seabed
    beside it as the band does (under a shadow or a patch of light) is pipe.

    Parameters
    ----------
    gray
        uint8 ``(rows, cols)``: the picture.
    band
        bool ``(rows, cols)``: the band as drawn.
    frame
        The band's axis (:func:`principal_frame`).
    s_range
        The band's extent along the axis.
    n_slices
        Slices of that extent.
    mads, floor_frac
        The cut (see :class:`BandOptions`).
    keep
        Optional bool ``(n_slices,)``: slices of ``s_range`` never cut;
        ``None``: none.

    Returns
    -------
    tuple of float
        The kept extent: ``s_range`` itself when nothing is cut, or when
        fewer than four slices hold three pixels or more.
    """
    # every second pixel each way: medians of a quarter of the band, at a quarter of the cost
    ys, xs = np.nonzero(band[::2, ::2])
    if ys.size == 0:
        return s_range
    ys, xs = 2 * ys, 2 * xs
    s = (xs - frame.centre[0]) * frame.axis[0] + (ys - frame.centre[1]) * frame.axis[1]
    edges = np.linspace(s_range[0], s_range[1], n_slices + 1)
    which = np.clip(np.searchsorted(edges, s, side="right") - 1, 0, n_slices - 1)
    medians = _nearest_rank_medians(gray[ys, xs].astype(np.float64), which, n_slices)
    held = np.isfinite(medians)
    if np.count_nonzero(held) < 4:
        return s_range
    ref = float(np.median(medians[held]))
    sigma = 1.4826 * float(np.median(np.abs(medians[held] - ref)))
    sigma = max(sigma, floor_frac * max(ref, 1.0))
    like = held & (np.abs(medians - ref) <= mads * sigma)
    if keep is not None:
        like |= held & keep
    kept = np.flatnonzero(like)
    if kept.size < 2:
        return s_range
    return float(max(edges[kept[0]], s_range[0])), float(min(edges[kept[-1] + 1], s_range[1]))


def fit_band(
    mask: np.ndarray, gray: np.ndarray, options: BandOptions | None = None
) -> np.ndarray | None:
    """The band that explains ``mask``, its edges snapped to ``gray``'s; ``None`` if none does.

    Parameters
    ----------
    mask
        bool ``(rows, cols)``: one region (a segmenter's kept region).
    gray
        uint8 ``(rows, cols)``: the picture the mask was found on.
    options
        :class:`BandOptions` (``None``: the defaults).

    Returns
    -------
    numpy.ndarray or None
        bool ``(rows, cols)``: the band; ``None`` when the mask (shrunk to
        ``fit_width_px``) has fewer than 20 pixels, too few slices, or an
        IoU with the unsnapped band below ``options.min_agreement``.

    Raises
    ------
    ImageError
        If the two arrays are not 2-D of one shape.
    """
    o = BandOptions() if options is None else options
    mask = np.asarray(mask, bool)
    gray = np.asarray(gray)
    if mask.ndim != 2 or gray.shape != mask.shape:
        raise ImageError(f"fit_band: expected a 2-D mask and picture of one shape, got "
                         f"{mask.shape} and {gray.shape}")  # fmt: skip
    small, g, factor = _shrunk(mask, gray, o.fit_width_px)
    corners = _band_corners(small, g, o)
    if corners is None:
        return None
    # pixel centres: x_full + 0.5 = factor (x_small + 0.5)
    return _fill(mask.shape, (corners + 0.5) * factor - 0.5)

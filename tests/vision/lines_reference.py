"""The line method as it was before its long functions were split (issue 19), kept as the reference of its test.

A verbatim copy of ``src/pipetrack/vision/lines.py`` at commit 97ad92b, where
``measure_line``, ``choose_band`` and ``perceive_lines`` were each one long
function. ``test_lines_stages.py`` checks that the split module gives the
same lines, bands, masks and perceptions on rendered frames. Not part of the
package.
"""

# ruff: noqa
# mypy: ignore-errors

from __future__ import annotations

import math
import time
from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING, Literal, NamedTuple

import cv2
import numpy as np

from pipetrack.errors import ConfigError
from pipetrack.vision.image import downscale_gray, to_gray
from pipetrack.vision.overlay import to_bgr8
from pipetrack.vision.regions import ComponentStats, select_region

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.vision.perceive import Perception, Status, VisionOptions
    from pipetrack.vision.threshold import Polarity

__all__ = [
    "BandChoice",
    "LineMeasure",
    "LineOptions",
    "band_mask",
    "choose_band",
    "detect_edges",
    "find_band",
    "find_lines",
    "measure_line",
    "perceive_hybrid",
    "perceive_lines",
]

#: The ridge (cable) strip is looked for within this offset of the line,
#: with its side strips this far from it (pixels at ``search_width_px``).
_RIDGE_SHIFT_PX = 3
_RIDGE_SIDE_PX = (3, 9)

BandKind = Literal["pair", "ridge", "edge", "none"]


@dataclass(frozen=True)
class LineOptions:
    """Options of the line method (every default chosen on realset ``dev``).

    Pixel sizes are at the method's own working width ``search_width_px``, so they
    do not depend on the frame's size.

    Attributes
    ----------
    search_width_px
        The frame is resized to this width for the line search (the
        prototype's 320 px; the mask is drawn at perceive's working size).
    median_px, blur_sigma_px
        Median filter aperture (odd) and Gaussian sigma before Canny.
    canny_percentile, canny_low_ratio
        Canny's high threshold is this percentile of the gradient
        magnitude, its low threshold ``canny_low_ratio`` times that.
    border_px
        Edge pixels this close to the frame's border are cleared.
    hough_votes_frac
        Hough accumulator threshold as a fraction of the frame's smaller side.
    max_lines, nms_rho_px, nms_theta_deg
        At most this many Hough peaks, a peak dropped when within both
        ``nms_rho_px`` and ``nms_theta_deg`` of a stronger one.
    support_tol_px
        A line sample is supported when an edge pixel lies this close.
    max_gap_frac
        The supported stretch bridges gaps up to this fraction of the
        frame's diagonal.
    strip_px
        ``(near, far)`` offsets of the side strips from the line.
    min_support, min_step_contrast
        Rule 1: an edge's least support and step contrast.
    min_stretch_frac
        An edge's supported stretch is at least this fraction of the diagonal.
    min_partner_support
        Rule 3: the second edge of a pair needs only this support.
    border_frac, border_angle_deg
        Rule 2: a line hugs the border when its middle is within
        ``border_frac`` of the frame's size from one side and it is within
        ``border_angle_deg`` of that side's direction.
    max_pair_angle_deg, min_band_px
        Rule 3: the pair's largest angle and the band's least width.
    min_ridge_contrast, max_ridge_step, ridge_half_px
        Rule 4: a ridge's least ridge contrast, its largest step contrast
        (the sides alike) and the band's half width.
    ridge_join_deg, ridge_join_frac
        Rule 4: other ridge lines within this angle and this fraction of
        the frame's larger side of the best one are followed too.
    min_side_frac, max_side_frac
        Rule 5: the share of the frame one edge's pipe side may cover.
    """

    search_width_px: int = 320
    median_px: int = 7
    blur_sigma_px: float = 2.5
    canny_percentile: float = 95.0
    canny_low_ratio: float = 0.4
    border_px: int = 4
    hough_votes_frac: float = 0.12
    max_lines: int = 20
    nms_rho_px: float = 6.0
    nms_theta_deg: float = 5.0
    support_tol_px: float = 2.0
    max_gap_frac: float = 0.08
    strip_px: tuple[int, int] = (2, 9)
    min_support: float = 0.52
    min_partner_support: float = 0.4
    min_step_contrast: float = 0.3
    min_stretch_frac: float = 0.25
    border_frac: float = 0.1
    border_angle_deg: float = 20.0
    max_pair_angle_deg: float = 30.0
    min_band_px: float = 3.0
    min_ridge_contrast: float = 0.6
    max_ridge_step: float = 0.3
    ridge_half_px: float = 3.0
    ridge_join_deg: float = 20.0
    ridge_join_frac: float = 0.1
    min_side_frac: float = 0.1
    max_side_frac: float = 0.9

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "strip_px":
                ok = (
                    isinstance(value, tuple)
                    and len(value) == 2
                    and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
                    and 0 <= value[0] < value[1] <= 50
                )
                if not ok:
                    raise ConfigError(
                        f"strip_px: expected (near, far) integers, 0 <= near < far <= 50, "
                        f"got {value!r}"
                    )
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigError(f"{f.name}: expected a number, got {value!r}")
            if not math.isfinite(value) or value < 0:
                raise ConfigError(f"{f.name}: expected a finite number >= 0, got {value!r}")
        w = self.search_width_px
        if not isinstance(w, int) or not 32 <= w <= 4096:
            raise ConfigError(f"search_width_px: expected an integer in [32, 4096], got {w!r}")
        for name in ("max_lines", "border_px"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < (1 if name == "max_lines" else 0):
                raise ConfigError(f"{name}: expected an integer >= 1, got {value!r}")
        if not isinstance(self.median_px, int) or self.median_px % 2 == 0:
            raise ConfigError(f"median_px: expected an odd integer, got {self.median_px!r}")
        if not 0 < self.canny_percentile <= 100:
            raise ConfigError(
                f"canny_percentile: expected a number in (0, 100], got {self.canny_percentile!r}"
            )
        if self.min_side_frac > self.max_side_frac:
            raise ConfigError(
                f"min_side_frac: expected <= max_side_frac ({self.max_side_frac!r}), "
                f"got {self.min_side_frac!r}"
            )


class LineMeasure(NamedTuple):
    """One Hough line measured on the frame (coordinates at ``search_width_px``).

    Attributes
    ----------
    rho, theta
        The line ``x cos(theta) + y sin(theta) = rho`` (OpenCV's form).
    start, end
        ``(x, y)`` ends of its in-image part.
    support
        Share of its in-image samples within ``support_tol_px`` of an edge.
    stretch
        ``(t0, t1)``: its longest supported run, distances from ``start``.
    density
        Share of the samples of that stretch that are supported.
    contrast
        Step contrast of its two sides.
    ridge
        Ridge contrast: the largest, over strips 3 px wide within
        ``_RIDGE_SHIFT_PX`` of the line, of the strip's Lab distance to the
        nearer of its two side strips, over their spread.
    ridge_at
        Offset of that strip from the line (along ``+normal``).
    plus, minus
        Lab means of the side strips on the ``+normal`` and ``-normal`` side.
    border
        ``"left"``, ``"right"``, ``"top"``, ``"bottom"`` if it hugs that side,
        else ``""``.
    """

    rho: float
    theta: float
    start: tuple[float, float]
    end: tuple[float, float]
    support: float
    stretch: tuple[float, float]
    density: float
    contrast: float
    ridge: float
    ridge_at: float
    plus: tuple[float, float, float]
    minus: tuple[float, float, float]
    border: str

    @property
    def normal(self) -> np.ndarray:
        """Unit normal ``(cos theta, sin theta)``."""
        return np.array([math.cos(self.theta), math.sin(self.theta)])

    @property
    def direction(self) -> np.ndarray:
        """Unit direction from ``start`` to ``end``."""
        d = np.subtract(self.end, self.start)
        n = float(np.hypot(*d))
        return d / n if n > 0 else np.array([-math.sin(self.theta), math.cos(self.theta)])

    def point(self, t: float) -> np.ndarray:
        """The point at distance ``t`` from ``start`` along the line."""
        return np.asarray(np.asarray(self.start, np.float64) + t * self.direction)

    def offset(self, xy: np.ndarray) -> np.ndarray:
        """Signed distance of points ``(..., 2)`` from the line (positive on ``+normal``)."""
        return np.asarray(np.asarray(xy, np.float64) @ self.normal - self.rho)


class BandChoice(NamedTuple):
    """The chosen pipe band (polygons at ``search_width_px``; see the module docstring).

    Attributes
    ----------
    kind
        ``"pair"``, ``"ridge"``, ``"edge"`` or ``"none"``.
    polygons
        float (k, 2) ``(x, y)`` vertices of the band's polygons (several for
        a ridge followed by several lines), none for ``"none"``.
    cut
        Polygons of occluded border strips removed from the band.
    score
        The rule's score (``min(support x contrast)`` of its lines).
    reason
        A short account of the choice.
    lines
        Every measured line.
    """

    kind: BandKind
    polygons: tuple[np.ndarray, ...]
    cut: tuple[np.ndarray, ...]
    score: float
    reason: str
    lines: tuple[LineMeasure, ...]


# --- stages ---------------------------------------------------------------------------------


def _shrink(bgr: np.ndarray, width_px: int) -> np.ndarray:
    rows, cols = bgr.shape[:2]
    if cols == width_px:
        return bgr
    size = (width_px, max(round(rows * width_px / cols), 8))
    interp = cv2.INTER_AREA if cols > width_px else cv2.INTER_LINEAR
    return np.asarray(cv2.resize(bgr, size, interpolation=interp))


def detect_edges(small_bgr: np.ndarray, options: LineOptions) -> np.ndarray:
    """Canny edges of the blurred gray frame (uint8 0/255, the border cleared).

    Parameters
    ----------
    small_bgr
        BGR uint8 (H, W, 3) frame at the method's width.
    options
        ``median_px``, ``blur_sigma_px``, ``canny_percentile``,
        ``canny_low_ratio`` and ``border_px`` are used.

    Returns
    -------
    numpy.ndarray
        uint8 (H, W) edge map.
    """
    gray = cv2.cvtColor(small_bgr, cv2.COLOR_BGR2GRAY)
    smooth = cv2.GaussianBlur(
        cv2.medianBlur(gray, options.median_px), (0, 0), options.blur_sigma_px
    )
    gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0)
    gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1)
    high = float(np.percentile(cv2.magnitude(gx, gy), options.canny_percentile))
    if high <= 0:
        return np.zeros(gray.shape, np.uint8)
    edges = cv2.Canny(smooth, options.canny_low_ratio * high, high, L2gradient=True)
    b = options.border_px
    if b:
        edges[:b] = 0
        edges[-b:] = 0
        edges[:, :b] = 0
        edges[:, -b:] = 0
    return np.asarray(edges)


def find_lines(edges: np.ndarray, options: LineOptions) -> list[tuple[float, float]]:
    """The strongest Hough lines ``(rho, theta)`` of an edge map, strongest first.

    Parameters
    ----------
    edges
        uint8 (H, W) edge map.
    options
        ``hough_votes_frac``, ``max_lines``, ``nms_rho_px``, ``nms_theta_deg``.

    Returns
    -------
    list of (float, float)
        OpenCV's ``(rho, theta)`` of each line kept.
    """
    votes = max(int(options.hough_votes_frac * min(edges.shape)), 2)
    found = cv2.HoughLines(edges, 1, np.pi / 180, votes)
    out: list[tuple[float, float]] = []
    if found is None:
        return out
    tol = math.radians(options.nms_theta_deg)
    for rho, theta in found[:, 0]:
        close = False
        for r, t in out:
            dt = abs(float(theta) - t)
            if dt > math.pi / 2:  # the same line near theta = 0 and pi, rho flipped
                dt, dr = math.pi - dt, abs(float(rho) + r)
            else:
                dr = abs(float(rho) - r)
            if dr <= options.nms_rho_px and dt <= tol:
                close = True
                break
        if not close:
            out.append((float(rho), float(theta)))
        if len(out) >= options.max_lines:
            break
    return out


def _clip(
    rho: float, theta: float, shape: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray] | None:
    """The in-image ends of a line (``None`` when it misses the frame)."""
    rows, cols = shape
    c, s = math.cos(theta), math.sin(theta)
    x0, y0 = c * rho, s * rho
    far = 4.0 * (rows + cols)
    p1 = (round(x0 - far * s), round(y0 + far * c))
    p2 = (round(x0 + far * s), round(y0 - far * c))
    ok, a, b = cv2.clipLine((0, 0, cols, rows), p1, p2)
    if not ok:
        return None
    start, end = np.array(a, np.float64), np.array(b, np.float64)
    if np.hypot(*(end - start)) < 2:
        return None
    return start, end


def _longest_run(flags: np.ndarray, max_gap: int) -> tuple[int, int]:
    """``(first, last)`` indices of the longest run of ``True`` bridging gaps <= ``max_gap``."""
    idx = np.flatnonzero(flags)
    if idx.size == 0:
        return 0, -1
    breaks = np.flatnonzero(np.diff(idx) > max_gap + 1)
    starts = np.concatenate(([0], breaks + 1))
    ends = np.concatenate((breaks, [idx.size - 1]))
    k = int(np.argmax(idx[ends] - idx[starts]))
    return int(idx[starts[k]]), int(idx[ends[k]])


def _border_side(
    start: np.ndarray, end: np.ndarray, shape: tuple[int, int], o: LineOptions
) -> str:
    """The frame side a line hugs (rule 2), else ``""``."""
    rows, cols = shape
    d = end - start
    angle = math.degrees(math.atan2(abs(d[1]), abs(d[0])))  # 0 horizontal, 90 vertical
    near_x, near_y = o.border_frac * cols, o.border_frac * rows
    mid = (start + end) / 2
    if angle >= 90 - o.border_angle_deg:
        if mid[0] <= near_x:
            return "left"
        if mid[0] >= cols - 1 - near_x:
            return "right"
    if angle <= o.border_angle_deg:
        if mid[1] <= near_y:
            return "top"
        if mid[1] >= rows - 1 - near_y:
            return "bottom"
    return ""


def measure_line(
    lab: np.ndarray,
    distance: np.ndarray,
    rho: float,
    theta: float,
    options: LineOptions,
) -> LineMeasure | None:
    """Measure one line on the frame (support, stretch, contrasts, border).

    Parameters
    ----------
    lab
        float32 (H, W, 3) Lab frame at the method's width.
    distance
        float32 (H, W) distance of each pixel to the nearest edge pixel.
    rho, theta
        The line.
    options
        The options.

    Returns
    -------
    LineMeasure or None
        ``None`` when the line misses the frame.
    """
    shape = distance.shape[:2]
    ends = _clip(rho, theta, shape)
    if ends is None:
        return None
    start, end = ends
    length = float(np.hypot(*(end - start)))
    n_t = int(length) + 1
    t = np.linspace(0.0, length, n_t, dtype=np.float32)
    near, far = options.strip_px
    reach = far + _RIDGE_SHIFT_PX + 1
    offsets = np.arange(-reach, reach + 1, dtype=np.float32)
    direction = (end - start) / length
    normal = np.array([math.cos(theta), math.sin(theta)])
    xs = start[0] + t[:, None] * direction[0] + offsets[None, :] * normal[0]
    ys = start[1] + t[:, None] * direction[1] + offsets[None, :] * normal[1]
    map_x, map_y = xs.astype(np.float32), ys.astype(np.float32)
    strip = cv2.remap(lab, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    inside = (map_x >= 0) & (map_x <= shape[1] - 1) & (map_y >= 0) & (map_y <= shape[0] - 1)
    centre = map_x[:, reach : reach + 1], map_y[:, reach : reach + 1]
    on = cv2.remap(distance, *centre, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)[:, 0]
    supported = on <= options.support_tol_px
    support = float(np.mean(supported))
    diag = math.hypot(*shape)
    first, last = _longest_run(supported, max(int(options.max_gap_frac * diag), 0))
    sel = np.zeros(n_t, bool)
    if last >= first:
        sel[first : last + 1] = True
        stretch = (float(t[first]), float(t[last]))
        density = float(np.mean(supported[first : last + 1]))
    else:
        stretch, density = (0.0, 0.0), 0.0
    # Running sums over the offsets of the count, sum and sum of squares of
    # the stretch's samples in the frame: any strip's mean and spread (the
    # norm of its channel standard deviations) is then a difference of sums.
    weight = (sel[:, None] & inside).astype(np.float64)
    zero = np.zeros((1, 3))
    cum_n = np.concatenate(([0.0], np.cumsum(weight.sum(axis=0))))
    cum_s = np.concatenate((zero, np.cumsum(np.einsum("to,toc->oc", weight, strip), axis=0)))
    sq = np.einsum("to,toc->oc", weight, strip.astype(np.float64) ** 2)
    cum_q = np.concatenate((zero, np.cumsum(sq, axis=0)))

    def stats(low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Means (k, 3) and spreads (k,) of the strips of offsets ``low..high``."""
        lo, hi = low + reach, high + reach + 1
        n = cum_n[hi] - cum_n[lo]
        safe = np.maximum(n, 1.0)[:, None]
        mean = (cum_s[hi] - cum_s[lo]) / safe
        var = np.maximum((cum_q[hi] - cum_q[lo]) / safe - mean**2, 0.0)
        spread = np.where(n >= 2, np.sqrt(var.sum(axis=1)), np.inf)
        return mean, spread

    (plus, minus), (s_plus, s_minus) = stats(np.array([near, -far]), np.array([far, -near]))
    contrast = float(np.linalg.norm(plus - minus) / (s_plus + s_minus + 1.0))
    c = np.arange(-_RIDGE_SHIFT_PX, _RIDGE_SHIFT_PX + 1)
    mid, _ = stats(c - 1, c + 1)
    right, s_right = stats(c + _RIDGE_SIDE_PX[0], c + _RIDGE_SIDE_PX[1])
    left, s_left = stats(c - _RIDGE_SIDE_PX[1], c - _RIDGE_SIDE_PX[0])
    gap_rl = np.minimum(np.linalg.norm(mid - right, axis=1), np.linalg.norm(mid - left, axis=1))
    values = gap_rl / (0.5 * (s_right + s_left) + 1.0)
    best = int(np.argmax(values))
    ridge, ridge_at = max(float(values[best]), 0.0), float(c[best])
    return LineMeasure(
        rho=rho,
        theta=theta,
        start=(float(start[0]), float(start[1])),
        end=(float(end[0]), float(end[1])),
        support=support,
        stretch=stretch,
        density=density,
        contrast=contrast,
        ridge=ridge,
        ridge_at=ridge_at,
        plus=(float(plus[0]), float(plus[1]), float(plus[2])),
        minus=(float(minus[0]), float(minus[1]), float(minus[2])),
        border=_border_side(start, end, shape, options),
    )


# --- the rules ------------------------------------------------------------------------------


def _frame_polygon(shape: tuple[int, int]) -> np.ndarray:
    rows, cols = shape
    return np.array([[0, 0], [cols - 1, 0], [cols - 1, rows - 1], [0, rows - 1]], np.float64)


def _half_plane(line: LineMeasure, side: float, shape: tuple[int, int]) -> np.ndarray:
    """The frame's polygon on the ``side`` (+1 or -1) of ``line`` (Sutherland-Hodgman)."""
    poly = _frame_polygon(shape)
    d = side * line.offset(poly)
    out: list[np.ndarray] = []
    for k in range(len(poly)):
        p, q = poly[k], poly[(k + 1) % len(poly)]
        dp, dq = d[k], d[(k + 1) % len(poly)]
        if dp >= 0:
            out.append(p)
        if (dp >= 0) != (dq >= 0):
            out.append(p + (q - p) * (dp / (dp - dq)))
    return np.array(out, np.float64).reshape(-1, 2)


def _area_frac(poly: np.ndarray, shape: tuple[int, int]) -> float:
    if len(poly) < 3:
        return 0.0
    return float(cv2.contourArea(poly.astype(np.float32))) / float(shape[0] * shape[1])


def _occluder_cuts(lines: list[LineMeasure], shape: tuple[int, int]) -> tuple[np.ndarray, ...]:
    """Border strips behind border-hugging lines whose border side is the darker (rule 2)."""
    rows, cols = shape
    corner = {"left": (0.0, rows / 2), "right": (cols - 1.0, rows / 2),
              "top": (cols / 2, 0.0), "bottom": (cols / 2, rows - 1.0)}  # fmt: skip
    cuts = []
    for line in lines:
        if not line.border:
            continue
        side = 1.0 if line.offset(np.array(corner[line.border])) > 0 else -1.0
        outer, inner = (line.plus, line.minus) if side > 0 else (line.minus, line.plus)
        if outer[0] < inner[0]:  # L channel: the border strip is the darker
            cuts.append(_half_plane(line, side, shape))
    return tuple(cuts)


def _is_edge(line: LineMeasure, diag: float, o: LineOptions, min_support: float) -> bool:
    return (
        not line.border
        and line.support >= min_support
        and line.contrast >= o.min_step_contrast
        and line.stretch[1] - line.stretch[0] >= o.min_stretch_frac * diag
    )


def _inner(line: LineMeasure, towards: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(inner, outer) side means of ``line``, inner being the side holding ``towards``."""
    if line.offset(towards) >= 0:
        return np.array(line.plus), np.array(line.minus)
    return np.array(line.minus), np.array(line.plus)


def _reach(line: LineMeasure, gap: float) -> tuple[np.ndarray, np.ndarray]:
    """The ends of a line's stretch, each moved to the frame's border when within ``gap`` of it."""
    length = float(np.hypot(*np.subtract(line.end, line.start)))
    t0, t1 = line.stretch
    return line.point(0.0 if t0 <= gap else t0), line.point(length if length - t1 <= gap else t1)


def _pair_band(
    a: LineMeasure, b: LineMeasure, diag: float, o: LineOptions
) -> tuple[np.ndarray, str] | None:
    """The quadrilateral between two edges' supported stretches (rule 3), or ``None``."""
    da, db = a.direction, b.direction
    cos = float(da @ db)
    if abs(cos) < math.cos(math.radians(o.max_pair_angle_deg)):
        return None
    if cos < 0:
        db = -db
    axis = da + db
    axis /= np.linalg.norm(axis)
    gap = o.max_gap_frac * diag
    ends_a, ends_b = list(_reach(a, gap)), list(_reach(b, gap))
    u = [float(p @ axis) for p in ends_a + ends_b]
    u0, u1 = min(u), max(u)

    def at(line: LineMeasure, d: np.ndarray, value: float) -> np.ndarray:
        p0 = np.asarray(line.start, np.float64)
        return np.asarray(p0 + d * ((value - float(p0 @ axis)) / float(d @ axis)))

    # The width between the lines is linear along the axis: keep the range
    # where it is at least min_band_px, on the side of the wider end (edges
    # converging in perspective: the band stops where they meet).
    perp = np.array([-axis[1], axis[0]])
    w0 = float((at(b, db, u0) - at(a, da, u0)) @ perp)
    w1 = float((at(b, db, u1) - at(a, da, u1)) @ perp)
    sign = 1.0 if (w0 if abs(w0) >= abs(w1) else w1) > 0 else -1.0
    lo, hi = u0, u1
    if w1 != w0:
        cut = u0 + (sign * o.min_band_px - w0) * (u1 - u0) / (w1 - w0)
        if sign * (w1 - w0) > 0:
            lo = max(lo, cut)
        else:
            hi = min(hi, cut)
    elif sign * w0 < o.min_band_px:
        return None
    # Each edge's own stretch must lie mostly in that range (not an X).
    for line in (a, b):
        s0, s1 = sorted(float(line.point(t) @ axis) for t in line.stretch)
        if min(s1, hi) - max(s0, lo) < 0.5 * (s1 - s0):
            return None
    if hi - lo < o.min_stretch_frac * diag:
        return None
    qa = [at(a, da, lo), at(a, da, hi)]
    qb = [at(b, db, lo), at(b, db, hi)]
    w0, w1 = float((qb[0] - qa[0]) @ perp), float((qb[1] - qa[1]) @ perp)
    centre = (qa[0] + qa[1] + qb[0] + qb[1]) / 4
    in_a, out_a = _inner(a, centre)
    in_b, out_b = _inner(b, centre)
    if (in_a[0] - out_a[0]) * (in_b[0] - out_b[0]) <= 0:  # one lighter, one darker step
        return None
    return np.array([qa[0], qa[1], qb[1], qb[0]]), f"width {abs(w0):.0f}-{abs(w1):.0f} px"


def _follows(a: LineMeasure, b: LineMeasure, shape: tuple[int, int], o: LineOptions) -> bool:
    """Whether ``b`` follows the same thin ridge as ``a``: close in angle and position."""
    if abs(float(a.direction @ b.direction)) < math.cos(math.radians(o.ridge_join_deg)):
        return False
    mid = b.point((b.stretch[0] + b.stretch[1]) / 2) + b.normal * b.ridge_at
    return abs(float(a.offset(mid)) - a.ridge_at) <= o.ridge_join_frac * max(shape)


def _ridge_band(line: LineMeasure, o: LineOptions) -> np.ndarray:
    n = line.normal * o.ridge_half_px
    shift = line.normal * line.ridge_at
    p, q = line.point(line.stretch[0]) + shift, line.point(line.stretch[1]) + shift
    return np.array([p - n, q - n, q + n, p + n])


def choose_band(
    lines: list[LineMeasure], shape: tuple[int, int], options: LineOptions
) -> BandChoice:
    """Apply the rules of the module docstring to the measured lines.

    Parameters
    ----------
    lines
        The measured lines, strongest Hough peak first.
    shape
        ``(rows, cols)`` of the frame at the method's width.
    options
        The options.

    Returns
    -------
    BandChoice
        The chosen band, or kind ``"none"`` with the reason.
    """
    o = options
    diag = math.hypot(*shape)
    cuts = _occluder_cuts(lines, shape)
    edges = [ln for ln in lines if _is_edge(ln, diag, o, o.min_support)]
    partners = [ln for ln in lines if _is_edge(ln, diag, o, o.min_partner_support)]
    kept = tuple(lines)
    best: tuple[float, np.ndarray, str] | None = None
    for a in edges:
        for b in partners:
            if b is a or (b in edges and edges.index(b) < edges.index(a)):
                continue
            band = _pair_band(a, b, diag, o)
            if band is None:
                continue
            score = min(a.support * a.contrast, b.support * b.contrast)
            if best is None or score > best[0]:
                best = (score, band[0], band[1])
    if best is not None:
        return BandChoice("pair", (best[1],), cuts, best[0], f"two edges, {best[2]}", kept)

    def ridge_like(ln: LineMeasure, min_support: float) -> bool:
        return (
            not ln.border
            and ln.support >= min_support
            and ln.ridge >= o.min_ridge_contrast
            and ln.contrast <= o.max_ridge_step
            and ln.stretch[1] - ln.stretch[0] >= o.min_stretch_frac * diag
        )

    ridges = [ln for ln in lines if ridge_like(ln, o.min_support)]
    if ridges:
        r = max(ridges, key=lambda ln: ln.support * ln.ridge)
        near = [ln for ln in lines if ln is r or (ridge_like(ln, o.min_partner_support)
                                                  and _follows(r, ln, shape, o))]  # fmt: skip
        return BandChoice(
            "ridge",
            tuple(_ridge_band(ln, o) for ln in near),
            cuts,
            r.support * r.ridge,
            f"a thin ridge (a cable) along {len(near)} line(s)",
            kept,
        )
    rows, cols = shape
    centre = np.array([(cols - 1) / 2, (rows - 1) / 2])
    singles = []
    for ln in edges:
        side = 1.0 if ln.offset(centre) >= 0 else -1.0
        poly = _half_plane(ln, side, shape)
        if o.min_side_frac <= _area_frac(poly, shape) <= o.max_side_frac:
            singles.append((ln.support * ln.contrast, poly))
    if singles:
        score, poly = max(singles, key=lambda s: s[0])
        return BandChoice(
            "edge", (poly,), cuts, score, "one edge (the other outside the frame)", kept
        )
    if not lines:
        why = "no straight line"
    elif not edges:
        s = max((ln.support for ln in lines if not ln.border), default=0.0)
        why = f"no strong straight edge (best support {s:.2f} < {o.min_support:g} or faint)"
    else:
        why = "no edge pair, ridge or single edge bounds a plausible band"
    return BandChoice("none", (), cuts, 0.0, why, kept)


def find_band(
    image: np.ndarray, options: LineOptions | None = None, *, color_order: str = "bgr"
) -> tuple[BandChoice, tuple[int, int]]:
    """Run the line method's stages on a frame.

    Parameters
    ----------
    image
        The frame (any image :func:`pipetrack.vision.perceive` accepts).
    options
        The options (``None``: the defaults).
    color_order
        ``"bgr"`` or ``"rgb"``.

    Returns
    -------
    (BandChoice, (rows, cols))
        The choice, and the shape of the frame at the method's width (the
        polygons' coordinate frame).
    """
    o = LineOptions() if options is None else options
    small = _shrink(to_bgr8(image, color_order=color_order), o.search_width_px)
    edges = detect_edges(small, o)
    lab = cv2.cvtColor(small, cv2.COLOR_BGR2Lab).astype(np.float32)
    distance = cv2.distanceTransform((edges == 0).view(np.uint8), cv2.DIST_L2, 3)
    shape = (small.shape[0], small.shape[1])
    measured = [measure_line(lab, distance, r, t, o) for r, t in find_lines(edges, o)]
    lines = [m for m in measured if m is not None]
    return choose_band(lines, shape, o), shape


def band_mask(
    choice: BandChoice, from_shape: tuple[int, int], to_shape: tuple[int, int]
) -> np.ndarray:
    """Rasterise a band (and cut its occluded strips) at another size.

    Parameters
    ----------
    choice
        The band.
    from_shape, to_shape
        ``(rows, cols)`` of the polygons' frame and of the mask.

    Returns
    -------
    numpy.ndarray
        uint8 (rows, cols) 0/255 mask.
    """
    mask = np.zeros(to_shape, np.uint8)
    polygons = [p for p in choice.polygons if len(p) >= 3]
    if choice.kind == "none" or not polygons:
        return mask
    sx = to_shape[1] / from_shape[1]
    sy = to_shape[0] / from_shape[0]

    def pts(poly: np.ndarray) -> np.ndarray:
        scaled = (poly + 0.5) * np.array([sx, sy]) - 0.5
        return np.asarray(np.round(scaled * 16).astype(np.int32).reshape(-1, 1, 2))

    cv2.fillPoly(mask, [pts(p) for p in polygons], 255, cv2.LINE_8, shift=4)
    for cut in choice.cut:
        if len(cut) >= 3:
            cv2.fillPoly(mask, [pts(cut)], 0, cv2.LINE_8, shift=4)
    return mask


def perceive_lines(image: np.ndarray, options: VisionOptions) -> Perception:
    """:func:`~pipetrack.vision.perceive` with ``method="lines"``.

    Parameters
    ----------
    image
        The frame.
    options
        The vision options: their ``lines`` group (:class:`LineOptions`),
        and ``max_width_px``, ``color_order``, the region and segment options.

    Returns
    -------
    Perception
        The band as the kept region; ``"found"`` for an edge pair or a
        ridge, ``"low_confidence"`` for one edge, ``"lost"`` otherwise.
    """
    from pipetrack.vision.perceive import _region_result

    t_start = time.perf_counter()
    gray = to_gray(image, color_order=options.input.color_order)
    in_rows, in_cols = gray.shape
    work, scale = downscale_gray(gray, max_width_px=options.input.max_width_px)
    rows, cols = work.shape
    t_convert = time.perf_counter()
    choice, line_shape = find_band(image, options.lines, color_order=options.input.color_order)
    mask = band_mask(choice, line_shape, (rows, cols))
    t_lines = time.perf_counter()
    kept, stats = select_region(
        mask,
        label_downscale=options.region.label_downscale,
        shape_checks=False,
        min_area_frac=options.region.min_area_frac,
        min_elongation=options.region.min_elongation,
        area_scale=scale * scale,
        join_collinear=False,
    )
    t_label = time.perf_counter()

    def decide(st: ComponentStats, _visible: np.ndarray) -> tuple[Status, str]:
        if choice.kind == "none" or st.bbox is None:
            why = choice.reason if choice.kind == "none" else "band left no region"
            return "lost", "lines: " + why
        if choice.kind == "edge":
            return "low_confidence", "lines: " + choice.reason
        return "found", ""

    timings = {
        "convert": (t_convert - t_start) * 1e3,
        "threshold": (t_lines - t_convert) * 1e3,  # the line search and the band
        "morphology": 0.0,
        "label": (t_label - t_lines) * 1e3,
        "retry": 0.0,
    }
    return _region_result(
        kept,
        stats,
        work,
        options,
        decide=decide,
        method="lines",
        band_on="lines",
        scale=scale,
        in_shape=(in_rows, in_cols),
        timings_ms=timings,
        t_start=t_start,
    )


def perceive_hybrid(
    image: np.ndarray,
    options: VisionOptions,
    *,
    roi: np.ndarray | None = None,
    prior_threshold: int | None = None,
    prior_weight: float = 0.0,
    prior_polarity: Polarity | None = None,
    hysteresis: float = 0.5,
) -> Perception:
    """:func:`~pipetrack.vision.perceive` with ``method="hybrid"``.

    The threshold method's result when it is ``"found"`` (the paper's method
    where it is sure: clean, contrasted pipes), else the line method's
    (``"lost"`` included: the threshold method's ``"low_confidence"`` on a
    bare seabed is what real negatives gave, issue 19).

    Parameters
    ----------
    image
        The frame.
    options
        The vision options.
    roi, prior_threshold, prior_weight, prior_polarity, hysteresis
        The tracker's priors for the threshold method (see
        :func:`~pipetrack.vision.perceive.run_perception`).

    Returns
    -------
    Perception
        The chosen result; ``reason`` says when the line method was used.
    """
    from pipetrack.vision.perceive import run_perception

    t_start = time.perf_counter()
    first = run_perception(
        image,
        options.updated(method="threshold"),
        roi=roi,
        prior_threshold=prior_threshold,
        prior_weight=prior_weight,
        prior_polarity=prior_polarity,
        hysteresis=hysteresis,
    )
    if first.status == "found":
        return first
    chosen = lines = perceive_lines(image, options)
    note = f"hybrid: threshold method {first.status}, line method {lines.status}"
    timings = dict(chosen.timings_ms)
    timings["total"] = (time.perf_counter() - t_start) * 1e3
    reason = f"{chosen.reason}; {note}" if chosen.reason else note
    return replace(chosen, reason=reason, timings_ms=timings)

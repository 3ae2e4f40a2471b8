"""The per-frame perception: :func:`perceive` and its :class:`Perception` result.

The stages, in order (each timed in ``Perception.timings_ms``), each a
function that ``_perceive_once`` calls in turn (``_convert``, ``_threshold``,
``filter_mask``, ``_select``, ``_other_levels``, ``_grow_far``,
``_measure_region``, ``_describe_band``, ``_status``); the learned and line
methods share the last stages:

``convert``
    validate the image and convert it to 8-bit gray (:mod:`.image`), shrink it
    by area averaging when wider than ``max_width_px``, and cut off letterbox
    bars (:func:`.regions.find_picture`);
``threshold``
    the paper's Eq. (1) with the user band, or the automatic band and polarity
    (:mod:`.threshold`);
``morphology``
    opening then closing (:mod:`.morphology`);
``label``
    8-connected labelling and the kept region with its shape checks
    (:mod:`.regions`); in automatic mode, when the most extreme threshold
    class holds nothing pipe-like (a bold text overlay, a bright fish), the
    rest of the histogram is split again, at most twice (``retry``); then
    the kept region grows beyond its far end into the weaker mask of
    ``far_hysteresis`` (:func:`.regions.grow_far_end`);
``features``
    the (n, 6) sub-segment features, visibility, end points and direction
    (:mod:`.features`, :mod:`.geometry`).

The status is ``"lost"`` when no pipe-like region is kept (or, in automatic
mode, the contrast is below ``min_contrast``), ``"low_confidence"`` when a
region is kept but the pipe is in fewer than two segments, a second region is
at least half as large, or the contrast is below 1.5 x ``min_contrast``, and
``"found"`` otherwise; ``reason`` says why. With ``polarity="auto"`` a lost
frame is perceived once more with the other polarity and a contrast floor of
``retry_min_contrast``, and that result is kept if it is not lost.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from functools import cached_property, lru_cache
from typing import TYPE_CHECKING, Any, Literal, NamedTuple, Unpack

import cv2
import numpy as np

from pipetrack._frozen import replaced, stored
from pipetrack.errors import ConfigError
from pipetrack.vision.features import fit_axis_of_profiles, matrix_features, profile_matrix
from pipetrack.vision.geometry import (
    half_segment_edges,
)
from pipetrack.vision.image import downscale_gray, to_gray
from pipetrack.vision.morphology import filter_mask
from pipetrack.vision.options import (
    FAR_HYSTERESIS,
    METHODS,
    Method,
    VisionKeywords,
    VisionOptions,
)
from pipetrack.vision.regions import (
    ComponentStats,
    Picture,
    far_end_rows,
    find_picture,
    grow_far_end,
    select_region,
    upsample_binary,
)
from pipetrack.vision.threshold import (
    Polarity,
    Threshold,
    auto_threshold,
    band_mask,
    level_mask,
)

if TYPE_CHECKING:  # pragma: no cover
    from collections.abc import Callable, Sequence

    from matplotlib.figure import Figure

__all__ = [
    "FAR_HYSTERESIS",
    "METHODS",
    "EndPoints",
    "Method",
    "Perception",
    "Status",
    "VisionOptions",
    "perceive",
    "perceive_with",
]

Status = Literal["found", "lost", "low_confidence"]
_LEVELS = 2  # extra threshold levels tried when the first holds nothing pipe-like
#: A kept region spanning less than this fraction of the picture's height and
#: width is a short stretch: in automatic mode it needs a contrast of at least
#: 1.5 x ``min_contrast`` (else the frame is lost): a bare seabed's texture
#: and noise make short, faint blobs, a pipe's end or a stretch next to a gap
#: is short but stands out.
SHORT_SPAN_FRAC = 1 / 3


class EndPoints(NamedTuple):
    """Near and far end points of the pipeline, ``(row, col)`` in input pixels.

    Pixel centres are at integer coordinates.

    Attributes
    ----------
    near
        The lower end in the image (nearer the vehicle).
    far
        The upper end.
    """

    near: tuple[float, float]
    far: tuple[float, float]


@dataclass(frozen=True, eq=False)
class Perception:
    """What :func:`perceive` saw in one frame (immutable; arrays are read-only).

    Attributes
    ----------
    features
        float64 (n, 6): row 0 = the bottom segment (nearest the vehicle, step
        1), columns x1..x6 in FIS order (areas of sub-segments 1-4, positions in
        the upper and lower half), in [0, 1] (a fuzzy system clips them into
        its universes). See :mod:`.features`.
    visible
        bool (n,): whether the segment holds pipe pixels.
    status
        ``"found"``, ``"lost"`` or ``"low_confidence"``.
    reason
        Why the status is not ``"found"`` (empty when it is).
    band
        ``(T1, T2)`` used, ``T1 < value <= T2``, on the image named by
        ``band_on``.
    band_on
        ``"gray"``, ``"flattened"`` or ``"clahe"`` (see :mod:`.threshold`).
    polarity
        ``"light"`` or ``"dark"``.
    method
        ``"band"`` or the automatic method.
    contrast
        d-prime of the automatic threshold (``nan`` in band mode).
    polarity_score
        In [-1, 1], positive for a light pipe (``nan`` in band mode).
    residual_threshold
        The automatic threshold on the residual (``None`` in band mode).
    components
        :class:`~pipetrack.vision.regions.ComponentStats` (bbox in input pixels).
    end_points
        :class:`EndPoints` in input pixels, or ``None`` if lost.
    direction_deg
        Direction of the pipe in the image: 0 = straight up, positive = leaning
        to the right at the top; ``None`` if lost.
    timings_ms
        Stage name -> milliseconds (``convert``, ``threshold``, ``morphology``,
        ``label``, ``retry`` (extra threshold levels, usually 0), ``features``,
        ``total``).
    image_shape
        ``(H, W)`` of the input.
    work_shape
        ``(rows, cols)`` of the working image (after shrinking).
    scale
        Input pixels per working pixel.
    picture
        ``(row0, row1, col0, col1)``, the picture inside letterbox bars, in input
        pixels (half-open).
    segment_edges
        The ``2 n + 1`` half-segment row edges in input pixels, bottom first.
    options
        The :class:`VisionOptions` used.
    confidence
        The learned segmenter's probability that a pipe is in view (methods
        ``"learned"`` and ``"auto"``; ``nan`` for the threshold method).
    """

    features: np.ndarray
    visible: np.ndarray
    status: Status
    reason: str
    band: tuple[int, int]
    band_on: str
    polarity: Polarity
    method: str
    contrast: float
    polarity_score: float
    residual_threshold: int | None
    components: ComponentStats
    end_points: EndPoints | None
    direction_deg: float | None
    timings_ms: dict[str, float]
    image_shape: tuple[int, int]
    work_shape: tuple[int, int]
    scale: float
    picture: tuple[int, int, int, int]
    segment_edges: np.ndarray
    options: VisionOptions
    _kept: np.ndarray = field(repr=False)
    _work_picture: Picture = field(repr=False)
    confidence: float = math.nan

    @property
    def found(self) -> bool:
        """True unless the status is ``"lost"``."""
        return self.status != "lost"

    @cached_property
    def mask(self) -> np.ndarray:
        """(H, W) bool, the kept pipeline region at the input resolution.

        Computed on first access (nearest-neighbour upscaling of the working
        mask when the frame was shrunk) and then cached.
        """
        work = np.zeros(self.work_shape, np.uint8)
        p = self._work_picture
        work[p.row0 : p.row1, p.col0 : p.col1] = self._kept
        factor = self._exact_factor()
        if factor is not None:
            work = upsample_binary(work, factor)
        else:
            rows, cols = self.image_shape
            work = np.asarray(cv2.resize(work, (cols, rows), interpolation=cv2.INTER_NEAREST))
        out = work.astype(bool)
        out.setflags(write=False)
        return out

    @cached_property
    def mask_box(self) -> tuple[tuple[slice, slice], np.ndarray] | None:
        """The bounding box of :attr:`mask` and the mask inside it; ``None`` if it is empty.

        ``((rows, cols), crop)``: slices in input pixels and the read-only
        bool ``crop`` equal to ``mask[rows, cols]``. When the frame was kept
        at its size or shrunk by exactly 2, 4 or 8, both come from the
        working mask without building the full-size one (2 MB for a 1080p
        frame), which is what drawing the overlay needs.
        """
        factor = self._exact_factor()
        if factor is None or "mask" in self.__dict__:
            full = self.mask
            x, y, w, h = cv2.boundingRect(full.view(np.uint8))
            if w == 0 or h == 0:
                return None
            box = slice(y, y + h), slice(x, x + w)
            return box, full[box]
        kept = np.ascontiguousarray(self._kept)
        x, y, w, h = cv2.boundingRect(kept)
        if w == 0 or h == 0:
            return None
        crop = upsample_binary(np.ascontiguousarray(kept[y : y + h, x : x + w]), factor)
        crop = crop.view(bool)
        crop.setflags(write=False)
        r0 = (self._work_picture.row0 + y) * factor
        c0 = (self._work_picture.col0 + x) * factor
        return (slice(r0, r0 + h * factor), slice(c0, c0 + w * factor)), crop

    def _exact_factor(self) -> int | None:
        """1, 2, 4 or 8 when the input is exactly that many times the working size, else None."""
        if self.work_shape == self.image_shape:
            return 1
        rows, cols = self.image_shape
        factor = cols // self.work_shape[1]
        exact = factor in (2, 4, 8) and (rows, cols) == (
            self.work_shape[0] * factor,
            self.work_shape[1] * factor,
        )
        return factor if exact else None

    @property
    def work_mask(self) -> np.ndarray:
        """uint8 0/1 kept region of the picture at working resolution (read-only view)."""
        return self._kept

    def overlay(
        self,
        image: np.ndarray | None = None,
        *,
        set_points: Sequence[float] | None = None,
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        """Draw the paper's Figs. 2-4 on the frame; see :func:`.overlay.draw_overlay`.

        Parameters
        ----------
        image
            The frame that was perceived (any accepted image type); ``None``
            draws on the mask shown in gray.
        set_points
            Optional set points in [0, 180] (90 = straight), one per segment,
            drawn as arrows.
        out
            A C-contiguous BGR uint8 ``(H, W, 3)`` array to draw in (reused
            by writers of many frames); ``None`` draws on a new array.

        Returns
        -------
        numpy.ndarray
            BGR uint8 (H, W, 3) picture (``out`` when given).
        """
        from pipetrack.vision.overlay import draw_overlay

        return draw_overlay(self, image, set_points=set_points, out=out)

    def to_dict(self) -> dict[str, object]:
        """The measurements as plain JSON-ready values (no mask, no options).

        Returns
        -------
        dict
            ``status``, ``reason``, ``features`` (lists, bottom segment
            first), ``visible``, ``band``, ``band_on``, ``polarity``,
            ``method``, ``contrast``, ``polarity_score``,
            ``residual_threshold``, ``confidence``, ``end_points``
            (``{"near": [row, col], "far": [row, col]}`` or ``None``),
            ``direction_deg``, ``timings_ms``, ``image_shape``, ``work_shape``,
            ``scale``, ``picture``, ``segment_edges``; NaN is ``None``.
        """

        def num(v: float | None) -> float | None:
            return None if v is None or not math.isfinite(v) else float(v)

        ends = self.end_points
        return {
            "status": self.status,
            "reason": self.reason,
            "features": np.asarray(self.features, dtype=np.float64).tolist(),
            "visible": np.asarray(self.visible, dtype=bool).tolist(),
            "band": [int(self.band[0]), int(self.band[1])],
            "band_on": self.band_on,
            "polarity": self.polarity,
            "method": self.method,
            "contrast": num(self.contrast),
            "polarity_score": num(self.polarity_score),
            "residual_threshold": self.residual_threshold,
            "confidence": num(self.confidence),
            "end_points": (
                None
                if ends is None
                else {"near": [float(v) for v in ends.near], "far": [float(v) for v in ends.far]}
            ),
            "direction_deg": num(self.direction_deg),
            "timings_ms": {k: float(v) for k, v in self.timings_ms.items()},
            "image_shape": list(self.image_shape),
            "work_shape": list(self.work_shape),
            "scale": float(self.scale),
            "picture": list(self.picture),
            "segment_edges": np.asarray(self.segment_edges).tolist(),
        }

    def plot(
        self,
        image: np.ndarray | None = None,
        *,
        set_points: Sequence[float] | None = None,
        ax: Any = None,
    ) -> Figure:
        """The :meth:`overlay` in a figure (:func:`pipetrack.plots.analysis.plot_image`).

        Parameters
        ----------
        image
            The frame that was perceived; ``None`` draws on the mask.
        set_points
            Optional set points drawn as arrows.
        ax
            Axes to draw on; ``None`` makes a new figure.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from pipetrack.plots.analysis import plot_image

        return plot_image(
            np.asarray(self.overlay(image, set_points=set_points), dtype=np.uint8),
            title=f"{self.status}" + (f": {self.reason}" if self.reason else ""),
            ax=ax,
        )


def _polarity_of_band(gray: np.ndarray, kept: np.ndarray) -> Polarity:
    """Light if the kept region is brighter on average than the rest of the picture."""
    inside = cv2.mean(gray, mask=kept)[0]
    outside = cv2.mean(gray, mask=(kept == 0).view(np.uint8))[0]
    return "light" if inside >= outside else "dark"


class _Measured(NamedTuple):
    """The kept region measured: the paper's features and its axis, in input pixels."""

    features: np.ndarray
    visible: np.ndarray
    edges: np.ndarray
    end_points: EndPoints | None
    direction_deg: float | None
    stats: ComponentStats  # bbox in input pixels


def _measure_region(
    kept: np.ndarray,
    stats: ComponentStats,
    options: VisionOptions,
    *,
    scale: float,
    offset_rc: tuple[int, int],
    in_shape: tuple[int, int],
) -> _Measured:
    """Measure the kept region of a working picture (a stage of every method).

    ``kept`` is the working picture's mask; ``offset_rc`` is where that
    picture starts in the downscaled image and ``scale`` the factor back to
    input pixels, so the end points and the bbox come back in input pixels.
    """
    rows, cols = kept.shape
    prof = profile_matrix(kept, stats.bbox)
    edges = half_segment_edges(
        rows,
        options.segments.n_segments,
        segmentation=options.segments.segmentation,
        camera=options.segments.camera,
        ground_range_m=options.segments.ground_range_m,
    )
    features, visible = matrix_features(prof, edges, cols)
    axis = fit_axis_of_profiles(kept, prof) if stats.bbox is not None else None
    row0, col0 = offset_rc

    def to_input(rc: tuple[float, float]) -> tuple[float, float]:
        return ((rc[0] + row0 + 0.5) * scale - 0.5, (rc[1] + col0 + 0.5) * scale - 0.5)

    end_points = None if axis is None else EndPoints(to_input(axis.near), to_input(axis.far))
    direction = None if axis is None else axis.direction_deg
    if stats.bbox is not None:
        r0, c0, r1, c1 = stats.bbox
        bbox = (
            math.floor((r0 + row0) * scale),
            math.floor((c0 + col0) * scale),
            min(math.ceil((r1 + row0) * scale), in_shape[0]),
            min(math.ceil((c1 + col0) * scale), in_shape[1]),
        )
        stats = replaced(stats, bbox=bbox)  # dataclasses.replace, for a quarter of its cost
    return _Measured(features, visible, edges, end_points, direction, stats)


def _nothing_seen(edges: np.ndarray, rows: int, cols: int) -> tuple[np.ndarray, np.ndarray]:
    """The features and visibility of an empty mask (a region rejected after selection)."""
    return matrix_features(np.zeros((rows, 3), np.float64), edges, cols)


def _region_result(
    kept: np.ndarray,
    stats: ComponentStats,
    work: np.ndarray,
    options: VisionOptions,
    *,
    decide: Callable[[ComponentStats, np.ndarray], tuple[Status, str]],
    method: str,
    band_on: str,
    scale: float,
    in_shape: tuple[int, int],
    timings_ms: dict[str, float],
    t_start: float,
    confidence: float = math.nan,
) -> Perception:
    """The last stages of a method that segments the whole working picture.

    The learned and the line methods: measure the kept region (the paper's
    features), the status from ``decide(stats, visible)``, the polarity
    measured on the region, nothing seen when the status is ``"lost"``, and
    the :class:`Perception` (no band threshold: ``band`` is the mask's own
    127/255 cut). ``timings_ms`` holds the stages before; this adds
    ``features`` and ``total`` (since ``t_start``, a ``perf_counter`` time).
    """
    t_features = time.perf_counter()
    rows, cols = work.shape
    measured = _measure_region(kept, stats, options, scale=scale, offset_rc=(0, 0),
                               in_shape=in_shape)  # fmt: skip
    features, visible, edges = measured.features, measured.visible, measured.edges
    end_points, direction, stats = measured.end_points, measured.direction_deg, measured.stats
    status, reason = decide(stats, visible)
    polarity = _polarity_of_band(work, kept) if stats.bbox is not None else "light"
    if status == "lost":
        end_points, direction = None, None
        if stats.bbox is not None:
            kept = np.zeros_like(kept)
            features, visible = _nothing_seen(edges, rows, cols)
    t_end = time.perf_counter()
    timings = {**timings_ms, "features": (t_end - t_features) * 1e3,
               "total": (t_end - t_start) * 1e3}  # fmt: skip
    return stored(  # Perception(...), for a ninth of its cost
        Perception,
        features=_readonly(features),
        visible=_readonly(visible),
        status=status,
        reason=reason,
        band=(127, 255),
        band_on=band_on,
        polarity=polarity,
        method=method,
        contrast=math.nan,
        polarity_score=math.nan,
        residual_threshold=None,
        components=stats,
        end_points=end_points,
        direction_deg=direction,
        timings_ms=timings,
        image_shape=in_shape,
        work_shape=(rows, cols),
        scale=scale,
        picture=(0, in_shape[0], 0, in_shape[1]),
        segment_edges=_readonly(edges * scale),
        options=options,
        _kept=_readonly(kept),
        _work_picture=Picture(0, rows, 0, cols),
        confidence=confidence,
    )


def _span_frac(bbox: tuple[int, int, int, int] | None, shape: tuple[int, int]) -> float:
    """Largest of the kept region's height and width as fractions of the picture's."""
    if bbox is None:
        return 0.0
    r0, c0, r1, c1 = bbox
    return max((r1 - r0) / shape[0], (c1 - c0) / shape[1])


def _status(
    stats: ComponentStats,
    visible: np.ndarray,
    contrast: float,
    options: VisionOptions,
    span_frac: float = 1.0,
) -> tuple[Status, str]:
    if stats.bbox is None:
        return "lost", "no pipe-like region: " + "; ".join(stats.rejected)
    if not math.isnan(contrast) and contrast < options.status.min_contrast:
        return "lost", f"contrast {contrast:.2f} < min_contrast {options.status.min_contrast:g}"
    strong = 1.5 * options.status.min_contrast
    if not math.isnan(contrast) and span_frac < SHORT_SPAN_FRAC and contrast < strong:
        return "lost", (
            f"short faint region: spans {span_frac:.0%} < {SHORT_SPAN_FRAC:.0%} of the "
            f"picture with contrast {contrast:.2f} < {strong:g}"
        )
    reasons = []
    n_visible = int(np.count_nonzero(visible))
    if n_visible < min(2, visible.size):
        reasons.append(f"pipe in {n_visible} of {visible.size} segments")
    if stats.second_area_frac >= 0.5 * stats.kept_area_frac:
        reasons.append(
            f"second region {stats.second_area_frac:.1%} vs kept {stats.kept_area_frac:.1%}"
        )
    if not math.isnan(contrast) and contrast < 1.5 * options.status.min_contrast:
        reasons.append(f"contrast {contrast:.2f} < {1.5 * options.status.min_contrast:g}")
    if reasons:
        return "low_confidence", "; ".join(reasons)
    return "found", ""


def _status_learned(
    stats: ComponentStats, visible: np.ndarray, presence: float, options: VisionOptions
) -> tuple[Status, str]:
    """The learned method's status from the network's presence probability (:mod:`.learned`)."""
    if presence < 0.5:
        return "lost", f"network: no pipe in view (presence {presence:.2f} < 0.5)"
    if stats.bbox is None:
        return "lost", "network: no region kept: " + "; ".join(stats.rejected)
    reasons = []
    if presence < options.learned.learned_confidence:
        reasons.append(f"presence {presence:.2f} < {options.learned.learned_confidence:g}")
    n_visible = int(np.count_nonzero(visible))
    if n_visible < min(2, visible.size):
        reasons.append(f"pipe in {n_visible} of {visible.size} segments")
    if stats.second_area_frac >= 0.5 * stats.kept_area_frac:
        reasons.append(
            f"second region {stats.second_area_frac:.1%} vs kept {stats.kept_area_frac:.1%}"
        )
    if reasons:
        return "low_confidence", "; ".join(reasons)
    return "found", ""


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


def run_perception(
    image: np.ndarray,
    options: VisionOptions,
    *,
    roi: np.ndarray | None = None,
    prior_threshold: int | None = None,
    prior_weight: float = 0.0,
    prior_polarity: Polarity | None = None,
    hysteresis: float = 0.5,
) -> Perception:
    """:func:`perceive` with options already validated, and the tracker's priors.

    Parameters
    ----------
    image
        The frame.
    options
        The options.
    roi
        uint8 0/255 mask of the working picture outside which the threshold
        mask is cleared (the tracker's region of interest), or ``None``; an ROI
        whose shape is not the picture's is ignored.
    prior_threshold, prior_weight
        Automatic mode: blend the frame's residual threshold with this prior,
        ``t = (1 - w) t_frame + w t_prior`` (the tracker's band smoothing).
    prior_polarity, hysteresis
        Automatic mode with ``polarity="auto"``: keep ``prior_polarity`` unless
        the frame's polarity score is at least ``hysteresis`` in magnitude.

    Returns
    -------
    Perception
        The result.
    """
    if options.method in ("lines", "hybrid"):  # the line method (no tracker priors)
        from pipetrack.vision.lines import perceive_hybrid, perceive_lines

        if options.method == "lines":
            return perceive_lines(image, options)
        return perceive_hybrid(image, options, roi=roi, prior_threshold=prior_threshold,
                               prior_weight=prior_weight, prior_polarity=prior_polarity,
                               hysteresis=hysteresis)  # fmt: skip
    if options.method != "threshold":  # the learned segmenter (no tracker priors)
        from pipetrack.vision.learned import perceive_learned

        return perceive_learned(image, options)
    priors = _Priors(prior_threshold, prior_weight, prior_polarity, hysteresis)
    first = _perceive_once(image, options, roi=roi, priors=priors)
    if first.status != "lost" or not _retries_polarity(options):
        return first
    return retry_other_polarity(image, options, first, roi)


def _retries_polarity(options: VisionOptions) -> bool:
    """Whether a lost frame is perceived again with the other polarity."""
    return (
        options.threshold.band is None
        and options.threshold.polarity == "auto"
        and options.recovery.retry_min_contrast is not None
    )


def retry_other_polarity(
    image: np.ndarray, options: VisionOptions, first: Perception, roi: np.ndarray | None
) -> Perception:
    """A lost frame again, with the polarity the automatic test did not choose.

    The second result is kept if it is not lost with ``min_contrast =
    retry_min_contrast``; else the first, with both reasons.
    """
    other: Polarity = "dark" if first.polarity == "light" else "light"
    assert options.recovery.retry_min_contrast is not None
    retry_options = options.updated(
        polarity=other, min_contrast=options.recovery.retry_min_contrast, retry_min_contrast=None
    )
    second = _perceive_once(image, retry_options, roi=roi)
    if second.status == "lost":
        result = first
        reason = f"{first.reason}; {other} polarity also lost: {second.reason}"
    else:
        result = second
        note = f"{other} polarity ({first.polarity} lost: {first.reason})"
        reason = f"{second.reason}; {note}" if second.reason else note
    timings = dict(result.timings_ms)
    spent = first.timings_ms["total"] + second.timings_ms["total"]
    timings["retry"] += spent - result.timings_ms["total"]
    timings["total"] = spent
    return replace(result, reason=reason, options=options, timings_ms=timings)


class _Working(NamedTuple):
    """The ``convert`` stage's output: the gray working picture and how it maps back."""

    in_shape: tuple[int, int]  # input (rows, cols)
    work_shape: tuple[int, int]  # the downscaled image's (rows, cols)
    scale: float  # input pixels per working pixel
    picture: Picture  # the part inside letterbox bars, in working pixels
    gray: np.ndarray  # that part, uint8, contiguous


class _Priors(NamedTuple):
    """The tracker's priors for the automatic threshold (none by default)."""

    threshold: int | None = None
    weight: float = 0.0
    polarity: Polarity | None = None
    hysteresis: float = 0.5


_NO_PRIORS = _Priors()


def _convert(image: np.ndarray, options: VisionOptions) -> _Working:
    """Stage ``convert``: gray, shrunk to the working width, letterbox bars cut off."""
    gray = to_gray(image, color_order=options.input.color_order)
    work, scale = downscale_gray(gray, max_width_px=options.input.max_width_px)
    rows, cols = work.shape
    pic = find_picture(work) if options.input.letterbox else Picture(0, rows, 0, cols)
    g = work[pic.row0 : pic.row1, pic.col0 : pic.col1]
    if not pic.is_full:
        g = np.ascontiguousarray(g)
    return _Working((gray.shape[0], gray.shape[1]), (rows, cols), scale, pic, g)


def _threshold(
    g: np.ndarray, options: VisionOptions, priors: _Priors, roi: np.ndarray | None
) -> tuple[np.ndarray, Threshold | None]:
    """Stage ``threshold``: the paper's Eq. (1) with the given band, or the automatic one.

    Returns the mask (cut to the region of interest) and the automatic
    threshold (``None`` with a given band).
    """
    if options.threshold.band is not None:
        th, mask = None, band_mask(g, options.threshold.band)
    else:
        th = auto_threshold(
            g,
            polarity=options.threshold.polarity,
            method=options.threshold.auto_method,
            prior_threshold=priors.threshold,
            prior_weight=priors.weight,
            prior_polarity=priors.polarity,
            hysteresis=priors.hysteresis,
            weak_frac=options.recovery.far_hysteresis,
        )
        mask = th.mask
    if roi is not None:
        mask = cv2.bitwise_and(mask, roi)
    return mask, th


def _select(
    mask: np.ndarray, options: VisionOptions, scale: float
) -> tuple[np.ndarray, ComponentStats]:
    """Stage ``label``: the kept region of a filtered mask (:func:`.regions.select_region`)."""
    return select_region(
        mask,
        label_downscale=options.region.label_downscale,
        shape_checks=options.region.shape_checks,
        min_area_frac=options.region.min_area_frac,
        min_elongation=options.region.min_elongation,
        area_scale=scale * scale,
        join_collinear=options.recovery.join_collinear,
    )


def _other_levels(
    g: np.ndarray,
    th: Threshold,
    kept: np.ndarray,
    stats: ComponentStats,
    options: VisionOptions,
    *,
    roi: np.ndarray | None,
    scale: float,
) -> tuple[Threshold, np.ndarray, ComponentStats, list[str]]:
    """Stage ``retry``: when the most extreme class holds nothing pipe-like, split again.

    A text overlay or a bright fish can take the first threshold; the rest
    of the histogram is split once more, at most ``_LEVELS`` times. Returns
    the threshold, the kept region, its statistics and a note per level.
    """
    notes: list[str] = []
    level = 0
    while stats.bbox is None and stats.n_regions > 0 and level < _LEVELS:
        assert th.residual_threshold is not None
        level += 1
        nxt = auto_threshold(
            g,
            polarity=th.polarity,
            method=options.threshold.auto_method,
            beyond=th.residual_threshold,
            weak_frac=options.recovery.far_hysteresis,
        )
        if nxt.residual_threshold == th.residual_threshold:
            break
        th = nxt
        mask = th.mask if roi is None else cv2.bitwise_and(th.mask, roi)
        filtered = filter_mask(mask, open_px=options.mask.open_px, close_px=options.mask.close_px)
        kept, stats = _select(filtered, options, scale)
        notes.append(f"threshold level {level + 1}")
    return th, kept, stats, notes


def _grow_far(
    g: np.ndarray,
    th: Threshold,
    kept: np.ndarray,
    stats: ComponentStats,
    options: VisionOptions,
    *,
    roi: np.ndarray | None,
    scale: float,
) -> tuple[np.ndarray, ComponentStats]:
    """Recovery ``far_growth``: the kept region grows beyond its far end at the weak level."""
    grow_rows = far_end_rows(kept, stats)
    if th.weak_level is None or grow_rows is None:
        return kept, stats
    weak = level_mask(g, th.weak_level, th.polarity, rows=grow_rows)
    if roi is not None:
        weak = cv2.bitwise_and(weak, roi[:grow_rows])
    return grow_far_end(
        kept,
        stats,
        weak,
        open_px=options.mask.open_px,
        close_px=options.mask.close_px,
        area_scale=scale * scale,
    )


class _Band(NamedTuple):
    """How the mask was made: band, polarity, method and the automatic mode's figures."""

    band: tuple[int, int]
    band_on: str
    polarity: Polarity
    method: str
    contrast: float
    polarity_score: float
    residual_threshold: int | None


def _describe_band(
    g: np.ndarray, kept: np.ndarray, found: bool, th: Threshold | None, options: VisionOptions
) -> _Band:
    """The band that made the mask; with a given band, the polarity measured on the region."""
    if th is not None:
        return _Band(th.band, th.band_on, th.polarity, th.method, th.contrast,
                     th.polarity_score, th.residual_threshold)  # fmt: skip
    band = options.threshold.band
    assert band is not None
    polarity: Polarity
    if options.threshold.polarity == "auto":
        polarity = _polarity_of_band(g, kept) if found else "light"
    else:
        polarity = options.threshold.polarity
    return _Band(band, "gray", polarity, "band", math.nan, math.nan, None)


def _perceive_once(  # over 80 lines: its redesign belongs to the perception issue
    image: np.ndarray,
    options: VisionOptions,
    *,
    roi: np.ndarray | None = None,
    priors: _Priors = _NO_PRIORS,
) -> Perception:
    """One pass of :func:`run_perception` with the given polarity option: the named stages."""
    t_start = time.perf_counter()
    w = _convert(image, options)
    g, scale = w.gray, w.scale
    t_convert = time.perf_counter()
    if roi is not None and roi.shape != g.shape:
        roi = None  # an ROI of another picture (the letterbox moved): ignored
    mask, th = _threshold(g, options, priors, roi)
    t_threshold = time.perf_counter()
    filtered = filter_mask(mask, open_px=options.mask.open_px, close_px=options.mask.close_px)
    t_morph = time.perf_counter()
    kept, stats = _select(filtered, options, scale)
    notes: list[str] = []
    t_retry = time.perf_counter()
    if th is not None:
        th, kept, stats, notes = _other_levels(g, th, kept, stats, options, roi=roi, scale=scale)
    retry_s = time.perf_counter() - t_retry if notes else 0.0
    if th is not None:
        kept, stats = _grow_far(g, th, kept, stats, options, roi=roi, scale=scale)
    t_label = time.perf_counter()
    rows, cols = g.shape
    span_frac = _span_frac(stats.bbox, (rows, cols))
    measured = _measure_region(
        kept, stats, options, scale=scale, offset_rc=(w.picture.row0, w.picture.col0),
        in_shape=w.in_shape,
    )  # fmt: skip
    features, visible, edges = measured.features, measured.visible, measured.edges
    end_points, direction, stats = measured.end_points, measured.direction_deg, measured.stats
    made = _describe_band(g, kept, stats.bbox is not None, th, options)
    status, reason = _status(stats, visible, made.contrast, options, span_frac)
    if notes and status != "lost":
        reason = "; ".join([reason, *notes]) if reason else "; ".join(notes)
    if status == "lost":
        end_points, direction = None, None
        if stats.bbox is not None:  # rejected after selection: report nothing seen
            kept = np.zeros_like(kept)
            features, visible = _nothing_seen(edges, rows, cols)
    t_end = time.perf_counter()
    timings = {
        "convert": (t_convert - t_start) * 1e3,
        "threshold": (t_threshold - t_convert) * 1e3,
        "morphology": (t_morph - t_threshold) * 1e3,
        "label": (t_label - t_morph - retry_s) * 1e3,
        "retry": retry_s * 1e3,
        "features": (t_end - t_label) * 1e3,
        "total": (t_end - t_start) * 1e3,
    }
    (in_rows, in_cols), pic = w.in_shape, w.picture
    return stored(  # Perception(...), for a ninth of its cost
        Perception,
        features=_readonly(features),
        visible=_readonly(visible),
        status=status,
        reason=reason,
        band=made.band,
        band_on=made.band_on,
        polarity=made.polarity,
        method=made.method,
        contrast=made.contrast,
        polarity_score=made.polarity_score,
        residual_threshold=made.residual_threshold,
        components=stats,
        end_points=end_points,
        direction_deg=direction,
        timings_ms=timings,
        image_shape=w.in_shape,
        work_shape=w.work_shape,
        scale=scale,
        picture=(
            round(pic.row0 * scale),
            min(round(pic.row1 * scale), in_rows),
            round(pic.col0 * scale),
            min(round(pic.col1 * scale), in_cols),
        ),
        segment_edges=_readonly((edges + pic.row0) * scale),
        options=options,
        _kept=_readonly(kept),
        _work_picture=pic,
    )


def perceive_with(image: np.ndarray, options: VisionOptions) -> Perception:
    """:func:`perceive` with a prepared :class:`VisionOptions` (validated once).

    Parameters
    ----------
    image
        The frame (see :func:`perceive`).
    options
        The options.

    Returns
    -------
    Perception
        The result.
    """
    if not isinstance(options, VisionOptions):
        raise ConfigError(f"options: expected a VisionOptions, got {type(options).__name__}")
    return run_perception(image, options)


def perceive(
    image: np.ndarray,
    options: VisionOptions | None = None,
    /,
    **overrides: Unpack[VisionKeywords],
) -> Perception:
    """Find the pipeline in one frame and compute the paper's features.

    Parameters
    ----------
    image
        The frame: uint8, uint16 or float in [0, 1]; gray (H, W), colour
        (H, W, 3) or with alpha (H, W, 4). See :mod:`pipetrack.vision.image`
        for the conversions.
    options
        A :class:`~pipetrack.vision.VisionOptions` tree; ``None`` (default):
        the defaults.
    **overrides
        Options by their flat names, set on top of ``options``; each is an
        attribute of one group of :mod:`pipetrack.vision.options`, where its
        meaning, its default and where the default comes from are written
        (docs/vision.md, *Options*):

        - method: ``method`` -- ``"threshold"`` (default: the paper's band),
          ``"learned"`` (the ONNX segmenter, :mod:`pipetrack.vision.learned`),
          ``"auto"`` (the learned result where the network is confident,
          else the threshold method), ``"lines"`` (the band between the
          pipe's two straight edges, :mod:`pipetrack.vision.lines`) or
          ``"hybrid"`` (the threshold result when ``"found"``, else the line
          method's);
        - input: ``color_order``, ``max_width_px``, ``letterbox``;
        - threshold: ``band`` (the paper's Eq. (1) ``(T1, T2)``; ``None``:
          automatic), ``polarity``, ``auto_method``;
        - mask: ``open_px``, ``close_px``;
        - region: ``shape_checks``, ``min_area_frac``, ``min_elongation``,
          ``label_downscale``;
        - recovery: ``retry_min_contrast``, ``far_hysteresis``,
          ``join_collinear``;
        - segments: ``n_segments`` (the paper: 5), ``segmentation``,
          ``camera``, ``ground_range_m``;
        - status: ``min_contrast``;
        - learned: ``model``, ``learned_confidence``;
        - lines: the line method's :class:`~pipetrack.vision.lines.LineOptions`
          (``min_support``, ``min_step_contrast``, ...).

    Returns
    -------
    Perception
        Features, visibility, status, mask, band, polarity, statistics, end
        points, direction and timings.

    Raises
    ------
    ImageError
        If the image is not accepted.
    ConfigError
        If an option is invalid or unknown.

    Examples
    --------
    >>> import numpy as np
    >>> from pipetrack.vision import perceive
    >>> frame = np.full((240, 320), 60, np.uint8)
    >>> frame[:, 140:180] = 200                      # a light pipe, straight ahead
    >>> p = perceive(frame, polarity="light")
    >>> p.status, p.features.shape
    ('found', (5, 6))
    """
    if options is not None and not isinstance(options, VisionOptions):
        raise ConfigError(f"options: expected a VisionOptions, got {type(options).__name__}")
    base = _default_options() if options is None else options
    if overrides:
        key = tuple((k, _type_key(v), v) for k, v in sorted(overrides.items()))
        try:
            base = _cached_options(base, key)
        except TypeError:  # an unhashable option value: validate it without the cache
            base = base.updated(**overrides)
    return run_perception(image, base)


@lru_cache(maxsize=1)
def _default_options() -> VisionOptions:
    """The default options, validated once (the tree is frozen, so one object serves all)."""
    return VisionOptions()


def _type_key(value: object) -> object:
    """The type of an option value, and of its items for a tuple (the cache's key)."""
    if isinstance(value, tuple):
        return (tuple, *(type(v) for v in value))
    return type(value)


@lru_cache(maxsize=64)
def _cached_options(
    base: VisionOptions, overrides: tuple[tuple[str, object, object], ...]
) -> VisionOptions:
    """Validated options, memoised for per-frame calls.

    The key holds each value's type beside it, so that ``3`` and ``3.0``, or
    a tuple band and a list band, are not confused.
    """
    return base.updated(**{name: value for name, _, value in overrides})

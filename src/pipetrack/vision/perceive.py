"""The per-frame perception: :func:`perceive` and its :class:`Perception` result.

The stages, in order (each timed in ``Perception.timings_ms``):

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
from typing import TYPE_CHECKING, Literal, NamedTuple

import cv2
import numpy as np

from pipetrack.errors import ConfigError
from pipetrack.vision.features import fit_axis, row_profiles, segment_features
from pipetrack.vision.geometry import (
    CameraGeometry,
    Segmentation,
    half_segment_edges,
    validate_ground_range,
)
from pipetrack.vision.image import ColorOrder, downscale_gray, to_gray
from pipetrack.vision.morphology import filter_mask, validate_kernel_px
from pipetrack.vision.regions import (
    ComponentStats,
    Picture,
    far_end_rows,
    find_picture,
    grow_far_end,
    select_region,
    upsample_binary,
    validate_label_downscale,
)
from pipetrack.vision.threshold import (
    AUTO_METHODS,
    AutoMethod,
    Polarity,
    PolarityOption,
    Threshold,
    auto_threshold,
    band_mask,
    level_mask,
    validate_band,
)

if TYPE_CHECKING:  # pragma: no cover
    from collections.abc import Sequence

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
#: ``"threshold"``: the paper's gray-level band (automatic or given);
#: ``"learned"``: the ONNX segmenter (:mod:`.learned`); ``"auto"``: the
#: learned result where the network is confident, else the threshold method.
Method = Literal["threshold", "learned", "auto"]
METHODS: tuple[Method, ...] = ("threshold", "learned", "auto")

_LEVELS = 2  # extra threshold levels tried when the first holds nothing pipe-like
#: A kept region spanning less than this fraction of the picture's height and
#: width is a short stretch: in automatic mode it needs a contrast of at least
#: 1.5 x ``min_contrast`` (else the frame is lost): a bare seabed's texture
#: and noise make short, faint blobs, a pipe's end or a stretch next to a gap
#: is short but stands out.
SHORT_SPAN_FRAC = 1 / 3
#: Default ``far_hysteresis``: the weak level beyond the kept region's far end
#: is this fraction of the way from the seabed to the frame's threshold.
#: Chosen on development suites, not ``holdout`` (docs/vision.md).
FAR_HYSTERESIS = 0.5


class EndPoints(NamedTuple):
    """Near and far end points of the pipeline, ``(row, col)`` in input pixels.

    ``near`` is the lower end in the image (nearer the vehicle), ``far`` the
    upper one. Pixel centres are at integer coordinates.
    """

    near: tuple[float, float]
    far: tuple[float, float]


def _check_number(name: str, value: object, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ConfigError(f"{name}: expected a number in [{low}, {high}], got {value!r}")
    out = float(value)
    if not (math.isfinite(out) and low <= out <= high):
        raise ConfigError(f"{name}: expected a number in [{low}, {high}], got {value!r}")
    return out


@dataclass(frozen=True)
class VisionOptions:
    """All options of :func:`perceive`, validated once (see :func:`perceive`).

    Raises
    ------
    ConfigError
        If an option is invalid; the message names it, the bad value and what
        was expected.
    """

    band: tuple[int, int] | None = None
    polarity: PolarityOption = "auto"
    n_segments: int = 5
    segmentation: Segmentation = "equal-height"
    camera: CameraGeometry | None = None
    open_px: int = 3
    close_px: int = 3
    min_area_frac: float = 0.005
    min_elongation: float = 1.6
    max_width_px: int | None = 480
    shape_checks: bool = True
    color_order: ColorOrder = "bgr"
    auto_method: AutoMethod = "flatten"
    label_downscale: int = 4
    letterbox: bool = True
    min_contrast: float = 3.0
    ground_range_m: tuple[float, float] | None = None
    join_collinear: bool = True
    retry_min_contrast: float | None = 2.0
    far_hysteresis: float | None = FAR_HYSTERESIS
    method: Method = "threshold"
    model: str | None = None
    learned_confidence: float = 0.8

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigError(f"method: expected one of {METHODS}, got {self.method!r}")
        if self.model is not None and not isinstance(self.model, str):
            raise ConfigError(f"model: expected None or a path string, got {self.model!r}")
        c = _check_number("learned_confidence", self.learned_confidence, 0.5, 1.0)
        object.__setattr__(self, "learned_confidence", c)
        if self.band is not None:
            object.__setattr__(self, "band", validate_band(self.band))
        if self.polarity not in ("auto", "light", "dark"):
            raise ConfigError(
                f"polarity: expected 'auto', 'light' or 'dark', got {self.polarity!r}"
            )
        n = self.n_segments
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 1 <= n <= 50:
            raise ConfigError(f"n_segments: expected an integer in [1, 50], got {n!r}")
        if self.segmentation not in ("equal-height", "equal-ground"):
            raise ConfigError(
                "segmentation: expected 'equal-height' or 'equal-ground', got "
                f"{self.segmentation!r}"
            )
        if self.camera is not None and not isinstance(self.camera, CameraGeometry):
            raise ConfigError(f"camera: expected a CameraGeometry, got {self.camera!r}")
        if self.segmentation == "equal-ground" and self.camera is None:
            raise ConfigError(
                "camera: segmentation='equal-ground' needs camera=CameraGeometry(height_m, "
                "pitch_deg, vfov_deg); got None"
            )
        if self.ground_range_m is not None:
            object.__setattr__(self, "ground_range_m", validate_ground_range(self.ground_range_m))
            if self.segmentation != "equal-ground":
                raise ConfigError(
                    "ground_range_m: only with segmentation='equal-ground', got "
                    f"{self.segmentation!r}"
                )
        validate_kernel_px(self.open_px, name="open_px")
        validate_kernel_px(self.close_px, name="close_px")
        _check_number("min_area_frac", self.min_area_frac, 0.0, 1.0)
        _check_number("min_elongation", self.min_elongation, 0.0, 1e6)
        _check_number("min_contrast", self.min_contrast, 0.0, 1e6)
        if self.retry_min_contrast is not None:
            _check_number("retry_min_contrast", self.retry_min_contrast, 0.0, 1e6)
        if self.far_hysteresis is not None:
            h = _check_number("far_hysteresis", self.far_hysteresis, 0.0, 1.0)
            if not 0.0 < h < 1.0:
                raise ConfigError(
                    f"far_hysteresis: expected None or a number in (0, 1), got {h!r}"
                )
        w = self.max_width_px
        if w is not None and (
            isinstance(w, bool) or not isinstance(w, int | np.integer) or not 16 <= w <= 16384
        ):
            raise ConfigError(
                f"max_width_px: expected None or an integer in [16, 16384], got {w!r}"
            )
        for name in ("shape_checks", "letterbox", "join_collinear"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name}: expected True or False, got {getattr(self, name)!r}")
        if self.color_order not in ("bgr", "rgb"):
            raise ConfigError(f"color_order: expected 'bgr' or 'rgb', got {self.color_order!r}")
        if self.auto_method not in AUTO_METHODS:
            raise ConfigError(
                f"auto_method: expected one of {AUTO_METHODS}, got {self.auto_method!r}"
            )
        validate_label_downscale(self.label_downscale)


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
        if self.work_shape != self.image_shape:
            rows, cols = self.image_shape
            factor = cols // self.work_shape[1]
            exact = factor in (2, 4, 8) and (rows, cols) == (
                self.work_shape[0] * factor,
                self.work_shape[1] * factor,
            )
            if exact:
                work = upsample_binary(work, factor)
            else:
                work = np.asarray(cv2.resize(work, (cols, rows), interpolation=cv2.INTER_NEAREST))
        out = work.astype(bool)
        out.setflags(write=False)
        return out

    @property
    def work_mask(self) -> np.ndarray:
        """uint8 0/1 kept region of the picture at working resolution (read-only view)."""
        return self._kept

    def overlay(
        self, image: np.ndarray | None = None, *, set_points: Sequence[float] | None = None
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

        Returns
        -------
        numpy.ndarray
            BGR uint8 (H, W, 3) picture.
        """
        from pipetrack.vision.overlay import draw_overlay

        return draw_overlay(self, image, set_points=set_points)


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
    left, right, moment = row_profiles(kept, stats.bbox)
    edges = half_segment_edges(
        rows,
        options.n_segments,
        segmentation=options.segmentation,
        camera=options.camera,
        ground_range_m=options.ground_range_m,
    )
    features, visible = segment_features(left, right, moment, edges, cols)
    axis = fit_axis(kept, left + right, moment) if stats.bbox is not None else None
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
        stats = replace(stats, bbox=bbox)
    return _Measured(features, visible, edges, end_points, direction, stats)


def _nothing_seen(edges: np.ndarray, rows: int, cols: int) -> tuple[np.ndarray, np.ndarray]:
    """The features and visibility of an empty mask (a region rejected after selection)."""
    empty = np.zeros(rows, np.float64)
    return segment_features(empty, empty, empty, edges, cols)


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
    if not math.isnan(contrast) and contrast < options.min_contrast:
        return "lost", f"contrast {contrast:.2f} < min_contrast {options.min_contrast:g}"
    strong = 1.5 * options.min_contrast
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
    if not math.isnan(contrast) and contrast < 1.5 * options.min_contrast:
        reasons.append(f"contrast {contrast:.2f} < {1.5 * options.min_contrast:g}")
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
    if presence < options.learned_confidence:
        reasons.append(f"presence {presence:.2f} < {options.learned_confidence:g}")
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
    if options.method != "threshold":  # the learned segmenter (no tracker priors)
        from pipetrack.vision.learned import perceive_learned

        return perceive_learned(image, options)
    first = _perceive_once(
        image,
        options,
        roi=roi,
        prior_threshold=prior_threshold,
        prior_weight=prior_weight,
        prior_polarity=prior_polarity,
        hysteresis=hysteresis,
    )
    if first.status != "lost" or not _retries_polarity(options):
        return first
    return _other_polarity(image, options, first, roi)


def _retries_polarity(options: VisionOptions) -> bool:
    """Whether a lost frame is perceived again with the other polarity."""
    return (
        options.band is None
        and options.polarity == "auto"
        and options.retry_min_contrast is not None
    )


def _other_polarity(
    image: np.ndarray, options: VisionOptions, first: Perception, roi: np.ndarray | None
) -> Perception:
    """A lost frame again, with the polarity the automatic test did not choose.

    The second result is kept if it is not lost with ``min_contrast =
    retry_min_contrast``; else the first, with both reasons.
    """
    other: Polarity = "dark" if first.polarity == "light" else "light"
    assert options.retry_min_contrast is not None
    retry_options = replace(
        options, polarity=other, min_contrast=options.retry_min_contrast, retry_min_contrast=None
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


def _perceive_once(
    image: np.ndarray,
    options: VisionOptions,
    *,
    roi: np.ndarray | None = None,
    prior_threshold: int | None = None,
    prior_weight: float = 0.0,
    prior_polarity: Polarity | None = None,
    hysteresis: float = 0.5,
) -> Perception:
    """One pass of :func:`run_perception` with the given polarity option."""
    t_start = time.perf_counter()
    gray = to_gray(image, color_order=options.color_order)
    in_rows, in_cols = gray.shape
    work, scale = downscale_gray(gray, max_width_px=options.max_width_px)
    work_rows, work_cols = work.shape
    pic = find_picture(work) if options.letterbox else Picture(0, work_rows, 0, work_cols)
    g = work[pic.row0 : pic.row1, pic.col0 : pic.col1]
    if not pic.is_full:
        g = np.ascontiguousarray(g)
    t_convert = time.perf_counter()

    th: Threshold | None = None
    if options.band is not None:
        mask = band_mask(g, options.band)
    else:
        th = auto_threshold(
            g,
            polarity=options.polarity,
            method=options.auto_method,
            prior_threshold=prior_threshold,
            prior_weight=prior_weight,
            prior_polarity=prior_polarity,
            hysteresis=hysteresis,
            weak_frac=options.far_hysteresis,
        )
        mask = th.mask
    if roi is not None and roi.shape != mask.shape:
        roi = None
    if roi is not None:
        mask = cv2.bitwise_and(mask, roi)
    t_threshold = time.perf_counter()

    filtered = filter_mask(mask, open_px=options.open_px, close_px=options.close_px)
    t_morph = time.perf_counter()

    def select(m: np.ndarray) -> tuple[np.ndarray, ComponentStats]:
        return select_region(
            m,
            label_downscale=options.label_downscale,
            shape_checks=options.shape_checks,
            min_area_frac=options.min_area_frac,
            min_elongation=options.min_elongation,
            area_scale=scale * scale,
            join_collinear=options.join_collinear,
        )

    kept, stats = select(filtered)
    notes: list[str] = []
    # Multi-level fallback: when the most extreme class held nothing
    # pipe-like (a text overlay, a bright fish), split the rest once more.
    level = 0
    retry_s = 0.0
    while th is not None and stats.bbox is None and stats.n_regions > 0 and level < _LEVELS:
        assert th.residual_threshold is not None
        level += 1
        t_again = time.perf_counter()
        nxt = auto_threshold(
            g,
            polarity=th.polarity,
            method=options.auto_method,
            beyond=th.residual_threshold,
            weak_frac=options.far_hysteresis,
        )
        if nxt.residual_threshold == th.residual_threshold:
            break
        th = nxt
        mask = th.mask if roi is None else cv2.bitwise_and(th.mask, roi)
        filtered = filter_mask(mask, open_px=options.open_px, close_px=options.close_px)
        kept, stats = select(filtered)
        notes.append(f"threshold level {level + 1}")
        retry_s += time.perf_counter() - t_again
    grow_rows = far_end_rows(kept, stats) if th is not None else None
    if th is not None and th.weak_level is not None and grow_rows is not None:
        weak = level_mask(g, th.weak_level, th.polarity, rows=grow_rows)
        if roi is not None:
            weak = cv2.bitwise_and(weak, roi[:grow_rows])
        kept, stats = grow_far_end(
            kept,
            stats,
            weak,
            open_px=options.open_px,
            close_px=options.close_px,
            area_scale=scale * scale,
        )
    t_label = time.perf_counter()

    rows, cols = g.shape
    span_frac = _span_frac(stats.bbox, (rows, cols))
    measured = _measure_region(
        kept,
        stats,
        options,
        scale=scale,
        offset_rc=(pic.row0, pic.col0),
        in_shape=(in_rows, in_cols),
    )
    features, visible, edges = measured.features, measured.visible, measured.edges
    end_points, direction, stats = measured.end_points, measured.direction_deg, measured.stats
    if th is None:
        polarity: Polarity
        if options.polarity == "auto":
            polarity = _polarity_of_band(g, kept) if stats.bbox is not None else "light"
        else:
            polarity = options.polarity
        band, band_on, method = options.band, "gray", "band"
        contrast, score, residual = math.nan, math.nan, None
    else:
        polarity, band, band_on, method = th.polarity, th.band, th.band_on, th.method
        contrast, score, residual = th.contrast, th.polarity_score, th.residual_threshold
    assert band is not None
    status, reason = _status(stats, visible, contrast, options, span_frac)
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
    return Perception(
        features=_readonly(features),
        visible=_readonly(visible),
        status=status,
        reason=reason,
        band=band,
        band_on=band_on,
        polarity=polarity,
        method=method,
        contrast=contrast,
        polarity_score=score,
        residual_threshold=residual,
        components=stats,
        end_points=end_points,
        direction_deg=direction,
        timings_ms=timings,
        image_shape=(in_rows, in_cols),
        work_shape=(work_rows, work_cols),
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
    *,
    band: tuple[int, int] | None = None,
    polarity: PolarityOption = "auto",
    n_segments: int = 5,
    segmentation: Segmentation = "equal-height",
    camera: CameraGeometry | None = None,
    open_px: int = 3,
    close_px: int = 3,
    min_area_frac: float = 0.005,
    min_elongation: float = 1.6,
    max_width_px: int | None = 480,
    shape_checks: bool = True,
    color_order: ColorOrder = "bgr",
    auto_method: AutoMethod = "flatten",
    label_downscale: int = 4,
    letterbox: bool = True,
    min_contrast: float = 3.0,
    ground_range_m: tuple[float, float] | None = None,
    join_collinear: bool = True,
    retry_min_contrast: float | None = 2.0,
    far_hysteresis: float | None = FAR_HYSTERESIS,
    method: Method = "threshold",
    model: str | None = None,
    learned_confidence: float = 0.8,
) -> Perception:
    """Find the pipeline in one frame and compute the paper's features.

    Parameters
    ----------
    image
        The frame: uint8, uint16 or float in [0, 1]; gray (H, W), colour
        (H, W, 3) or with alpha (H, W, 4). See :mod:`pipetrack.vision.image`
        for the conversions.
    band
        ``(T1, T2)``: the paper's Eq. (1), pipe where ``T1 < F <= T2`` on the
        gray image, ``-1 <= T1 < T2 <= 255``. ``None`` (default) picks band and
        polarity automatically per frame.
    polarity
        ``"auto"`` (default), ``"light"`` or ``"dark"``: whether the pipe is
        lighter or darker than the seabed. With a user band it is only
        reported (``"auto"``: measured on the kept region).
    n_segments
        Horizontal segments, bottom to top, one per vehicle step (paper: 5).
    segmentation
        ``"equal-height"`` (the paper, default) or ``"equal-ground"`` (needs
        ``camera``), see :mod:`pipetrack.vision.geometry`.
    camera
        :class:`CameraGeometry` for ``"equal-ground"``.
    ground_range_m
        With ``"equal-ground"``: ``(near_m, far_m)``, the stretch of seabed
        ahead of the camera the segments share out (default ``None``: all the
        picture sees). ``(step_m / 2, (n_segments + 1/2) step_m)`` centres
        segment ``k`` on the row of step ``k``; see
        :mod:`pipetrack.vision.geometry`.
    open_px, close_px
        Side of the square opening and closing kernels in working pixels
        (0 or 1 = off).
    min_area_frac
        Shape check: smallest pipe area as a fraction of the picture.
    min_elongation
        Shape check: smallest ratio of the region's principal axes.
    max_width_px
        Frames wider than this are halved (area averaging) until at most this
        wide before processing (1920 x 1080 -> 480 x 270); the features are
        fractions and do not change; end points, ``mask`` and the bounding box
        come back in input pixels. ``None`` never shrinks.
    shape_checks
        Keep the largest *pipe-like* region (``True``) or simply the largest
        (``False``, the paper).
    color_order
        ``"bgr"`` (default, OpenCV's) or ``"rgb"`` for colour input.
    auto_method
        Background estimate of the automatic mode: ``"flatten"`` (default),
        ``"tophat"``, ``"adaptive"``, ``"clahe"`` or ``"otsu"``
        (:mod:`pipetrack.vision.threshold`; docs/vision.md compares them).
    label_downscale
        OR-pooling factor before labelling: 1, 2, 4 (default) or 8
        (:mod:`pipetrack.vision.regions`).
    letterbox
        Find and cut off letterbox and pillarbox bars (default ``True``).
    min_contrast
        Automatic mode: below this d-prime of the threshold the pipe counts as
        lost, below 1.5 times it as low confidence.
    join_collinear
        Also keep the regions that continue the kept one along its axis (a
        pipe broken by weed, silt or a buried stretch; default ``True``;
        ``False``: one region, as the paper), see
        :mod:`pipetrack.vision.regions`.
    retry_min_contrast
        Automatic mode with ``polarity="auto"``: a frame that is lost is
        perceived once more with the other polarity, and that result is kept
        if it is not lost with this ``min_contrast`` (default 2.0; the
        polarity test can pick the wrong class when a dark pipe carries light
        weed, or a lamp's lobe outshines a pale pipe). ``None``: no retry.
    far_hysteresis
        Automatic mode (background methods): the kept region also takes the
        pixels above its top row that are connected to it at a weaker
        threshold, this fraction of the way from the seabed to the frame's
        threshold (a hysteresis threshold, beyond the far end only: the far
        pipe fades with range in turbid water and in the dark end of a
        lamp's lobe). In (0, 1); default :data:`FAR_HYSTERESIS`; ``None``:
        off.
    method
        ``"threshold"`` (default: the paper's band, the options above),
        ``"learned"`` (the ONNX segmenter run by ``cv2.dnn``, see
        :mod:`pipetrack.vision.learned`; its status follows the network's
        presence probability) or ``"auto"`` (the learned result where the
        network is confident either way, else the threshold method).
    model
        Learned methods: path of an ONNX model from ``pipetrack vision
        train``; ``None`` (default): the shipped one.
    learned_confidence
        Learned methods: presence probability, in [0.5, 1], from which the
        network counts as confident (a pipe below it is
        ``"low_confidence"``; with ``"auto"``, presences between ``1 - c``
        and ``c`` go to the threshold method). Default 0.8.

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
        If an option is invalid.
    """
    args = (band, polarity, n_segments, segmentation, camera, open_px, close_px,
            min_area_frac, min_elongation, max_width_px, shape_checks, color_order,
            auto_method, label_downscale, letterbox, min_contrast,
            ground_range_m, join_collinear, retry_min_contrast, far_hysteresis,
            method, model, learned_confidence)  # fmt: skip
    # The cache compares by value (typed only at the top level): use it only
    # when the band is None or exactly a tuple of ints, so that a float band
    # still fails validation.
    plain = band is None or (type(band) is tuple and all(type(t) is int for t in band))
    plain = plain and (ground_range_m is None or type(ground_range_m) is tuple)
    try:
        options = _cached_options(*args) if plain else VisionOptions(*args)
    except TypeError:  # an unhashable option value: validate it without the cache
        options = VisionOptions(*args)
    return run_perception(image, options)


@lru_cache(maxsize=32, typed=True)
def _cached_options(*args: object) -> VisionOptions:
    """Validated options, memoised (typed: 3 and 3.0 differ) for per-frame calls."""
    return VisionOptions(*args)  # type: ignore[arg-type]

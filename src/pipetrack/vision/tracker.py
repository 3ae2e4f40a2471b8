"""A thin stateful tracker around :func:`~pipetrack.vision.perceive`.

With ``memory=True`` the tracker uses the last frame in which the pipe was
seen:

* **region of interest**: the threshold mask is cleared outside a band around
  the last axis (extended to the picture's edges), as wide as the pipe plus
  ``roi_margin_frac`` of the picture width on each side, so a fish, a diver
  or a second pipe outside it cannot be taken; if nothing pipe-like is left
  in the band, the frame is perceived again over the whole picture (the
  reason says so);
* **band smoothing** (automatic mode): the residual threshold is blended with
  the last one, ``t = (1 - w) t_frame + w t_last`` with ``w = band_smoothing``;
* **polarity hysteresis** (automatic mode, ``polarity="auto"``): the last
  polarity is kept unless the frame's polarity score is at least
  ``polarity_hysteresis`` in magnitude;
* **axis filter** (``axis_filter``, on by default): a Kalman filter on the
  pipe's axis (:mod:`.axis_filter`) smooths it, gates every measurement
  (normalised innovation squared against a chi-square quantile) and predicts
  through frames without one. What reaches the steering:

  - a ``"found"`` frame inside the gate updates the filter and is returned
    as perceived (its features are the measurement; ``track.axis`` is the
    filtered axis);
  - a ``"low_confidence"`` frame inside the gate is returned as perceived
    but only predicts;
  - a frame outside the gate (a jump to a fish, a second pipe, a shadow) is
    **refused**, and a frame without the pipe is **bridged**: for at most
    ``max_missed_frames`` frames in a row the result carries the features of
    the predicted axis (a band as wide as the pipe last seen), status
    ``"low_confidence"`` and a reason saying so, so the vehicle keeps
    following the predicted pipe and is never steered towards a refused one;
  - one frame more and the filter gives up: that frame is reported as
    perceived, or ``"lost"`` if it was refused, and the next ``"found"``
    frame starts the filter again.

  ``axis_filter=None`` keeps the behaviour without it.

With ``memory=False`` :meth:`Tracker.update` is exactly
:func:`~pipetrack.vision.perceive` with the same options (and no filter).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Unpack

import cv2
import numpy as np

from pipetrack._frozen import stored
from pipetrack.errors import ConfigError
from pipetrack.vision.axis_filter import (
    REFERENCE_ROWS_FRAC,
    AxisFilter,
    AxisFilterOptions,
    AxisStep,
)
from pipetrack.vision.features import matrix_features, profile_matrix
from pipetrack.vision.geometry import half_segment_edges
from pipetrack.vision.options import VisionKeywords, VisionOptions
from pipetrack.vision.perceive import EndPoints, Perception, run_perception

__all__ = [
    "DEFAULT_AXIS_FILTER",
    "MIN_AXIS_SPAN_FRAC",
    "TrackedPerception",
    "Tracker",
    "axis_of_end_points",
    "end_points_of_axis",
    "roi_band",
]

#: An axis whose end points span fewer rows than this fraction of the
#: picture's height is not measured (its columns at the reference rows would
#: be extrapolated far from a short stretch: the simulator's ``dim`` videos
#: give such stretches columns tens of picture widths off).
MIN_AXIS_SPAN_FRAC = 0.1
#: The default ``Tracker(axis_filter=...)``: :class:`AxisFilterOptions`' defaults.
DEFAULT_AXIS_FILTER = AxisFilterOptions()


@dataclass(frozen=True, eq=False)
class TrackedPerception(Perception):
    """A :class:`~pipetrack.vision.Perception` with what the axis filter did.

    Attributes
    ----------
    track
        The filter's :class:`~pipetrack.vision.axis_filter.AxisStep` for this
        frame (mode, filtered axis, NIS, frames missed), or ``None`` when the
        filter is off (``axis_filter=None`` or ``memory=False``).
    """

    track: AxisStep | None = None


#: The fields a :class:`TrackedPerception` copies from its :class:`Perception`.
_PERCEPTION_FIELDS = tuple(f.name for f in fields(Perception))


def _tracked(result: Perception, track: AxisStep | None, **changes: object) -> TrackedPerception:
    """``result`` as a :class:`TrackedPerception`, with ``changes``."""
    # the fields from the instance's __dict__ (a frozen dataclass without slots stores
    # them there), not its cached properties
    state = result.__dict__
    values = {name: state[name] for name in _PERCEPTION_FIELDS}
    values.update(changes)
    # TrackedPerception(...), for a quarter of its cost (the tracker makes one per frame)
    return stored(TrackedPerception, **values, track=track)


def axis_of_end_points(
    end_points: EndPoints, picture: tuple[int, int, int, int]
) -> tuple[float, float] | None:
    """The measurement ``(u_near, u_far)`` of an axis, or ``None``.

    Parameters
    ----------
    end_points
        Near and far end points, ``(row, col)`` in input pixels.
    picture
        ``(row0, row1, col0, col1)``, the picture in input pixels.

    Returns
    -------
    tuple of float or None
        The axis's columns at the rows :data:`~.axis_filter.REFERENCE_ROWS_FRAC`
        of the picture, as ``(col + 0.5 - col0) / width``; ``None`` when the
        end points span fewer rows than :data:`MIN_AXIS_SPAN_FRAC` of the
        picture's height (a short stretch, or an axis across the picture,
        which has no column at a row).
    """
    row0, row1, col0, col1 = picture
    height, width = row1 - row0, col1 - col0
    (r_n, c_n), (r_f, c_f) = end_points
    if height <= 0 or width <= 0 or abs(r_n - r_f) < max(MIN_AXIS_SPAN_FRAC * height, 1.0):
        return None
    slope = (c_f - c_n) / (r_f - r_n)

    def u(frac: float) -> float:
        row = row0 + frac * height - 0.5
        return (c_n + (row - r_n) * slope + 0.5 - col0) / width

    return u(REFERENCE_ROWS_FRAC[0]), u(REFERENCE_ROWS_FRAC[1])


def _col_at(axis: tuple[float, float], v: float) -> float:
    """Column (picture widths) of the axis at height fraction ``v``."""
    (v_n, v_f), (u_n, u_f) = REFERENCE_ROWS_FRAC, axis
    return u_n + (v - v_n) * (u_f - u_n) / (v_f - v_n)


def end_points_of_axis(
    axis: tuple[float, float],
    picture: tuple[int, int, int, int],
    *,
    rows_frac: tuple[float, float],
) -> EndPoints:
    """End points in input pixels of an axis ``(u_near, u_far)`` (inverse of the above).

    Parameters
    ----------
    axis
        ``(u_near, u_far)``, see :func:`axis_of_end_points`.
    picture
        ``(row0, row1, col0, col1)`` in input pixels.
    rows_frac
        ``(v_near, v_far)``: the rows of the end points as fractions of the
        picture's height (``(row + 0.5 - row0) / height``).

    Returns
    -------
    EndPoints
        ``near`` and ``far`` on the axis at those rows.
    """
    row0, row1, col0, col1 = picture
    height, width = row1 - row0, col1 - col0

    def point(v: float) -> tuple[float, float]:
        return (row0 + v * height - 0.5, col0 + _col_at(axis, v) * width - 0.5)

    return EndPoints(point(rows_frac[0]), point(rows_frac[1]))


def roi_band(
    shape: tuple[int, int],
    near: tuple[float, float],
    far: tuple[float, float],
    half_width_px: float,
) -> np.ndarray:
    """uint8 0/255 mask of a band around the line through ``near`` and ``far``.

    Parameters
    ----------
    shape
        ``(rows, cols)`` of the mask.
    near, far
        Two points ``(row, col)`` of the line (pixel centres).
    half_width_px
        Half the band's width, measured perpendicular to the line.

    Returns
    -------
    numpy.ndarray
        The band, extended to the edges of the mask.
    """
    rows, cols = shape
    out = np.zeros(shape, np.uint8)
    d_row, d_col = far[0] - near[0], far[1] - near[1]
    length = math.hypot(d_row, d_col)
    if length < 1e-6:
        d_row, d_col, length = -1.0, 0.0, 1.0
    reach = 2.0 * math.hypot(rows, cols) / length
    p1 = (near[1] - d_col * reach, near[0] - d_row * reach)
    p2 = (near[1] + d_col * reach, near[0] + d_row * reach)
    thickness = max(round(2 * half_width_px), 1)
    shift = 4
    one = 1 << shift
    cv2.line(
        out,
        (round(p1[0] * one), round(p1[1] * one)),
        (round(p2[0] * one), round(p2[1] * one)),
        255,
        thickness=min(thickness, 32767),
        lineType=cv2.LINE_8,
        shift=shift,
    )
    return out


class Tracker:
    """Perceive a sequence of frames, using the last ones.

    Parameters
    ----------
    options
        A :class:`~pipetrack.vision.VisionOptions` tree, as for
        :func:`~pipetrack.vision.perceive` (``None``: the defaults); any
        method works (``"threshold"``, ``"learned"``, ``"auto"``): the region
        of interest and the band and polarity priors act on the threshold
        method only, the axis filter on every method.
    **overrides
        Options by their flat names, set on top of ``options``, as for
        :func:`~pipetrack.vision.perceive` (``Tracker(band=(0, 80))``).
    memory
        Use the last frames (``True``, default); ``False`` makes
        :meth:`update` equal to :func:`~pipetrack.vision.perceive`.
    roi_margin_frac
        Margin of the region of interest on each side of the pipe, as a
        fraction of the picture width, in [0, 2].
    band_smoothing
        Weight ``w`` of the last threshold in [0, 1) (0 = no smoothing).
    polarity_hysteresis
        Polarity score magnitude in [0, 1] needed to change polarity.
    axis_filter
        The Kalman filter on the pipe's axis (with ``memory=True``): an
        :class:`~pipetrack.vision.axis_filter.AxisFilterOptions` (default
        :data:`DEFAULT_AXIS_FILTER`: constant velocity, ``q = 0.01``,
        ``r = 0.02`` picture widths, 99 % gate (NIS 9.21), 5 frames bridged),
        or ``None`` for none (the behaviour before issue 19).

    Raises
    ------
    ConfigError
        If an option is invalid.
    """

    def __init__(
        self,
        options: VisionOptions | None = None,
        /,
        *,
        memory: bool = True,
        roi_margin_frac: float = 0.15,
        band_smoothing: float = 0.5,
        polarity_hysteresis: float = 0.5,
        axis_filter: AxisFilterOptions | None = DEFAULT_AXIS_FILTER,
        **overrides: Unpack[VisionKeywords],
    ) -> None:
        if options is not None and not isinstance(options, VisionOptions):
            raise ConfigError(f"options: expected a VisionOptions, got {type(options).__name__}")
        base = VisionOptions() if options is None else options
        self.options = base.updated(**overrides) if overrides else base
        if not isinstance(memory, bool):
            raise ConfigError(f"memory: expected True or False, got {memory!r}")
        checks = (
            ("roi_margin_frac", roi_margin_frac, 0.0, 2.0, True),
            ("band_smoothing", band_smoothing, 0.0, 1.0, False),
            ("polarity_hysteresis", polarity_hysteresis, 0.0, 1.0, True),
        )
        for name, value, low, high, closed in checks:
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            ok = (
                ok
                and math.isfinite(value)
                and low <= value
                and (value <= high if closed else value < high)
            )
            if not ok:
                bracket = "]" if closed else ")"
                raise ConfigError(
                    f"{name}: expected a number in [{low}, {high}{bracket}, got {value!r}"
                )
        self.memory = memory
        self.roi_margin_frac = float(roi_margin_frac)
        self.band_smoothing = float(band_smoothing)
        self.polarity_hysteresis = float(polarity_hysteresis)
        if axis_filter is not None and not isinstance(axis_filter, AxisFilterOptions):
            raise ConfigError(
                f"axis_filter: expected an AxisFilterOptions or None, got {axis_filter!r}"
            )
        self.axis_filter = axis_filter
        self._filter = None if axis_filter is None else AxisFilter(axis_filter)
        # The last accepted pipe: (v_near, v_far) of its end points and its
        # half width in picture widths, to draw the predicted pipe.
        self._extent: tuple[tuple[float, float], float] | None = None
        self._last: Perception | None = None
        self.frames = 0

    def reset(self) -> None:
        """Forget the past frames (the next update is like the first)."""
        self._last = None
        self._extent = None
        if self._filter is not None:
            self._filter.reset()
        self.frames = 0

    @property
    def last(self) -> Perception | None:
        """The last perception in which the pipe was seen, or ``None``."""
        return self._last

    def _roi(self, last: Perception) -> np.ndarray | None:
        """The region of interest in the working picture, from the last result."""
        if last.end_points is None:
            return None
        pic = last._work_picture
        rows, cols = pic.shape
        s = last.scale

        def to_work(rc: tuple[float, float]) -> tuple[float, float]:
            return ((rc[0] + 0.5) / s - 0.5 - pic.row0, (rc[1] + 0.5) / s - 0.5 - pic.col0)

        near, far = to_work(last.end_points.near), to_work(last.end_points.far)
        length = max(math.hypot(near[0] - far[0], near[1] - far[1]), 1.0)
        kept_px = last.components.kept_area_px / (s * s)
        pipe_half = 0.5 * kept_px / length
        return roi_band((rows, cols), near, far, pipe_half + self.roi_margin_frac * cols)

    def update(self, image: np.ndarray) -> TrackedPerception:
        """Perceive the next frame.

        Parameters
        ----------
        image
            The frame (see :func:`~pipetrack.vision.perceive`).

        Returns
        -------
        TrackedPerception
            The result; with memory, ``reason`` mentions a region-of-interest
            miss when the whole picture had to be searched again, and, with
            the axis filter, a refused or bridged frame (see the module);
            ``track`` is what the filter did.
        """
        self.frames += 1
        if not self.memory:
            return _tracked(run_perception(image, self.options), None)
        result = self._perceive(image)
        if self._filter is None:
            out = _tracked(result, None)
            if out.status != "lost":
                self._last = out
            return out
        return self._track(result)

    def _perceive(self, image: np.ndarray) -> Perception:
        """The frame's perception with the region of interest and the priors."""
        last = self._last
        auto = self.options.threshold.band is None
        prior_t = last.residual_threshold if (last is not None and auto) else None
        prior_pol = last.polarity if (last is not None and auto) else None
        # run_perception ignores an ROI whose shape is not the new picture's.
        roi = None if last is None else self._roi(last)
        result = run_perception(
            image,
            self.options,
            roi=roi,
            prior_threshold=prior_t,
            prior_weight=self.band_smoothing,
            prior_polarity=prior_pol,
            hysteresis=self.polarity_hysteresis,
        )
        if roi is not None and result.status == "lost":
            retry = run_perception(
                image,
                self.options,
                prior_threshold=prior_t,
                prior_weight=self.band_smoothing,
                prior_polarity=prior_pol,
                hysteresis=self.polarity_hysteresis,
            )
            result = _with_reason(retry, "region of interest missed; searched the whole picture")
        return result

    def _track(self, result: Perception) -> TrackedPerception:
        """Run the axis filter on a perception and decide what reaches the steering."""
        assert self._filter is not None
        z = None
        if result.status != "lost" and result.end_points is not None:
            z = axis_of_end_points(result.end_points, result.picture)
        step = self._filter.step(z, usable=result.status == "found")
        refused = step.nis > step.threshold  # False for nan
        if step.mode in ("init", "update"):
            out = _tracked(result, step)
            self._remember(out)
            return out
        if step.mode == "off" or (step.mode == "predict" and z is not None):
            # nothing to track yet, or a low-confidence frame inside the gate
            out = _tracked(result, step)
            if out.status != "lost":
                self._last = out
            return out
        if step.mode == "gave_up":
            self._extent = None
            note = (
                f"axis filter gave up after {step.missed} frames without an accepted measurement"
            )
            if refused:
                return self._lost(result, step, note)
            out = _tracked(_with_reason(result, note), step)
            if out.status != "lost":
                self._last = out
            return out
        assert step.axis is not None
        n_max = self._filter.options.max_missed_frames
        if step.mode == "refused":
            why = f"axis jump refused (NIS {step.nis:.1f} > {step.threshold:.2f})"
        else:
            why = "pipe not measured"
        note = f"{why}; steering on the predicted axis (frame {step.missed} of at most {n_max})"
        return self._predicted(result, step, note)

    def _remember(self, result: Perception) -> None:
        """Keep an accepted perception: the region of interest and the pipe's extent."""
        assert result.end_points is not None
        self._last = result
        row0, row1, col0, col1 = result.picture
        height, width = row1 - row0, col1 - col0
        (r_n, c_n), (r_f, c_f) = result.end_points
        length_px = max(math.hypot(r_n - r_f, c_n - c_f), 1.0)
        half_px = 0.5 * result.components.kept_area_px / length_px
        self._extent = (
            ((r_n + 0.5 - row0) / height, (r_f + 0.5 - row0) / height),
            half_px / width,
        )

    def _predicted(self, result: Perception, step: AxisStep, note: str) -> TrackedPerception:
        """The perception of the predicted pipe: a band along the predicted axis."""
        assert step.axis is not None
        assert self._extent is not None
        (v_near, v_far), half_frac = self._extent
        pic = result._work_picture
        rows, cols = pic.row1 - pic.row0, pic.col1 - pic.col0
        axis = step.axis

        def work(v: float) -> tuple[float, float]:
            return (v * rows - 0.5, _col_at(axis, v) * cols - 0.5)

        band = roi_band((rows, cols), work(v_near), work(v_far), half_frac * cols)
        top = min(max(round(v_far * rows - 0.5), 0), rows)
        bottom = min(max(round(v_near * rows - 0.5) + 1, 0), rows)
        kept = np.zeros((rows, cols), np.uint8)
        kept[top:bottom] = band[top:bottom] // 255
        profiles = profile_matrix(kept)
        o = self.options.segments
        edges = half_segment_edges(
            rows,
            o.n_segments,
            segmentation=o.segmentation,
            camera=o.camera,
            ground_range_m=o.ground_range_m,
        )
        features, visible = matrix_features(profiles, edges, cols)
        end_points = end_points_of_axis(axis, result.picture, rows_frac=(v_near, v_far))
        (r_n, c_n), (r_f, c_f) = end_points
        direction = math.degrees(math.atan2(c_f - c_n, r_n - r_f))
        return _tracked(
            _with_reason(result, note),
            step,
            status="low_confidence",
            features=_readonly(features),
            visible=_readonly(visible),
            end_points=end_points,
            direction_deg=direction,
            _kept=_readonly(kept),
        )

    def _lost(self, result: Perception, step: AxisStep, note: str) -> TrackedPerception:
        """A refused perception reported as lost: nothing seen, nothing to steer on."""
        pic = result._work_picture
        rows, cols = pic.row1 - pic.row0, pic.col1 - pic.col0
        features = np.zeros((self.options.segments.n_segments, 6))
        features[:, 4:6] = 0.5
        reason = f"axis jump refused (NIS {step.nis:.1f} > {step.threshold:.2f}); {note}"
        return _tracked(
            _with_reason(result, reason),
            step,
            status="lost",
            features=_readonly(features),
            visible=_readonly(np.zeros(self.options.segments.n_segments, bool)),
            end_points=None,
            direction_deg=None,
            _kept=_readonly(np.zeros((rows, cols), np.uint8)),
        )


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _with_reason(result: Perception, note: str) -> Perception:
    reason = note if not result.reason else f"{result.reason}; {note}"
    return replace(result, reason=reason)

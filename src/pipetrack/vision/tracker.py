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
  ``polarity_hysteresis`` in magnitude.

With ``memory=False`` :meth:`Tracker.update` is exactly
:func:`~pipetrack.vision.perceive` with the same options.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from pipetrack.errors import ConfigError
from pipetrack.vision.geometry import CameraGeometry, Segmentation
from pipetrack.vision.image import ColorOrder
from pipetrack.vision.perceive import FAR_HYSTERESIS, Perception, VisionOptions, run_perception
from pipetrack.vision.threshold import AutoMethod, PolarityOption

__all__ = ["Tracker", "roi_band"]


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
    band, polarity, n_segments, segmentation, camera, open_px, close_px, \
min_area_frac, min_elongation, max_width_px, shape_checks, color_order, \
auto_method, label_downscale, letterbox, min_contrast, ground_range_m, \
join_collinear, retry_min_contrast, far_hysteresis
        As for :func:`~pipetrack.vision.perceive`.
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

    Raises
    ------
    ConfigError
        If an option is invalid.
    """

    def __init__(
        self,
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
        memory: bool = True,
        roi_margin_frac: float = 0.15,
        band_smoothing: float = 0.5,
        polarity_hysteresis: float = 0.5,
    ) -> None:
        self.options = VisionOptions(
            band=band,
            polarity=polarity,
            n_segments=n_segments,
            segmentation=segmentation,
            camera=camera,
            open_px=open_px,
            close_px=close_px,
            min_area_frac=min_area_frac,
            min_elongation=min_elongation,
            max_width_px=max_width_px,
            shape_checks=shape_checks,
            color_order=color_order,
            auto_method=auto_method,
            label_downscale=label_downscale,
            letterbox=letterbox,
            min_contrast=min_contrast,
            ground_range_m=ground_range_m,
            join_collinear=join_collinear,
            retry_min_contrast=retry_min_contrast,
            far_hysteresis=far_hysteresis,
        )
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
        self._last: Perception | None = None
        self.frames = 0

    def reset(self) -> None:
        """Forget the past frames (the next update is like the first)."""
        self._last = None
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

    def update(self, image: np.ndarray) -> Perception:
        """Perceive the next frame.

        Parameters
        ----------
        image
            The frame (see :func:`~pipetrack.vision.perceive`).

        Returns
        -------
        Perception
            The result; with memory, ``reason`` mentions a region-of-interest
            miss when the whole picture had to be searched again.
        """
        self.frames += 1
        if not self.memory:
            return run_perception(image, self.options)
        last = self._last
        auto = self.options.band is None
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
        if result.status != "lost":
            self._last = result
        return result


def _with_reason(result: Perception, note: str) -> Perception:
    from dataclasses import replace

    reason = note if not result.reason else f"{result.reason}; {note}"
    return replace(result, reason=reason)

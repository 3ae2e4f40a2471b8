"""Decoding video straight to luma: the decoder's Y plane in place of a BGR frame.

A video decoder produces Y'CbCr pictures. OpenCV's FFmpeg backend converts
each to BGR (``sws_scale``), and perception then converts BGR back to gray
(``cv2.cvtColor``). For a method that works on gray only (the paper's
threshold method) both conversions can be skipped: with
``CAP_PROP_CONVERT_RGB`` off, the backend hands over the picture's first
plane, which for 8-bit planar formats is luma, Y'.

Y' is not yet the gray ``cvtColor`` gives. Most video stores it in limited
("TV") range, 16-235, and the BGR path stretches that to 0-255; full-range
("JPEG") video and gray video do not. OpenCV does not say which range a
stream uses, so the mapping is *measured*: the first frame is decoded both
ways and a straight line is fitted from Y' to the gray of the BGR frame.
Measured on yuv420p, yuvj420p, yuv444p, MJPEG, gray FFV1 and odd-width
H.264 files: slope 1.000 (full range) or 1.162-1.166 (limited range), every
pixel then within one gray level of the BGR path (mean 0.03-0.10). The
line is accepted only when it has that shape (:data:`SLOPE_RANGE`,
:data:`MAX_MEAN_ERROR`); anything else (10-bit video, whose first plane is
not 8-bit luma, or a first frame too flat to fit) keeps the BGR decoding.

This module imports NumPy and OpenCV only.
"""

from __future__ import annotations

from typing import NamedTuple

import cv2
import numpy as np
import numpy.typing as npt

__all__ = [
    "LUMA_FOURCCS",
    "MAX_MEAN_ERROR",
    "MIN_SPREAD",
    "SLOPE_RANGE",
    "LumaLevels",
    "apply_levels",
    "fourcc_text",
    "measure_levels",
]

#: Pixel formats (``CAP_PROP_CODEC_PIXEL_FORMAT``, as FourCC text) whose first
#: plane is 8-bit luma: planar 4:2:0 (``I420``, also yuvj420p; ``YV12``), the
#: semi-planar ``NV12``/``NV21``, planar 4:2:2 and 4:4:4, and gray.
LUMA_FOURCCS = frozenset({"I420", "IYUV", "YV12", "NV12", "NV21", "422P", "Y42B", "444P", "Y800"})
#: Slopes a luma-to-gray line may have: 1 (full range) to 255 / 219 = 1.164
#: (limited range), with room for the decoder's rounding.
SLOPE_RANGE = (0.95, 1.25)
#: The largest mean error, in gray levels, of the fitted line on the pixels it
#: was fitted on (measured: 0.03-0.10; the rounding of the BGR path alone).
MAX_MEAN_ERROR = 0.5
#: The least standard deviation of luma, in levels, for a line to be fitted:
#: a flat frame (a fade from black) does not tell the range.
MIN_SPREAD = 4.0


class LumaLevels(NamedTuple):
    """The measured line from a decoder's luma to the gray of its BGR frames.

    Attributes
    ----------
    slope, offset
        ``gray = slope * luma + offset`` (rounded, clipped to 0-255).
    mean_error
        Mean absolute difference, in gray levels, from the BGR path's gray on
        the frame it was measured on.
    """

    slope: float
    offset: float
    mean_error: float

    @property
    def identity(self) -> bool:
        """Whether luma already is the gray (full-range or gray video)."""
        return round(self.slope, 3) == 1.0 and abs(self.offset) < 0.5


def fourcc_text(code: float) -> str:
    """A FourCC number (``cv2.VideoCapture.get`` of a format property) as its four letters."""
    value = int(code)
    return "".join(chr((value >> (8 * i)) & 0xFF) for i in range(4)).strip("\x00 ")


def measure_levels(luma: npt.NDArray[np.uint8], bgr: npt.NDArray[np.uint8]) -> LumaLevels | None:
    """Fit the line from a frame's luma to the gray of the same frame decoded as BGR.

    Parameters
    ----------
    luma
        The frame as the decoder's first plane, ``(H, W)`` ``uint8``.
    bgr
        The same frame decoded to BGR, ``(H, W, 3)`` ``uint8``.

    Returns
    -------
    LumaLevels or None
        The line, or ``None`` when luma cannot stand in for gray: the shapes
        differ, the frame is too flat to fit (:data:`MIN_SPREAD`), the slope
        is outside :data:`SLOPE_RANGE`, or the line misses the gray by more
        than :data:`MAX_MEAN_ERROR` on average.
    """
    if luma.ndim != 2 or bgr.ndim != 3 or luma.shape != bgr.shape[:2]:
        return None
    if luma.dtype != np.uint8 or bgr.dtype != np.uint8:
        return None
    # every fourth pixel each way fits the line as well as the whole frame
    # (57,600 pixels of a 720p frame), with small temporaries; cvtColor works
    # pixel by pixel, so converting those alone gives the same gray
    gray = cv2.cvtColor(np.ascontiguousarray(bgr[::4, ::4]), cv2.COLOR_BGR2GRAY)
    y = luma[::4, ::4].astype(np.float64)
    g = gray.astype(np.float64)
    y_mean, g_mean = float(y.mean()), float(g.mean())
    dy = y - y_mean
    var = float(np.mean(dy * dy))
    if var < MIN_SPREAD**2:
        return None
    # least squares in closed form, without BLAS: np.polyfit's SVD costs 20 ms on a
    # 720p frame, and a BLAS dot product this long wakes OpenBLAS's thread pool,
    # which then costs about 0.6 ms of CPU on every later frame (measured)
    slope = float(np.mean(dy * (g - g_mean))) / var
    if not SLOPE_RANGE[0] <= slope <= SLOPE_RANGE[1]:
        return None
    levels = LumaLevels(slope, g_mean - slope * y_mean, 0.0)
    fitted = apply_levels(np.ascontiguousarray(luma[::4, ::4]), levels)
    error = float(np.abs(fitted.astype(np.int16) - gray).mean())
    if error > MAX_MEAN_ERROR:
        return None
    return levels._replace(mean_error=error)


def apply_levels(
    luma: npt.NDArray[np.uint8], levels: LumaLevels, *, in_place: bool = False
) -> npt.NDArray[np.uint8]:
    """Map luma to gray with the measured line (rounded and saturated, as the BGR path is).

    Parameters
    ----------
    luma
        ``(H, W)`` ``uint8``, C-contiguous.
    levels
        From :func:`measure_levels`.
    in_place
        Write the gray over ``luma`` (a frame just decoded, that nothing else
        holds) instead of into a new array.

    Returns
    -------
    numpy.ndarray
        ``(H, W)`` ``uint8`` (``luma`` itself when the line is the identity or
        ``in_place`` is set).
    """
    if levels.identity:
        return luma
    # cv2.addWeighted rounds and saturates like a look-up table of the line, and
    # costs about 0.5 ms of one core on a 1080p frame (cv2.LUT: 0.8 ms)
    if in_place:
        cv2.addWeighted(luma, levels.slope, luma, 0.0, levels.offset, dst=luma)
        return luma
    out = cv2.addWeighted(luma, levels.slope, luma, 0.0, levels.offset)
    return np.asarray(out, dtype=np.uint8)

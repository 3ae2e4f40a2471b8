"""Morphological filtering of the binary mask ("the important part", Section 2.1).

Opening (erosion then dilation) removes specks, noise and thin strokes smaller
than the kernel; closing (dilation then erosion) fills pin holes and cracks
inside the pipe and bridges gaps narrower than the kernel. Both use square
kernels (``cv2.MORPH_RECT``; the cheapest in OpenCV, and for 3 x 3 identical
in effect to a disc) of side ``open_px`` and ``close_px`` working pixels;
0 or 1 switches a step off.
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

from pipetrack import _checks

__all__ = ["filter_mask", "validate_kernel_px"]


def validate_kernel_px(value: object, *, name: str) -> int:
    """Check a kernel size: an integer in [0, 99].

    Parameters
    ----------
    value
        The candidate size in pixels.
    name
        The parameter name for the error message.

    Returns
    -------
    int
        The size.

    Raises
    ------
    ConfigError
        If ``value`` is not an integer in [0, 99].
    """
    return _checks.integer(
        name, value, low=0, high=99, expected="an integer kernel size in [0, 99] px"
    )


@lru_cache(maxsize=32)
def _kernel(size_px: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_RECT, (size_px, size_px))


def filter_mask(mask: np.ndarray, *, open_px: int = 3, close_px: int = 3) -> np.ndarray:
    """Open, then close, a 0/255 mask.

    Parameters
    ----------
    mask
        uint8 (H, W) with values 0 and 255.
    open_px
        Side of the opening's square kernel in pixels; 0 or 1 skips it.
    close_px
        Side of the closing's square kernel in pixels; 0 or 1 skips it.

    Returns
    -------
    numpy.ndarray
        The filtered uint8 mask (a new array unless both steps are skipped).
    """
    if open_px > 1 and close_px > 1 and open_px % 2 == 1 and close_px % 2 == 1:
        # erode(o) dilate(o) dilate(c) erode(c); the two dilations by centred odd squares
        # are one dilation by a square of side o + c - 1 (exactly).
        out = cv2.erode(mask, _kernel(open_px))
        out = cv2.dilate(out, _kernel(open_px + close_px - 1))
        return np.asarray(cv2.erode(out, _kernel(close_px)))
    out = mask
    if open_px > 1:
        out = cv2.morphologyEx(out, cv2.MORPH_OPEN, _kernel(open_px))
    if close_px > 1:
        out = cv2.morphologyEx(out, cv2.MORPH_CLOSE, _kernel(close_px))
    return out

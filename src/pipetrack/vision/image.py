"""Input validation and conversion to the 8-bit gray image of the paper's step 1.

Accepted inputs (anything else raises :class:`~pipetrack.errors.ImageError`
naming what was wrong; nothing is rescaled by the image's own content):

=====================  ==========================================================
input                  conversion to gray ``F`` (uint8, 0..255)
=====================  ==========================================================
uint8 (H, W)           used as is
uint8 (H, W, 1)        the single channel
uint8 (H, W, 3)        ``cv2.cvtColor`` BGR2GRAY (RGB2GRAY with ``color_order="rgb"``),
                       i.e. ``0.114 B + 0.587 G + 0.299 R`` rounded
uint8 (H, W, 4)        the same, alpha ignored (BGRA / RGBA)
uint16, any of above   gray computed in 16 bit, then ``round(v / 257)``: the dtype's
                       full scale 65535 maps to 255 (a fixed mapping, not a stretch;
                       12-bit data stored in uint16 therefore looks dark)
float16/32/64          values must lie in [0, 1]; gray computed in float, then
                       ``round(255 v)``; NaN, infinities or values outside [0, 1]
                       raise, they are not clipped
=====================  ==========================================================

Bool, signed integer, uint32/uint64, complex and object arrays are refused:
convert them yourself (``image.astype(np.uint8)``) so the mapping is explicit.
Each side must be at least :data:`MIN_SIDE_PX` and at most :data:`MAX_SIDE_PX`
pixels, and the image at most :data:`MAX_PIXELS` pixels.
"""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np

from pipetrack.errors import ConfigError, ImageError

__all__ = [
    "MAX_PIXELS",
    "MAX_SIDE_PX",
    "MIN_SIDE_PX",
    "ColorOrder",
    "checked_out",
    "downscale_gray",
    "to_gray",
    "validate_image",
]

ColorOrder = Literal["bgr", "rgb"]

#: Smallest accepted side, in pixels (5 segments of 2 halves need rows; the
#: coarse background estimate needs a few cells).
MIN_SIDE_PX = 16
#: Largest accepted side, in pixels.
MAX_SIDE_PX = 16384
#: Largest accepted number of pixels (about 134 megapixels).
MAX_PIXELS = 1 << 27

_GRAY_CODES = {
    ("bgr", 3): cv2.COLOR_BGR2GRAY,
    ("rgb", 3): cv2.COLOR_RGB2GRAY,
    ("bgr", 4): cv2.COLOR_BGRA2GRAY,
    ("rgb", 4): cv2.COLOR_RGBA2GRAY,
}


def validate_image(image: object, *, name: str = "image") -> np.ndarray:
    """Check that ``image`` is an image pipetrack can use and return it as an array.

    Parameters
    ----------
    image
        The candidate image (see the module docstring for what is accepted).
    name
        The parameter name used in error messages.

    Returns
    -------
    numpy.ndarray
        The same array (not copied).

    Raises
    ------
    ImageError
        If the type, dtype, shape, size or content is not accepted; the message
        names ``name``, the bad value and what was expected.
    """
    if not isinstance(image, np.ndarray):
        raise ImageError(f"{name}: expected a numpy.ndarray, got {type(image).__name__}")
    if image.ndim not in (2, 3):
        raise ImageError(
            f"{name}: expected shape (H, W) or (H, W, C), got {image.ndim} dimensions "
            f"{image.shape}"
        )
    if image.ndim == 3 and image.shape[2] not in (1, 3, 4):
        raise ImageError(
            f"{name}: expected 1, 3 or 4 channels in shape (H, W, C), got {image.shape[2]} "
            f"(shape {image.shape})"
        )
    if image.size == 0:
        raise ImageError(f"{name}: the image is empty (shape {image.shape})")
    rows, cols = int(image.shape[0]), int(image.shape[1])
    if min(rows, cols) < MIN_SIDE_PX:
        raise ImageError(
            f"{name}: image of {rows} x {cols} pixels is too small; each side must be at "
            f"least {MIN_SIDE_PX} pixels"
        )
    if max(rows, cols) > MAX_SIDE_PX or rows * cols > MAX_PIXELS:
        raise ImageError(
            f"{name}: image of {rows} x {cols} pixels is too large; each side must be at "
            f"most {MAX_SIDE_PX} pixels and the image at most {MAX_PIXELS} pixels"
        )
    kind = image.dtype
    if kind == np.uint8 or kind == np.uint16:
        return image
    if kind.kind == "f":
        if kind.itemsize > 8:
            raise ImageError(f"{name}: float dtype {kind} is not supported; use float32 or 64")
        finite = np.isfinite(image)
        if not bool(finite.all()):
            bad = int(image.size - np.count_nonzero(finite))
            raise ImageError(
                f"{name}: float image holds {bad} NaN or infinite value(s); expected finite "
                "values in [0, 1]"
            )
        low, high = float(image.min()), float(image.max())
        if low < 0.0 or high > 1.0:
            raise ImageError(
                f"{name}: float image values span [{low:g}, {high:g}]; expected [0, 1] "
                "(scale it yourself; pipetrack does not rescale silently)"
            )
        return image
    raise ImageError(
        f"{name}: dtype {kind} is not supported; expected uint8, uint16 or float in [0, 1] "
        "(convert explicitly, e.g. image.astype(np.uint8))"
    )


def to_gray(image: np.ndarray, *, color_order: ColorOrder = "bgr") -> np.ndarray:
    """Validate ``image`` and convert it to the 8-bit gray image ``F``.

    Parameters
    ----------
    image
        uint8, uint16 or float image, gray (H, W) or (H, W, 1), colour (H, W, 3)
        or with alpha (H, W, 4); see the module docstring for the conversions.
    color_order
        Channel order of colour images: ``"bgr"`` (OpenCV's, the default) or
        ``"rgb"``.

    Returns
    -------
    numpy.ndarray
        uint8 array of shape (H, W), C-contiguous.

    Raises
    ------
    ImageError
        If the image is not accepted (see :func:`validate_image`).
    ConfigError
        If ``color_order`` is not ``"bgr"`` or ``"rgb"``.
    """
    if color_order not in ("bgr", "rgb"):
        raise ConfigError(f"color_order: expected 'bgr' or 'rgb', got {color_order!r}")
    arr = validate_image(image)
    if arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[:, :, 0]
    if arr.dtype.kind == "f" and arr.dtype != np.float32:
        arr = arr.astype(np.float32)
    if arr.ndim == 3:
        arr = cv2.cvtColor(np.ascontiguousarray(arr), _GRAY_CODES[(color_order, arr.shape[2])])
    out: np.ndarray
    if arr.dtype == np.uint8:
        out = np.ascontiguousarray(arr)
    elif arr.dtype == np.uint16:
        out = np.rint(arr.astype(np.float32) / np.float32(257.0)).astype(np.uint8)
    else:
        out = np.rint(np.clip(arr, 0.0, 1.0) * np.float32(255.0)).astype(np.uint8)
    return out


def downscale_gray(gray: np.ndarray, *, max_width_px: int | None) -> tuple[np.ndarray, float]:
    """Halve ``gray`` (area averaging) until it is at most ``max_width_px`` wide.

    Halving by area averaging is OpenCV's fast resizing path (other factors
    are several times slower here); a 1920 x 1080 frame becomes 480 x 270
    with the default 640, a 1280 x 720 frame 640 x 360.

    Parameters
    ----------
    gray
        uint8 (H, W) image.
    max_width_px
        Largest working width; ``None`` keeps the input size.

    Returns
    -------
    tuple
        ``(work, scale)``: the working image and the input pixels per working
        pixel along a row (1.0 when not shrunk; a power of 2 for even sizes).
    """
    cols = gray.shape[1]
    if max_width_px is None or cols <= max_width_px:
        return gray, 1.0
    work = gray
    while work.shape[1] > max_width_px and min(work.shape) >= 2 * MIN_SIDE_PX:
        rows_w, cols_w = work.shape
        work = cv2.resize(work, (cols_w // 2, rows_w // 2), interpolation=cv2.INTER_AREA)
    return work, cols / work.shape[1]


def checked_out(out: object, size_hw: tuple[int, int], *, name: str = "out") -> np.ndarray:
    """``out`` if it can take a BGR uint8 picture of ``size_hw`` in place (NumPy's ``out``).

    Parameters
    ----------
    out
        The array a caller offers to draw in.
    size_hw
        ``(rows, cols)`` of the picture.
    name
        The parameter's name in the error.

    Returns
    -------
    numpy.ndarray
        ``out``, unchanged.

    Raises
    ------
    ImageError
        Unless ``out`` is a writable C-contiguous ``uint8`` array of shape
        ``(rows, cols, 3)``.
    """
    shape = (int(size_hw[0]), int(size_hw[1]), 3)
    if (
        isinstance(out, np.ndarray)
        and out.dtype == np.uint8
        and out.shape == shape
        and out.flags.c_contiguous
        and out.flags.writeable
    ):
        return out
    if not isinstance(out, np.ndarray):
        got = type(out).__name__
    elif out.dtype != np.uint8 or out.shape != shape:
        got = f"a {out.dtype} array of shape {out.shape}"
    else:
        got = "a read-only or non-contiguous array"
    raise ImageError(
        f"{name}: expected a writable C-contiguous uint8 array of shape {shape}, got {got}"
    )

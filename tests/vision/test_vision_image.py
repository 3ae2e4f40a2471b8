"""Input validation and conversion (issue 4, point 1).

Reference for the gray conversion: OpenCV's documented BGR2GRAY weights,
Y = 0.299 R + 0.587 G + 0.114 B (docs.opencv.org, "Color conversions").
"""

from __future__ import annotations

import numpy as np
import pytest

from pipetrack.errors import ConfigError, ImageError, PipetrackError
from pipetrack.vision import perceive, to_gray
from pipetrack.vision.image import MAX_SIDE_PX, MIN_SIDE_PX, downscale_gray


def _colour(seed: int = 0, shape: tuple[int, int] = (32, 48)) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (*shape, 3), dtype=np.uint8)


def test_gray_uint8_passes_through_unchanged() -> None:
    img = np.random.default_rng(1).integers(0, 256, (20, 30), dtype=np.uint8)
    out = to_gray(img)
    assert out.dtype == np.uint8
    assert np.array_equal(out, img)
    assert np.array_equal(to_gray(img[:, :, None]), img)


def test_bgr_weights_follow_opencv_documentation() -> None:
    img = _colour()
    b, g, r = (img[:, :, i].astype(np.float64) for i in range(3))
    expected = 0.299 * r + 0.587 * g + 0.114 * b
    out = to_gray(img).astype(np.float64)
    assert np.max(np.abs(out - expected)) <= 1.0  # OpenCV's fixed-point rounding


def test_rgb_order_swaps_channels() -> None:
    img = _colour(2)
    assert np.array_equal(to_gray(img[:, :, ::-1].copy(), color_order="rgb"), to_gray(img))


def test_alpha_is_ignored() -> None:
    img = _colour(3)
    alpha = np.random.default_rng(4).integers(0, 256, img.shape[:2], dtype=np.uint8)
    bgra = np.dstack([img, alpha])
    assert np.array_equal(to_gray(bgra), to_gray(img))
    rgba = np.dstack([img[:, :, ::-1], alpha])
    assert np.array_equal(to_gray(rgba, color_order="rgb"), to_gray(img))


def test_uint16_full_scale_maps_to_uint8_full_scale() -> None:
    img8 = _colour(5)
    img16 = img8.astype(np.uint16) * 257  # v * 257: 255 -> 65535 exactly
    assert np.array_equal(to_gray(img16), to_gray(img8)) or (
        np.max(np.abs(to_gray(img16).astype(int) - to_gray(img8).astype(int))) <= 1
    )
    gray16 = np.array([[0, 257, 65535, 128 * 257]] * 16 * 4, np.uint16).reshape(16, 16)
    out = to_gray(gray16)
    assert out.max() == 255
    assert out.min() == 0
    assert np.array_equal(np.unique(out), np.array([0, 1, 128, 255]))


def test_float_in_unit_range_is_scaled_by_255() -> None:
    img8 = np.random.default_rng(6).integers(0, 256, (16, 20), dtype=np.uint8)
    for dtype in (np.float32, np.float64):
        assert np.array_equal(to_gray((img8 / 255.0).astype(dtype)), img8)


@pytest.mark.parametrize(
    ("image", "words"),
    [
        ([[1, 2], [3, 4]], "numpy.ndarray"),
        (np.zeros((0, 40), np.uint8), "empty"),
        (np.zeros((1, 1), np.uint8), "too small"),
        (np.zeros((MIN_SIDE_PX - 1, 64), np.uint8), "too small"),
        (np.zeros(64, np.uint8), "dimensions"),
        (np.zeros((16, 16, 3, 1), np.uint8), "dimensions"),
        (np.zeros((16, 16, 2), np.uint8), "channels"),
        (np.zeros((16, 16, 5), np.uint8), "channels"),
        (np.zeros((16, 16), bool), "dtype bool"),
        (np.zeros((16, 16), np.int32), "dtype int32"),
        (np.zeros((16, 16), np.uint32), "dtype uint32"),
        (np.zeros((16, 16), np.complex64), "dtype complex64"),
        (np.full((16, 16), np.nan, np.float32), "NaN"),
        (np.full((16, 16), np.inf), "NaN or infinite"),
        (np.full((16, 16), 1.5), "[0, 1]"),
        (np.full((16, 16), -0.1), "[0, 1]"),
        (np.broadcast_to(np.uint8(0), (MAX_SIDE_PX + 1, 16)), "too large"),
    ],
)
def test_bad_images_raise_image_error_naming_the_problem(image: object, words: str) -> None:
    with pytest.raises(ImageError, match="image") as info:
        to_gray(image)  # type: ignore[arg-type]
    assert words in str(info.value)
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, PipetrackError)
    with pytest.raises(ImageError):
        perceive(image)  # type: ignore[arg-type]


def test_bad_color_order_raises_config_error() -> None:
    with pytest.raises(ConfigError, match="color_order"):
        to_gray(_colour(), color_order="hsv")  # type: ignore[arg-type]


def test_downscale_keeps_aspect_and_reports_scale() -> None:
    gray = np.zeros((1080, 1920), np.uint8)
    work, scale = downscale_gray(gray, max_width_px=640)
    assert work.shape == (270, 480)  # halved twice: the first width <= 640
    assert scale == 4.0
    assert downscale_gray(np.zeros((720, 1280), np.uint8), max_width_px=640)[0].shape == (360, 640)
    odd, odd_scale = downscale_gray(np.zeros((101, 1001), np.uint8), max_width_px=300)
    assert odd.shape == (25, 250)
    assert odd_scale == pytest.approx(1001 / 250)
    same, one = downscale_gray(gray, max_width_px=None)
    assert same is gray
    assert one == 1.0

"""The overlay picture (issue 4, point 4: the paper's Figs. 2-4)."""

from __future__ import annotations

import numpy as np
import pytest

from pipetrack.errors import ConfigError, ImageError
from pipetrack.vision import perceive, render_scene
from pipetrack.vision.overlay import PIPE_TINT_BGR, to_bgr8
from pipetrack.vision.scenes import SCENE_PRESETS

SCENE = render_scene(SCENE_PRESETS["staged"])
RESULT = perceive(SCENE.image)


def test_overlay_shape_copy_and_tint() -> None:
    before = SCENE.image.copy()
    out = RESULT.overlay(SCENE.image)
    assert out.shape == SCENE.image.shape
    assert out.dtype == np.uint8
    assert np.array_equal(SCENE.image, before)  # the frame is not drawn on
    # Inside the pipe the tint moved pixels half-way towards PIPE_TINT_BGR
    # (grid lines, labels and markers excepted: compare the median pixel).
    inside = RESULT.mask
    expected = (SCENE.image[inside].astype(float) + np.array(PIPE_TINT_BGR)) / 2
    error = np.abs(out[inside].astype(float) - expected).max(axis=1)
    assert np.median(error) <= 1.0


def test_overlay_draws_the_grid_and_set_points() -> None:
    plain = RESULT.overlay(SCENE.image)
    arrows = RESULT.overlay(SCENE.image, set_points=[90, 60, 120, 0, 180])
    assert np.any(plain != arrows)
    # the segment cuts (every 96 rows) are drawn in white across the picture
    assert np.all(plain[288, 5:630:37] >= 250)
    assert np.mean(np.all(plain[100:400, 320] >= 250, axis=1)) > 0.8  # the centre line


def test_overlay_without_an_image_draws_on_the_mask() -> None:
    out = RESULT.overlay()
    assert out.shape == (480, 640, 3)
    assert np.count_nonzero(out.sum(axis=2)) > RESULT.mask.sum() * 0.9


def test_overlay_accepts_other_input_types() -> None:
    gray = SCENE.image[:, :, 1]
    assert RESULT.overlay(gray).shape == (480, 640, 3)
    assert np.array_equal(to_bgr8(SCENE.image.astype(np.uint16) * 257), SCENE.image)
    assert np.array_equal(to_bgr8(SCENE.image[:, :, ::-1], color_order="rgb"), SCENE.image)


def test_overlay_of_a_lost_frame() -> None:
    lost = perceive(np.full((120, 160, 3), 90, np.uint8))
    out = lost.overlay(np.full((120, 160, 3), 90, np.uint8))
    assert out.shape == (120, 160, 3)


@pytest.mark.parametrize("points", [[90, 90], [90, 90, 90, 90, 181], [np.nan] * 5])
def test_bad_set_points(points: list[float]) -> None:
    with pytest.raises(ConfigError, match="set_points"):
        RESULT.overlay(SCENE.image, set_points=points)


def test_wrong_image_size() -> None:
    with pytest.raises(ImageError, match="differs"):
        RESULT.overlay(SCENE.image[:100])

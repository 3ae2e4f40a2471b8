"""The synthetic scenes: their ground truth is what was drawn."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipetrack.errors import ConfigError
from pipetrack.vision import SCENE_PRESETS, SceneSpec, render_scene
from pipetrack.vision.scenes import scene_preset


def test_truth_polygon_area_and_axis() -> None:
    spec = SceneSpec(angle_deg=0.0, width_near_px=100.0, width_far_px=40.0, noise_sigma=0.0)
    scene = render_scene(spec)
    # A vertical trapezoid 100 px wide at the bottom edge, 40 px at the top:
    # area = mean width x height, plus about one pixel per row because
    # cv2.fillPoly also fills the pixels its edges pass through.
    assert 70.0 * 480 <= scene.truth_mask.sum() <= 71.0 * 480
    assert scene.near_rc == pytest.approx((479.0, 319.5))
    assert scene.far_rc == pytest.approx((0.0, 319.5))


@pytest.mark.parametrize("angle", [-30.0, 12.0])
def test_axis_end_points_follow_the_angle(angle: float) -> None:
    scene = render_scene(SceneSpec(angle_deg=angle, offset_frac=0.1))
    (r0, c0), (r1, c1) = scene.near_rc, scene.far_rc
    assert math.degrees(math.atan2(c1 - c0, r0 - r1)) == pytest.approx(angle)
    assert scene.truth_mask[int(r0), round(c0)]


def test_presets_render_and_are_reproducible() -> None:
    for name, spec in SCENE_PRESETS.items():
        a, b = render_scene(spec), render_scene(spec)
        assert a.image.shape == (480, 640, 3), name
        assert a.image.dtype == np.uint8
        assert np.array_equal(a.image, b.image)
        assert 0.03 < a.truth_mask.mean() < 0.4


def test_letterbox_bars_are_black_and_outside_the_truth() -> None:
    scene = render_scene(scene_preset("letterbox"))
    assert not scene.image[:60].any()
    assert not scene.image[-60:].any()
    assert not scene.truth_mask[:60].any()
    assert scene.near_rc[0] == 419.0


@pytest.mark.parametrize(
    "changes",
    [{"shape": (8, 640)}, {"angle_deg": 85.0}, {"letterbox_px": 240}, {"light": "disco"}],
)
def test_bad_scene_parameters(changes: dict[str, object]) -> None:
    with pytest.raises(ConfigError):
        render_scene(scene_preset("staged", **changes))


def test_unknown_preset() -> None:
    with pytest.raises(ConfigError, match="preset"):
        scene_preset("moon")

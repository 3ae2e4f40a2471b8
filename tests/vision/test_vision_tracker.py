"""The stateful Tracker (issue 4, point 5)."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from pipetrack.errors import ConfigError
from pipetrack.vision import SceneSpec, Tracker, perceive, render_scene
from pipetrack.vision.tracker import roi_band


def _sequence(n: int = 6) -> list[np.ndarray]:
    """A pipe drifting right and turning, one frame per step."""
    return [
        render_scene(
            SceneSpec(
                angle_deg=-10.0 + 4 * k,
                offset_frac=-0.3 + 0.1 * k,
                light="vignette",
                light_strength=0.3 + 0.05 * k,
                seed=k,
            )
        ).image
        for k in range(n)
    ]


def test_without_memory_the_tracker_is_perceive_frame_by_frame() -> None:
    # filterpy's test_procedure_form idea: the stateful wrapper and the pure
    # function agree when the state is switched off.
    options = {"n_segments": 4, "open_px": 5, "label_downscale": 2}
    tracker = Tracker(memory=False, **options)  # type: ignore[arg-type]
    for frame in _sequence():
        got = tracker.update(frame)
        want = perceive(frame, **options)  # type: ignore[arg-type]
        assert np.array_equal(got.features, want.features)
        assert np.array_equal(got.visible, want.visible)
        assert np.array_equal(got.mask, want.mask)
        assert (got.status, got.reason, got.band, got.polarity) == (
            want.status,
            want.reason,
            want.band,
            want.polarity,
        )
        assert got.end_points == want.end_points
        assert got.components == want.components
    assert tracker.frames == 6


def test_first_frame_with_memory_equals_perceive() -> None:
    frame = _sequence(1)[0]
    got, want = Tracker().update(frame), perceive(frame)
    assert np.array_equal(got.features, want.features)
    assert got.band == want.band


def test_region_of_interest_ignores_a_bigger_distractor() -> None:
    pipe = SceneSpec(angle_deg=5.0, offset_frac=-0.4, width_near_px=60, width_far_px=30)
    first = render_scene(pipe)
    # Next frame: a wider bar of the same colour appears on the right (a
    # second pipe, a wreck): the largest region is no longer the one followed.
    second = render_scene(dataclasses.replace(pipe, seed=3))
    img = second.image.copy()
    cv2.line(img, (520, 479), (540, 0), (200, 200, 190), 110)
    plain = perceive(img)
    tracker = Tracker()
    tracker.update(first.image)
    tracked = tracker.update(img)
    truth = second.truth_mask

    def iou(mask: np.ndarray) -> float:
        return float(np.logical_and(mask, truth).sum() / np.logical_or(mask, truth).sum())

    assert iou(plain.mask) < 0.5  # perceive() alone takes the distractor
    assert iou(tracked.mask) > 0.95


def test_roi_miss_searches_the_whole_picture() -> None:
    # Without the axis filter, which refuses this jump (test_vision_axis_filter.py).
    tracker = Tracker(roi_margin_frac=0.05, axis_filter=None)
    tracker.update(
        render_scene(SceneSpec(offset_frac=-0.7, width_near_px=40, width_far_px=30)).image
    )
    jumped = tracker.update(
        render_scene(SceneSpec(offset_frac=0.7, width_near_px=40, width_far_px=30)).image
    )
    assert jumped.status != "lost"
    assert "region of interest missed" in jumped.reason
    assert jumped.end_points is not None
    assert jumped.end_points.near[1] > 320


def test_band_smoothing_blends_with_the_last_frame() -> None:
    frames = _sequence(3)
    tracker = Tracker(band_smoothing=0.5)
    first = tracker.update(frames[0])
    second = tracker.update(frames[1])
    own = perceive(frames[1])
    assert first.residual_threshold is not None
    assert own.residual_threshold is not None
    expected = round(0.5 * own.residual_threshold + 0.5 * first.residual_threshold)
    assert second.residual_threshold == expected


def test_reset_forgets() -> None:
    frames = _sequence(2)
    tracker = Tracker()
    tracker.update(frames[0])
    assert tracker.last is not None
    tracker.reset()
    assert tracker.last is None
    assert tracker.frames == 0
    again = tracker.update(frames[1])
    assert np.array_equal(again.features, perceive(frames[1]).features)


def test_lost_frames_keep_the_last_sighting() -> None:
    # Without the axis filter, which bridges a lost frame (test_vision_axis_filter.py).
    tracker = Tracker(axis_filter=None)
    seen = tracker.update(_sequence(1)[0])
    blank = tracker.update(np.full((480, 640, 3), 100, np.uint8))
    assert blank.status == "lost"
    assert tracker.last is seen


def test_roi_band_geometry() -> None:
    band = roi_band((100, 200), (99.0, 100.0), (0.0, 100.0), 10.0)
    assert band[50, 100] == 255
    assert band[50, 89] == 0
    assert band[50, 111] == 0
    assert band[0, 100] == 255
    assert band[99, 100] == 255


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("memory", 1),
        ("roi_margin_frac", -0.1),
        ("band_smoothing", 1.0),
        ("polarity_hysteresis", 2.0),
        ("n_segments", 0),
    ],
)
def test_bad_tracker_options(option: str, value: object) -> None:
    with pytest.raises(ConfigError, match=option):
        Tracker(**{option: value})  # type: ignore[arg-type]

"""A lost frame is perceived once more with the other polarity (``retry_min_contrast``).

The scene: a dark pipe (gray 60 on a seabed of 120) with two bright round
patches (235), a lamp's lobe or pale shells. The patches hold the most tail
mass, so the automatic polarity test picks "light"; nothing light is
pipe-like (elongation about 1), and the frame would be lost. The values are
chosen here, not taken from elsewhere; the pipe's true centre is known from
the drawing.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from pipetrack.errors import ConfigError
from pipetrack.vision import Tracker, VisionOptions, perceive

ROWS, COLS = 240, 320
SLOPE = 0.15  # pipe centre column = CENTRE + SLOPE (row - 120)
CENTRE = 150


def _scene(*, pipe: bool = True, patches: bool = True, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = np.full((ROWS, COLS), 120.0) + rng.normal(0.0, 4.0, (ROWS, COLS))
    if pipe:
        for r in range(ROWS):
            c = int(CENTRE + SLOPE * (r - 120))
            img[r, c - 9 : c + 9] = 60.0 + rng.normal(0.0, 4.0, 18)
    if patches:
        cv2.circle(img, (60, 70), 22, 235.0, -1)
        cv2.circle(img, (260, 170), 22, 235.0, -1)
    return np.clip(img, 0, 255).astype(np.uint8)


def test_the_other_polarity_finds_the_dark_pipe() -> None:
    p = perceive(_scene())
    assert p.status != "lost"
    assert p.polarity == "dark"
    assert "dark polarity (light lost: no pipe-like region" in p.reason
    assert p.options.recovery.retry_min_contrast == 2.0  # the options asked for, not the retry's
    assert p.options.threshold.polarity == "auto"
    # Where the pipe is: every segment sees it, within 2 % of the width of the drawing.
    assert p.visible.all()
    rows = np.arange(ROWS) + 0.5
    truth = (CENTRE + 0.5 + SLOPE * (rows - 120)) / COLS
    position = 0.5 * (p.features[:, 4] + p.features[:, 5])
    # equal-height segments, bottom first: segment k spans rows [ROWS (1 - (k+1)/5), ...)
    centres = [truth[int(ROWS * (1 - (k + 0.5) / 5))] for k in range(5)]
    np.testing.assert_allclose(position, centres, atol=0.02)
    assert p.timings_ms["retry"] > 0.0
    assert p.timings_ms["total"] >= p.timings_ms["retry"]


def test_without_the_retry_the_frame_is_lost() -> None:
    p = perceive(_scene(), retry_min_contrast=None)
    assert p.status == "lost"
    assert p.polarity == "light"
    assert "polarity" not in p.reason


def test_a_bare_seabed_stays_lost_and_says_both_tries() -> None:
    p = perceive(_scene(pipe=False))
    assert p.status == "lost"
    assert not p.visible.any()
    assert "dark polarity also lost" in p.reason
    assert not p.mask.any()


def test_a_fixed_polarity_or_band_is_not_second_guessed() -> None:
    light = perceive(_scene(), polarity="light")
    assert light.status == "lost"
    assert light.polarity == "light"
    assert "also lost" not in light.reason
    banded = perceive(_scene(), band=(200, 255))
    assert banded.status == "lost"
    assert "also lost" not in banded.reason


def test_a_found_frame_is_perceived_once() -> None:
    frame = _scene(patches=False)
    with_retry = perceive(frame)
    without = perceive(frame, retry_min_contrast=None)
    assert with_retry.status == "found"
    np.testing.assert_array_equal(with_retry.features, without.features)
    assert with_retry.reason == without.reason


def test_the_tracker_passes_the_option() -> None:
    assert Tracker().options.recovery.retry_min_contrast == 2.0
    tracker = Tracker(retry_min_contrast=None)
    assert tracker.options.recovery.retry_min_contrast is None
    assert tracker.update(_scene()).status == "lost"
    assert Tracker().update(_scene()).polarity == "dark"


@pytest.mark.parametrize("bad", [-1.0, float("nan"), "2", True])
def test_a_bad_retry_min_contrast_is_named(bad: object) -> None:
    with pytest.raises(ConfigError, match="retry_min_contrast"):
        VisionOptions.from_flat(retry_min_contrast=bad)  # type: ignore[arg-type]

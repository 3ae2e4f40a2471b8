"""Band threshold (Eq. 1), the automatic band and polarity, morphology (issue 4, point 2)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from pipetrack.errors import ConfigError
from pipetrack.vision import AUTO_METHODS, perceive, render_scene
from pipetrack.vision.morphology import filter_mask
from pipetrack.vision.scenes import SCENE_PRESETS, scene_preset
from pipetrack.vision.threshold import auto_threshold, band_mask, otsu_threshold, validate_band


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.logical_and(a, b).sum() / max(np.logical_or(a, b).sum(), 1))


RAMP = np.tile(np.arange(256, dtype=np.uint8), (16, 1))


@pytest.mark.parametrize("band", [(-1, 0), (-1, 255), (0, 255), (100, 101), (37, 200), (254, 255)])
def test_band_is_eq1_exactly(band: tuple[int, int]) -> None:
    # Paper, Eq. (1): B = 1 where T1 < F <= T2.
    t1, t2 = band
    got = band_mask(RAMP, band) > 0
    expected = (RAMP.astype(int) > t1) & (RAMP.astype(int) <= t2)
    assert np.array_equal(got, expected)


@pytest.mark.parametrize(
    "band", [(5, 5), (10, 3), (-2, 5), (0, 256), (1.5, 9), (True, 9), (1, 2, 3), None, "0,9"]
)
def test_bad_band_raises(band: object) -> None:
    with pytest.raises(ConfigError, match="band"):
        validate_band(band)


def test_otsu_matches_opencv() -> None:
    # Reference: OpenCV's THRESH_OTSU on the same pixels (class 0 is <= t).
    rng = np.random.default_rng(0)
    for _ in range(5):
        img = np.concatenate(
            [rng.normal(rng.uniform(40, 90), 9, 3000), rng.normal(rng.uniform(130, 200), 12, 900)]
        )
        img = np.clip(np.rint(img), 0, 255).astype(np.uint8).reshape(60, -1)
        cv_t, _ = cv2.threshold(img, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        hist = np.bincount(img.ravel(), minlength=256)
        t, dprime = otsu_threshold(hist)
        assert t == int(cv_t)
        assert dprime > 4.0  # two well separated classes


def test_otsu_degenerate_histograms() -> None:
    assert otsu_threshold(np.zeros(256)) == (0, 0.0)
    one = np.zeros(256)
    one[7] = 10
    assert otsu_threshold(one) == (0, 0.0)


@pytest.mark.parametrize("name", sorted(SCENE_PRESETS))
def test_auto_polarity_per_scene(name: str) -> None:
    scene = render_scene(SCENE_PRESETS[name])
    result = perceive(scene.image)
    expected = "dark" if name == "weedy" else "light"
    assert result.polarity == expected
    assert result.method == "flatten"
    assert result.band_on == "flattened"
    t1, t2 = result.band
    assert (t2 == 255) if expected == "light" else (t1 == -1)


@pytest.mark.parametrize(
    ("name", "min_iou"),
    # The thresholds are the worst case over the random variants of each
    # preset measured for docs/vision.md, less a margin; "hotspot" (a spot
    # 1.8 x brighter than the rest of the floor) is the documented weak case.
    [
        ("staged", 0.97),
        ("haze", 0.9),
        ("weedy", 0.95),
        ("vignette", 0.93),
        ("letterbox", 0.93),
        ("snow_fish", 0.95),
        ("parallel", 0.95),
        ("hotspot", 0.65),
    ],
)
def test_auto_mask_matches_truth(name: str, min_iou: float) -> None:
    scene = render_scene(SCENE_PRESETS[name])
    assert _iou(perceive(scene.image).mask, scene.truth_mask) >= min_iou


@pytest.mark.parametrize("method", AUTO_METHODS)
def test_every_auto_method_segments_the_staged_scene(method: str) -> None:
    scene = render_scene(SCENE_PRESETS["staged"])
    result = perceive(scene.image, auto_method=method)  # type: ignore[arg-type]
    assert result.method == method
    assert _iou(result.mask, scene.truth_mask) >= 0.9


def test_vignetting_defeats_global_otsu_but_not_flattening() -> None:
    # The reason for background flattening: under strong vignetting a global
    # threshold loses the pipe in the dark corners.
    scene = render_scene(scene_preset("vignette", light_strength=0.8))
    flat = _iou(perceive(scene.image).mask, scene.truth_mask)
    plain = _iou(perceive(scene.image, auto_method="otsu").mask, scene.truth_mask)
    assert flat >= 0.97
    assert plain < flat - 0.1


def test_hot_spot_limits() -> None:
    # docs/vision.md: a spot 1.5 x brighter than the floor is flattened well;
    # a spot 2.6 x brighter is not, and the result says it is unsure.
    mild = render_scene(scene_preset("hotspot", light_strength=0.4))
    result = perceive(mild.image)
    assert result.status == "found"
    assert _iou(result.mask, mild.truth_mask) >= 0.9
    strong = perceive(render_scene(scene_preset("hotspot", light_strength=1.2)).image)
    assert strong.status != "found"


@pytest.mark.parametrize("name", ["staged", "haze", "weedy", "vignette", "letterbox", "snow_fish"])
@pytest.mark.parametrize("gain", [0.6, 0.8, 1.25])
def test_global_gain_leaves_auto_mask_unchanged(name: str, gain: float) -> None:
    # Every step of the automatic mode scales with F (F' = 128 F / BG is a
    # ratio, Otsu's threshold is scale-equivariant), so only the rounding of
    # the scaled image to whole gray levels can move pixels near the
    # threshold: at most a 1-pixel band along the pipe's edges, here < 3 % of
    # its area. The scenes are chosen to saturate < 3 % of pixels at 1.25.
    scene = render_scene(SCENE_PRESETS[name])
    scaled = np.clip(np.rint(scene.image.astype(np.float64) * gain), 0, 255).astype(np.uint8)
    a, b = perceive(scene.image), perceive(scaled)
    assert a.polarity == b.polarity
    changed = np.logical_xor(a.mask, b.mask).sum() / a.mask.sum()
    assert changed < 0.03
    assert np.max(np.abs(a.features - b.features)) < 0.015


def test_fixed_polarity_is_respected() -> None:
    scene = render_scene(SCENE_PRESETS["staged"])
    gray = cv2.cvtColor(scene.image, cv2.COLOR_BGR2GRAY)
    dark = auto_threshold(gray, polarity="dark")
    assert dark.polarity == "dark"
    light = auto_threshold(gray, polarity="light")
    assert _iou(light.mask > 0, scene.truth_mask) > 0.9
    assert _iou(dark.mask > 0, scene.truth_mask) < 0.1


def test_prior_threshold_blends_and_hysteresis_keeps_polarity() -> None:
    scene = render_scene(SCENE_PRESETS["staged"])
    gray = cv2.cvtColor(scene.image, cv2.COLOR_BGR2GRAY)
    own = auto_threshold(gray)
    assert own.residual_threshold is not None
    t = own.residual_threshold
    blended = auto_threshold(
        gray, prior_threshold=t + 20, prior_weight=0.5, prior_polarity="light"
    )
    assert blended.residual_threshold == round(0.5 * t + 0.5 * (t + 20))
    # A prior of the other polarity is not blended.
    other = auto_threshold(gray, prior_threshold=t + 20, prior_weight=0.5, prior_polarity="dark")
    assert other.polarity == "light"
    assert other.residual_threshold == t
    # Hysteresis of 1.01 keeps any prior polarity.
    kept = auto_threshold(gray, prior_polarity="dark", hysteresis=1.01)
    assert kept.polarity == "dark"


def test_bad_auto_options_raise() -> None:
    gray = np.zeros((32, 32), np.uint8)
    with pytest.raises(ConfigError, match="auto_method"):
        auto_threshold(gray, method="magic")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="polarity"):
        auto_threshold(gray, polarity="both")  # type: ignore[arg-type]


def test_morphology_open_then_close() -> None:
    mask = np.zeros((40, 40), np.uint8)
    mask[10:30, 10:30] = 255
    mask[20, 20] = 0  # a pin hole: closing fills it
    mask[2, 2] = 255  # a speck: opening removes it
    out = filter_mask(mask, open_px=3, close_px=3)
    assert out[2, 2] == 0
    assert out[20, 20] == 255
    assert np.array_equal(out[10:30, 10:30], np.full((20, 20), 255, np.uint8))
    assert filter_mask(mask, open_px=0, close_px=1) is mask


@pytest.mark.parametrize(("open_px", "close_px"), [(3, 3), (5, 3), (3, 7), (2, 2), (4, 5), (1, 5)])
def test_morphology_equals_opencv_open_then_close(open_px: int, close_px: int) -> None:
    rng = np.random.default_rng(open_px * 10 + close_px)
    mask = ((rng.random((50, 70)) > 0.55) * 255).astype(np.uint8)
    ref = mask
    if open_px > 1:
        ref = cv2.morphologyEx(ref, cv2.MORPH_OPEN, np.ones((open_px, open_px), np.uint8))
    if close_px > 1:
        ref = cv2.morphologyEx(ref, cv2.MORPH_CLOSE, np.ones((close_px, close_px), np.uint8))
    assert np.array_equal(filter_mask(mask, open_px=open_px, close_px=close_px), ref)

"""The kept region grows beyond its far end into a weaker mask (``far_hysteresis``).

The scene: a light pipe 16 px wide on a seabed of gray 120 (noise sigma 4)
whose contrast fades linearly from +60 at the bottom row to a few gray
levels at the top, as a far pipe does in turbid water or at the dark end of
a lamp's lobe. The global threshold keeps only its nearer stretch. The
values are chosen here, not taken from elsewhere; the pipe's true centre is
known from the drawing.
"""

from __future__ import annotations

import numpy as np
import pytest

from pipetrack.errors import ConfigError
from pipetrack.vision import FAR_HYSTERESIS, Tracker, VisionOptions, perceive
from pipetrack.vision.regions import ComponentStats, far_end_rows, grow_far_end
from pipetrack.vision.threshold import auto_threshold, level_mask

ROWS, COLS = 240, 320
CENTRE, SLOPE, HALF_WIDTH = (
    150,
    0.15,
    8,
)  # pipe columns c - 8 .. c + 7, c = CENTRE + SLOPE (r - 120)


def _centre(r: int) -> int:
    return int(CENTRE + SLOPE * (r - 120))


def _scene(*, top: float = 4.0, bottom: float = 60.0, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = np.full((ROWS, COLS), 120.0) + rng.normal(0.0, 4.0, (ROWS, COLS))
    for r in range(ROWS):
        c = _centre(r)
        img[r, c - HALF_WIDTH : c + HALF_WIDTH] += top + (bottom - top) * r / (ROWS - 1)
    return np.clip(img, 0, 255).astype(np.uint8)


def test_the_faded_far_stretch_is_kept() -> None:
    img = _scene()
    without = perceive(img, far_hysteresis=None)
    grown = perceive(img)
    assert grown.options.recovery.far_hysteresis == FAR_HYSTERESIS == 0.5
    assert without.components.bbox is not None
    assert grown.components.bbox is not None
    assert without.components.grown_px == 0
    assert grown.components.grown_px > 0
    # The far end moves up the picture by more than a segment (48 rows) ...
    assert without.components.bbox[0] - grown.components.bbox[0] > 30
    assert not without.visible[4]
    assert grown.visible[4]
    # ... and stays on the drawn pipe: every grown row's pixels lie on it.
    mask = grown.mask > 0
    for r in range(grown.components.bbox[0], without.components.bbox[0]):
        cols = np.flatnonzero(mask[r])
        if cols.size:
            assert cols.min() >= _centre(r) - HALF_WIDTH - 2
            assert cols.max() <= _centre(r) + HALF_WIDTH + 1
    # The near stretch is what it was.
    r0 = without.components.bbox[0]
    np.testing.assert_array_equal(mask[r0:], without.mask[r0:] > 0)
    np.testing.assert_array_equal(grown.features[:3], without.features[:3])
    # Segment 5 reads the drawn pipe (equal-height segments: rows 0-47).
    truth = (_centre(24) + 0.5) / COLS
    assert abs(0.5 * grown.features[4, 4:].sum() - truth) < 0.02
    assert grown.components.kept_area_px > without.components.kept_area_px


def test_a_faint_patch_beside_the_pipe_does_not_join() -> None:
    img = _scene(top=4.0).astype(np.float64)
    # Faint enough for the weak level only, touching the pipe's right side
    # below its far end, and another one above the picture's lit stretch but
    # away from the pipe.
    img[150:190, _centre(170) + HALF_WIDTH : _centre(170) + HALF_WIDTH + 30] += 14.0
    img[10:40, 20:60] += 14.0
    img8 = np.clip(img, 0, 255).astype(np.uint8)
    p = perceive(img8)
    assert p.components.grown_px > 0
    mask = p.mask > 0
    assert not mask[150:190, _centre(170) + HALF_WIDTH + 4 :].any()
    assert not mask[:, :100].any()


def test_mirrored_frame_gives_mirrored_features() -> None:
    img = _scene()
    p, q = perceive(img), perceive(np.ascontiguousarray(img[:, ::-1]))
    np.testing.assert_allclose(q.features[:, 4:], 1.0 - p.features[:, 4:], atol=1e-9)
    np.testing.assert_allclose(q.features[:, [1, 0, 3, 2]], p.features[:, :4], atol=1e-9)
    np.testing.assert_array_equal(q.visible, p.visible)
    assert q.components.grown_px == p.components.grown_px


def test_band_mode_and_a_pipe_reaching_the_top_do_not_grow() -> None:
    img = _scene()
    assert perceive(img, band=(150, 255)).components.grown_px == 0
    full = _scene(top=60.0)
    p = perceive(full)
    assert p.components.bbox is not None
    assert p.components.bbox[0] == 0
    assert p.components.grown_px == 0


def _stats(bbox: tuple[int, int, int, int], area: float) -> ComponentStats:
    return ComponentStats(1, area, area / (40 * 30), 0.0, 5.0, bbox, (), 4)


def test_grow_far_end_takes_only_what_meets_the_top_rows() -> None:
    kept = np.zeros((40, 30), np.uint8)
    kept[20:40, 10:16] = 1
    weak = np.zeros((40, 30), np.uint8)
    weak[5:24, 11:17] = 255  # continues the kept region upwards
    weak[0:4, 24:29] = 255  # a blob apart from it
    weak[30:38, 16:24] = 255  # beside the kept region, below its top
    stats = _stats((20, 10, 40, 16), float(kept.sum()))
    grown, out = grow_far_end(kept, stats, weak, open_px=0, close_px=0)
    assert out.grown_px == 15 * 6  # rows 5-19, columns 11-16
    assert grown[5:20, 11:17].all()
    assert not grown[5:20, 10].any()
    assert not grown[0:4].any()
    assert not grown[30:38, 16:].any()
    assert out.bbox == (5, 10, 40, 17)
    assert out.kept_area_px == pytest.approx(kept.sum() + 90)
    assert out.kept_area_frac == pytest.approx((kept.sum() + 90) / (40 * 30))
    assert kept[:20].sum() == 0  # the input is not modified


def test_grow_far_end_leaves_what_cannot_grow() -> None:
    kept = np.zeros((40, 30), np.uint8)
    kept[0:40, 10:16] = 1
    weak = np.full((40, 30), 255, np.uint8)
    stats = _stats((0, 10, 40, 16), float(kept.sum()))
    assert grow_far_end(kept, stats, weak)[1] is stats  # reaches the top already
    empty = ComponentStats(0, 0.0, 0.0, 0.0, float("nan"), None, ("empty",), 4)
    assert grow_far_end(kept, empty, weak)[1] is empty
    kept2 = np.zeros((40, 30), np.uint8)
    kept2[20:40, 10:16] = 1
    stats2 = _stats((20, 10, 40, 16), float(kept2.sum()))
    assert grow_far_end(kept2, stats2, np.zeros((40, 30), np.uint8))[1] is stats2
    assert grow_far_end(kept2, stats2, np.zeros((20, 30), np.uint8))[1] is stats2
    assert far_end_rows(kept2, stats2) == 22  # top row 20 + 2 rows (1/30 of 40, at least 2)
    # Touching the picture's side in its top rows: the pipe leaves there.
    kept3 = np.zeros((40, 30), np.uint8)
    kept3[20:40, 24:30] = 1
    stats3 = _stats((20, 24, 40, 30), float(kept3.sum()))
    assert far_end_rows(kept3, stats3) is None
    assert grow_far_end(kept3, stats3, weak)[1] is stats3


def test_weak_mask_holds_the_mask() -> None:
    img = _scene()
    th = auto_threshold(img, weak_frac=0.5)
    assert th.weak_level is not None
    weak = level_mask(img, th.weak_level, th.polarity)
    assert np.all(weak[th.mask > 0] > 0)
    assert np.count_nonzero(weak) > np.count_nonzero(th.mask)
    np.testing.assert_array_equal(
        level_mask(img, th.weak_level, th.polarity, rows=101), weak[:101]
    )
    assert level_mask(img, th.weak_level, th.polarity, rows=0).shape == (0, COLS)
    assert auto_threshold(img).weak_level is None
    assert auto_threshold(img, method="otsu", weak_frac=0.5).weak_level is None
    # The strong mask does not depend on asking for the weak one, and
    # weak_frac close to 1 gives it back.
    np.testing.assert_array_equal(th.mask, auto_threshold(img).mask)
    full = auto_threshold(img, weak_frac=1.0)
    assert full.weak_level is not None
    np.testing.assert_array_equal(level_mask(img, full.weak_level, full.polarity), th.mask)


@pytest.mark.parametrize("bad", [0, 0.0, 1, 1.0, -0.2, 1.5, float("nan"), "0.5", True])
def test_a_bad_far_hysteresis_is_named(bad: object) -> None:
    with pytest.raises(ConfigError, match="far_hysteresis"):
        VisionOptions.from_flat(far_hysteresis=bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", [0, 1.5, -1, True, "x"])
def test_a_bad_weak_frac_is_named(bad: object) -> None:
    with pytest.raises(ConfigError, match="weak_frac"):
        auto_threshold(_scene(), weak_frac=bad)  # type: ignore[arg-type]


def test_the_tracker_passes_it_on() -> None:
    assert Tracker().options.recovery.far_hysteresis == FAR_HYSTERESIS
    tracker = Tracker(far_hysteresis=None)
    assert tracker.options.recovery.far_hysteresis is None
    assert tracker.update(_scene()).components.grown_px == 0

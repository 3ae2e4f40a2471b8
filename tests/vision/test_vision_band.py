"""The learned mask straightened into the band between its edges (``pipetrack.vision.band``).

The reference is geometric: a band drawn as an exact quadrilateral
(``cv2.fillPoly``) is the pipe a frame shows (the classical trackers'
model, Ortiz et al.; Balasuriya and Ura). A mask that spills off it must
come back closer to it, its edges on the picture's own edges; a mask no band
explains (an arc) must be left alone.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import ConfigError, ImageError
from pipetrack.vision import perceive
from pipetrack.vision.band import (
    BandOptions,
    edge_points,
    fit_band,
    fit_edge,
    principal_frame,
)
from pipetrack.vision.options import VisionOptions

SHAPE = (120, 160)


def _quad(
    angle_deg: float, width_px: float, *, far_width_px: float | None = None, shape=SHAPE
) -> np.ndarray:
    """A band through the frame's centre: a quadrilateral (perspective when widths differ)."""
    rows, cols = shape
    c = np.array([cols / 2, rows / 2])
    a = math.radians(angle_deg)
    d = np.array([math.cos(a), math.sin(a)])
    n = np.array([-d[1], d[0]])
    far = width_px if far_width_px is None else far_width_px
    half = 2 * math.hypot(rows, cols)
    pts = np.array([
        c - half * d - width_px / 2 * n, c + half * d - far / 2 * n,
        c + half * d + far / 2 * n, c - half * d + width_px / 2 * n,
    ])  # fmt: skip
    out = np.zeros(shape, np.uint8)
    cv2.fillPoly(out, [np.rint(pts).astype(np.int32)], 1)
    return out.astype(bool)


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.count_nonzero(a & b) / max(np.count_nonzero(a | b), 1))


def _picture(truth: np.ndarray) -> np.ndarray:
    """A light pipe on a darker textured ground, its edges where the truth's are."""
    rng = np.random.default_rng(0)
    ground = 70 + rng.normal(0, 6, truth.shape)
    return np.clip(np.where(truth, 170.0, ground), 0, 255).astype(np.uint8)


def test_principal_frame_of_a_band_lies_along_it() -> None:
    truth = _quad(30.0, 24.0)
    frame, s, t = principal_frame(truth)
    angle = math.degrees(math.atan2(frame.axis[1], frame.axis[0])) % 180
    assert angle == pytest.approx(30.0, abs=1.0)
    assert abs(float(np.mean(t))) < 0.5  # the centroid is on the axis
    assert np.ptp(s) > 4 * np.ptp(t)


def test_edge_points_are_the_band_edges() -> None:
    s = np.repeat(np.arange(10.0), 101)
    t = np.tile(np.linspace(-5.0, 5.0, 101), 10)
    mids, low, high = edge_points(s, t, n_slices=5, percentile=0.0)
    assert mids.size == 5
    np.testing.assert_allclose(low, -5.0)
    np.testing.assert_allclose(high, 5.0)


def test_fit_edge_ignores_a_few_outliers() -> None:
    s = np.arange(20.0)
    t = 0.5 * s + 3.0
    t[3] += 40.0  # one slice of spill
    line = fit_edge(s, t)
    assert line.slope == pytest.approx(0.5, abs=0.05)
    assert line.offset == pytest.approx(3.0, abs=0.6)


def test_a_spill_off_the_band_is_cut() -> None:
    truth = _quad(20.0, 30.0, far_width_px=18.0)
    spilled = truth.copy()
    cv2.circle(spilled.view(np.uint8), (40, 95), 18, 1, -1)  # a blob of shaded seabed
    band = fit_band(spilled, _picture(truth))
    assert band is not None
    assert _iou(band, truth) > 0.9
    assert _iou(band, truth) > _iou(spilled, truth) + 0.05


def test_edges_snap_to_the_picture() -> None:
    truth = _quad(-35.0, 28.0)
    # the network's coarse mask: the band, 5 px too wide on one side
    wide = truth | np.roll(truth, 5, axis=0)
    band = fit_band(wide, _picture(truth))
    assert band is not None
    unsnapped = fit_band(wide, _picture(truth), BandOptions(snap_slope=0.0, snap_offset_frac=0.0))
    assert unsnapped is not None
    assert _iou(band, truth) > 0.93
    assert _iou(band, truth) > _iou(unsnapped, truth)


def test_a_mask_no_band_explains_is_left_alone() -> None:
    arc = np.zeros(SHAPE, np.uint8)
    cv2.ellipse(arc, (80, 20), (60, 60), 0, 20, 160, 1, 12)  # a cable curving back
    assert fit_band(arc.astype(bool), _picture(arc.astype(bool))) is None
    assert fit_band(np.zeros(SHAPE, bool), np.zeros(SHAPE, np.uint8)) is None


def test_a_large_picture_is_fitted_shrunk_and_drawn_full_size() -> None:
    shape = (480, 640)
    truth = _quad(10.0, 90.0, shape=shape)
    band = fit_band(truth, _picture(truth))
    assert band is not None
    assert band.shape == shape
    assert band.dtype == bool
    assert _iou(band, truth) > 0.95


@settings(max_examples=40, deadline=None)
@given(
    angle=st.floats(-89.0, 89.0),
    width=st.floats(8.0, 50.0),
    taper=st.floats(0.5, 1.0),
)
def test_a_clean_band_is_kept(angle: float, width: float, taper: float) -> None:
    truth = _quad(angle, width, far_width_px=width * taper)
    band = fit_band(truth, _picture(truth))
    assert band is not None
    assert band.shape == truth.shape
    # a band narrowing below 8 px may come back a pixel off per edge (its two
    # edges' gradients overlap after the blur), i.e. an IoU of 1 - 2 / w for
    # its mean width w (0.67 for 8 px tapering to 4); 0.9+ wider
    mean_width = width * (1 + taper) / 2
    assert _iou(band, truth) > (1 - 2 / mean_width if width * taper < 8 else 0.88)


def test_bad_input_is_a_clear_error() -> None:
    with pytest.raises(ImageError, match="one shape"):
        fit_band(np.zeros((10, 10), bool), np.zeros((10, 11), np.uint8))
    with pytest.raises(ConfigError, match="n_slices"):
        BandOptions(n_slices=2)
    with pytest.raises(ConfigError, match="min_agreement"):
        BandOptions(min_agreement=1.5)
    with pytest.raises(ConfigError, match="straighten"):
        BandOptions(straighten="yes")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="fit_width_px"):
        BandOptions(fit_width_px=8)


def test_the_switch_from_keywords_and_toml(tmp_path) -> None:
    assert VisionOptions().band_fit.straighten is True
    assert VisionOptions.from_flat(straighten=False).band_fit.straighten is False
    path = tmp_path / "v.toml"
    path.write_text('method = "learned"\n[band_fit]\nstraighten = false\nsnap_slope = 0.0\n')
    opts = VisionOptions.from_toml(path)
    assert opts.band_fit.straighten is False
    assert opts.band_fit.snap_slope == 0.0


def test_learned_perception_reports_the_stage() -> None:
    rng = np.random.default_rng(1)
    frame = rng.integers(0, 255, (240, 320, 3), dtype=np.uint8)
    p = perceive(frame, method="learned")
    assert "straighten" in p.timings_ms
    q = perceive(frame, method="learned", straighten=False)
    assert q.timings_ms["straighten"] == pytest.approx(0.0, abs=1.0)


def test_an_end_over_an_occluder_is_cut() -> None:
    """The mask runs on over a dark object across the pipe's end (the vehicle's frame in view)."""
    truth = _quad(10.0, 30.0)
    picture = _picture(truth)
    occluder = np.zeros(SHAPE, bool)
    occluder[:, :30] = True  # a dark upright in the left of the view hides the pipe there
    picture[occluder] = 15
    pipe_in_view = truth & ~occluder
    band = fit_band(truth, picture)  # the network marked the pipe under the occluder too
    assert band is not None
    whole = fit_band(truth, picture, BandOptions(end_mads=0.0))
    assert whole is not None
    assert np.count_nonzero(band & occluder) < 0.3 * np.count_nonzero(whole & occluder)
    assert _iou(band, pipe_in_view) > _iou(whole, pipe_in_view) + 0.05


def test_a_gradual_fall_of_the_light_is_not_an_end() -> None:
    """Lamp fall-off darkens the pipe along its length by a third: nothing is cut."""
    truth = _quad(80.0, 30.0)
    fall = np.linspace(1.0, 0.66, SHAPE[0])[:, None]  # darker towards the top (far)
    picture = np.clip(_picture(truth) * fall, 0, 255).astype(np.uint8)
    band = fit_band(truth, picture)
    whole = fit_band(truth, picture, BandOptions(end_mads=0.0))
    assert band is not None
    assert whole is not None
    assert np.array_equal(band, whole)


def test_a_mask_that_stops_short_of_the_pipe_is_grown_to_it() -> None:
    """The segmenter marked the near half of a pipe that goes on, fainter, to the frame's top."""
    truth = _quad(80.0, 26.0)
    rng = np.random.default_rng(1)
    ground = 70 + rng.normal(0, 6, SHAPE)
    fade = np.linspace(0.45, 1.0, SHAPE[0])[:, None]  # the far (top) part fades into murk
    picture = np.clip(np.where(truth, 70 + 100 * fade, ground), 0, 255).astype(np.uint8)
    near_half = truth.copy()
    near_half[: SHAPE[0] // 2] = False
    band = fit_band(near_half, picture)
    short = fit_band(near_half, picture, BandOptions(grow_frac=0.0))
    assert band is not None
    assert short is not None
    assert _iou(band, truth) > 0.85
    assert _iou(band, truth) > _iou(short, truth) + 0.2


def test_a_band_is_not_grown_over_bare_seabed() -> None:
    """The pipe ends (buried) where the mask ends: beyond it there is only seabed."""
    truth = _quad(80.0, 26.0)
    buried = truth.copy()
    buried[: SHAPE[0] // 2] = False
    band = fit_band(buried, _picture(buried))
    assert band is not None
    assert np.count_nonzero(band[: SHAPE[0] // 2 - 6]) == 0


def test_a_shadow_over_the_pipe_is_not_an_end() -> None:
    """A vehicle's shadow darkens the pipe's end and the seabed beside it alike: still pipe."""
    truth = _quad(10.0, 30.0)
    picture = _picture(truth).astype(float)
    picture[:, :40] *= 0.3  # the pipe there is darker than the rest, but lighter than its flanks
    picture = picture.astype(np.uint8)
    band = fit_band(truth, picture)
    whole = fit_band(truth, picture, BandOptions(end_mads=0.0))
    assert band is not None
    assert whole is not None
    assert np.array_equal(band, whole)

"""The speed-ups of issue 4, point 7 leave the vision results unchanged.

Each fast path is checked against the straightforward computation it
replaced (written out here as the reference): the robust smooth's passes
(four matrix products per pass and ``cv2.dilate``), the lamp decision
(both candidates always computed), the OR-pooling (``cv2.resize`` area
halvings), the banded level comparison (the full-size level image) and the
folded-histogram MAD of :func:`_choose`. The results must be identical, not
close: the bench's quality table and the simulator frames depend on them.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.sim import Pose, World, random_scenarios, render_frame
from pipetrack.vision import SCENE_PRESETS, render_scene
from pipetrack.vision.image import to_gray
from pipetrack.vision.regions import _pool, find_picture
from pipetrack.vision.threshold import (
    _LEVEL_BAND,
    _LIT_MIN_SPREAD,
    _LIT_SPREAD,
    _OFFSET,
    _compare_level,
    _fold_index,
    _gauss_matrix,
    _log_quadratic,
    _log_spread,
    _plane_background,
    _robust_smooth,
    _robust_smooth_passes,
    _smooth_passes,
    coarse_pyramid,
)

_SMOOTH_FRACS = (1 / 3, 1 / 7, 1 / 12)
_KERNEL3 = np.ones((3, 3), np.uint8)


def _reference_passes(coarse: np.ndarray) -> np.ndarray:
    """The robust smooth's passes as first written (before the speed-up)."""
    img = coarse.astype(np.float32)
    rows, cols = img.shape
    weights = np.ones_like(img)
    weighted = img
    width = float(max(rows, cols))
    background = img
    for i, frac in enumerate(_SMOOTH_FRACS):
        sigma = max(width * frac, 0.5)
        k_rows, k_cols = _gauss_matrix(rows, sigma), _gauss_matrix(cols, sigma)
        num = k_rows @ weighted @ k_cols
        den = k_rows @ weights @ k_cols
        background = num / np.maximum(den, np.float32(1e-6))
        if i == len(_SMOOTH_FRACS) - 1:
            break
        residual = img - background
        inliers = weights > 0
        r_in = residual[inliers]
        k = r_in.size // 2
        med = float(np.partition(r_in, k)[k])
        deviation = np.abs(residual - np.float32(med))
        mad = float(np.partition(deviation[inliers], k)[k])
        limit = 2.5 * max(1.4826 * mad, 0.5)
        outlier = cv2.dilate((deviation > limit).view(np.uint8), _KERNEL3)
        if bool(outlier.all()):
            break
        weights = np.float32(1.0) - outlier
        weighted = img * weights
    return np.asarray(background, dtype=np.float32)


def _reference_lit(coarse: np.ndarray) -> bool:
    """The lamp decision with both candidates always computed."""
    plain = _reference_passes(coarse)
    surface = _log_quadratic(coarse)
    ratio = np.clip(_OFFSET * coarse.astype(np.float64) / surface, 0.0, 255.0)
    local = _reference_passes(ratio.astype(np.float32))
    lit = np.asarray(local * (surface / _OFFSET), dtype=np.float32)
    return _log_spread(coarse, lit) < _LIT_SPREAD * _log_spread(coarse, plain)


def _coarse(image: np.ndarray) -> np.ndarray:
    gray = to_gray(image)
    pic = find_picture(gray)
    return coarse_pyramid(np.ascontiguousarray(gray[pic.row0 : pic.row1, pic.col0 : pic.col1]))[-1]


@settings(max_examples=40, deadline=None)
@given(
    rows=st.integers(4, 24),
    cols=st.integers(4, 24),
    seed=st.integers(0, 2**31 - 1),
    stripe=st.booleans(),
)
def test_smooth_passes_equal_the_reference(rows: int, cols: int, seed: int, stripe: bool) -> None:
    # A vignetted, noisy background with (or without) a bright stripe: the
    # outlier rejection then has work to do.
    rng = np.random.default_rng(seed)
    r, c = np.mgrid[0:rows, 0:cols]
    img = (
        150 - 60 * ((r / rows - 0.5) ** 2 + (c / cols - 0.5) ** 2) + rng.normal(0, 6, (rows, cols))
    )
    if stripe:
        img[:, cols // 3 : cols // 3 + max(cols // 6, 1)] += 70
    coarse = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    assert np.array_equal(_robust_smooth_passes(coarse), _reference_passes(coarse))


def test_lamp_decision_unchanged_on_scenes_and_dim_frames() -> None:
    # The lighting surface is skipped when the plain spread is at most
    # _LIT_MIN_SPREAD; measured over 716 frames (docs/vision.md) no decision
    # changed. Here: the bench's scene presets and 6 dim simulator frames
    # (random_scenarios seed 11, all dim), where the surface matters.
    coarses = [_coarse(render_scene(spec).image) for spec in SCENE_PRESETS.values()]
    for sc in random_scenarios(6, seed=11, dim_fraction=1.0, image_size_px=(160, 120)):
        world = World.from_scenario(sc, seed=1)
        x_m, y_m = sc.vehicle.start_m
        coarses.append(_coarse(render_frame(world, Pose(x_m, y_m + 0.8, sc.vehicle.heading_deg))))
    decisions = []
    for coarse in coarses:
        background, lit = _robust_smooth(coarse)
        assert lit == _reference_lit(coarse)
        plain = _reference_passes(coarse)
        if not lit:  # the final background: the same passes, the last one local-linear
            assert np.array_equal(background, _plane_background(coarse, *_smooth_passes(coarse)))
        # The skip is taken where it can be: the lit frames are well above
        # the bound (measured minimum 0.17), the presets at or below it.
        spread = _log_spread(coarse, plain)
        if lit:
            assert spread > _LIT_MIN_SPREAD
        decisions.append(lit)
    n_presets = len(SCENE_PRESETS)
    skipped = [
        _log_spread(c, _reference_passes(c)) <= _LIT_MIN_SPREAD for c in coarses[:n_presets]
    ]
    assert all(skipped)
    assert any(decisions)  # the dim frames take the surface ...
    assert not all(decisions)  # ... the presets do not


@pytest.mark.parametrize("factor", [1, 2, 4, 8])
@settings(max_examples=25, deadline=None)
@given(
    rows=st.integers(1, 70),
    cols=st.integers(1, 90),
    density=st.floats(0.0, 0.3),
    seed=st.integers(0, 999),
)
def test_or_pool_equals_area_halvings(
    factor: int, rows: int, cols: int, density: float, seed: int
) -> None:
    mask = ((np.random.default_rng(seed).random((rows, cols)) < density) * 255).astype(np.uint8)
    pooled = _pool(mask, factor)
    # Reference: pad to a multiple, then OR over each factor x factor cell.
    pad = np.zeros((-(-rows // factor) * factor, -(-cols // factor) * factor), np.uint8)
    pad[:rows, :cols] = mask
    cells = pad.reshape(pad.shape[0] // factor, factor, pad.shape[1] // factor, factor)
    assert np.array_equal(pooled > 0, cells.max(axis=(1, 3)) > 0)


@settings(max_examples=40, deadline=None)
@given(
    rows=st.integers(1, 50),
    cols=st.integers(1, 60),
    level_rows=st.integers(1, 15),
    level_cols=st.integers(1, 20),
    light=st.booleans(),
    seed=st.integers(0, 999),
)
def test_banded_level_compare_equals_full_upscaling(
    rows: int, cols: int, level_rows: int, level_cols: int, light: bool, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    image = rng.integers(0, 256, (rows, cols)).astype(np.uint8)
    level = rng.integers(0, 256, (level_rows, level_cols)).astype(np.uint8)
    op = cv2.CMP_GT if light else cv2.CMP_LT
    bands = cv2.resize(level, (cols, -(-rows // _LEVEL_BAND)), interpolation=cv2.INTER_LINEAR)
    full = np.repeat(bands, _LEVEL_BAND, axis=0)[:rows]
    assert np.array_equal(_compare_level(image, level, op), cv2.compare(image, full, op))


@settings(max_examples=40, deadline=None)
@given(median=st.integers(0, 255), seed=st.integers(0, 999))
def test_fold_index_counts_the_values_within_d_of_the_median(median: int, seed: int) -> None:
    hist = np.random.default_rng(seed).integers(0, 50, 256).astype(np.float64)
    cums = np.concatenate(([0.0], np.cumsum(hist)))
    upper, lower = _fold_index(median)
    within = cums[upper] - cums[lower]
    values = np.arange(256)
    expected = [hist[np.abs(values - median) <= d].sum() for d in range(256)]
    assert np.array_equal(within, expected)

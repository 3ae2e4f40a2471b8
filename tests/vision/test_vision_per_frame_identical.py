"""Issue 24's cheaper per-frame code leaves the results bit-identical.

Each rewritten computation is checked against the array formulation it
replaced, written out here as the reference (as in
``test_vision_speedups.py``): the segment features' per-half arithmetic in
plain floats, the plane fit's division where its equations are sound, the
spread's in-place partitions and the level mask's single comparison;
then the labelling without OpenCV's statistics for one region, the
profiles as one (H, 3) array and both threshold levels in one pass.
Equal means equal bytes, not close: the steering and the closed-loop
figures read these values.
"""

from __future__ import annotations

import cv2
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.vision.features import (
    fit_axis,
    fit_axis_of_profiles,
    matrix_features,
    profile_matrix,
    row_profiles,
    segment_features,
)
from pipetrack.vision.regions import _label
from pipetrack.vision.threshold import (
    _LEVEL_BAND,
    _level,
    _levels,
    _local_linear,
    _log_spread,
    _weak_level,
    level_mask,
)


def _reference_segment_features(
    left: np.ndarray, right: np.ndarray, moment: np.ndarray, edges: np.ndarray, cols: int
) -> tuple[np.ndarray, np.ndarray]:
    """The features as computed on arrays before issue 24."""
    n = (edges.size - 1) // 2
    prof = np.zeros((left.size + 1, 3), np.float64)
    np.cumsum(np.stack([left, right, moment], axis=1), axis=0, out=prof[1:])
    sums = prof[edges[:-1]] - prof[edges[1:]]
    half_px = (edges[:-1] - edges[1:]).astype(np.float64) * (cols / 2.0)
    count = sums[:, 0] + sums[:, 1]
    frac = sums[:, :2] / np.maximum(half_px, 1.0)[:, None]
    has = count > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        position = np.where(has, sums[:, 2] / (np.maximum(count, 1e-12) * cols), np.nan)
    features = np.empty((n, 6), np.float64)
    features[:, 0:2] = frac[1::2]
    features[:, 2:4] = frac[0::2]
    pos_up, pos_low = position[1::2], position[0::2]
    up_ok, low_ok = has[1::2], has[0::2]
    features[:, 4] = np.where(up_ok, pos_up, np.where(low_ok, pos_low, 0.5))
    features[:, 5] = np.where(low_ok, pos_low, np.where(up_ok, pos_up, 0.5))
    np.clip(features, 0.0, 1.0, out=features)
    return features, up_ok | low_ok


def _edges(draw: st.DrawFn, rows: int, n: int) -> np.ndarray:
    inner = draw(st.lists(st.integers(0, rows), min_size=2 * n - 1, max_size=2 * n - 1))
    return np.array([rows, *sorted(inner, reverse=True), 0], dtype=np.intp)


@st.composite
def _masks(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, int]:
    rows, cols, n = draw(st.integers(1, 40)), draw(st.integers(1, 60)), draw(st.integers(1, 6))
    seed = draw(st.integers(0, 2**32 - 1))
    density = draw(st.floats(0.0, 1.0))
    kept = (np.random.default_rng(seed).random((rows, cols)) < density).astype(np.uint8)
    return kept, _edges(draw, rows, n), cols


@st.composite
def _profiles(draw: st.DrawFn) -> tuple[tuple[np.ndarray, ...], np.ndarray, int]:
    """Any float profiles: negative values, -0.0, NaN and inf included."""
    rows, n, cols = draw(st.integers(1, 30)), draw(st.integers(1, 6)), draw(st.integers(1, 80))
    values = st.one_of(
        st.floats(allow_nan=True, allow_infinity=True, width=64),
        st.sampled_from([0.0, -0.0, 0.5, 1.0]),
    )
    profiles = tuple(
        np.array(draw(st.lists(values, min_size=rows, max_size=rows)), dtype=np.float64)
        for _ in range(3)
    )
    return profiles, _edges(draw, rows, n), cols


def _same(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> bool:
    return all(
        x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
        for x, y in zip(a, b, strict=True)
    )


@settings(max_examples=300, deadline=None)
@given(_masks())
def test_segment_features_of_masks_are_the_array_formulas(case: tuple) -> None:
    kept, edges, cols = case
    left, right, moment = row_profiles(kept)
    expected = _reference_segment_features(left, right, moment, edges, cols)
    assert _same(segment_features(left, right, moment, edges, cols), expected)


@settings(max_examples=300, deadline=None)
@given(_profiles())
def test_segment_features_of_any_floats_are_the_array_formulas(case: tuple) -> None:
    (left, right, moment), edges, cols = case
    with np.errstate(all="ignore"):
        expected = _reference_segment_features(left, right, moment, edges, cols)
        got = segment_features(left, right, moment, edges, cols)
    assert _same(got, expected)


def _reference_local_linear(
    img: np.ndarray, weights: np.ndarray, sigma: float, *, fallback: np.ndarray
) -> np.ndarray:
    """The plane fit's last step as written before issue 24 (``np.where`` twice)."""
    from pipetrack.vision.threshold import _moment_kernels

    rows, cols = img.shape
    left, right = _moment_kernels(rows, cols, sigma)
    w = np.asarray(weights, dtype=np.float32)
    q = left @ (np.stack([w, w * img]) @ right)
    r2, c2 = 2 * rows, 2 * cols
    a, b, d = q[0, :rows, :cols], q[0, :rows, cols:c2], q[0, :rows, c2:]
    c, e, f = q[0, rows:r2, :cols], q[0, rows:r2, cols:c2], q[0, r2:, :cols]
    r0, r1, rr = q[1, :rows, :cols], q[1, :rows, cols:c2], q[1, rows:r2, :cols]
    ridge = np.float32(1e-3) * a + np.float32(1e-9)
    d = d + ridge
    f = f + ridge
    m00 = d * f - e * e
    m01 = b * f - c * e
    m02 = b * e - c * d
    det = a * m00 - b * m01 + c * m02
    num = r0 * m00 - b * (r1 * f - e * rr) + c * (r1 * e - d * rr)
    ok = (a > 1e-3) & (np.abs(det) > np.float32(1e-6) * np.abs(a * m00) + np.float32(1e-30))
    plane = np.where(ok, num / np.where(ok, det, np.float32(1.0)), fallback)
    return np.asarray(plane, dtype=np.float32)


@settings(max_examples=80, deadline=None)
@given(
    shape=st.tuples(st.integers(2, 16), st.integers(2, 24)),
    seed=st.integers(0, 2**32 - 1),
    inlier_frac=st.floats(0.0, 1.0),
    wide=st.booleans(),
)
def test_plane_fit_is_the_where_formula(
    shape: tuple[int, int], seed: int, inlier_frac: float, wide: bool
) -> None:
    rng = np.random.default_rng(seed)
    img = (rng.random(shape) * 255).astype(np.float64 if wide else np.float32)
    weights = (rng.random(shape) < inlier_frac).astype(np.float32)
    fallback = (rng.random(shape) * 255).astype(np.float32)
    sigma = max(float(max(shape)) / 12, 0.5)
    got = _local_linear(img, weights, sigma, fallback=fallback)
    expected = _reference_local_linear(img, weights, sigma, fallback=fallback)
    assert got.dtype == expected.dtype
    assert got.tobytes() == expected.tobytes()


@settings(max_examples=80, deadline=None)
@given(shape=st.tuples(st.integers(1, 16), st.integers(1, 24)), seed=st.integers(0, 2**32 - 1))
def test_log_spread_is_the_partition_formula(shape: tuple[int, int], seed: int) -> None:
    rng = np.random.default_rng(seed)
    coarse = rng.integers(0, 256, shape).astype(np.uint8)
    background = (rng.random(shape) * 300).astype(np.float32)
    ratio = np.maximum(coarse, 1.0) / np.maximum(background, np.float32(1.0))
    residual = np.log(ratio, dtype=np.float32).ravel()
    k = residual.size // 2
    center = float(np.partition(residual, k)[k])
    expected = 1.4826 * float(np.partition(np.abs(residual - np.float32(center)), k)[k])
    assert _log_spread(coarse, background) == expected


@settings(max_examples=80, deadline=None)
@given(
    shape=st.tuples(st.integers(1, 40), st.integers(1, 50)),
    level_shape=st.tuples(st.integers(1, 8), st.integers(1, 8)),
    rows=st.one_of(st.none(), st.integers(-2, 45)),
    light=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_level_mask_is_the_full_band_comparison(
    shape: tuple[int, int],
    level_shape: tuple[int, int],
    rows: int | None,
    light: bool,
    seed: int,
) -> None:
    rng = np.random.default_rng(seed)
    image = rng.integers(0, 256, shape).astype(np.uint8)
    level = rng.integers(0, 256, level_shape).astype(np.uint8)
    n_bands = -(-shape[0] // _LEVEL_BAND)
    bands = cv2.resize(level, (shape[1], n_bands), interpolation=cv2.INTER_LINEAR)
    full = np.repeat(bands, _LEVEL_BAND, axis=0)[: shape[0]]
    op = cv2.CMP_GT if light else cv2.CMP_LT
    expected = cv2.compare(image, full, op)
    n_rows = shape[0] if rows is None else min(max(rows, 0), shape[0])
    got = level_mask(image, level, "light" if light else "dark", rows=rows)
    assert got.shape == (n_rows, shape[1])
    assert np.array_equal(got, expected[:n_rows])


@settings(max_examples=200, deadline=None)
@given(
    shape=st.tuples(st.integers(1, 30), st.integers(1, 40)),
    density=st.floats(0.0, 1.0),
    scale=st.sampled_from([1, 255]),
    seed=st.integers(0, 2**32 - 1),
)
def test_labels_and_statistics_are_opencvs(
    shape: tuple[int, int], density: float, scale: int, seed: int
) -> None:
    """``_label`` gives OpenCV's BBDT labels and, for every region, its statistics."""
    pooled = (np.random.default_rng(seed).random(shape) < density).astype(np.uint8) * scale
    n, labels, stats = _label(pooled)
    n_cv, labels_cv, stats_cv, _ = cv2.connectedComponentsWithStatsWithAlgorithm(
        pooled, 8, cv2.CV_32S, cv2.CCL_BBDT
    )
    assert n == n_cv
    assert np.array_equal(labels, labels_cv)
    assert stats.dtype == stats_cv.dtype
    assert stats.shape == stats_cv.shape
    assert np.array_equal(stats[1:], stats_cv[1:])  # row 0, the background, is not read


@settings(max_examples=200, deadline=None)
@given(_masks())
def test_profile_matrix_features_are_the_three_profiles(case: tuple) -> None:
    kept, edges, cols = case
    prof = profile_matrix(kept)
    left, right, moment = row_profiles(kept)
    assert _same((prof[:, 0], prof[:, 1], prof[:, 2]), (left, right, moment))
    assert _same(
        matrix_features(prof, edges, cols), segment_features(left, right, moment, edges, cols)
    )


@settings(max_examples=120, deadline=None)
@given(
    shape=st.tuples(st.integers(1, 16), st.integers(1, 24)),
    t=st.integers(1, 254),
    weak_frac=st.one_of(st.none(), st.floats(0.01, 1.0)),
    root=st.booleans(),
    light=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_both_levels_at_once_are_each_level(
    shape: tuple[int, int],
    t: int,
    weak_frac: float | None,
    root: bool,
    light: bool,
    seed: int,
) -> None:
    bg32 = np.random.default_rng(seed).integers(1, 256, shape).astype(np.float32)
    polarity = "light" if light else "dark"
    level, weak = _levels(bg32, t, weak_frac, root=root, polarity=polarity)
    expected = _level(bg32, t, root=root, polarity=polarity)
    assert level.dtype == expected.dtype
    assert level.tobytes() == expected.tobytes()
    expected_weak = _weak_level(bg32, t, weak_frac, root=root, polarity=polarity)
    if expected_weak is None:
        assert weak is None
    else:
        assert weak is not None
        assert weak.tobytes() == expected_weak.tobytes()


@settings(max_examples=200, deadline=None)
@given(_masks())
def test_axis_of_the_profile_matrix_is_fit_axis(case: tuple) -> None:
    kept, _, _ = case
    prof = profile_matrix(kept)
    assert fit_axis_of_profiles(kept, prof) == fit_axis(kept, prof[:, 0] + prof[:, 1], prof[:, 2])

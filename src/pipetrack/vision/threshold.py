"""Segmentation by threshold: the paper's band (Eq. 1) and the automatic mode.

Band mode (``band=(T1, T2)`` given) is the paper's Eq. (1) on the gray image
``F``, exactly: ``B = 1 where T1 < F <= T2``.

Automatic mode picks the polarity (pipe lighter or darker than the seabed)
and the band per frame. The background methods work on the flattened image

    F' = 128 F / BG     (saturated to 0..255; 128 = "like the seabed here")

with ``BG`` a smooth background estimate computed on a coarse copy of the
frame (area halvings down to at most 24 pixels wide), per ``method``:

``"flatten"`` (the default)
    a robust normalised convolution: the Gaussian-weighted mean of the inlier
    cells, three passes coarse to fine, cells beyond 2.5 robust sigmas left
    out after each (see :func:`_robust_smooth`); it follows vignetting, hot
    spots and haze gradients but not the pipe, even a wide one. Under a
    strong lamp hot spot in dim light (when it cuts the robust spread of
    ``log(F / BG)`` to under 0.3 of the plain smooth's; tried only when that
    spread is above 0.15, which no measured frame of ordinary light reached), a
    robust quadratic fit to ``log F`` (the lighting surface,
    :func:`_log_quadratic`) comes first, and the flattening is then on the
    square roots, ``F' = 128 + 48 (sqrt F - sqrt BG)``: the shot noise of a
    pixel grows as ``sqrt F``, so its square root has the same noise
    everywhere (a variance-stabilising transform), where ``128 F / BG``
    amplifies the noise of the dark corners into "pipe" blobs and
    ``F - BG`` loses the pipe where the lamp's light is weak. A light pipe
    under the hot spot saturates the sensor, so there the level on ``F`` is
    at most 244 (otherwise it could exceed 255 and drop the pipe's nearest
    stretch, the one the vehicle steers by first). The last of
    the three passes is local-linear (:func:`_local_linear`) for every
    frame: a weighted mean is biased towards the interior where the light
    has a slope at the picture's edge;
``"median"``
    a median over a window of about 45 % of the coarse copy's short side;
``"tophat"``
    a morphological opening (light pipe) or closing (dark pipe) with that
    window, i.e. a top-hat or black-hat transform;
``"adaptive"``
    the local mean over that window (an adaptive mean threshold);
``"clahe"``
    no background: the frame equalised by CLAHE (clip 2, 8 x 8 tiles), then
    as ``"otsu"``;
``"otsu"``
    no background: a global threshold on ``F`` itself.

The statistics come from the 256-bin histogram of a quarter-scale copy (the
averaging suppresses specks), winsorised at its 0.5 % and 99.5 % quantiles
so that a small, extreme text overlay cannot take over. The polarity is the
sign of the heavier tail beyond three robust standard deviations (1.4826 x
MAD) of the median: a pipe is a large coherent deviation, texture and noise
are symmetric. The threshold is Otsu's split, at least 2.5 robust standard
deviations from the median on the pipe's side; it is applied at full working
resolution as the level ``BG t / 128`` on ``F``.

The band reported for automatic mode applies to ``F'`` (``"otsu"``: to ``F``;
``"clahe"``: to the equalised image) with Eq. (1): a light pipe has band
``(t, 255)``, a dark pipe ``(-1, t - 1)``. Every step scales with ``F``, so
a global gain change leaves the mask unchanged up to rounding.
docs/vision.md compares the methods on synthetic scenes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import cv2
import numpy as np

from pipetrack._frozen import stored
from pipetrack.errors import ConfigError

__all__ = [
    "AUTO_METHODS",
    "AutoMethod",
    "Polarity",
    "PolarityOption",
    "Threshold",
    "auto_threshold",
    "band_mask",
    "coarse_pyramid",
    "level_mask",
    "otsu_threshold",
    "validate_band",
]

Polarity = Literal["light", "dark"]
PolarityOption = Literal["auto", "light", "dark"]
AutoMethod = Literal["flatten", "median", "tophat", "adaptive", "clahe", "otsu"]
#: The automatic methods, the default first.
AUTO_METHODS: tuple[AutoMethod, ...] = (
    "flatten",
    "median",
    "tophat",
    "adaptive",
    "clahe",
    "otsu",
)

_COARSE_MAX_WIDTH = 24  # the coarse copy is the first pyramid level at most this wide
_STATS_LEVEL = 2  # quarter scale for the histogram statistics
_TAIL_SIGMAS = 3.0  # polarity: tail mass beyond this many robust sigmas
_MIN_SIGMAS = 2.5  # threshold at least this many robust sigmas from the median
_MIN_SIGMA = 0.5  # gray levels: floor of the robust sigma (noise-free images)
_OFFSET = 128  # the flattened image is F' = 128 F / BG
_SMOOTH_FRACS = (1 / 3, 1 / 7, 1 / 12)  # robust smooth: Gaussian sigmas / coarse width
_REJECT_SIGMAS = 2.5  # robust smooth: outlier cells beyond this many robust sigmas
_QUAD_PASSES = 4  # lighting surface: least-squares fits, each without the last outliers
_LIT_SPREAD = 0.3  # use the lighting surface if it cuts the spread of log(F / BG) this much
# The lighting surface is tried only when the plain smooth leaves a robust
# spread of log(F / BG) above this: measured (benchmarks/bench_vision.py's
# scenes, 416 simulator frames incl. 240 dim ones, the holdout suites) every
# frame that took the surface had a plain spread >= 0.17, and every frame of
# ordinary light <= 0.13; the surface's own spread was never below 0.029, so
# it cannot cut a plain spread under ~0.1 to 0.3 of itself.
_LIT_MIN_SPREAD = 0.15
_QUAD_MIN_SIGMA = 0.01  # lighting surface: floor of the robust sigma of log F (1 %)
_POWERS = np.arange(256, dtype=np.float64) ** np.arange(3.0)[:, None]  # (3, 256): 1, v, v^2
_POWERS.setflags(write=False)
_ROOT_GAIN = 48.0  # lit frames: F' = 128 + 48 (sqrt F - sqrt BG), docs/vision.md
_LEVEL_BAND = 4  # rows per band of the upscaled level image
# Lit frames, light polarity: the level never above this. A light pipe under
# the hot spot saturates the sensor (255) while the seabed beside it reads
# 200..240, and the background estimate there, pulled up by the pipe itself,
# would put the level above 255 (no pixel could pass). Chosen on the
# training suites (train, train-select), not the held-out one: docs/vision.md.
_SATURATED_LEVEL = 244.0
_WINSOR = 0.005  # fraction of pixels clamped at either end of the histogram
_QUANTILES = np.array([_WINSOR, 1.0 - _WINSOR, 0.5])  # winsorising bounds, median
# float32 scalars of the per-frame arithmetic, made once (the same values as
# np.float32(...) in place, without its per-call cost)
_F32_ONE = np.float32(1.0)
_F32_TINY = np.float32(1e-6)
_F32_RIDGE = np.float32(1e-3)
_F32_RIDGE_FLOOR = np.float32(1e-9)
_F32_DET_FLOOR = np.float32(1e-30)


def _gather(k: tuple[int, ...], p: tuple[int, ...], s: tuple[int, ...]) -> tuple[object, ...]:
    """An index of the moments ``[k, p, :, s, :]`` (:func:`_local_linear`), as arrays."""
    return (np.array(k), np.array(p), slice(None), np.array(s))


# _local_linear's gathers from the moments [k, p, :, s, :] (k: weights or
# weighted values, p and s: the powers of dy and dx): a = (0, 0, 0),
# b = (0, 0, 1), d = (0, 0, 2), c = (0, 1, 0), e = (0, 1, 1), f = (0, 2, 0),
# r0 = (1, 0, 0), r1 = (1, 0, 1), rr = (1, 1, 0). The cofactors are x y - z w
# with x = (d, b, b, r1, r1), y = (f, f, e, f, e), z = (e, c, c, e, d),
# w = (e, e, d, rr, rr); the expansions (a, b, c) and (r0, b, c) times
# (m00, m01, m02) and (m00, u1, u2).
_COFACTOR_X = _gather((0, 0, 0, 1, 1), (0, 0, 0, 0, 0), (2, 1, 1, 1, 1))
_COFACTOR_Y = _gather((0, 0, 0, 0, 0), (2, 2, 1, 2, 1), (0, 0, 1, 0, 1))
_COFACTOR_Z = _gather((0, 0, 0, 0, 0), (1, 1, 1, 1, 0), (1, 0, 0, 1, 2))
_COFACTOR_W = _gather((0, 0, 0, 1, 1), (1, 1, 0, 1, 1), (1, 1, 2, 0, 0))
_EXPANSION_ROW = _gather((0, 0, 0, 1, 0, 0), (0, 0, 1, 0, 0, 1), (0, 1, 0, 0, 1, 0))
_EXPANSION_COFACTOR = np.array([0, 1, 2, 0, 3, 4])


@dataclass(frozen=True)
class Threshold:
    """The result of thresholding one frame.

    Attributes
    ----------
    mask
        uint8 (H, W) with 255 where the pixel is taken as pipeline, 0 elsewhere.
    band
        ``(T1, T2)`` with ``T1 < value <= T2`` selecting the pipe, on the image
        named by ``band_on``.
    band_on
        ``"gray"`` (band mode and ``"otsu"``), ``"flattened"`` (``128 F / BG``,
        or ``128 + 48 (sqrt F - sqrt BG)`` under a strong hot spot) or ``"clahe"``.
    polarity
        ``"light"`` or ``"dark"``: the pipe is lighter or darker than the seabed.
    method
        ``"band"`` for user bands, else the automatic method.
    polarity_score
        In [-1, 1]: (light tail - dark tail) / (sum); positive means light.
        ``nan`` in band mode.
    contrast
        Separation of the two classes at the threshold on the quarter-scale
        residual: (mean difference) / (pooled standard deviation), a d-prime.
        ``nan`` in band mode.
    residual_threshold
        The threshold on the residual ``R`` (pipe if ``R > t`` for light,
        ``R < t`` for dark); ``None`` in band mode.
    weak_level
        With ``weak_frac`` given to :func:`auto_threshold` (background
        methods only): the coarse uint8 level on ``F`` of the weaker residual
        threshold ``128 + weak_frac (t - 128)``, part of the way from the
        seabed to ``t`` (the low level of a hysteresis threshold); its mask
        is ``level_mask(gray, weak_level, polarity)``, computed only when
        needed. Else ``None``.
    """

    mask: np.ndarray
    band: tuple[int, int]
    band_on: str
    polarity: Polarity
    method: str
    polarity_score: float
    contrast: float
    residual_threshold: int | None
    weak_level: np.ndarray | None = None


def validate_band(band: object) -> tuple[int, int]:
    """Check a user band ``(T1, T2)`` and return it as two ints.

    Parameters
    ----------
    band
        Two integers with ``-1 <= T1 < T2 <= 255`` (``T1 = -1`` includes 0).

    Returns
    -------
    tuple of int
        ``(T1, T2)``.

    Raises
    ------
    ConfigError
        If ``band`` is not two integers in that order and range.
    """
    if not isinstance(band, tuple | list) or len(band) != 2:
        raise ConfigError(f"band: expected a pair (T1, T2), got {band!r}")
    t1, t2 = band
    ints = all(isinstance(t, int | np.integer) and not isinstance(t, bool) for t in (t1, t2))
    if not ints:
        raise ConfigError(f"band: expected two integers (T1, T2), got {band!r}")
    t1, t2 = int(t1), int(t2)
    if not -1 <= t1 < t2 <= 255:
        raise ConfigError(
            f"band: expected -1 <= T1 < T2 <= 255 (Eq. 1 selects T1 < F <= T2), got {band!r}"
        )
    return t1, t2


def band_mask(gray: np.ndarray, band: tuple[int, int]) -> np.ndarray:
    """The paper's Eq. (1): 255 where ``T1 < gray <= T2``, else 0.

    Parameters
    ----------
    gray
        uint8 (H, W) image.
    band
        ``(T1, T2)``, validated by :func:`validate_band`.

    Returns
    -------
    numpy.ndarray
        uint8 (H, W) mask with values 0 and 255.
    """
    t1, t2 = band
    return cv2.inRange(gray, t1 + 1, t2)


def coarse_pyramid(gray: np.ndarray) -> list[np.ndarray]:
    """Area-averaged halvings of ``gray`` down to at most 48 pixels wide.

    Parameters
    ----------
    gray
        uint8 (H, W) image.

    Returns
    -------
    list of numpy.ndarray
        ``[gray, half, quarter, ...]``; the last level is the coarse copy.
    """
    levels = [gray]
    while levels[-1].shape[1] > _COARSE_MAX_WIDTH and min(levels[-1].shape) >= 8:
        rows, cols = levels[-1].shape
        levels.append(cv2.resize(levels[-1], (cols // 2, rows // 2), interpolation=cv2.INTER_AREA))
    return levels


def otsu_threshold(hist: np.ndarray) -> tuple[int, float]:
    """Otsu's threshold of a histogram, and the d-prime of the split.

    Parameters
    ----------
    hist
        Counts per bin (bin ``i`` holds value ``i``).

    Returns
    -------
    tuple
        ``(t, dprime)``: class 0 is ``value <= t``; ``dprime`` is the class
        mean difference over the pooled standard deviation (``inf`` when both
        classes are constant; ``(0, 0.0)`` when the histogram has fewer than
        two distinct values).
    """
    counts = np.asarray(hist, dtype=np.float64)
    values = np.arange(counts.size, dtype=np.float64)
    w0 = np.cumsum(counts)
    total = w0[-1] if w0.size else 0.0
    if total <= 0 or np.count_nonzero(counts) < 2:
        return 0, 0.0
    m0 = np.cumsum(counts * values)
    s0 = np.cumsum(counts * values * values)
    t = _otsu_split(w0, m0, float(total))
    n0, n1, mean0, mean1, var0, var1 = _split_stats(w0, m0, s0, t)
    pooled = math.sqrt((n0 * var0 + n1 * var1) / total)
    dprime = math.inf if pooled == 0 else (mean1 - mean0) / pooled
    return t, float(dprime)


def _otsu_split(w: np.ndarray, m: np.ndarray, total: float) -> int:
    """Otsu's split from cumulative counts ``w`` and moments ``m`` (class 0 is <= t).

    The between-class variance of every split, empty classes scoring 0; the
    first maximum wins (as in OpenCV).
    """
    between = (m[-1] / total * w - m) ** 2 / np.maximum(w * (total - w), 1e-12)
    return int(between.argmax())


def _odd(value: float, low: int, high: int) -> int:
    k = round(value)
    k = min(max(k, low), high)
    return k if k % 2 == 1 else k + 1


@lru_cache(maxsize=32)
def _gauss_matrix(n: int, sigma: float) -> np.ndarray:
    """(n, n) float32 matrix of a Gaussian smoothing along one axis (no border padding)."""
    i = np.arange(n, dtype=np.float64)
    out = np.exp(-0.5 * ((i[:, None] - i[None, :]) / sigma) ** 2).astype(np.float32)
    out.setflags(write=False)
    return out


@lru_cache(maxsize=32)
def _smooth_matrices(
    rows: int, cols: int
) -> tuple[tuple[tuple[np.ndarray, np.ndarray], ...], np.ndarray, np.ndarray, np.ndarray]:
    """Per-shape constants of :func:`_robust_smooth_passes`.

    The (row, column) Gaussian matrices of each pass, the first pass's
    denominator (the smoothing of all ones, at least 1e-6), and the
    (rows, rows) and (cols, cols) tridiagonal matrices of ones (a 3 x 3
    dilation without padding is ``T_rows @ X @ T_cols > 0``).
    """
    width = float(max(rows, cols))
    kernels = tuple(
        (_gauss_matrix(rows, max(width * frac, 0.5)), _gauss_matrix(cols, max(width * frac, 0.5)))
        for frac in _SMOOTH_FRACS
    )
    k_rows, k_cols = kernels[0]
    ones = np.ones((rows, cols), np.float32)
    first_den: np.ndarray = np.maximum(np.dot(np.dot(k_rows, ones), k_cols), np.float32(1e-6))
    first_den.setflags(write=False)

    def tridiagonal(n: int) -> np.ndarray:
        i = np.arange(n)
        out: np.ndarray = (np.abs(i[:, None] - i[None, :]) <= 1).astype(np.float32)
        out.setflags(write=False)
        return out

    return kernels, first_den, tridiagonal(rows), tridiagonal(cols)


@lru_cache(maxsize=32)
def _quad_design(rows: int, cols: int) -> np.ndarray:
    """(rows cols, 6) monomials 1, x, y, x^2, xy, y^2 of the cell centres (x, y in widths)."""
    r, c = np.mgrid[0:rows, 0:cols]
    y = ((r - 0.5 * (rows - 1)) / cols).ravel()
    x = ((c - 0.5 * (cols - 1)) / cols).ravel()
    out = np.stack([np.ones_like(x), x, y, x * x, x * y, y * y], axis=1)
    out.setflags(write=False)
    return out


def _log_quadratic(coarse: np.ndarray) -> np.ndarray:
    """Robust fit of a quadratic surface to ``log F`` on the coarse copy (float64).

    A lamp's hot spot is close to a Gaussian in ``F`` (a quadratic in
    ``log F``) and vignetting is a slow fall-off towards the corners, so
    their product is close to the exponential of a quadratic whatever their
    strength; a pipe is a narrow stripe off that surface. Least squares over
    the six monomials, refitted without the cells beyond 2.5 robust sigmas
    of the residual (any side), a few times.
    """
    rows, cols = coarse.shape
    values = np.log(np.maximum(coarse.astype(np.float64), 1.0)).ravel()
    design = _quad_design(rows, cols)
    inliers = np.ones(values.size, dtype=bool)
    fit = np.full_like(values, float(np.median(values)))
    for _ in range(_QUAD_PASSES):
        if np.count_nonzero(inliers) < 2 * design.shape[1]:
            break
        a_in = design[inliers]
        normal = a_in.T @ a_in
        try:
            coef = np.linalg.solve(normal, a_in.T @ values[inliers])
        except np.linalg.LinAlgError:  # degenerate inlier layout: keep the last fit
            break
        fit = design @ coef
        residual = values - fit
        r_in = residual[inliers]
        k = r_in.size // 2
        center = float(np.partition(r_in, k)[k])
        sigma = 1.4826 * float(np.partition(np.abs(r_in - center), k)[k])
        inliers = np.abs(residual - center) <= _REJECT_SIGMAS * max(sigma, _QUAD_MIN_SIGMA)
    return np.asarray(np.exp(fit).reshape(rows, cols))


def _robust_smooth(coarse: np.ndarray) -> tuple[np.ndarray, bool]:
    """Smooth background of the coarse copy that ignores the pipe (float32), and ``lit``.

    Two candidates: the passes of :func:`_robust_smooth_passes` on ``F``
    itself, and the lighting surface of :func:`_log_quadratic` (a strong
    lamp hot spot with vignetting) times those passes on ``128 F / surface``.
    The second is used (``lit`` true) only when it cuts the robust spread of
    ``log(F / BG)`` over the coarse cells to under ``_LIT_SPREAD`` of the
    first's: on the frames of ordinary lighting the first is kept as is. The
    second is not computed when the first's spread is at most
    ``_LIT_MIN_SPREAD`` (it could not win there; measured bounds at the
    constant).
    """
    plain, plain_weights = _smooth_passes(coarse)
    plain_spread = _log_spread(coarse, plain)
    if plain_spread > _LIT_MIN_SPREAD:
        surface = _log_quadratic(coarse)
        ratio = np.clip(_OFFSET * coarse.astype(np.float64) / surface, 0.0, 255.0)
        ratio32 = ratio.astype(np.float32)
        local, local_weights = _smooth_passes(ratio32)
        lit = np.asarray(local * (surface / _OFFSET), dtype=np.float32)
        if _log_spread(coarse, lit) < _LIT_SPREAD * plain_spread:
            plane = _plane_background(ratio32, local, local_weights)
            return np.asarray(plane * (surface / _OFFSET), dtype=np.float32), True
    return _plane_background(coarse, plain, plain_weights), False


def _log_spread(coarse: np.ndarray, background: np.ndarray) -> float:
    """Robust sigma (1.4826 x MAD) of ``log(F / BG)`` over the coarse cells."""
    ratio = np.maximum(coarse, 1.0) / np.maximum(background, _F32_ONE)
    residual = np.log(ratio, dtype=np.float32).ravel()  # ratio cast to float32 first
    k = residual.size // 2
    # (partitioned in place: the k-th values are np.partition's, and the
    # deviations' median does not depend on the order of the residuals)
    residual.partition(k)
    center = float(residual[k])
    deviation = np.abs(residual - np.float32(center))
    deviation.partition(k)
    return 1.4826 * float(deviation[k])


def _robust_smooth_passes(coarse: np.ndarray) -> np.ndarray:
    """The normalised-convolution passes of the robust smooth (float32 out; not modified).

    Normalised convolution (the Gaussian-weighted mean of the inliers; near
    the border only the cells inside count, so there is no padding bias) in
    three passes, coarse to fine (sigma 1/3, 1/7 and 1/12 of the width):
    after each of the first two, cells whose residual is beyond 2.5 robust
    sigmas of the inliers' (either side), and their 8 neighbours, are left
    out of the next. The first, wide pass sees even a near, wide pipe as an
    outlier; the later ones follow vignetting and hot spots. The coarse copy
    has a few hundred cells: the Gaussian is applied as two small matrix
    products, and the cost is the number of array operations, kept small.
    """
    return _smooth_passes(coarse)[0]


def _smooth_passes(coarse: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_robust_smooth_passes`, and the 0/1 inlier weights of its last pass."""
    img = np.asarray(coarse, dtype=np.float32)
    rows, cols = img.shape
    kernels, first_den, grow_rows, grow_cols = _smooth_matrices(rows, cols)
    k_rows, k_cols = kernels[0]
    # First pass: every cell counts, so the denominator is a per-shape constant.
    background = np.dot(np.dot(k_rows, img), k_cols) / first_den
    stack = np.empty((2, rows, cols), np.float32)  # the weighted image and the weights
    weights = stack[1]
    inliers: np.ndarray | None = None  # None: every cell
    for n_pass, (k_rows, k_cols) in enumerate(kernels[1:]):
        residual = img - background
        if n_pass:  # after the first weighted pass: its inliers
            inliers = weights > 0
        # (copies partitioned in place: the k-th value is np.partition's)
        r_in = residual.flatten() if inliers is None else residual[inliers]
        k = r_in.size // 2
        r_in.partition(k)
        med = float(r_in[k])
        deviation = np.abs(residual - np.float32(med))
        d_in = deviation.flatten() if inliers is None else deviation[inliers]
        d_in.partition(k)
        mad = float(d_in[k])
        limit = _REJECT_SIGMAS * max(1.4826 * mad, _MIN_SIGMA)
        # The outliers grown by a 3 x 3 dilation, as two products with
        # tridiagonal ones (exact: small integer counts in float32), and
        # the weights 1 (inlier) or 0 that this leaves.
        np.greater(deviation, np.float32(limit), out=weights)
        np.equal(np.dot(np.dot(grow_rows, weights), grow_cols), 0.0, out=weights)
        if not np.count_nonzero(weights):  # no inlier left: the last background stands
            return np.asarray(background, dtype=np.float32), np.ones_like(img)
        np.multiply(img, weights, out=stack[0])
        num, den = k_rows @ stack @ k_cols  # both smoothed by one pair of products
        background = num / np.maximum(den, _F32_TINY)
    return np.asarray(background, dtype=np.float32), weights


def _plane_background(
    coarse: np.ndarray, background: np.ndarray, weights: np.ndarray
) -> np.ndarray:
    """The last pass of :func:`_smooth_passes` redone as a local plane (float32).

    The same Gaussian and inliers (``weights``), but a plane fitted to the
    inlier cells around each cell (:func:`_local_linear`) instead of their
    mean: a weighted mean is biased towards the interior wherever the light
    has a slope near the picture's edge (the top rows under a lamp's cone,
    the corners under vignetting), a plane is not. ``background`` (the
    mean) stands where the plane is degenerate.
    """
    rows, cols = coarse.shape
    sigma = max(float(max(rows, cols)) * _SMOOTH_FRACS[-1], 0.5)
    img = np.asarray(coarse, dtype=np.float32)
    return _local_linear(img, weights, sigma, fallback=background)


@lru_cache(maxsize=32)
def _moment_kernels(rows: int, cols: int, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """The Gaussian kernels weighted by the offset and its square, stacked (float32).

    ``left`` is (3 rows, rows): ``K``, ``K (j - i)``, ``K (j - i)^2`` along
    the rows; ``right`` is (cols, 3 cols): the same along the columns, side
    by side, so that ``left @ X @ right`` holds every moment
    ``sum_j K(i, j) X_j dy^p dx^q`` with ``p, q <= 2`` about each cell.
    """

    def weighted(n: int) -> np.ndarray:
        k = _gauss_matrix(n, sigma).astype(np.float64)
        i = np.arange(n, dtype=np.float64)
        offset = i[None, :] - i[:, None]  # [i, j] = j - i
        return np.stack([k, k * offset, k * offset * offset])

    rows_k = weighted(rows)
    left = rows_k.reshape(3 * rows, rows).astype(np.float32)
    cols_k = weighted(cols)  # [q, i, j]: right[j, q cols + i] = K(i, j) (j - i)^q
    right = np.concatenate(list(cols_k.transpose(0, 2, 1)), axis=1).astype(np.float32)
    left.setflags(write=False)
    right.setflags(write=False)
    return left, right


def _local_linear(
    img: np.ndarray,
    weights: np.ndarray,
    sigma: float,
    *,
    fallback: np.ndarray,
) -> np.ndarray:
    """Locally weighted plane fit at every cell (the intercept), float32.

    Minimises ``sum_j K(i, j) w_j (v_j - a - b dx_ij - c dy_ij)^2`` per cell
    ``i`` with the separable Gaussian ``K`` of ``sigma`` cells (first-order
    normalised convolution): the moments about each cell come from two
    batched products with offset-weighted kernels (no coordinates, so no
    cancellation), then the 3 x 3 normal equations are solved in closed
    form. Cells whose equations are degenerate (too few inliers around them)
    take ``fallback``.
    """
    rows, cols = img.shape
    left, right = _moment_kernels(rows, cols, sigma)
    w = np.asarray(weights, dtype=np.float32)
    stacked = np.empty((2, rows, cols), np.result_type(w, img))  # w and w * img
    stacked[0] = w
    np.multiply(w, img, out=stacked[1])
    q = left @ (stacked @ right)  # (2, 3 rows, 3 cols)
    # moments[k, p, :, s, :]: sum K w dy^p dx^s (k = 0) and sum K w v dy^p dx^s (k = 1)
    moments = q.reshape(2, 3, rows, 3, cols)
    a = moments[0, 0, :, 0]
    ridge = _F32_RIDGE * a + _F32_RIDGE_FLOOR  # keeps the slopes finite on a line
    moments[0, 0, :, 2] += ridge  # d
    moments[0, 2, :, 0] += ridge  # f
    # The cofactors m00, m01, m02 and the numerator's two, each x y - z w,
    # as one stacked product per term (the same float operations, elementwise).
    first = moments[_COFACTOR_X]
    first *= moments[_COFACTOR_Y]
    second = moments[_COFACTOR_Z]
    second *= moments[_COFACTOR_W]
    first -= second  # m00, m01, m02, r1 f - e rr, r1 e - d rr
    # det = a m00 - b m01 + c m02 and num = r0 m00 - b (..) + c (..), left to right
    terms = moments[_EXPANSION_ROW]
    terms *= first[_EXPANSION_COFACTOR]
    terms = terms.reshape(2, 3, rows, cols)
    sums = terms[:, 0] - terms[:, 1]
    sums += terms[:, 2]
    det, num = sums[0], sums[1]
    a_m00 = terms[0, 0]
    ok = (a > 1e-3) & (np.abs(det) > _F32_TINY * np.abs(a_m00) + _F32_DET_FLOOR)
    # num / det where the equations are sound, the fallback elsewhere
    plane = np.array(fallback, dtype=np.float32)
    np.divide(num, det, out=plane, where=ok)
    return plane


def _background_coarse(coarse: np.ndarray, method: AutoMethod, polarity: Polarity) -> np.ndarray:
    """The background estimate on the coarse copy (uint8, same shape, at least 1)."""
    return _background_model(coarse, method, polarity)[0]


def _background_model(
    coarse: np.ndarray, method: AutoMethod, polarity: Polarity
) -> tuple[np.ndarray, bool]:
    """The background estimate (as :func:`_background_coarse`) and whether it is lit.

    ``lit`` (only ``"flatten"``, on a strong lamp hot spot) asks for the
    root flattening ``128 + 48 (sqrt F - sqrt BG)`` (see the module
    docstring).
    """
    lit = False
    if method == "flatten":
        background, lit = _robust_smooth(coarse)
    else:
        window = _odd(min(coarse.shape) / 2.3, 3, 31)
        if method == "median":
            raw = cv2.medianBlur(coarse, window)
        elif method == "tophat":
            kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (window, window))
            op = cv2.MORPH_OPEN if polarity == "light" else cv2.MORPH_CLOSE
            raw = cv2.morphologyEx(coarse, op, kernel, borderType=cv2.BORDER_REPLICATE)
        elif method == "adaptive":
            raw = cv2.blur(coarse, (window, window), borderType=cv2.BORDER_REPLICATE)
        else:  # pragma: no cover - callers pass only background methods
            raise ConfigError(f"auto_method: {method!r} has no background")
        smooth = _odd(window / 3.0, 3, 9)
        background = cv2.blur(
            raw.astype(np.float32), (smooth, smooth), borderType=cv2.BORDER_REPLICATE
        )
    # (np.minimum / np.maximum: np.clip's Python wrappers cost more here.)
    out: np.ndarray = np.minimum(np.maximum(np.rint(background), 1), 255).astype(np.uint8)
    return out, lit


def _split_stats(w: np.ndarray, m: np.ndarray, s: np.ndarray, t: int) -> tuple[float, ...]:
    """Counts, means and variances of ``value <= t`` and ``value > t`` from cumsums."""
    return _class_stats(
        float(w[t]), float(m[t]), float(s[t]), float(w[-1]), float(m[-1]), float(s[-1])
    )


def _class_stats(
    w_t: float, m_t: float, s_t: float, w_all: float, m_all: float, s_all: float
) -> tuple[float, ...]:
    """:func:`_split_stats` from the cumulative sums at ``t`` and at the end."""
    n0, n1 = w_t, w_all - w_t
    mean0 = m_t / n0 if n0 > 0 else 0.0
    mean1 = (m_all - m_t) / n1 if n1 > 0 else 0.0
    var0 = max(s_t / n0 - mean0 * mean0, 0.0) if n0 > 0 else 0.0
    var1 = max((s_all - s_t) / n1 - mean1 * mean1, 0.0) if n1 > 0 else 0.0
    return n0, n1, mean0, mean1, var0, var1


def _choose(
    hist: np.ndarray,
    polarity: PolarityOption,
    prior_polarity: Polarity | None,
    hysteresis: float,
    beyond: int | None = None,
) -> tuple[Polarity, float, int, float]:
    """Polarity, its score, the threshold and its d-prime from a 256-bin histogram.

    The pipe is ``value > t`` (light) or ``value < t`` (dark). ``beyond``
    (with a fixed polarity) drops the values past an earlier threshold, i.e.
    splits the rest of the histogram: the next level of a multi-level Otsu.
    """
    hist = hist.copy()
    if beyond is not None:
        if polarity == "light":
            hist[beyond + 1 :] = 0
        else:
            hist[:beyond] = 0
    cum = np.add.accumulate(hist)  # (np.cumsum of a float64 histogram, without its wrapper)
    total = float(cum[-1])
    if total <= 0:
        chosen_empty: Polarity = "dark" if polarity == "dark" else "light"
        return chosen_empty, 0.0, 254 if chosen_empty == "light" else 1, 0.0
    # Winsorise: the last 0.5 % at either end moves to the 0.5 % quantiles, so
    # a few extreme pixels (a white text overlay, a black logo) cannot pull
    # the polarity test or Otsu's split towards themselves.
    # (The median of the winsorised histogram is the original's: it lies
    # between the two quantiles, where the cumulative counts agree.)
    low, high, median = cum.searchsorted(total * _QUANTILES).tolist()
    hist[low] = cum[low]
    hist[:low] = 0
    hist[high] += total - cum[high]
    hist[high + 1 :] = 0
    # Cumulative counts, first and second moments, after a leading 0: the
    # counts of value <= v are cums[0, v + 1].
    cums = np.zeros((3, 257))
    np.add.accumulate(hist * _POWERS, axis=1, out=cums[:, 1:])
    w, m = cums[0, 1:], cums[1, 1:]
    # Robust sigma: the median absolute deviation, the smallest d with at
    # least half the counts in [median - d, median + d] (the histogram folded
    # about the median; the counts are integers, so the sums are exact).
    upper, lower = _fold_index(median)
    within = cums[0, upper] - cums[0, lower]
    sigma = max(1.4826 * int(within.searchsorted(0.5 * total)), _MIN_SIGMA)
    tail = _TAIL_SIGMAS * sigma
    # Tail masses beyond median +- tail, weighted by the distance past it:
    # sum over v > a of (v - a) h(v) = (M - M(a)) - a (W - W(a)).
    # (One gather of the four sums, as Python floats: W(a_lo - 1) and
    # M(a_lo - 1) are the leading zeros when a_lo is 0.)
    a_hi = min(math.floor(median + tail), 255)
    a_lo = max(math.ceil(median - tail), 0)
    (w_hi, w_lo), (m_hi, m_lo) = cums[:2, (a_hi + 1, a_lo)].tolist()
    m_all = float(cums[1, 256])
    light_mass = (m_all - m_hi) - (median + tail) * (total - w_hi)
    dark_mass = (median - tail) * w_lo - m_lo
    light_mass, dark_mass = max(light_mass, 0.0), max(dark_mass, 0.0)
    score = (light_mass - dark_mass) / max(light_mass + dark_mass, 1e-12)
    chosen: Polarity
    if polarity != "auto":
        chosen = polarity
    elif prior_polarity is not None and abs(score) < hysteresis:
        chosen = prior_polarity
    else:
        chosen = "light" if score >= 0 else "dark"
    margin = max(math.ceil(_MIN_SIGMAS * sigma), 1)
    t_otsu = _otsu_split(w, m, total)
    if chosen == "light":
        t = min(max(t_otsu, median + margin), 254)
        split = t  # pipe is value > t
    else:
        # Otsu's class 0 is value <= t: the dark pipe is value < t + 1.
        t = max(min(t_otsu + 1, median - margin), 1)
        split = t - 1  # pipe is value <= t - 1
    (w_t, w_all), (m_t, _), (s_t, s_all) = cums[:, (split + 1, 256)].tolist()
    n0, n1, mean0, mean1, var0, var1 = _class_stats(w_t, m_t, s_t, w_all, m_all, s_all)
    if n0 == 0 or n1 == 0:
        return chosen, score, t, 0.0
    pooled = math.sqrt((n0 * var0 + n1 * var1) / (n0 + n1))
    return chosen, score, t, abs(mean1 - mean0) / max(pooled, _MIN_SIGMA)


@lru_cache(maxsize=256)
def _fold_index(median: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices into ``[0, cumsum(hist)]`` of ``median + d`` and ``median - d - 1``, d = 0..255.

    Both clamped to the histogram: ``W(median + d) - W(median - d - 1)`` is
    the count within ``d`` of the median.
    """
    d = np.arange(256)
    upper = np.minimum(median + d, 255) + 1
    lower = np.maximum(median - d, 0)
    upper.setflags(write=False)
    lower.setflags(write=False)
    return upper, lower


def _histogram(img: np.ndarray) -> np.ndarray:
    return cv2.calcHist([img], [0], None, [256], [0, 256]).ravel().astype(np.float64)


def _flattened(img: np.ndarray, background: np.ndarray, *, root: bool = False) -> np.ndarray:
    """F' = 128 F / BG (or 128 + 48 (sqrt F - sqrt BG)), saturated to 0..255.

    ``background`` (the coarse estimate) is resized to ``img`` first.
    """
    bg = cv2.resize(background, (img.shape[1], img.shape[0]), interpolation=cv2.INTER_LINEAR)
    if root:
        diff = np.sqrt(img.astype(np.float32)) - np.sqrt(bg.astype(np.float32))
        return np.asarray(np.clip(np.rint(_OFFSET + _ROOT_GAIN * diff), 0, 255), dtype=np.uint8)
    return np.asarray(cv2.divide(img, bg, scale=float(_OFFSET)), dtype=np.uint8)


def _compare_level(
    image: np.ndarray, level: np.ndarray, op: int, *, rows: int | None = None
) -> np.ndarray:
    """``cv2.compare`` of ``image`` with the coarse level image, upscaled in bands of 4 rows.

    The level is interpolated bilinearly to a quarter of the rows, and each
    of its rows serves 4 image rows (the band rows repeated, a plain copy,
    then one comparison): about twice as fast as OpenCV's full upscaling
    here, and the level varies by well under a gray level over 4 rows of a
    background that is smooth on the scale of the coarse cells. With
    ``rows``, only the first ``rows`` rows are compared (and returned).
    """
    full_rows, cols = image.shape
    bands = cv2.resize(level, (cols, -(-full_rows // _LEVEL_BAND)), interpolation=cv2.INTER_LINEAR)
    n_rows = full_rows if rows is None else min(max(rows, 0), full_rows)
    if n_rows == 0:
        return np.empty((0, cols), np.uint8)
    # (One comparison with the repeated rows: cheaper than one per interleaved
    # row view, the same values.)
    upscaled = bands[: -(-n_rows // _LEVEL_BAND)].repeat(_LEVEL_BAND, axis=0)[:n_rows]
    out: np.ndarray = cv2.compare(image[:n_rows], upscaled, op)
    return out


def _blend(t: int, prior: int | None, weight: float, same: bool) -> int:
    if prior is None or not same:
        return t
    return min(max(round((1.0 - weight) * t + weight * prior), 1), 254)


def auto_threshold(
    gray: np.ndarray,
    *,
    polarity: PolarityOption = "auto",
    method: AutoMethod = "flatten",
    prior_threshold: int | None = None,
    prior_weight: float = 0.0,
    prior_polarity: Polarity | None = None,
    hysteresis: float = 0.5,
    beyond: int | None = None,
    weak_frac: float | None = None,
) -> Threshold:
    """Pick the polarity and band for one frame and threshold it.

    Parameters
    ----------
    gray
        uint8 (H, W) working image (the picture inside any bars).
    polarity
        ``"auto"`` decides per frame; ``"light"`` or ``"dark"`` fixes it.
    method
        Background estimate, see the module docstring. One of
        :data:`AUTO_METHODS`.
    prior_threshold, prior_weight
        If ``prior_threshold`` is given (the ``band`` threshold of an earlier
        frame with the same polarity), use ``round((1 - w) t + w t_prior)``
        instead of this frame's threshold ``t`` (the tracker's band
        smoothing); ``w`` in [0, 1].
    prior_polarity, hysteresis
        With ``polarity="auto"``, keep ``prior_polarity`` unless this frame's
        polarity score is at least ``hysteresis`` in magnitude.
    beyond
        With ``polarity`` fixed: ignore the histogram past this earlier
        threshold and split the rest (used when the brightest, or darkest,
        class held nothing pipe-like, e.g. only a text overlay).
    weak_frac
        If given (in (0, 1]), also return the level of the residual
        threshold ``128 + weak_frac (t - 128)`` as ``Threshold.weak_level``
        (background methods; ``"otsu"`` and ``"clahe"`` return ``None``).

    Returns
    -------
    Threshold
        The mask, band, polarity and statistics.

    Raises
    ------
    ConfigError
        If ``method`` or ``polarity`` is not one of the accepted values, or
        ``weak_frac`` is not in (0, 1].
    """
    _check_auto_options(method=method, polarity=polarity, beyond=beyond, weak_frac=weak_frac)
    image, levels, stats_img = _working_images(gray, method)

    if method in ("otsu", "clahe"):
        chosen, score, t, dprime = _choose(
            _histogram(stats_img), polarity, prior_polarity, hysteresis, beyond
        )
        t = _blend(t, prior_threshold, prior_weight, chosen == prior_polarity)
        return _global_threshold(image, t, chosen, method, score, dprime)

    coarse = levels[-1]
    # The polarity test needs a polarity-neutral background (the robust
    # smooth for top-hat); top-hat then uses the opening or closing of that
    # polarity.
    base: AutoMethod = "flatten" if method == "tophat" else method
    background, root = _background_model(coarse, base, "light")
    hist = _histogram(_flattened(stats_img, background, root=root))
    chosen, score, t, dprime = _choose(hist, polarity, prior_polarity, hysteresis, beyond)
    if method == "tophat":
        background, root = _background_model(coarse, method, chosen)
        hist = _histogram(_flattened(stats_img, background, root=root))
        _, _, t, dprime = _choose(hist, chosen, None, hysteresis, beyond)
    t = _blend(t, prior_threshold, prior_weight, chosen == prior_polarity)
    return _level_threshold(
        image, background, t, chosen, method, score, dprime, root=root, weak_frac=weak_frac
    )


def _level_threshold(
    image: np.ndarray,
    background: np.ndarray,
    t: int,
    chosen: Polarity,
    method: AutoMethod,
    score: float,
    dprime: float,
    *,
    root: bool,
    weak_frac: float | None,
) -> Threshold:
    """The residual threshold ``t`` of ``image`` over ``background`` (the background methods)."""
    bg32 = background.astype(np.float32)
    level, weak = _levels(bg32, t, weak_frac, root=root, polarity=chosen)
    band = (t, 255) if chosen == "light" else (-1, t - 1)
    return stored(  # Threshold(...), for a third of its cost per frame
        Threshold,
        mask=level_mask(image, level, chosen),
        band=band,
        band_on="flattened",
        polarity=chosen,
        method=method,
        polarity_score=score,
        contrast=dprime,
        residual_threshold=t,
        weak_level=weak,
    )


def _working_images(
    gray: np.ndarray, method: AutoMethod
) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
    """The image to threshold (CLAHE-equalised for ``"clahe"``), its pyramid and stats level."""
    image = gray
    if method == "clahe":
        image = cv2.createCLAHE(clipLimit=2.0, tileGridSize=(8, 8)).apply(gray)
    levels = coarse_pyramid(image)
    return image, levels, levels[min(_STATS_LEVEL, len(levels) - 1)]


def _weak_level(
    bg32: np.ndarray, t: int, weak_frac: float | None, *, root: bool, polarity: Polarity
) -> np.ndarray | None:
    """The level of the residual threshold ``128 + weak_frac (t - 128)``, if asked for."""
    if weak_frac is None:
        return None
    return _level(bg32, _OFFSET + weak_frac * (t - _OFFSET), root=root, polarity=polarity)


def _levels(
    bg32: np.ndarray, t: int, weak_frac: float | None, *, root: bool, polarity: Polarity
) -> tuple[np.ndarray, np.ndarray | None]:
    """:func:`_level` of ``t`` and :func:`_weak_level`, the two in one pass when not lit.

    Stacked, each level is the same float32 product of ``bg32`` and its
    gain, rounded and saturated as :func:`_level` does (the same values).
    """
    if root or weak_frac is None:
        level = _level(bg32, t, root=root, polarity=polarity)
        return level, _weak_level(bg32, t, weak_frac, root=root, polarity=polarity)
    weak_t = _OFFSET + weak_frac * (t - _OFFSET)
    gains = np.array([t / _OFFSET, weak_t / _OFFSET], dtype=np.float32)
    both = _quantised(bg32 * gains[:, None, None])
    return both[0], both[1]


def _check_auto_options(
    *, method: str, polarity: str, beyond: int | None, weak_frac: float | None
) -> None:
    """Raise :class:`ConfigError` on an option :func:`auto_threshold` does not accept."""
    if method not in AUTO_METHODS:
        raise ConfigError(f"auto_method: expected one of {AUTO_METHODS}, got {method!r}")
    if polarity not in ("auto", "light", "dark"):
        raise ConfigError(f"polarity: expected 'auto', 'light' or 'dark', got {polarity!r}")
    if beyond is not None and polarity == "auto":
        raise ConfigError("beyond: needs polarity 'light' or 'dark', got 'auto'")
    if weak_frac is not None and (
        isinstance(weak_frac, bool)
        or not isinstance(weak_frac, int | float)
        or not 0 < weak_frac <= 1
    ):
        raise ConfigError(f"weak_frac: expected a number in (0, 1], got {weak_frac!r}")


def _global_threshold(
    image: np.ndarray,
    t: int,
    chosen: Polarity,
    method: AutoMethod,
    score: float,
    dprime: float,
) -> Threshold:
    """One global threshold ``t`` of ``image`` (the ``"otsu"`` and ``"clahe"`` methods)."""
    if chosen == "light":
        band = (t, 255)
        mask = cv2.threshold(image, t, 255, cv2.THRESH_BINARY)[1]
    else:
        band = (-1, t - 1)
        mask = cv2.threshold(image, t - 1, 255, cv2.THRESH_BINARY_INV)[1]
    on = "gray" if method == "otsu" else "clahe"
    return Threshold(mask, band, on, chosen, method, score, dprime, t)


def level_mask(
    gray: np.ndarray, level: np.ndarray, polarity: Polarity, *, rows: int | None = None
) -> np.ndarray:
    """Threshold ``gray`` at a coarse level image, as :func:`auto_threshold` does.

    Parameters
    ----------
    gray
        uint8 (H, W) working image.
    level
        uint8 coarse level (e.g. :attr:`Threshold.weak_level`), upscaled
        bilinearly to ``gray``'s size.
    polarity
        ``"light"``: pipe where ``gray > level``; ``"dark"``: where ``gray < level``.
    rows
        Only the first ``rows`` rows (the same values as the whole mask's);
        ``None``: all.

    Returns
    -------
    numpy.ndarray
        uint8 (rows or H, W) mask with values 0 and 255.
    """
    op = cv2.CMP_GT if polarity == "light" else cv2.CMP_LT
    return _compare_level(gray, level, op, rows=rows)


def _level(bg32: np.ndarray, t: float, *, root: bool, polarity: Polarity) -> np.ndarray:
    """The coarse uint8 level on ``F`` of the residual threshold ``t``.

    Pipe where ``F' = 128 F / BG > t`` (light) or ``< t`` (dark), i.e. where
    ``F`` is above (below) the level ``BG t / 128``; with root flattening,
    ``(sqrt BG + (t - 128) / gain)^2``, at most ``_SATURATED_LEVEL`` for a
    light pipe (a saturated pipe under the hot spot).
    """
    if root:
        base_root = np.maximum(np.sqrt(bg32) + np.float32((t - _OFFSET) / _ROOT_GAIN), 0)
        raw_level = base_root * base_root
        if polarity == "light":
            raw_level = np.minimum(raw_level, np.float32(_SATURATED_LEVEL))
    else:
        raw_level = bg32 * np.float32(t / _OFFSET)
    return _quantised(raw_level)


def _quantised(raw: np.ndarray) -> np.ndarray:
    """``raw`` (a float32 temporary, overwritten) rounded and saturated to uint8 levels."""
    np.rint(raw, out=raw)
    np.maximum(raw, 0, out=raw)
    np.minimum(raw, 255, out=raw)
    return raw.astype(np.uint8)

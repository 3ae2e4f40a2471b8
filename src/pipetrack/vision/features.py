"""The paper's 5 x 6 sub-segment features, end points and direction.

For each segment (row 0 = the bottom one, nearest the vehicle) the six
sub-segments of the paper give the fuzzy inputs in FIS order:

* ``x1..x4``: pipeline area fraction in sub-segment 1 (upper-left),
  2 (upper-right), 3 (lower-left), 4 (lower-right) of the segment, i.e. the
  pipe pixels (Eq. 2) divided by the sub-segment's pixels;
* ``x5``, ``x6``: pipeline position in the segment's upper half (sub-segment 5)
  and lower half (6): the mean column of the pipe pixels, at pixel centres,
  divided by the picture width (0.5 = the image centre).

All six are fractions in [0, 1]. They are *not* clipped into the paper's
universe [0.1, 1.0] (:data:`UNIVERSE`) here: a fuzzy system clips its inputs
into its own universes (``range_policy="clip"``), which gives exactly the
paper's clipping with ``paper.fis``, and a system whose position universe is
[0, 1] (a tuned mirror-symmetric one, docs/tuning.md) can tell a pipe at the
picture's left edge from one 10 % in, as it can on the right.
A half without pipe pixels takes the position of the other half of its
segment, or 0.5 (the centre) when the whole segment is empty; ``visible``
says which segments hold pipe. With an odd width the middle column counts
half to the left and half to the right, so a mirrored image gives exactly
mirrored values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = [
    "UNIVERSE",
    "Axis",
    "fit_axis",
    "fit_axis_of_profiles",
    "matrix_features",
    "profile_matrix",
    "row_profiles",
    "segment_features",
]

#: The paper's FIS universe of every input (paper-notes.md); the features
#: themselves are in [0, 1] and each system clips them into its own universes.
UNIVERSE = (0.1, 1.0)


@lru_cache(maxsize=8)
def _row_weights(cols: int) -> np.ndarray:
    """float32 (cols, 3): left-half indicator, right-half indicator, col + 0.5.

    The middle column of an odd width weighs 0.5 in both halves.
    """
    out = np.zeros((cols, 3), np.float32)
    half = cols // 2
    out[:half, 0] = 1.0
    out[cols - half :, 1] = 1.0
    if cols % 2:
        out[half, :2] = 0.5
    out[:, 2] = np.arange(cols, dtype=np.float32) + np.float32(0.5)
    out.setflags(write=False)
    return out


@lru_cache(maxsize=8)
def _col_weights(rows: int) -> np.ndarray:
    """float32 (2, rows): ones, and row + 0.5."""
    out = np.ones((2, rows), np.float32)
    out[1] = np.arange(rows, dtype=np.float32) + np.float32(0.5)
    out.setflags(write=False)
    return out


def row_profiles(
    kept: np.ndarray, bbox: tuple[int, int, int, int] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-row pipe pixel counts (left half, right half) and column moments.

    Parameters
    ----------
    kept
        uint8 (H, W) 0/1 mask of the kept region.
    bbox
        ``(row0, col0, row1, col1)`` outside which ``kept`` is zero (saves
        time); ``None`` uses the whole mask.

    Returns
    -------
    tuple of numpy.ndarray
        ``(left, right, moment)``, float64 arrays of length H: pipe pixels in
        the left and right halves of each row (the middle column of an odd
        width counts half to each), and the sum of ``col + 0.5`` over the row's
        pipe pixels. One matrix product; exact (float32 holds these integers
        exactly up to 2**24, i.e. rows up to 4096 pixels wide; wider working
        images are computed in float64).
    """
    prof = profile_matrix(kept, bbox)
    return prof[:, 0], prof[:, 1], prof[:, 2]


def profile_matrix(kept: np.ndarray, bbox: tuple[int, int, int, int] | None = None) -> np.ndarray:
    """:func:`row_profiles` as the columns of one float64 (H, 3) array (what it slices).

    Parameters
    ----------
    kept, bbox
        As for :func:`row_profiles`.

    Returns
    -------
    numpy.ndarray
        float64 (H, 3): left, right, moment per row (see :func:`row_profiles`).
    """
    rows, cols = kept.shape
    r0, c0, r1, c1 = (0, 0, rows, cols) if bbox is None else bbox
    weights = _row_weights(cols)[c0:c1]
    sub = kept[r0:r1, c0:c1]
    prof = np.zeros((rows, 3), np.float64)
    if cols <= 4096:
        prof[r0:r1] = sub.astype(np.float32) @ weights
    else:
        prof[r0:r1] = sub.astype(np.float64) @ weights.astype(np.float64)
    return prof


def segment_features(
    left: np.ndarray, right: np.ndarray, moment: np.ndarray, edges: np.ndarray, cols: int
) -> tuple[np.ndarray, np.ndarray]:
    """The (n, 6) features and the (n,) visibility from the row profiles.

    Parameters
    ----------
    left, right, moment
        The output of :func:`row_profiles`.
    edges
        ``2 n + 1`` half-segment row edges, bottom first (see
        :func:`pipetrack.vision.geometry.half_segment_edges`).
    cols
        Picture width in pixels.

    Returns
    -------
    tuple of numpy.ndarray
        ``(features, visible)``: float64 (n, 6) in FIS order x1..x6, in
        [0, 1], row 0 = the bottom segment; bool (n,).
    """
    return matrix_features(np.stack([left, right, moment], axis=1), edges, cols)


def matrix_features(
    profiles: np.ndarray, edges: np.ndarray, cols: int
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`segment_features` from the (H, 3) columns of :func:`profile_matrix`.

    Parameters
    ----------
    profiles
        float64 (H, 3): left, right, moment per row.
    edges, cols
        As for :func:`segment_features`.

    Returns
    -------
    tuple of numpy.ndarray
        As :func:`segment_features`.
    """
    n = (edges.size - 1) // 2
    # Cumulative sums over rows, one leading zero: sums over [top, bottom).
    # (One accumulation down the three columns: each column's running sums
    # are the same additions, in the same order, as its own cumsum.)
    prof = np.zeros((profiles.shape[0] + 1, 3), np.float64)
    profiles.cumsum(axis=0, out=prof[1:])
    # The 2 n + 1 edges' sums and the few values per half segment in plain
    # floats: the same operations, in the same order, as NumPy would do on
    # arrays of ten (the per-call cost of NumPy dominated here).
    cum_left, cum_right, cum_moment = prof[edges].T.tolist()
    bounds: list[int] = edges.tolist()
    half_cols = cols / 2.0
    halves = []  # per half j (rows [e[j+1], e[j])): left, right fractions, position
    for j in range(2 * n):
        s_left = cum_left[j] - cum_left[j + 1]
        s_right = cum_right[j] - cum_right[j + 1]
        half_px = max(float(bounds[j] - bounds[j + 1]) * half_cols, 1.0)
        count = s_left + s_right
        position = (cum_moment[j] - cum_moment[j + 1]) / (max(count, 1e-12) * cols)
        halves.append((s_left / half_px, s_right / half_px, position if count > 0 else None))
    rows_out = []
    seen = []
    for k in range(n):
        # half 2k is segment k's lower half, 2k + 1 its upper half
        low_l, low_r, pos_low = halves[2 * k]
        up_l, up_r, pos_up = halves[2 * k + 1]
        x5 = pos_up if pos_up is not None else (pos_low if pos_low is not None else 0.5)
        x6 = pos_low if pos_low is not None else (pos_up if pos_up is not None else 0.5)
        rows_out.append([_clip01(v) for v in (up_l, up_r, low_l, low_r, x5, x6)])
        seen.append(pos_up is not None or pos_low is not None)
    features = np.array(rows_out, dtype=np.float64).reshape(n, 6)
    visible = np.array(seen, dtype=bool)
    return features, visible


def _clip01(v: float) -> float:
    """``np.clip(v, 0.0, 1.0)`` for one float (NaN and -0.0 kept, as NumPy keeps them)."""
    if v < 0.0:
        return 0.0
    return 1.0 if v > 1.0 else v


@dataclass(frozen=True)
class Axis:
    """The pipe axis fitted to the kept region, in picture pixels.

    Attributes
    ----------
    near, far
        ``(row, col)`` end points at pixel-centre coordinates: ``near`` is the
        lower end in the image (nearer the vehicle).
    direction_deg
        0 = straight up, positive = leaning to the right at the top.
    """

    near: tuple[float, float]
    far: tuple[float, float]
    direction_deg: float


def _weighted_line(
    weights: np.ndarray, moments: np.ndarray
) -> tuple[float, float, int, int] | None:
    """Fit ``centre = a + b * index`` through index-wise centres, weighted by counts."""
    idx = np.flatnonzero(weights)
    if idx.size == 0:
        return None
    w = weights[idx]
    x = idx.astype(np.float64)
    # sums of w, w x, w c, w x x, w x c with c = moment / w - 0.5 (pixel centres)
    sw = float(w.sum())
    sx = float(w @ x)
    sc = float(moments[idx].sum()) - 0.5 * sw
    sxx = float(w @ (x * x))
    sxc = float(x @ moments[idx]) - 0.5 * sx
    return (*_line_of_sums(sw, sx, sc, sxx, sxc), int(idx[0]), int(idx[-1]))


def _line_of_sums(sw: float, sx: float, sc: float, sxx: float, sxc: float) -> tuple[float, float]:
    """Intercept and slope of the weighted least-squares line from its five sums."""
    var = sxx - sx * sx / sw
    b = 0.0 if var <= 1e-9 * max(sxx, 1.0) else (sxc - sx * sc / sw) / var
    return (sc - b * sx) / sw, b


@lru_cache(maxsize=8)
def _indices(n: int) -> np.ndarray:
    """float64 (2, n): the indices 0..n-1 and their squares (read-only)."""
    i = np.arange(n, dtype=np.float64)
    out = np.stack([i, i * i])
    out.setflags(write=False)
    return out


def _weighted_line_exact(
    weights: np.ndarray, moments: np.ndarray
) -> tuple[float, float, int, int] | None:
    """:func:`_weighted_line` of a mask's profiles, summed over every index.

    The counts are integers and the moments half-integers, so every sum and
    product is exact in float64 (up to the size :func:`fit_axis_of_profiles`
    checks) and the indices without pixels, which add exact zeros, need not
    be gathered out first: the same values, in fewer operations.
    """
    idx = weights.nonzero()[0]  # (np.flatnonzero of a 1-D array, without its wrappers)
    if idx.size == 0:
        return None
    x, xx = _indices(weights.size)
    sw = float(weights.sum())
    sx = float(weights @ x)
    sc = float(moments.sum()) - 0.5 * sw
    sxx = float(weights @ xx)
    sxc = float(x @ moments) - 0.5 * sx
    return (*_line_of_sums(sw, sx, sc, sxx, sxc), int(idx[0]), int(idx[-1]))


def fit_axis_of_profiles(kept: np.ndarray, profiles: np.ndarray) -> Axis | None:
    """:func:`fit_axis` from the (H, 3) :func:`profile_matrix` of ``kept``.

    Parameters
    ----------
    kept
        uint8 (H, W) 0/1 mask of the kept region.
    profiles
        Its :func:`profile_matrix`.

    Returns
    -------
    Axis or None
        The same as ``fit_axis(kept, left + right, moment)``.
    """
    rows, cols = kept.shape
    counts = profiles[:, 0] + profiles[:, 1]
    # Up to 4096 pixels a side the moments are exact half-integers (the
    # float32 product of profile_matrix) and every sum of the fit stays far
    # below 2**53, so it is exact in float64 in any order.
    exact = max(rows, cols) <= 4096
    return _fit_axis(kept, counts, profiles[:, 2], exact=exact)


def fit_axis(kept: np.ndarray, row_counts: np.ndarray, row_moments: np.ndarray) -> Axis | None:
    """Fit the pipe's axis and find its near and far end points.

    The axis is a least-squares line through the centres of the region's rows
    (weighted by their pixel counts), or through the centres of its columns
    when the region is wider than tall (its mean run per row exceeds the
    number of rows it covers). The ends are where that line meets the
    region's first and last rows (columns), clipped into the picture.

    Parameters
    ----------
    kept
        uint8 (H, W) 0/1 mask of the kept region.
    row_counts, row_moments
        Pipe pixels per row and the sum of ``col + 0.5`` per row.

    Returns
    -------
    Axis or None
        ``None`` when the region is empty.
    """
    return _fit_axis(kept, row_counts, row_moments, exact=False)


def _fit_axis(
    kept: np.ndarray, row_counts: np.ndarray, row_moments: np.ndarray, *, exact: bool
) -> Axis | None:
    """:func:`fit_axis`; ``exact``: the row fit by :func:`_weighted_line_exact`."""
    rows, cols = kept.shape
    fit = (_weighted_line_exact if exact else _weighted_line)(row_counts, row_moments)
    if fit is None:
        return None
    a, b, first, last = fit
    n_rows = last - first + 1
    mean_run = float(row_counts.sum()) / n_rows
    if mean_run <= n_rows:
        near = (float(last), min(max(a + b * last, 0.0), cols - 1.0))
        far = (float(first), min(max(a + b * first, 0.0), cols - 1.0))
    else:
        prof = _col_weights(rows).astype(np.float64) @ kept.astype(np.float64)
        cfit = _weighted_line(prof[0], prof[1])
        assert cfit is not None  # the region is not empty
        ca, cb, c_first, c_last = cfit
        p1 = (min(max(ca + cb * c_first, 0.0), rows - 1.0), float(c_first))
        p2 = (min(max(ca + cb * c_last, 0.0), rows - 1.0), float(c_last))
        near, far = (p1, p2) if p1[0] >= p2[0] else (p2, p1)
    d_row, d_col = near[0] - far[0], far[1] - near[1]
    direction = math.degrees(math.atan2(d_col, d_row)) if (d_row or d_col) else 0.0
    return Axis(near, far, direction)

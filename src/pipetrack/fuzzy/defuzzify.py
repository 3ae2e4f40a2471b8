"""Defuzzification: exact clip-level tables for centroids, and grid defuzzifiers.

The output grid
---------------
Each Mamdani output is sampled on ``resolution`` evenly spaced points of its
range plus the characteristic points of its terms (feet, shoulders, centres;
both one-sided limits where a term jumps). Between grid points each output
term is taken as linear. Piecewise-linear terms (``trimf``, ``trapmf``,
``linsmf``, ``linzmf``, ``pwlmf``) are therefore represented exactly and
smooth ones to O(h^2).

Centroid with min implication: clip-level tables
------------------------------------------------
With min implication, rule outputs are *clipped* term shapes
``min(w, g(y))``. For a piecewise-linear ``g`` the area
``F(w) = integral of min(w, g)`` and first moment
``G(w) = integral of y min(w, g)`` are piecewise polynomials in ``w``
(quadratic and cubic) whose breakpoints are the grid values of ``g``.
:func:`clip_table` computes those polynomials once per system, exactly, so
the clipping itself introduces no discretisation error at all.

With max aggregation the aggregated set is ``max_k min(w_k, g_k)``. Sorting
the clip levels ``w(1) >= w(2) >= ... >= w(K)`` (and ``w(K+1) = 0``), its
level set at height ``t`` in ``[w(j+1), w(j))`` is the union of the level
sets of the top ``j`` terms, i.e. the level set of ``g_{A_j} = max over the
top j terms``. Hence::

    area   = sum_j  F_{A_j}(w(j)) - F_{A_j}(w(j+1))
    moment = sum_j  G_{A_j}(w(j)) - G_{A_j}(w(j+1))

with one table per subset ``A`` of the output's terms (2^K - 1 of them,
built for K up to :data:`MAX_UNION_TERMS`), so one sample costs 2K - 1 table
look-ups instead of an integral over a grid. With sum aggregation the area
is the plain sum of each rule's ``F_k(w_r)``; with product implication and
sum aggregation it is ``sum_r w_r F_k(1)``. Every other combination (product
implication with max aggregation, probabilistic-OR aggregation, and the
bisector / mean, smallest and largest of maximum) is computed on the grid
on the grid (the set is taken as linear between grid points, so its area and
moment are exact for that shape); those are :func:`grid_defuzzify`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt

__all__ = [
    "MAX_UNION_TERMS",
    "ClipTable",
    "FastTables",
    "StackedTables",
    "clip_table",
    "diff_table",
    "diff_tables",
    "fast_tables",
    "flush",
    "grid_defuzzify",
    "moment_weights",
    "stack_tables",
    "trapezoid_weights",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

MAX_UNION_TERMS = 6
"""Largest number of output sets for which the exact union tables are built."""

_FLAT = 1e-12


@dataclass(frozen=True)
class ClipTable:
    """``F(w)`` and ``G(w)`` of one piecewise-linear shape, as polynomials in ``w``.

    Attributes
    ----------
    b
        Breakpoints, increasing, from 0 to 1 (shape (P + 1,)).
    coef
        Shape (P + 1, 7): for ``w`` in ``[b[k], b[k+1]]`` and ``u = w - b[k]``,
        ``F = c0 + u (c1 + u c2)`` and ``G = c3 + u (c4 + u (c5 + u c6))``.
        The last row holds ``F(1)``, ``G(1)``.
    area, moment
        ``F(1)`` and ``G(1)``: the unclipped shape's area and first moment.
    """

    b: FloatArray
    coef: FloatArray
    area: float
    moment: float

    def __call__(self, w: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Area and first moment of ``min(w, g)`` for each clip level ``w`` in [0, 1].

        Parameters
        ----------
        w
            Clip levels.

        Returns
        -------
        tuple of numpy.ndarray
            ``F(w)`` and ``G(w)``.
        """
        wa = np.asarray(w, dtype=np.float64)
        k = np.searchsorted(self.b, wa, side="right") - 1
        np.clip(k, 0, self.b.size - 1, out=k)
        return _poly(self.coef, k, wa - self.b[k])


def _poly(coef: FloatArray, k: IntArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
    row = coef.take(k, axis=0)
    F = row[..., 0] + u * (row[..., 1] + u * row[..., 2])
    G = row[..., 3] + u * (row[..., 4] + u * (row[..., 5] + u * row[..., 6]))
    return F, G


@dataclass(frozen=True)
class _Segments:
    """The shape's segments of positive width: each a linear piece from ``lo`` to ``hi``."""

    h: FloatArray  # width
    lo: FloatArray  # lower value (both the mean when flat)
    hi: FloatArray  # higher value
    d: FloatArray  # hi - lo (0 when flat)
    e: FloatArray  # y at the low end
    sgn: FloatArray  # +1 rising, -1 falling
    ybar: FloatArray  # midpoint
    area: FloatArray  # area under the whole segment
    moment: FloatArray  # its first moment


def _segments(y: FloatArray, g: FloatArray) -> _Segments:
    """Split the piecewise-linear shape through ``(y, g)`` into its segments."""
    h = np.diff(y)
    left = np.flatnonzero(h > 0)  # the left end of each segment of positive width
    right = left + 1
    h = h.take(left)
    gl = g.take(left)
    gr = g.take(right)
    yl = y.take(left)
    yr = y.take(right)
    lo = np.minimum(gl, gr)
    hi = np.maximum(gl, gr)
    d = hi - lo
    flat = d <= _FLAT
    mid = 0.5 * (lo + hi)
    lo = np.where(flat, mid, lo)
    hi = np.where(flat, mid, hi)
    d = np.where(flat, 0.0, d)
    inc = gr >= gl
    e = np.where(inc, yl, yr)  # y at the low end of the segment
    sgn = np.where(inc, 1.0, -1.0)
    ybar = 0.5 * (yl + yr)
    seg_area = h * mid
    seg_mom = hi * h * ybar - 0.5 * e * h * d - sgn * h * h * d / 6.0
    return _Segments(h, lo, hi, d, e, sgn, ybar, seg_area, seg_mom)


def clip_table(y: FloatArray, g: FloatArray) -> ClipTable:
    """Exact clip-level table of the piecewise-linear shape through ``(y, g)``.

    Parameters
    ----------
    y
        Grid, non-decreasing (repeated points encode jumps).
    g
        Values in [0, 1] at the grid points.

    Returns
    -------
    ClipTable
        The table.
    """
    y = np.asarray(y, dtype=np.float64)
    g = np.clip(np.asarray(g, dtype=np.float64), 0.0, 1.0)
    sg = _segments(y, g)
    b = np.unique(np.concatenate(([0.0, 1.0], sg.lo, sg.hi)))
    P = b.size - 1
    i_lo = np.searchsorted(b, sg.lo)
    i_hi = np.searchsorted(b, sg.hi)

    # segments entirely above the clip level (w <= lo): interval k < i_lo
    def suffix(weights: FloatArray) -> FloatArray:
        cnt = np.bincount(i_lo, weights=weights, minlength=P + 1)
        s = np.cumsum(cnt[::-1])[::-1]
        out = np.zeros(P + 1)
        out[:P] = s[1:]
        return out

    # segments entirely below the clip level (w >= hi): interval k >= i_hi
    def prefix(weights: FloatArray) -> FloatArray:
        return np.cumsum(np.bincount(i_hi, weights=weights, minlength=P + 1))

    HL = suffix(sg.h)
    HYL = suffix(sg.h * sg.ybar)
    AU = prefix(sg.area)
    GU = prefix(sg.moment)
    acc = _crossed(sg, b, i_lo, i_hi)
    acc[:, 0] += b * HL + AU
    acc[:, 1] += HL
    acc[:, 3] += b * HYL + GU
    acc[:, 4] += HYL
    area = float(sg.area.sum())
    moment = float(sg.moment.sum())
    acc[P] = (area, 0.0, 0.0, moment, 0.0, 0.0, 0.0)
    return ClipTable(b=b, coef=acc, area=area, moment=moment)


def _crossed(sg: _Segments, b: FloatArray, i_lo: IntArray, i_hi: IntArray) -> FloatArray:
    """Polynomial coefficients, per level interval, of the segments the clip level crosses."""
    P = b.size - 1
    cnt_w = i_hi - i_lo
    total = int(cnt_w.sum())
    seg = np.repeat(np.arange(sg.h.size), cnt_w)
    start = np.repeat(np.cumsum(cnt_w) - cnt_w, cnt_w)
    k = i_lo.take(seg) + (np.arange(total) - start)
    hs = sg.h.take(seg)
    ds = sg.d.take(seg)
    es = sg.e.take(seg)
    ss = sg.sgn.take(seg)
    ybs = sg.ybar.take(seg)
    bk = b.take(k)
    v0 = bk - sg.lo.take(seg)
    inv = 1.0 / ds
    r = hs * inv
    q = v0 * inv
    acc = np.zeros((P + 1, 7))

    def add(col: int, values: FloatArray) -> None:
        acc[:, col] += np.bincount(k, weights=values, minlength=P + 1)

    add(0, bk * hs - 0.5 * hs * v0 * q)
    add(1, hs * (1.0 - q))
    add(2, -0.5 * r)
    add(3, bk * hs * ybs - 0.5 * es * hs * v0 * q - ss * hs * hs * v0 * q * q / 6.0)
    add(4, hs * ybs - es * hs * q - 0.5 * ss * hs * hs * q * q)
    add(5, -0.5 * es * r - 0.5 * ss * hs * r * q)
    add(6, -ss * hs * r * inv / 6.0)
    return acc


def diff_table(big: ClipTable, small: ClipTable) -> ClipTable:
    """The table of ``F_big - F_small`` (and ``G_big - G_small``).

    Used for max aggregation: the area added by one more term at a level is
    ``F_{A + k}(w) - F_A(w)``. The result's breakpoints are the union of both.

    Parameters
    ----------
    big, small
        Tables of two shapes.

    Returns
    -------
    ClipTable
        The difference table.
    """
    return diff_tables([(big, small)])[0]


def diff_tables(pairs: Sequence[tuple[ClipTable, ClipTable]]) -> list[ClipTable]:
    """:func:`diff_table` of each ``(big, small)`` pair, re-centred in one pass.

    Parameters
    ----------
    pairs
        The pairs of tables.

    Returns
    -------
    list of ClipTable
        One difference table per pair.
    """
    bs = [np.union1d(big.b, small.b) for big, small in pairs]
    ends = np.cumsum([b.size for b in bs])
    total = int(ends[-1]) if bs else 0
    # columns [0, total): each big table on its pair's breakpoints; then each small one
    c = np.empty((7, 2 * total))
    d = np.empty(2 * total)
    for (big, small), b, end in zip(pairs, bs, ends.tolist(), strict=True):
        for tab, at in ((big, end - b.size), (small, total + end - b.size)):
            k = np.searchsorted(tab.b, b, side="right") - 1
            np.maximum(k, 0, out=k)
            np.minimum(k, tab.b.size - 1, out=k)
            np.subtract(b, tab.b.take(k), out=d[at : at + b.size])
            c[:, at : at + b.size] = tab.coef.take(k, axis=0).T
    both = _recenter_columns(c, d)
    out = np.ascontiguousarray((both[:, :total] - both[:, total:]).T)
    return [
        ClipTable(
            b=b,
            coef=out[end - b.size : end],
            area=big.area - small.area,
            moment=big.moment - small.moment,
        )
        for (big, small), b, end in zip(pairs, bs, ends.tolist(), strict=True)
    ]


def _recenter_columns(c: FloatArray, d: FloatArray) -> FloatArray:
    """Coefficient columns ``c`` (7, n) of polynomials in ``u``, re-expanded about ``u = d``."""
    out = np.empty_like(c)
    out[0] = c[0] + d * (c[1] + d * c[2])
    out[1] = c[1] + 2.0 * d * c[2]
    out[2] = c[2]
    out[3] = c[3] + d * (c[4] + d * (c[5] + d * c[6]))
    out[4] = c[4] + d * (2.0 * c[5] + 3.0 * d * c[6])
    out[5] = c[5] + 3.0 * d * c[6]
    out[6] = c[6]
    return out


@dataclass(frozen=True)
class StackedTables:
    """Several :class:`ClipTable` in one array, looked up in one call.

    Table ``t`` occupies the key range ``[2t, 2t + 1]``, so a single
    ``searchsorted`` on ``w + 2t`` finds the interval in the right table.
    """

    keys: FloatArray
    b: FloatArray
    coef: FloatArray

    def __call__(self, w: FloatArray, t: IntArray) -> tuple[FloatArray, FloatArray]:
        """``F`` and ``G`` of table ``t[i]`` at level ``w[i]``.

        Parameters
        ----------
        w
            Clip levels in [0, 1].
        t
            Table indices, same shape.

        Returns
        -------
        tuple of numpy.ndarray
            Areas and first moments.
        """
        k = np.searchsorted(self.keys, w + 2.0 * t, side="right") - 1
        return _poly(self.coef, k, w - self.b[k])


def stack_tables(tables: Sequence[ClipTable]) -> StackedTables:
    """Concatenate tables for :class:`StackedTables`.

    Parameters
    ----------
    tables
        The tables, in table-index order.

    Returns
    -------
    StackedTables
        The stack.
    """
    keys = np.concatenate([t.b + 2.0 * i for i, t in enumerate(tables)])
    b = np.concatenate([t.b for t in tables])
    coef = np.concatenate([t.coef for t in tables])
    return StackedTables(keys=keys, b=b, coef=coef)


_MB = 8  # sub-buckets per octave: 2**_MB
_ESPAN = 64  # octaves resolved below 0.5 and below 1 (values under 2**-64 count as 0)
_SHIFT = 52 - _MB
_ZHALF = int(np.array(0.5).view(np.int64)) >> _SHIFT
_ZLO = _ZHALF - _ESPAN * (1 << _MB)
_NB = 2 * _ESPAN * (1 << _MB) + 1
_TINY = 2.0**-_ESPAN
_INDEX_AT = 4096  # levels in one look-up from which FastTables writes out its bucket index


def _bucket(c: FloatArray) -> npt.NDArray[np.int64]:
    """Monotone bucket of each level in [0, 1]: logarithmic towards 0 and towards 1."""
    high = c >= 0.5
    v = np.where(high, 1.0 - c, c)
    z = v.view(np.int64) >> _SHIFT
    z = np.where(high, 2 * _ZHALF - z, z) - _ZLO
    np.maximum(z, 0, out=z)
    np.minimum(z, _NB - 1, out=z)
    return z


@dataclass(frozen=True)
class FastTables:
    """Several :class:`ClipTable`, looked up without a binary search.

    The breakpoints of all tables are concatenated. A level's bucket (from its
    float bits: 256 buckets per octave, mirrored about 0.5 so that both ends
    of [0, 1] are resolved logarithmically) gives the first candidate
    interval; at most ``steps`` comparisons with the next breakpoints finish
    the search. The result is the same interval a binary search would find,
    so the table stays exact. Levels under ``2**-64`` are looked up as 0
    (the tables are built with shapes flushed to 0 below that level).

    The bucket index :attr:`start` (``n_tables * 32769`` entries, 3 MB for 12
    tables) is a step function kept as runs: ``run_value[r]`` on the buckets
    before ``run_end[r]``. It is written out on the first look-up of at least
    :data:`_INDEX_AT` levels; smaller batches (a tuning candidate scores a
    few hundred) find the same first candidate in the runs by a binary
    search, so both give the same interval and the same bits.
    """

    run_value: npt.NDArray[np.int64]  # first candidate interval of each run of buckets
    run_end: npt.NDArray[np.int64]  # global bucket position where each run ends
    b: FloatArray  # concatenated breakpoints
    bnext: FloatArray  # next breakpoint within the same table (inf at a table's end)
    coef: FloatArray  # concatenated coefficient rows
    steps: int

    def __call__(self, w: FloatArray, t: npt.NDArray[np.int64]) -> tuple[FloatArray, FloatArray]:
        """``F`` and ``G`` of table ``t[i]`` at level ``w[i]``.

        Parameters
        ----------
        w
            Levels in [0, 1] (any shape).
        t
            Table indices, same shape.

        Returns
        -------
        tuple of numpy.ndarray
            Areas and first moments, shape of ``w``.
        """
        wa = np.where(w < _TINY, 0.0, w)
        key = _bucket(wa)
        key += t * _NB
        if key.size >= _INDEX_AT or "start" in self.__dict__:
            k = self.start.take(key)
        else:
            k = self.run_value.take(np.searchsorted(self.run_end, key, side="right"))
        for step in range(self.steps):
            more = wa >= self.bnext.take(k)
            if step >= 1 and not more.any():
                break
            k += more
        return _poly(self.coef, k, wa - self.b.take(k))

    @cached_property
    def start(self) -> npt.NDArray[np.int64]:
        """First candidate interval of every bucket, shape (n_tables * 32769,)."""
        return np.repeat(self.run_value, np.diff(self.run_end, prepend=0))


def fast_tables(tables: Sequence[ClipTable]) -> FastTables:
    """Index tables for :class:`FastTables`.

    Parameters
    ----------
    tables
        Tables built by :func:`clip_table` from shapes flushed below
        ``2**-64`` (see :func:`flush`).

    Returns
    -------
    FastTables
        The index.
    """
    sizes = np.array([tab.b.size for tab in tables], dtype=np.int64)
    last = np.cumsum(sizes) - 1  # position of each table's last breakpoint
    offset = last + 1 - sizes  # and of its first
    b = np.concatenate([tab.b for tab in tables])
    keys = _bucket(b)  # non-decreasing within a table, as its b is increasing
    table = np.repeat(np.arange(sizes.size, dtype=np.int64), sizes)
    # the first candidate interval of bucket z is max(#{keys < z} - 1, 0): a step
    # function of z, constant on (keys[c - 1], keys[c]], kept as runs; table t's
    # buckets are t * _NB + z
    run_end = np.insert(keys + 1, last + 1, _NB) + np.repeat(
        np.arange(sizes.size, dtype=np.int64) * _NB, sizes + 1
    )
    local = np.arange(b.size + sizes.size, dtype=np.int64) - np.repeat(
        offset + np.arange(sizes.size), sizes + 1
    )
    run_value = np.maximum(local - 1, 0) + np.repeat(offset, sizes + 1)
    # the most breakpoints in one bucket of one table: the longest run of equal keys
    tkey = keys + table * _NB
    change = np.flatnonzero(tkey[1:] != tkey[:-1])
    steps = int(np.diff(change, prepend=-1, append=b.size - 1).max())
    bnext = np.empty_like(b)
    bnext[:-1] = b[1:]
    bnext[last] = np.inf
    return FastTables(
        run_value=run_value,
        run_end=run_end,
        b=b,
        bnext=bnext,
        coef=np.concatenate([tab.coef for tab in tables]),
        steps=steps,
    )


def flush(g: FloatArray) -> FloatArray:
    """Shape values with everything below ``2**-64`` set to 0 (for :class:`FastTables`).

    Parameters
    ----------
    g
        Values in [0, 1].

    Returns
    -------
    numpy.ndarray
        The flushed copy.
    """
    return np.where(g < _TINY, 0.0, g)


def trapezoid_weights(y: FloatArray) -> FloatArray:
    """Weights ``w`` with ``sum(w * f) ==`` the trapezoidal integral of ``f`` on ``y``.

    Parameters
    ----------
    y
        Non-decreasing grid.

    Returns
    -------
    numpy.ndarray
        The weights, shape of ``y``.
    """
    h = np.diff(y)
    w = np.zeros_like(y)
    w[:-1] += 0.5 * h
    w[1:] += 0.5 * h
    return w


def moment_weights(y: FloatArray) -> FloatArray:
    """Weights ``w`` with ``sum(w * f)`` = the first moment of the linear interpolant of ``f``.

    Parameters
    ----------
    y
        Non-decreasing grid.

    Returns
    -------
    numpy.ndarray
        The weights, shape of ``y``.
    """
    h = np.diff(y)
    w = np.zeros_like(y)
    w[:-1] += h / 6.0 * (2.0 * y[:-1] + y[1:])
    w[1:] += h / 6.0 * (y[:-1] + 2.0 * y[1:])
    return w


def grid_defuzzify(
    agg: FloatArray, y: FloatArray, wts: FloatArray, method: str
) -> tuple[FloatArray, FloatArray]:
    """Defuzzify aggregated sets sampled on a grid.

    Parameters
    ----------
    agg
        Shape (n, m): the aggregated set of each sample on the grid ``y``.
    y
        Grid, shape (m,).
    wts
        :func:`trapezoid_weights` of ``y``.
    method
        ``"centroid"`` (exact moments of the piecewise-linear set through
        the grid values), ``"bisector"`` (the point
        splitting the trapezoidal area in half, linear within a cell),
        ``"mom"`` (measure-weighted mean of the grid points at the maximum),
        ``"som"`` / ``"lom"`` (smallest / largest grid point at the maximum).

    Returns
    -------
    crisp
        Shape (n,); NaN where the set is empty.
    area
        Shape (n,): the set's area (> 0 means some rule fired).
    """
    area = agg @ wts
    ok = area > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        if method == "centroid":
            crisp = (agg @ moment_weights(y)) / area
        elif method == "bisector":
            cells = 0.5 * (agg[:, 1:] + agg[:, :-1]) * np.diff(y)
            cum = np.cumsum(cells, axis=1)
            half = 0.5 * area
            j = np.minimum((cum < half[:, None]).sum(axis=1), cells.shape[1] - 1)
            rows = np.arange(agg.shape[0])
            before = np.where(j > 0, cum[rows, np.maximum(j - 1, 0)], 0.0)
            cell = cells[rows, j]
            frac = np.where(cell > 0, (half - before) / np.where(cell > 0, cell, 1.0), 0.0)
            crisp = y[j] + np.clip(frac, 0.0, 1.0) * (y[j + 1] - y[j])
        else:
            top = agg.max(axis=1)
            on = agg >= top[:, None] * (1.0 - 1e-12)
            if method == "som":
                crisp = y[np.argmax(on, axis=1)]
            elif method == "lom":
                crisp = y[y.size - 1 - np.argmax(on[:, ::-1], axis=1)]
            else:  # mom
                onw = on * np.where(wts > 0, wts, 1.0)
                crisp = (onw @ y) / onw.sum(axis=1)
            ok = ok & (top > 0)
    crisp = np.where(ok, crisp, np.nan)
    return np.asarray(crisp, dtype=np.float64), np.where(ok, area, 0.0)

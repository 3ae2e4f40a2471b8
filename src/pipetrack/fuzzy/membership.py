"""Membership functions with MATLAB's names, parameter order and semantics.

Every function here is analytic and vectorised: ``x`` is any array and each
parameter is a float or an array that broadcasts against ``x`` (the engine
evaluates all terms of one kind in a single call that way). Each function
also has a pure-Python scalar twin in :data:`SCALAR` with the same formula;
the engine uses the twins for very small batches, where NumPy's per-call
overhead would dominate, and the tests check that the two agree.

The definitions follow the MATLAB Fuzzy Logic Toolbox reference pages
(``gaussmf``, ``gauss2mf``, ``gbellmf``, ``sigmf``, ``dsigmf``, ``psigmf``,
``smf``, ``zmf``, ``pimf``, ``trimf``, ``trapmf``, ``linsmf``, ``linzmf``):

==========  =================  ===========================================
name        params             membership
==========  =================  ===========================================
gaussmf     ``[sigma c]``      ``exp(-(x - c)^2 / (2 sigma^2))``
gauss2mf    ``[s1 c1 s2 c2]``  left Gaussian below ``c1``, right one above
                               ``c2``, 1 between (product where they overlap)
gbellmf     ``[a b c]``        ``1 / (1 + |(x - c) / a|^(2 b))``
sigmf       ``[a c]``          ``1 / (1 + exp(-a (x - c)))``
dsigmf      ``[a1 c1 a2 c2]``  ``|sigmf(a1, c1) - sigmf(a2, c2)|``
psigmf      ``[a1 c1 a2 c2]``  ``sigmf(a1, c1) * sigmf(a2, c2)``
smf         ``[a b]``          spline S-curve from 0 at ``a`` to 1 at ``b``
zmf         ``[a b]``          spline Z-curve from 1 at ``a`` to 0 at ``b``
pimf        ``[a b c d]``      ``smf(a, b) * zmf(c, d)``
trimf       ``[a b c]``        triangle with feet ``a``, ``c`` and peak ``b``
trapmf      ``[a b c d]``      ``max(min((x-a)/(b-a), 1, (d-x)/(d-c)), 0)``
linsmf      ``[a b]``          0 below ``a``, linear to 1 at ``b``
linzmf      ``[a b]``          1 below ``a``, linear to 0 at ``b``
constant    ``[c]``            Sugeno output: the value ``c``
linear      ``[p1 .. pn c]``   Sugeno output: ``p . x + c`` over the inputs
pwlmf       ``[x1 y1 x2 y2..]``  pipetrack extension: piecewise linear
                               through the points, constant beyond them
                               (FCL point lists, FuzzyLite ``Discrete``)
==========  =================  ===========================================

Degenerate shoulders follow MATLAB's code: ``smf``/``zmf``/``linsmf``/
``linzmf`` with ``a == b`` are steps at ``a`` (value 1 at ``x == a`` for the
S-shapes, 1 at ``x == a`` for the Z-shapes too), ``trimf`` with ``a == b`` is
1 at ``b`` and 0 left of it, ``trapmf`` with ``a == b`` is 1 from ``a`` on.
pipetrack is stricter than MATLAB in one place: MATLAB reads ``smf``/``zmf``
with ``a > b`` as a step at ``(a + b) / 2``; pipetrack rejects it, because a
tuner that crosses the shoulders should hear about it.

The paper's Eq. (6) writes the pi-shaped function with two parameters
``(b, c)``: centre ``b`` and half-width ``c``, as the S-function ``S(x; b - c,
b)`` rising and ``1 - S(x; b, b + c)`` falling. In MATLAB's four-parameter
form that is ``pimf`` with ``[a b c d] = [b - c, b, b, b + c]``; MATLAB's form
is more general (a flat top from ``b`` to ``c``), so pipetrack uses it.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pipetrack.errors import FuzzyError

__all__ = [
    "INPUT_MFS",
    "MF_NAMES",
    "MONOTONIC_MFS",
    "SCALAR",
    "SUGENO_MFS",
    "VECTOR",
    "breakpoints",
    "dsigmf",
    "evaluate",
    "gauss2mf",
    "gaussmf",
    "gbellmf",
    "linsmf",
    "linzmf",
    "pimf",
    "psigmf",
    "pwlmf",
    "sigmf",
    "smf",
    "trapmf",
    "trimf",
    "tsukamoto",
    "validate",
    "zmf",
]

FloatArray = npt.NDArray[np.float64]
ArrayLike = npt.ArrayLike
Param = float | FloatArray


# ---------------------------------------------------------------------------
# vectorised definitions


def _sig(x: ArrayLike, a: Param, c: Param) -> FloatArray:
    # 1 / (1 + exp(-z)) == (1 + tanh(z / 2)) / 2, without overflow warnings.
    z = np.multiply(a, np.subtract(x, c))
    return np.asarray(0.5 * (1.0 + np.tanh(0.5 * z)), dtype=np.float64)


def gaussmf(x: ArrayLike, sigma: Param, c: Param) -> FloatArray:
    """Gaussian, MATLAB ``gaussmf(x, [sigma c])``; paper Eq. (5).

    Parameters
    ----------
    x
        Points to evaluate.
    sigma
        Standard deviation, > 0.
    c
        Centre.

    Returns
    -------
    numpy.ndarray
        Memberships, shape of ``x`` broadcast with the parameters.
    """
    t = np.divide(np.subtract(x, c), sigma)
    return np.asarray(np.exp(-0.5 * t * t), dtype=np.float64)


def gauss2mf(x: ArrayLike, sigma1: Param, c1: Param, sigma2: Param, c2: Param) -> FloatArray:
    """Two-sided Gaussian, MATLAB ``gauss2mf(x, [sigma1 c1 sigma2 c2])``.

    Parameters
    ----------
    x
        Points to evaluate.
    sigma1, c1
        Left Gaussian, applied where ``x < c1``.
    sigma2, c2
        Right Gaussian, applied where ``x > c2``.

    Returns
    -------
    numpy.ndarray
        Memberships (at most 1; below 1 everywhere when ``c1 > c2``).
    """
    xa = np.asarray(x, dtype=np.float64)
    t1 = np.divide(np.minimum(xa - c1, 0.0), sigma1)
    t2 = np.divide(np.maximum(xa - c2, 0.0), sigma2)
    return np.asarray(np.exp(-0.5 * (t1 * t1 + t2 * t2)), dtype=np.float64)


def gbellmf(x: ArrayLike, a: Param, b: Param, c: Param) -> FloatArray:
    """Generalised bell, MATLAB ``gbellmf(x, [a b c])``.

    Parameters
    ----------
    x
        Points to evaluate.
    a
        Half-width (nonzero; its sign does not matter).
    b
        Slope exponent, > 0.
    c
        Centre.

    Returns
    -------
    numpy.ndarray
        Memberships.
    """
    t = np.abs(np.divide(np.subtract(x, c), a))
    with np.errstate(over="ignore"):
        p = np.power(t, np.multiply(2.0, b))
    return np.asarray(1.0 / (1.0 + p), dtype=np.float64)


def sigmf(x: ArrayLike, a: Param, c: Param) -> FloatArray:
    """Sigmoid, MATLAB ``sigmf(x, [a c])``.

    Parameters
    ----------
    x
        Points to evaluate.
    a
        Slope (negative opens to the left).
    c
        Crossover point (membership 0.5).

    Returns
    -------
    numpy.ndarray
        Memberships.
    """
    return _sig(x, a, c)


def dsigmf(x: ArrayLike, a1: Param, c1: Param, a2: Param, c2: Param) -> FloatArray:
    """Difference of two sigmoids, MATLAB ``dsigmf(x, [a1 c1 a2 c2])``.

    Parameters
    ----------
    x
        Points to evaluate.
    a1, c1
        First sigmoid.
    a2, c2
        Second sigmoid.

    Returns
    -------
    numpy.ndarray
        ``|sigmf(x, [a1 c1]) - sigmf(x, [a2 c2])|``.
    """
    return np.asarray(np.abs(_sig(x, a1, c1) - _sig(x, a2, c2)), dtype=np.float64)


def psigmf(x: ArrayLike, a1: Param, c1: Param, a2: Param, c2: Param) -> FloatArray:
    """Product of two sigmoids, MATLAB ``psigmf(x, [a1 c1 a2 c2])``.

    Parameters
    ----------
    x
        Points to evaluate.
    a1, c1
        First sigmoid.
    a2, c2
        Second sigmoid.

    Returns
    -------
    numpy.ndarray
        ``sigmf(x, [a1 c1]) * sigmf(x, [a2 c2])``.
    """
    return np.asarray(_sig(x, a1, c1) * _sig(x, a2, c2), dtype=np.float64)


def smf(x: ArrayLike, a: Param, b: Param) -> FloatArray:
    """Spline S-curve, MATLAB ``smf(x, [a b])``; the paper's S-function, Eq. (7).

    Parameters
    ----------
    x
        Points to evaluate.
    a
        Foot (membership 0 at and below it).
    b
        Shoulder (membership 1 at and above it), ``b >= a``.

    Returns
    -------
    numpy.ndarray
        Memberships: ``2 ((x-a)/(b-a))^2`` up to the midpoint, then
        ``1 - 2 ((x-b)/(b-a))^2``.
    """
    xa = np.asarray(x, dtype=np.float64)
    aa = np.asarray(a, dtype=np.float64)
    ba = np.asarray(b, dtype=np.float64)
    w = np.where(ba > aa, ba - aa, 1.0)
    m = 0.5 * (aa + ba)
    t = (xa - aa) / w
    s = (xa - ba) / w
    y = np.where(xa <= m, 2.0 * t * t, 1.0 - 2.0 * s * s)
    y = np.where(xa <= aa, 0.0, y)
    return np.asarray(np.where(xa >= ba, 1.0, y), dtype=np.float64)


def zmf(x: ArrayLike, a: Param, b: Param) -> FloatArray:
    """Spline Z-curve, MATLAB ``zmf(x, [a b])``.

    Parameters
    ----------
    x
        Points to evaluate.
    a
        Shoulder (membership 1 at and below it).
    b
        Foot (membership 0 at and above it), ``b >= a``.

    Returns
    -------
    numpy.ndarray
        Memberships: ``1 - 2 ((x-a)/(b-a))^2`` up to the midpoint, then
        ``2 ((x-b)/(b-a))^2``.
    """
    xa = np.asarray(x, dtype=np.float64)
    aa = np.asarray(a, dtype=np.float64)
    ba = np.asarray(b, dtype=np.float64)
    w = np.where(ba > aa, ba - aa, 1.0)
    m = 0.5 * (aa + ba)
    t = (xa - aa) / w
    s = (xa - ba) / w
    y = np.where(xa <= m, 1.0 - 2.0 * t * t, 2.0 * s * s)
    y = np.where(xa >= ba, 0.0, y)
    return np.asarray(np.where(xa <= aa, 1.0, y), dtype=np.float64)


def pimf(x: ArrayLike, a: Param, b: Param, c: Param, d: Param) -> FloatArray:
    """Pi-shaped spline, MATLAB ``pimf(x, [a b c d])``; paper Eq. (6).

    Parameters
    ----------
    x
        Points to evaluate.
    a, b
        Left foot and shoulder (``a <= b``).
    c, d
        Right shoulder and foot (``c <= d``).

    Returns
    -------
    numpy.ndarray
        ``smf(x, [a b]) * zmf(x, [c d])``.
    """
    return np.asarray(smf(x, a, b) * zmf(x, c, d), dtype=np.float64)


def trimf(x: ArrayLike, a: Param, b: Param, c: Param) -> FloatArray:
    """Triangle, MATLAB ``trimf(x, [a b c])`` with ``a <= b <= c``.

    Parameters
    ----------
    x
        Points to evaluate.
    a, c
        Feet.
    b
        Peak.

    Returns
    -------
    numpy.ndarray
        Memberships.
    """
    xa = np.asarray(x, dtype=np.float64)
    aa = np.asarray(a, dtype=np.float64)
    ba = np.asarray(b, dtype=np.float64)
    ca = np.asarray(c, dtype=np.float64)
    left = (xa - aa) / np.where(ba > aa, ba - aa, 1.0)
    right = (ca - xa) / np.where(ca > ba, ca - ba, 1.0)
    y = np.where((xa > aa) & (xa < ba), left, 0.0)
    y = np.where((xa > ba) & (xa < ca), right, y)
    return np.asarray(np.where(xa == ba, 1.0, y), dtype=np.float64)


def trapmf(x: ArrayLike, a: Param, b: Param, c: Param, d: Param) -> FloatArray:
    """Trapezoid, MATLAB ``trapmf(x, [a b c d])`` with ``a <= b``, ``c <= d``.

    Parameters
    ----------
    x
        Points to evaluate.
    a, d
        Feet.
    b, c
        Shoulders; ``b > c`` gives a triangle lower than 1, as in MATLAB.

    Returns
    -------
    numpy.ndarray
        Memberships.
    """
    xa = np.asarray(x, dtype=np.float64)
    aa = np.asarray(a, dtype=np.float64)
    ba = np.asarray(b, dtype=np.float64)
    ca = np.asarray(c, dtype=np.float64)
    da = np.asarray(d, dtype=np.float64)
    y1 = np.where(
        xa >= ba, 1.0, np.where(xa < aa, 0.0, (xa - aa) / np.where(ba > aa, ba - aa, 1.0))
    )
    y2 = np.where(
        xa <= ca, 1.0, np.where(xa > da, 0.0, (da - xa) / np.where(da > ca, da - ca, 1.0))
    )
    return np.asarray(np.minimum(y1, y2), dtype=np.float64)


def linsmf(x: ArrayLike, a: Param, b: Param) -> FloatArray:
    """Linear S-shape, MATLAB ``linsmf(x, [a b])`` with ``a <= b``.

    Parameters
    ----------
    x
        Points to evaluate.
    a
        Foot (0 below it).
    b
        Shoulder (1 at and above it).

    Returns
    -------
    numpy.ndarray
        Memberships.
    """
    xa = np.asarray(x, dtype=np.float64)
    aa = np.asarray(a, dtype=np.float64)
    ba = np.asarray(b, dtype=np.float64)
    y = np.where(xa < aa, 0.0, (xa - aa) / np.where(ba > aa, ba - aa, 1.0))
    return np.asarray(np.where(xa >= ba, 1.0, y), dtype=np.float64)


def linzmf(x: ArrayLike, a: Param, b: Param) -> FloatArray:
    """Linear Z-shape, MATLAB ``linzmf(x, [a b])`` with ``a <= b``.

    Parameters
    ----------
    x
        Points to evaluate.
    a
        Shoulder (1 at and below it).
    b
        Foot (0 above it).

    Returns
    -------
    numpy.ndarray
        Memberships.
    """
    xa = np.asarray(x, dtype=np.float64)
    aa = np.asarray(a, dtype=np.float64)
    ba = np.asarray(b, dtype=np.float64)
    y = np.where(xa > ba, 0.0, (ba - xa) / np.where(ba > aa, ba - aa, 1.0))
    return np.asarray(np.where(xa <= aa, 1.0, y), dtype=np.float64)


def pwlmf(x: ArrayLike, points: Sequence[float]) -> FloatArray:
    """Piecewise-linear membership through ``(x1, y1), (x2, y2), ...``.

    Parameters
    ----------
    x
        Points to evaluate.
    points
        Flat sequence ``x1 y1 x2 y2 ...`` with non-decreasing x; beyond the
        first and last point the membership stays at ``y1`` and ``yn``. Where
        two points share an x (a jump), the later point's value holds at that
        x (right-continuous, like MATLAB's steps).

    Returns
    -------
    numpy.ndarray
        Memberships.
    """
    xs = np.asarray([float(v) for v in points[0::2]])
    ys = np.asarray([float(v) for v in points[1::2]])
    xa = np.asarray(x, dtype=np.float64)
    k = np.clip(np.searchsorted(xs, xa, side="right") - 1, 0, xs.size - 2)
    x0 = xs[k]
    x1 = xs[k + 1]
    t = np.clip((xa - x0) / np.where(x1 > x0, x1 - x0, 1.0), 0.0, 1.0)
    y = ys[k] + (ys[k + 1] - ys[k]) * t
    y = np.where(xa >= xs[-1], ys[-1], y)
    y = np.where(xa < xs[0], ys[0], y)
    return np.asarray(np.where(np.isnan(xa), np.nan, y), dtype=np.float64)


def cosinemf(x: ArrayLike, c: Param, w: Param) -> FloatArray:
    """Raised cosine, FuzzyLite ``Cosine center width`` (pyfuzzylite ``term.Cosine``).

    Parameters
    ----------
    x
        Points to evaluate.
    c
        Centre.
    w
        Width (> 0): the support is ``[c - w/2, c + w/2]``. jFuzzyLogic's
        ``COSINE t c`` is ``cosinemf [c, 2 t]``.

    Returns
    -------
    numpy.ndarray
        ``(1 + cos(2 pi (x - c) / w)) / 2`` on the support, 0 outside.
    """
    xa = np.asarray(x, dtype=np.float64)
    within = (xa >= np.subtract(c, np.multiply(0.5, w))) & (xa <= np.add(c, np.multiply(0.5, w)))
    y = 0.5 * (1.0 + np.cos(np.divide(2.0 * np.pi * np.subtract(xa, c), w)))
    return np.asarray(np.where(within, y, np.where(np.isnan(xa), np.nan, 0.0)), dtype=np.float64)


def spikemf(x: ArrayLike, c: Param, w: Param) -> FloatArray:
    """Spike, FuzzyLite ``Spike center width``: ``exp(-|10 (x - c) / w|)``.

    Parameters
    ----------
    x
        Points to evaluate.
    c
        Centre.
    w
        Width (> 0).

    Returns
    -------
    numpy.ndarray
        Memberships.
    """
    t = np.abs(np.divide(np.multiply(10.0, np.subtract(x, c)), w))
    return np.asarray(np.exp(-t), dtype=np.float64)


def concavemf(x: ArrayLike, i: Param, e: Param) -> FloatArray:
    """Concave, FuzzyLite ``Concave inflection end`` (pyfuzzylite ``term.Concave``).

    Parameters
    ----------
    x
        Points to evaluate.
    i
        Inflection (membership 0.5 there).
    e
        End (membership 1 from there on, away from ``i``).

    Returns
    -------
    numpy.ndarray
        ``(e - i) / (2e - i - x)`` for ``i <= e, x < e``; ``(i - e) / (i - 2e + x)``
        for ``i > e, x > e``; 1 otherwise.
    """
    xa = np.asarray(x, dtype=np.float64)
    ia = np.asarray(i, dtype=np.float64)
    ea = np.asarray(e, dtype=np.float64)
    inc = (ia <= ea) & (xa < ea)
    dec = (ia > ea) & (xa > ea)
    with np.errstate(divide="ignore", invalid="ignore"):  # the branch not taken
        y = np.where(inc, (ea - ia) / (2.0 * ea - ia - xa), 1.0)
        y = np.where(dec, (ia - ea) / (ia - 2.0 * ea + xa), y)
    return np.asarray(np.where(np.isnan(xa), np.nan, y), dtype=np.float64)


def rampmf(x: ArrayLike, s: Param, e: Param) -> FloatArray:
    """Ramp, FuzzyLite ``Ramp start end`` (0 at ``start``, 1 at ``end``, either order).

    Parameters
    ----------
    x
        Points to evaluate.
    s
        Start (membership 0 on its side).
    e
        End (membership 1 on its side), ``e != s``.

    Returns
    -------
    numpy.ndarray
        Memberships.
    """
    xa = np.asarray(x, dtype=np.float64)
    sa = np.asarray(s, dtype=np.float64)
    ea = np.asarray(e, dtype=np.float64)
    inc = sa < ea
    t = (xa - sa) / np.where(ea != sa, ea - sa, 1.0)
    y = np.clip(t, 0.0, 1.0)
    y = np.where(inc & (xa >= ea), 1.0, y)
    y = np.where(~inc & (xa <= ea), 1.0, y)
    return np.asarray(np.where(np.isnan(xa), np.nan, y), dtype=np.float64)


def rectmf(x: ArrayLike, s: Param, e: Param) -> FloatArray:
    """Rectangle, FuzzyLite ``Rectangle start end``: 1 on ``[min, max]``, 0 outside.

    Parameters
    ----------
    x
        Points to evaluate.
    s, e
        The ends (either order).

    Returns
    -------
    numpy.ndarray
        Memberships.
    """
    xa = np.asarray(x, dtype=np.float64)
    lo = np.minimum(s, e)
    hi = np.maximum(s, e)
    y = ((xa >= lo) & (xa <= hi)).astype(np.float64)
    return np.asarray(np.where(np.isnan(xa), np.nan, y), dtype=np.float64)


def arcmf(x: ArrayLike, s: Param, e: Param) -> FloatArray:
    """Quarter circle, FuzzyLite 8 ``Arc start end`` (pyfuzzylite ``term.Arc``).

    Parameters
    ----------
    x
        Points to evaluate.
    s
        Start (membership 0), ``s != e``.
    e
        End (membership 1, and 1 beyond it, away from ``s``).

    Returns
    -------
    numpy.ndarray
        ``sqrt(r^2 - (x - e)^2) / |r|`` between ``s`` and ``e`` with ``r = e - s``.
    """
    xa = np.asarray(x, dtype=np.float64)
    sa = np.asarray(s, dtype=np.float64)
    ea = np.asarray(e, dtype=np.float64)
    r = ea - sa
    right = sa < ea
    inside = np.where(right, (sa <= xa) & (xa <= ea), (ea <= xa) & (xa <= sa))
    beyond = np.where(right, xa > ea, xa < ea)
    with np.errstate(invalid="ignore", divide="ignore"):
        arc = np.sqrt(np.maximum(r * r - (xa - ea) ** 2, 0.0)) / np.abs(r)
    y = np.where(inside, arc, np.where(beyond, 1.0, 0.0))
    return np.asarray(np.where(np.isnan(xa), np.nan, y), dtype=np.float64)


def semiellipsemf(x: ArrayLike, s: Param, e: Param) -> FloatArray:
    """Half ellipse, FuzzyLite 8 ``SemiEllipse start end``: 1 at the centre, 0 at the ends.

    Parameters
    ----------
    x
        Points to evaluate.
    s, e
        The ends (either order, distinct).

    Returns
    -------
    numpy.ndarray
        ``sqrt(r^2 - (x - c)^2) / r`` on ``[min, max]``, ``c`` the centre and ``r``
        the half-width; 0 outside.
    """
    xa = np.asarray(x, dtype=np.float64)
    lo = np.minimum(s, e)
    hi = np.maximum(s, e)
    r = (hi - lo) / 2.0
    c = lo + r
    with np.errstate(invalid="ignore", divide="ignore"):
        y = np.sqrt(np.maximum(r * r - (xa - c) ** 2, 0.0)) / r
    y = np.where((xa >= lo) & (xa <= hi), y, 0.0)
    return np.asarray(np.where(np.isnan(xa), np.nan, y), dtype=np.float64)


def binarymf(x: ArrayLike, s: Param, d: Param) -> FloatArray:
    """Step, FuzzyLite ``Binary start direction``: 1 from ``s`` on towards ``d``.

    Parameters
    ----------
    x
        Points to evaluate.
    s
        Start.
    d
        Direction: above ``s`` (FuzzyLite's ``inf``) gives 1 for ``x >= s``,
        below it (``-inf``) 1 for ``x <= s``.

    Returns
    -------
    numpy.ndarray
        Memberships, 0 or 1.
    """
    xa = np.asarray(x, dtype=np.float64)
    right = np.greater(d, s) & (xa >= s)
    left = np.less(d, s) & (xa <= s)
    y = (right | left).astype(np.float64)
    return np.asarray(np.where(np.isnan(xa), np.nan, y), dtype=np.float64)


# ---------------------------------------------------------------------------
# scalar twins (pure Python, same formulas)


def _s_arcmf(x: float, s: float, e: float) -> float:
    r = e - s
    if (s < e and s <= x <= e) or (s > e and e <= x <= s):
        d = x - e  # d * d, as numpy squares: C's pow(d, 2) may differ by an ulp
        return math.sqrt(max(r * r - d * d, 0.0)) / abs(r)
    return 1.0 if (s < e and x > e) or (s > e and x < e) else 0.0


def _s_semiellipsemf(x: float, s: float, e: float) -> float:
    lo, hi = min(s, e), max(s, e)
    if not lo <= x <= hi:
        return 0.0
    r = (hi - lo) / 2.0
    d = x - (lo + r)  # as semiellipsemf does it: near the ends sqrt magnifies an ulp
    return math.sqrt(max(r * r - d * d, 0.0)) / r


def _s_binarymf(x: float, s: float, d: float) -> float:
    return 1.0 if (d > s and x >= s) or (d < s and x <= s) else 0.0


def _s_cosinemf(x: float, c: float, w: float) -> float:
    if c - 0.5 * w <= x <= c + 0.5 * w:
        return 0.5 * (1.0 + math.cos(2.0 * math.pi * (x - c) / w))
    return 0.0


def _s_spikemf(x: float, c: float, w: float) -> float:
    return math.exp(-abs(10.0 * (x - c) / w))


def _s_concavemf(x: float, i: float, e: float) -> float:
    if i <= e and x < e:
        return (e - i) / (2.0 * e - i - x)
    if i > e and x > e:
        return (i - e) / (i - 2.0 * e + x)
    return 1.0


def _s_rampmf(x: float, s: float, e: float) -> float:
    if s < e:
        return 1.0 if x >= e else max((x - s) / (e - s), 0.0)
    return 1.0 if x <= e else max((x - s) / (e - s), 0.0)


def _s_rectmf(x: float, s: float, e: float) -> float:
    return 1.0 if min(s, e) <= x <= max(s, e) else 0.0


def _s_sig(x: float, a: float, c: float) -> float:
    return 0.5 * (1.0 + math.tanh(0.5 * (a * (x - c))))


def _s_gaussmf(x: float, sigma: float, c: float) -> float:
    t = (x - c) / sigma
    return math.exp(-0.5 * t * t)


def _s_gauss2mf(x: float, s1: float, c1: float, s2: float, c2: float) -> float:
    t1 = min(x - c1, 0.0) / s1
    t2 = max(x - c2, 0.0) / s2
    return math.exp(-0.5 * (t1 * t1 + t2 * t2))


def _s_gbellmf(x: float, a: float, b: float, c: float) -> float:
    t = abs((x - c) / a)
    if t == 0.0:
        return 1.0
    e = 2.0 * b * math.log(t)
    if e > 709.0:
        return 0.0
    return 1.0 / (1.0 + math.exp(e))


def _s_sigmf(x: float, a: float, c: float) -> float:
    return _s_sig(x, a, c)


def _s_dsigmf(x: float, a1: float, c1: float, a2: float, c2: float) -> float:
    return abs(_s_sig(x, a1, c1) - _s_sig(x, a2, c2))


def _s_psigmf(x: float, a1: float, c1: float, a2: float, c2: float) -> float:
    return _s_sig(x, a1, c1) * _s_sig(x, a2, c2)


def _s_smf(x: float, a: float, b: float) -> float:
    if x >= b:
        return 1.0
    if x <= a:
        return 0.0
    w = b - a
    if x <= 0.5 * (a + b):
        t = (x - a) / w
        return 2.0 * t * t
    s = (x - b) / w
    return 1.0 - 2.0 * s * s


def _s_zmf(x: float, a: float, b: float) -> float:
    if x <= a:
        return 1.0
    if x >= b:
        return 0.0
    w = b - a
    if x <= 0.5 * (a + b):
        t = (x - a) / w
        return 1.0 - 2.0 * t * t
    s = (x - b) / w
    return 2.0 * s * s


def _s_pimf(x: float, a: float, b: float, c: float, d: float) -> float:
    return _s_smf(x, a, b) * _s_zmf(x, c, d)


def _s_trimf(x: float, a: float, b: float, c: float) -> float:
    if x == b:
        return 1.0
    if a < x < b:
        return (x - a) / (b - a)
    if b < x < c:
        return (c - x) / (c - b)
    return 0.0


def _s_trapmf(x: float, a: float, b: float, c: float, d: float) -> float:
    if x >= b:
        y1 = 1.0
    elif x < a:
        y1 = 0.0
    else:
        y1 = (x - a) / (b - a)
    if x <= c:
        y2 = 1.0
    elif x > d:
        y2 = 0.0
    else:
        y2 = (d - x) / (d - c)
    return min(y1, y2)


def _s_linsmf(x: float, a: float, b: float) -> float:
    if x >= b:
        return 1.0
    if x < a:
        return 0.0
    return (x - a) / (b - a)


def _s_linzmf(x: float, a: float, b: float) -> float:
    if x <= a:
        return 1.0
    if x > b:
        return 0.0
    return (b - x) / (b - a)


def _s_pwlmf(x: float, *points: float) -> float:
    xs = points[0::2]
    ys = points[1::2]
    if x >= xs[-1]:
        return ys[-1]
    if x < xs[0]:
        return ys[0]
    k = bisect.bisect_right(xs, x) - 1
    x0, x1 = xs[k], xs[k + 1]
    return ys[k] + (ys[k + 1] - ys[k]) * min(max((x - x0) / (x1 - x0), 0.0), 1.0)


def _v_pwlmf(x: ArrayLike, *points: float) -> FloatArray:
    return pwlmf(x, points)


# ---------------------------------------------------------------------------
# registry

VectorFn = Callable[..., FloatArray]
ScalarFn = Callable[..., float]

VECTOR: dict[str, VectorFn] = {
    "gaussmf": gaussmf,
    "gauss2mf": gauss2mf,
    "gbellmf": gbellmf,
    "sigmf": sigmf,
    "dsigmf": dsigmf,
    "psigmf": psigmf,
    "smf": smf,
    "zmf": zmf,
    "pimf": pimf,
    "trimf": trimf,
    "trapmf": trapmf,
    "linsmf": linsmf,
    "linzmf": linzmf,
    "pwlmf": _v_pwlmf,
    "cosinemf": cosinemf,
    "spikemf": spikemf,
    "concavemf": concavemf,
    "rampmf": rampmf,
    "rectmf": rectmf,
    "arcmf": arcmf,
    "semiellipsemf": semiellipsemf,
    "binarymf": binarymf,
}
"""Vectorised membership function of each input/Mamdani-output MF name."""

SCALAR: dict[str, ScalarFn] = {
    "gaussmf": _s_gaussmf,
    "gauss2mf": _s_gauss2mf,
    "gbellmf": _s_gbellmf,
    "sigmf": _s_sigmf,
    "dsigmf": _s_dsigmf,
    "psigmf": _s_psigmf,
    "smf": _s_smf,
    "zmf": _s_zmf,
    "pimf": _s_pimf,
    "trimf": _s_trimf,
    "trapmf": _s_trapmf,
    "linsmf": _s_linsmf,
    "linzmf": _s_linzmf,
    "pwlmf": _s_pwlmf,
    "cosinemf": _s_cosinemf,
    "spikemf": _s_spikemf,
    "concavemf": _s_concavemf,
    "rampmf": _s_rampmf,
    "rectmf": _s_rectmf,
    "arcmf": _s_arcmf,
    "semiellipsemf": _s_semiellipsemf,
    "binarymf": _s_binarymf,
}
"""Pure-Python twin of each function in :data:`VECTOR`."""

INPUT_MFS: frozenset[str] = frozenset(VECTOR) | {"function"}
"""MF names usable for inputs and Mamdani outputs."""

SUGENO_MFS: frozenset[str] = frozenset({"constant", "linear"})
"""MF names usable only for Sugeno outputs."""

MF_NAMES: frozenset[str] = INPUT_MFS | SUGENO_MFS
"""Every MF name pipetrack knows."""

MONOTONIC_MFS: frozenset[str] = frozenset(
    {"linsmf", "linzmf", "rampmf", "sigmf", "smf", "zmf", "concavemf", "arcmf"}
)
"""MFs with an inverse on (0, 1]: a Takagi-Sugeno output of these is Tsukamoto's.

FuzzyLite's monotonic terms (``Term.is_monotonic`` in pyfuzzylite 8:
``Ramp``, ``Sigmoid``, ``SShape``, ``ZShape``, ``Concave``, ``Arc``); see
:func:`tsukamoto`.
"""


def tsukamoto(mf: str, params: Sequence[float], w: ArrayLike) -> FloatArray:
    """The point where a monotonic term reaches degree ``w`` (Tsukamoto's inverse).

    FuzzyLite 8's ``Term.tsukamoto`` formulas (``fuzzylite/term.py``), with
    height 1, in pipetrack's parameters: ``linsmf [a b]`` ``a + (b - a) w``,
    ``linzmf [a b]`` ``b - (b - a) w``, ``rampmf [s e]`` ``s + (e - s) w``,
    ``sigmf [a c]`` ``c + log(1/w - 1) / -a``, ``smf [a b]`` ``a + (b - a)
    sqrt(w/2)`` for ``w <= 1/2`` else ``b - (b - a) sqrt((1 - w)/2)``, ``zmf
    [a b]`` ``b - (b - a) sqrt(w/2)`` for ``w <= 1/2`` else ``a + (b - a)
    sqrt((1 - w)/2)``, ``concavemf [i e]`` ``(i - e)/w + 2e - i``, ``arcmf [s
    e]`` ``e -+ sqrt(r^2 - (w r)^2)`` with ``r = e - s`` (minus for ``s < e``).

    Parameters
    ----------
    mf
        One of :data:`MONOTONIC_MFS`.
    params
        Its validated parameters.
    w
        Activation degrees.

    Returns
    -------
    numpy.ndarray
        The points, shape of ``w``; as FuzzyLite, not clipped to any range
        (``sigmf`` at ``w = 1`` is infinite, ``concavemf`` at ``w = 0`` too).
    """
    y = np.asarray(w, dtype=np.float64)
    p = tuple(float(v) for v in params)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if mf == "linsmf":
            x = p[0] + (p[1] - p[0]) * y
        elif mf == "linzmf":
            x = p[1] - (p[1] - p[0]) * y
        elif mf == "rampmf":
            x = p[0] + (p[1] - p[0]) * y
        elif mf == "sigmf":
            x = p[1] + np.log(1.0 / y - 1.0) / -p[0]
        elif mf in ("smf", "zmf"):
            a, b = p
            low = np.sqrt(y / 2.0)
            high = np.sqrt((1.0 - y) / 2.0)
            if mf == "smf":
                x = np.where(y <= 0.5, a + (b - a) * low, b - (b - a) * high)
            else:
                x = np.where(y <= 0.5, b - (b - a) * low, a + (b - a) * high)
        elif mf == "concavemf":
            i, e = p
            x = (i - e) / y + 2.0 * e - i
        elif mf == "arcmf":
            s, e = p
            r = e - s
            sign = -1.0 if s < e else 1.0
            x = e + sign * np.sqrt(r * r - np.square(y * r))
        else:
            raise FuzzyError(
                f"{mf!r} is not monotonic; expected one of {', '.join(sorted(MONOTONIC_MFS))} "
                "for a Tsukamoto output"
            )
    return np.asarray(x, dtype=np.float64)


@dataclass(frozen=True)
class _Spec:
    names: str  # parameter names, for messages
    n: int  # parameter count (0: variable)


_SPECS: dict[str, _Spec] = {
    "gaussmf": _Spec("sigma c", 2),
    "gauss2mf": _Spec("sigma1 c1 sigma2 c2", 4),
    "gbellmf": _Spec("a b c", 3),
    "sigmf": _Spec("a c", 2),
    "dsigmf": _Spec("a1 c1 a2 c2", 4),
    "psigmf": _Spec("a1 c1 a2 c2", 4),
    "smf": _Spec("a b", 2),
    "zmf": _Spec("a b", 2),
    "pimf": _Spec("a b c d", 4),
    "trimf": _Spec("a b c", 3),
    "trapmf": _Spec("a b c d", 4),
    "linsmf": _Spec("a b", 2),
    "linzmf": _Spec("a b", 2),
    "constant": _Spec("c", 1),
    "linear": _Spec("p1 .. pn c", 0),
    "pwlmf": _Spec("x1 y1 x2 y2 ..", 0),
    "cosinemf": _Spec("center width", 2),
    "spikemf": _Spec("center width", 2),
    "concavemf": _Spec("inflection end", 2),
    "rampmf": _Spec("start end", 2),
    "rectmf": _Spec("start end", 2),
    "arcmf": _Spec("start end", 2),
    "semiellipsemf": _Spec("start end", 2),
    "binarymf": _Spec("start direction", 2),
    "function": _Spec("(none: the formula is the term's formula)", 0),
}


def _fmt(params: Sequence[float]) -> str:
    return "[" + " ".join(f"{p:g}" for p in params) + "]"


def validate(mf: str, params: Sequence[float], *, where: str = "term") -> tuple[float, ...]:
    """Check a membership function's name and parameters.

    Parameters
    ----------
    mf
        MATLAB name (see the module docstring).
    params
        Parameters in MATLAB's order.
    where
        What to call the owner in messages, e.g. ``"term 'Small' of input 'x1'"``.

    Returns
    -------
    tuple of float
        The parameters as floats.

    Raises
    ------
    FuzzyError
        Unknown name, wrong count, non-finite value or a violated condition;
        the message names the owner, the MF, the parameter and what was
        expected.
    """
    if mf not in _SPECS:
        raise FuzzyError(
            f"{where}: unknown membership function {mf!r}; expected one of "
            f"{', '.join(sorted(MF_NAMES))}"
        )
    spec = _SPECS[mf]
    try:
        p = tuple(float(v) for v in params)
    except (TypeError, ValueError) as exc:
        raise FuzzyError(f"{where}: {mf} parameters {params!r} are not numbers") from exc
    if spec.n and len(p) != spec.n:
        raise FuzzyError(
            f"{where}: {mf} takes {spec.n} parameters [{spec.names}], got {len(p)}: {_fmt(p)}"
        )
    if not all(math.isfinite(v) for v in p):
        raise FuzzyError(f"{where}: {mf} parameters {_fmt(p)} must all be finite")

    violated = _violation(mf, p)
    if violated is not None:
        cond, value = violated
        raise FuzzyError(f"{where}: {mf} {_fmt(p)} has {value}; expected {cond}")
    return p


def _violation(mf: str, p: tuple[float, ...]) -> tuple[str, str] | None:
    """``(expected condition, what it has)`` of the first condition ``p`` breaks, else None."""
    # MATLAB's fis.c squares sigma, so a negative sigma is the same curve
    # (real files hold them); only 0 is an error there too
    if mf == "gaussmf":
        if p[0] == 0:
            return ("sigma != 0", "sigma = 0")
    elif mf == "gauss2mf":
        if p[0] == 0:
            return ("sigma1 != 0", "sigma1 = 0")
        if p[2] == 0:
            return ("sigma2 != 0", "sigma2 = 0")
    elif mf in ("cosinemf", "spikemf"):
        if p[1] <= 0:
            return ("width > 0", f"width = {p[1]:g}")
    elif mf in ("arcmf", "semiellipsemf", "binarymf"):
        if p[0] == p[1]:
            return ("start != end (or direction)", f"both = {p[0]:g}")
    elif mf == "rampmf":
        if p[0] == p[1]:
            return ("start != end (FuzzyLite gives NaN)", f"start = end = {p[0]:g}")
    elif mf == "gbellmf":
        if p[0] == 0:
            return ("a != 0", "a = 0")
        if p[1] <= 0:
            return ("b > 0", f"b = {p[1]:g}")
    elif mf in ("smf", "zmf", "linsmf", "linzmf"):
        if p[0] > p[1]:
            return ("a <= b", f"a = {p[0]:g} > b = {p[1]:g}")
    elif mf in ("pimf", "trapmf"):
        if p[0] > p[1]:
            return ("a <= b", f"a = {p[0]:g} > b = {p[1]:g}")
        if p[2] > p[3]:
            return ("c <= d", f"c = {p[2]:g} > d = {p[3]:g}")
    elif mf == "trimf":
        if p[0] > p[1]:
            return ("a <= b <= c", f"a = {p[0]:g} > b = {p[1]:g}")
        if p[1] > p[2]:
            return ("a <= b <= c", f"b = {p[1]:g} > c = {p[2]:g}")
    elif mf == "linear":
        if len(p) < 1:
            return ("at least one parameter (the constant)", "no parameters")
    elif mf == "pwlmf":
        if len(p) < 4 or len(p) % 2:
            return ("an even count >= 4 (x1 y1 x2 y2 ..)", f"{len(p)} parameters")
        xs, ys = p[0::2], p[1::2]
        for i in range(1, len(xs)):
            if xs[i] < xs[i - 1]:
                return ("non-decreasing x", f"x{i + 1} = {xs[i]:g} < x{i} = {xs[i - 1]:g}")
        for i, y in enumerate(ys):
            if not 0.0 <= y <= 1.0:
                return ("every y in [0, 1]", f"y{i + 1} = {y:g}")
    return None


def evaluate(mf: str, params: Sequence[float], x: ArrayLike) -> FloatArray:
    """Evaluate a membership function at ``x`` (after :func:`validate`).

    Parameters
    ----------
    mf
        MATLAB name of an input/Mamdani MF (not ``constant``/``linear``).
    params
        Validated parameters.
    x
        Points.

    Returns
    -------
    numpy.ndarray
        Memberships, same shape as ``x``; NaN where ``x`` is NaN.
    """
    xa = np.asarray(x, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        y = VECTOR[mf](xa, *params)
    return np.asarray(np.broadcast_to(y, xa.shape), dtype=np.float64).copy()


def breakpoints(mf: str, params: Sequence[float]) -> tuple[tuple[float, ...], bool]:
    """Characteristic points of an MF: feet, shoulders, centres, kinks.

    The engine adds them to the output grid so that piecewise-linear shapes
    are integrated exactly and kinks fall on grid nodes.

    Parameters
    ----------
    mf
        MATLAB name.
    params
        Validated parameters.

    Returns
    -------
    points
        The points.
    discontinuous
        Whether the MF may jump at one of them (a degenerate shoulder); the
        engine then also samples the left limit.
    """
    p = params
    if mf == "gaussmf":
        return (p[1],), False
    if mf in ("gauss2mf", "dsigmf", "psigmf"):
        return (p[1], p[3]), False
    if mf in ("gbellmf",):
        return (p[2],), False
    if mf == "sigmf":
        return (p[1],), False
    if mf in ("smf", "zmf"):
        return (p[0], 0.5 * (p[0] + p[1]), p[1]), p[0] == p[1]
    if mf in ("linsmf", "linzmf"):
        return (p[0], p[1]), p[0] == p[1]
    if mf == "pimf":
        pts = (p[0], 0.5 * (p[0] + p[1]), p[1], p[2], 0.5 * (p[2] + p[3]), p[3])
        return pts, p[0] == p[1] or p[2] == p[3]
    if mf == "trimf":
        return (p[0], p[1], p[2]), p[0] == p[1] or p[1] == p[2]
    if mf == "trapmf":
        return (p[0], p[1], p[2], p[3]), p[0] == p[1] or p[2] == p[3]
    if mf == "cosinemf":
        return (p[0] - 0.5 * p[1], p[0], p[0] + 0.5 * p[1]), False
    if mf == "spikemf":
        return (p[0],), False
    if mf == "concavemf":
        return (p[1],), False
    if mf == "rampmf":
        return (p[0], p[1]), False
    if mf == "rectmf":
        return (min(p), max(p)), True
    if mf == "arcmf":
        return (p[0], p[1]), False
    if mf == "semiellipsemf":
        return (min(p), 0.5 * (p[0] + p[1]), max(p)), False
    if mf == "binarymf":
        return (p[0],), True
    if mf == "pwlmf":
        xs = p[0::2]
        jump = any(xs[i] == xs[i - 1] for i in range(1, len(xs)))
        return tuple(xs), jump
    return (), False

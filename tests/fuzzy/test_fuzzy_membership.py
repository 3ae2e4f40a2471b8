"""Membership functions: MATLAB semantics, validation, scalar/vector agreement.

Reference values are hand-computed from the definitions on the MATLAB Fuzzy
Logic Toolbox reference pages (https://www.mathworks.com/help/fuzzy/<name>.html,
e.g. .../gaussmf.html, .../trapmf.html), mostly at the parameter sets used in
those pages' own examples (gaussmf [2 5], gauss2mf [2 4 1 8], gbellmf
[2 4 6], sigmf [2 4], dsigmf [5 2 5 7], psigmf [2 3 -5 8], smf [1 8],
zmf [3 7], pimf [1 4 5 10], trimf [3 6 8], trapmf [1 5 7 8]).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import FuzzyError
from pipetrack.fuzzy import Term, membership

E = math.exp

# (mf, params, x, expected) -- expected from the MATLAB definition, by hand
HAND = [
    ("gaussmf", (2, 5), 5.0, 1.0),
    ("gaussmf", (2, 5), 7.0, E(-0.5)),  # exp(-(7-5)^2 / (2*2^2))
    ("gaussmf", (2, 5), 1.0, E(-2.0)),
    ("gauss2mf", (2, 4, 1, 8), 3.0, E(-1 / 8)),  # left Gaussian: exp(-1/(2*4))
    ("gauss2mf", (2, 4, 1, 8), 6.0, 1.0),  # between the centres
    ("gauss2mf", (2, 4, 1, 8), 9.0, E(-0.5)),  # right Gaussian, sigma 1
    ("gauss2mf", (1, 6, 1, 4), 5.0, E(-1.0)),  # c1 > c2: both sides apply
    ("gbellmf", (2, 4, 6), 6.0, 1.0),
    ("gbellmf", (2, 4, 6), 8.0, 0.5),  # |(8-6)/2|^8 = 1
    ("gbellmf", (2, 4, 6), 7.0, 1 / (1 + 0.5**8)),
    ("gbellmf", (-2, 4, 6), 7.0, 1 / (1 + 0.5**8)),  # the sign of a does not matter
    ("sigmf", (2, 4), 4.0, 0.5),
    ("sigmf", (2, 4), 5.0, 1 / (1 + E(-2))),
    ("sigmf", (-2, 4), 5.0, 1 / (1 + E(2))),
    ("dsigmf", (5, 2, 5, 7), 4.5, 1 / (1 + E(-12.5)) - 1 / (1 + E(12.5))),
    ("psigmf", (2, 3, -5, 8), 5.0, 1 / (1 + E(-4)) / (1 + E(-15))),
    ("smf", (1, 8), 1.0, 0.0),
    ("smf", (1, 8), 2.0, 2 * (1 / 7) ** 2),
    ("smf", (1, 8), 4.5, 0.5),
    ("smf", (1, 8), 7.0, 1 - 2 * (1 / 7) ** 2),
    ("smf", (1, 8), 8.0, 1.0),
    ("zmf", (3, 7), 4.0, 1 - 2 * 0.25**2),
    ("zmf", (3, 7), 5.0, 0.5),
    ("zmf", (3, 7), 6.0, 2 * 0.25**2),
    ("zmf", (3, 7), 7.5, 0.0),
    ("pimf", (1, 4, 5, 10), 2.0, 2 * (1 / 3) ** 2),
    ("pimf", (1, 4, 5, 10), 4.5, 1.0),
    ("pimf", (1, 4, 5, 10), 7.5, 0.5),
    ("pimf", (1, 4, 5, 10), 9.0, 2 * (1 / 5) ** 2),
    ("pimf", (1, 4, 5, 10), 0.5, 0.0),
    ("trimf", (3, 6, 8), 5.0, 2 / 3),
    ("trimf", (3, 6, 8), 6.0, 1.0),
    ("trimf", (3, 6, 8), 7.0, 0.5),
    ("trimf", (3, 6, 8), 8.0, 0.0),
    ("trapmf", (1, 5, 7, 8), 3.0, 0.5),
    ("trapmf", (1, 5, 7, 8), 6.0, 1.0),
    ("trapmf", (1, 5, 7, 8), 7.5, 0.5),
    ("trapmf", (5, 6, 4, 6), 5.5, 0.25),  # b > c: a triangle below 1 (MATLAB doc)
    ("linsmf", (4, 6), 5.0, 0.5),
    ("linsmf", (4, 6), 3.0, 0.0),
    ("linsmf", (4, 6), 7.0, 1.0),
    ("linzmf", (4, 6), 4.5, 0.75),
    ("linzmf", (4, 6), 7.0, 0.0),
    ("pwlmf", (0, 0, 1, 1, 3, 0.5), 2.0, 0.75),
    ("pwlmf", (0, 0.2, 1, 1), -5.0, 0.2),  # constant beyond the first point
    # degenerate shoulders, as MATLAB's code treats them
    ("trimf", (0, 0, 1), 0.0, 1.0),
    ("trimf", (0, 0, 1), -0.1, 0.0),
    ("trimf", (0, 1, 1), 1.0, 1.0),
    ("trapmf", (1, 1, 2, 3), 1.0, 1.0),
    ("trapmf", (1, 1, 2, 3), 0.99, 0.0),
    ("smf", (2, 2), 2.0, 1.0),
    ("smf", (2, 2), 1.999, 0.0),
    ("zmf", (2, 2), 2.0, 1.0),
    ("zmf", (2, 2), 2.001, 0.0),
    ("linsmf", (2, 2), 2.0, 1.0),
    ("linzmf", (2, 2), 2.0, 1.0),
]


@pytest.mark.parametrize(("mf", "params", "x", "expected"), HAND)
def test_hand_values(mf: str, params: tuple[float, ...], x: float, expected: float) -> None:
    t = Term("t", mf, params)
    assert float(t.evaluate(x)) == pytest.approx(expected, abs=1e-12)
    assert membership.SCALAR[mf](x, *t.params) == pytest.approx(expected, abs=1e-12)


def test_paper_eq6_maps_to_pimf() -> None:
    # Paper Eq. (6): pi(x; b, c) = S(x; c-b... ) written with centre b, half-width c:
    # rising S(x; b - c, b), falling 1 - S(x; b, b + c) -> pimf [b-c, b, b, b+c].
    b, c = 0.5, 0.2
    x = np.linspace(0.0, 1.0, 201)
    rising = membership.smf(x, b - c, b)
    falling = 1.0 - membership.smf(x, b, b + c)
    paper = np.where(x <= b, rising, falling)
    assert np.allclose(Term("pi", "pimf", (b - c, b, b, b + c)).evaluate(x), paper, atol=1e-15)


def test_shape_preserved_and_nan_propagates() -> None:
    t = Term("g", "gaussmf", (1.0, 0.0))
    x = np.array([[0.0, np.nan], [1.0, 2.0]])
    y = t.evaluate(x)
    assert y.shape == (2, 2)
    assert np.isnan(y[0, 1])
    assert y[0, 0] == 1.0


def test_no_warnings_for_extreme_inputs() -> None:
    # pytest turns warnings into errors; overflow in exp/power must stay silent
    x = np.array([-1e300, -1e10, 0.0, 1e10, 1e300])
    for mf, p in [("gbellmf", (1e-3, 50, 0)), ("sigmf", (1e3, 0)), ("gaussmf", (1e-3, 0))]:
        y = Term("t", mf, p).evaluate(x)
        assert np.all((y >= 0) & (y <= 1))


BAD = [
    ("gaussmf", (0.0, 1.0), "sigma != 0"),
    ("gaussmf", (1.0,), "takes 2 parameters"),
    ("gauss2mf", (1, 0, 0, 1), "sigma2 != 0"),
    ("gbellmf", (0, 2, 1), "a != 0"),
    ("gbellmf", (1, 0, 1), "b > 0"),
    ("trimf", (2, 1, 3), "a <= b <= c"),
    ("trimf", (1, 3, 2), "a <= b <= c"),
    ("trapmf", (2, 1, 3, 4), "a <= b"),
    ("trapmf", (1, 2, 4, 3), "c <= d"),
    ("pimf", (1, 2, 4, 3), "c <= d"),
    ("smf", (2, 1), "a <= b"),
    ("linzmf", (2, 1), "a <= b"),
    ("pwlmf", (0, 0, 1), "even count"),
    ("pwlmf", (1, 0, 0, 1), "non-decreasing x"),
    ("pwlmf", (0, 0, 1, 2), "in [0, 1]"),
    ("trimf", (0, float("nan"), 1), "finite"),
    ("nosuchmf", (1,), "unknown membership function"),
]


@pytest.mark.parametrize(("mf", "params", "fragment"), BAD)
def test_invalid_parameters_raise_at_construction(
    mf: str, params: tuple[float, ...], fragment: str
) -> None:
    with pytest.raises(FuzzyError, match="term 'bad'") as info:
        Term("bad", mf, params)
    assert fragment in str(info.value)
    assert isinstance(info.value, ValueError)


def test_bad_names_rejected() -> None:
    for name in ["", " x", "it's", "a\nb"]:
        with pytest.raises(FuzzyError):
            Term(name, "trimf", (0, 1, 2))


def _params(mf: str, draw: st.DrawFn) -> tuple[float, ...]:
    f = st.floats(-5, 5, allow_nan=False)
    pos = st.floats(0.05, 5)
    if mf == "gaussmf":
        return (draw(pos), draw(f))
    if mf == "gauss2mf":
        return (draw(pos), draw(f), draw(pos), draw(f))
    if mf == "gbellmf":
        return (draw(pos), draw(st.floats(0.2, 5)), draw(f))
    if mf in ("sigmf",):
        return (draw(f), draw(f))
    if mf in ("dsigmf", "psigmf"):
        return (draw(f), draw(f), draw(f), draw(f))
    if mf in ("smf", "zmf", "linsmf", "linzmf"):
        return tuple(sorted((draw(f), draw(f))))
    if mf == "trimf":
        return tuple(sorted((draw(f), draw(f), draw(f))))
    if mf in ("trapmf", "pimf"):
        a, b, c, d = sorted((draw(f), draw(f), draw(f), draw(f)))
        return (a, b, c, d)
    if mf in ("cosinemf", "spikemf"):
        return (draw(f), draw(pos))
    if mf == "concavemf":
        return (draw(f), draw(f))
    if mf in ("rampmf", "rectmf", "arcmf", "semiellipsemf", "binarymf"):
        a, b = draw(f), draw(f)
        return (a, b if b != a else a + 1.0)
    xs = sorted(draw(st.lists(f, min_size=2, max_size=5)))
    ys = draw(st.lists(st.floats(0, 1), min_size=len(xs), max_size=len(xs)))
    return tuple(v for pair in zip(xs, ys, strict=True) for v in pair)


@st.composite
def mf_case(draw: st.DrawFn) -> tuple[str, tuple[float, ...], list[float]]:
    # every MF with a pure-Python twin ("function" terms are formulas, tested apart)
    mf = draw(st.sampled_from(sorted(membership.SCALAR)))
    params = _params(mf, draw)
    xs = draw(st.lists(st.floats(-10, 10, allow_nan=False), min_size=1, max_size=8))
    return mf, params, xs


@settings(max_examples=150, deadline=None)
@given(mf_case())
def test_memberships_in_unit_interval_and_twins_agree(
    case: tuple[str, tuple[float, ...], list[float]],
) -> None:
    mf, params, xs = case
    t = Term("t", mf, params)
    x = np.array(xs)
    y = t.evaluate(x)
    assert np.all((y >= 0.0) & (y <= 1.0))
    scalar = np.array([membership.SCALAR[mf](v, *t.params) for v in xs])
    assert np.allclose(y, scalar, rtol=0, atol=1e-12)


def test_sugeno_terms() -> None:
    assert np.all(Term("c", "constant", (3.5,)).evaluate(np.zeros(4)) == 3.5)
    lin = Term("l", "linear", (2.0, -1.0, 0.5))
    assert lin.evaluate(np.array([[1.0, 2.0], [0.0, 0.0]])).tolist() == [0.5, 0.5]
    with pytest.raises(FuzzyError, match="last axis"):
        lin.evaluate(np.zeros((2, 3)))


def test_breakpoints_cover_kinks() -> None:
    pts, jump = membership.breakpoints("pimf", (1, 4, 5, 10))
    assert pts == (1, 2.5, 4, 5, 7.5, 10)
    assert not jump
    assert membership.breakpoints("trimf", (0, 0, 1))[1]


@pytest.mark.parametrize(
    ("mf", "params", "x"),
    [
        # found by hypothesis: 1 ulp of pow(d, 2) against d * d, magnified by the sqrt near an end
        ("semiellipsemf", (-2.4156999464671607, -1.7696382045010566), -1.769638205086223),
        ("semiellipsemf", (1.9, -3.0), 1.8999999999),
        ("arcmf", (-1.7696382045010566, -2.4156999464671607), -2.4156999464),
    ],
)
def test_twins_agree_bit_for_bit_near_the_ends(
    mf: str, params: tuple[float, float], x: float
) -> None:
    y = Term("t", mf, params).evaluate(np.array([x]))[0]
    assert y == membership.SCALAR[mf](x, *params)

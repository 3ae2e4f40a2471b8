"""The expression language and the readers' robustness on mutated files.

Formulas are parsed into a tree and evaluated with NumPy, never handed to
``eval``/``exec``; the precedence follows FuzzyLite 8's FunctionFactory
(``^`` binds tighter than unary minus, ``and`` tighter than ``or``). The
fuzzing tests mutate the corpus files and check that the readers raise only
:mod:`pipetrack.errors` exceptions (a one-line message), whatever the text.
"""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipetrack.errors import FuzzyError, PipetrackError
from pipetrack.fuzzy import loads
from pipetrack.fuzzy.expression import parse, parse_number

CORPUS = Path(__file__).parent / "corpus"


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("-pi/4", -math.pi / 4),
        ("2*5", 10.0),
        ("-2^2", -4.0),  # MATLAB and FuzzyLite: -(2^2)
        ("2^-1", 0.5),
        ("2^3^2", 512.0),  # right-associative
        ("(1+2)*3", 9.0),
        ("1e-3", 1e-3),
        ("Inf", math.inf),
        ("-inf", -math.inf),
        ("+.5", 0.5),
    ],
)
def test_matlab_number_arithmetic(text: str, value: float) -> None:
    assert parse_number(text) == value


@pytest.mark.parametrize(
    "text",
    ["exp(1)", "__import__('os')", "a", "1+", "(1", "1 % 2", "x.__class__", "", "1 2", "[1]"],
)
def test_anything_else_in_a_number_is_a_clear_error(text: str) -> None:
    with pytest.raises(FuzzyError, match="expression"):
        parse_number(text)


@pytest.mark.parametrize(
    ("formula", "x", "expected"),
    [
        ("1 - x", 0.25, 0.75),
        ("exp(-(x - 2)^2)", 2.0, 1.0),
        ("max(x, 0.5) + min(x, 0.5)", 0.2, 0.7),
        ("lt(x, 0.333) * x / 0.333 + eq(x, 0.333)", 0.333, 1.0),  # FuzzyLite's terms/function.fll
        ("gt(x, 1) or lt(x, 0)", 2.0, 1.0),
        ("gt(x, 1) and lt(x, 0)", 2.0, 0.0),
        ("!x", 0.0, 1.0),
        ("~x^2", 3.0, 9.0),  # FuzzyLite: ~ binds tighter than ^
        ("fmod(x, 3) + atan2(0, 1) + pow(x, 2)", 7.0, 50.0),
        ("sqrt(x) + abs(-x) + floor(x) + ceil(x)", 4.0, 2 + 4 + 4 + 4),
    ],
)
def test_fuzzylite_functions(formula: str, x: float, expected: float) -> None:
    assert float(parse(formula).evaluate({"x": x})) == pytest.approx(expected)


def test_evaluation_is_vectorised() -> None:
    e = parse("sin(x) * 2")
    xs = np.linspace(0, 1, 5)
    np.testing.assert_allclose(e.evaluate({"x": xs}), 2 * np.sin(xs))


def test_jfuzzylogic_functions_ln_and_log() -> None:
    # jFuzzyLogic's FuncLn is the natural logarithm, FuncLog base 10
    e = parse("ln(x) + log(x)", function_set="jfuzzylogic")
    assert float(e.evaluate({"x": 100.0})) == pytest.approx(math.log(100) + 2)
    with pytest.raises(FuzzyError, match="unknown function 'sqrt'"):
        parse("sqrt(x)", function_set="jfuzzylogic")


@pytest.mark.parametrize(
    ("formula", "fragment"),
    [
        ("y + 1", "unknown name 'y'"),
        ("sin(x, 1)", "takes 1 argument"),
        ("open(x)", "unknown function 'open'"),
        ("x ; 1", "unexpected character"),
        ("(" * 200 + "x" + ")" * 200, "nested more than"),
        ("x" + "+x" * 6000, "too long"),
    ],
)
def test_bad_formulas_are_clear_errors(formula: str, fragment: str) -> None:
    with pytest.raises(FuzzyError, match=fragment):
        parse(formula)


def test_function_term_in_fll() -> None:
    text = (CORPUS / "fuzzylite" / "terms_v8.fll").read_text(encoding="utf-8")
    s = loads(text, format="fll")
    fun = s.inputs[0].terms[s.inputs[0].term_index("fun")]
    assert fun.mf == "function"
    assert fun.formula == "1 - x"
    np.testing.assert_allclose(fun.evaluate([0.0, 0.25, 1.0]), [1.0, 0.75, 0.0])
    bad = text.replace("Function 1 - x", "Function __import__('os').system('true')")
    with pytest.raises(PipetrackError, match="unexpected character"):
        loads(bad, format="fll")


# -------------------------------------------------------------------- fuzzing

SOURCES = [
    (p, {".fis": "fis", ".fcl": "fcl", ".fll": "fll"}[p.suffix])
    for p in sorted(CORPUS.rglob("*"))
    if p.suffix in (".fis", ".fcl", ".fll")
]
ALPHABET = "0123456789 .,;:=()[]'-+*/^%#\n\tABCDEFGHIJKLMNOPQRSTUVWXYZabcdefxyz_!~|{}\"\\"


@st.composite
def _mutated(draw: st.DrawFn) -> tuple[str, str]:
    path, fmt = draw(st.sampled_from(SOURCES))
    text = path.read_text(encoding="utf-8-sig")
    rng = random.Random(draw(st.integers(0, 2**32 - 1)))
    chars = list(text)
    for _ in range(draw(st.integers(1, 12))):
        op = rng.randrange(4)
        pos = rng.randrange(len(chars) + 1)
        if op == 0 and chars:  # delete a run
            del chars[pos : pos + rng.randrange(1, 20)]
        elif op == 1:  # insert characters
            chars[pos:pos] = rng.choices(ALPHABET, k=rng.randrange(1, 8))
        elif op == 2 and chars:  # duplicate a run (lines, sections)
            run = chars[pos : pos + rng.randrange(1, 200)]
            chars[pos:pos] = run
        elif chars:  # replace one character
            chars[min(pos, len(chars) - 1)] = rng.choice(ALPHABET)
    return "".join(chars), fmt


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_mutated())
def test_mutated_files_raise_only_pipetrack_errors(case: tuple[str, str]) -> None:
    text, fmt = case
    try:
        system = loads(text, format=fmt, path="mutated")  # type: ignore[arg-type]
    except PipetrackError as exc:
        message = str(exc)
        system = None
    if system is None:
        assert message
        assert "\n" not in message
        return
    # what loads evaluates: anything else would be a reader bug
    X = np.array([[0.5 * (v.range[0] + v.range[1]) for v in system.inputs]])
    try:
        out = system.evaluate(X)
    except PipetrackError:
        return
    assert out.shape == (1, len(system.outputs))

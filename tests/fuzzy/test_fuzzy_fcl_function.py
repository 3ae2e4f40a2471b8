"""jFuzzyLogic's FUNCTION terms in FCL (issue 22).

jFuzzyLogic (``membership/MembershipFunctionFuncion.java``, grammar ``fcl/Fcl.g``
``function``/``fun_pm``) evaluates a FUNCTION term's formula (numbers, the
input variables' current values, ``+ - * / ^ %`` and ``exp ln log sin cos tan
abs``) and puts a singleton of height 1 there; ``COGS`` is the weighted
average of the singletons. pipetrack parses the formula with its expression
language (never ``eval``) and reads a formula without variables as a constant
singleton, one affine in the inputs as a Sugeno ``linear`` output and any
other formula of the inputs as a Takagi-Sugeno ``function`` term (the
formula at the inputs), all exact under COGS; the expected values below are
computed by hand from that definition.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import FisFormatError, FuzzyError
from pipetrack.fuzzy import dumps, loads
from pipetrack.fuzzy.expression import affine, parse, to_fuzzylite
from pipetrack.fuzzy.io_fcl import loads_fcl

FCL = """FUNCTION_BLOCK f
VAR_INPUT
    a : REAL;
    b : REAL;
END_VAR
VAR_OUTPUT
    y : REAL;
END_VAR
FUZZIFY a
    TERM lo := (0, 1) (1, 0);
    TERM hi := (0, 0) (1, 1);
END_FUZZIFY
FUZZIFY b
    TERM lo := (0, 1) (1, 0);
    TERM hi := (0, 0) (1, 1);
END_FUZZIFY
DEFUZZIFY y
    TERM lin := FUNCTION 2 * a - (b + 1) / 2 + exp(0);
    TERM k := FUNCTION (3 + 4) * log(100);
    TERM other := FUNCTION a * 3;
    RANGE := (-5 .. 20);
    METHOD : COGS;
END_DEFUZZIFY
RULEBLOCK r
    RULE 1 : IF a IS lo THEN y IS lin;
    RULE 2 : IF a IS hi THEN y IS k;
    RULE 3 : IF b IS hi THEN y IS other;
END_RULEBLOCK
END_FUNCTION_BLOCK
"""


def test_function_terms_are_singletons_at_the_formula() -> None:
    system = loads(FCL, format="fcl", path="f.fcl")
    terms = {t.name: (t.mf, t.params) for t in system.outputs[0].terms}
    assert terms == {
        "lin": ("linear", (2.0, -0.5, 0.5)),
        "k": ("constant", (14.0,)),  # log is base 10 in jFuzzyLogic (MffLog)
        "other": ("linear", (3.0, 0.0, 0.0)),
    }
    X = np.random.default_rng(1).uniform(0, 1, size=(20, 2))
    a, b = X[:, 0], X[:, 1]
    w = [1 - a, a, b]  # the point lists' memberships
    z = [2 * a - (b + 1) / 2 + 1, np.full_like(a, 14.0), 3 * a]
    expected = sum(wi * zi for wi, zi in zip(w, z, strict=True)) / sum(w)
    assert np.allclose(system.evaluate(X)[:, 0], expected, rtol=1e-12)
    again = loads(dumps(system, format="fcl"), format="fcl")
    assert np.allclose(again.evaluate(X), system.evaluate(X), rtol=1e-12)


@pytest.mark.parametrize(
    ("formula", "value"),
    [
        ("a * b", lambda a, b: a * b),
        ("a ^ 2", lambda a, b: a**2),
        ("exp(a)", lambda a, b: np.exp(a)),
        ("1 / a", lambda a, b: 1 / a),
        ("(a * 3.0) + 5 * SIN(b)", lambda a, b: 3 * a + 5 * np.sin(b)),  # any case: Mff*
        ("LN(a + 1) - log(100 * b)", lambda a, b: np.log(a + 1) - np.log10(100 * b)),
        ("abs(a - b) % 0.5", lambda a, b: np.remainder(np.abs(a - b), 0.5)),
        ("(a - b) % 0.3", lambda a, b: np.fmod(a - b, 0.3)),  # Java's %: MffModulus
    ],
)
def test_function_terms_of_the_inputs_are_singletons_where_the_formula_is(
    formula: str, value: object
) -> None:
    """A FUNCTION neither constant nor affine: a singleton at its value (COGS: exact)."""
    text = FCL.replace("a * 3;", f"{formula};")
    system = loads(text, format="fcl", path="f.fcl")
    other = system.outputs[0].terms[2]
    assert (other.mf, other.formula, other.function_set) == ("function", formula, "jfuzzylogic")
    X = np.random.default_rng(2).uniform(0.05, 1, size=(30, 2))
    a, b = X[:, 0], X[:, 1]
    w = [1 - a, a, b]
    z = [2 * a - (b + 1) / 2 + 1, np.full_like(a, 14.0), value(a, b)]  # type: ignore[operator]
    expected = sum(wi * zi for wi, zi in zip(w, z, strict=True)) / sum(w)
    assert np.allclose(system.evaluate(X)[:, 0], expected, rtol=1e-12)
    assert np.allclose(system.evaluate(X[:1])[0], expected[0], rtol=1e-12)  # one row too
    written = dumps(system, format="fcl")
    assert f"TERM other := FUNCTION {formula};" in written
    again = loads(written, format="fcl")
    assert again.outputs == system.outputs
    assert np.allclose(again.evaluate(X), system.evaluate(X), rtol=1e-12)
    # .fll: the formula in FuzzyLite's names (its log is natural: ln -> log, log -> log10,
    # Java's % -> fmod), the same values
    fll = loads(dumps(system, format="fll"), format="fll")
    assert fll.outputs[0].terms[2].function_set == "fuzzylite"
    assert np.allclose(fll.evaluate(X), system.evaluate(X), rtol=1e-12)
    with pytest.raises(FuzzyError, match=r"Function term: \.fis cannot .* expected FCL or \.fll"):
        dumps(system, format="fis")


def test_function_terms_of_the_inputs_where_they_cannot_be_exact_are_errors() -> None:
    """In FUZZIFY (a set moving with the inputs) or under COG: errors naming term and line."""
    lines = FCL.splitlines()  # b's term hi (the last FUZZIFY's) becomes a FUNCTION of a
    at = max(i for i, ln in enumerate(lines) if ln == "    TERM hi := (0, 0) (1, 1);")
    lines[at] = "    TERM hi := FUNCTION a * a;"
    with pytest.raises(FisFormatError, match="term 'hi' of input 'b': a FUNCTION") as info:
        loads("\n".join(lines), format="fcl", path="f.fcl")
    assert info.value.line == at + 1
    cog = (
        FCL.replace(
            "TERM lin := FUNCTION 2 * a - (b + 1) / 2 + exp(0);", "TERM lin := (0, 1) (1, 0);"
        )
        .replace("TERM k := FUNCTION (3 + 4) * log(100);", "TERM k := (0, 0) (1, 1);")
        .replace("a * 3;", "sin(a);")
        .replace("METHOD : COGS;", "METHOD : COG;")
    )
    with pytest.raises(
        FisFormatError, match="term 'other' of output 'y' is a singleton, but METHOD is COG"
    ) as info:
        loads(cog, format="fcl", path="f.fcl")
    assert info.value.line == cog.splitlines().index("    TERM other := FUNCTION sin(a);") + 1


@pytest.mark.parametrize(
    ("formula", "fragment"),
    [
        ("c + 1", "unknown name 'c'"),
        ("sqrt(2)", "unknown function 'sqrt'"),  # not one of jFuzzyLogic's functions
        ("2 +", "FUNCTION"),
    ],
)
def test_function_terms_pipetrack_cannot_hold_are_clear_errors(
    formula: str, fragment: str
) -> None:
    text = FCL.replace("a * 3;", f"{formula};")
    with pytest.raises(FisFormatError) as info:
        loads(text, format="fcl", path="f.fcl")
    assert fragment in str(info.value)
    assert info.value.line == text.splitlines().index(f"    TERM other := FUNCTION {formula};") + 1


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("3", ((0.0, 0.0), 3.0)),
        ("x", ((1.0, 0.0), 0.0)),
        ("-(x - 2 * y) / 4 + 1", ((-0.25, 0.5), 1.0)),
        ("2 * (3 * x) - x", ((5.0, 0.0), 0.0)),
        ("abs(-2) * y + exp(0)", ((0.0, 2.0), 1.0)),
        ("x * y", None),
        ("x / (y - y)", None),
        ("abs(x)", None),
        ("x ^ 1", None),  # a power of a variable is not taken apart
    ],
)
def test_affine_decides_on_the_tree(
    text: str, expected: tuple[tuple[float, ...], float] | None
) -> None:
    expr = parse(text, function_set="jfuzzylogic", variables=("x", "y"))
    assert affine(expr, ("x", "y")) == expected


_ATOMS = st.sampled_from(["x", "y", "2", "0.5", "-3", "ln(2)", "abs(-1)"])


@st.composite
def _formulas(draw: st.DrawFn, depth: int = 0) -> str:
    if depth > 3 or draw(st.booleans()):
        return draw(_ATOMS)
    op = draw(st.sampled_from(["+", "-", "*", "/", "^"]))
    return f"({draw(_formulas(depth + 1))} {op} {draw(_formulas(depth + 1))})"


@settings(max_examples=80, deadline=None, derandomize=True)
@given(text=_formulas())
def test_affine_agrees_with_evaluation(text: str) -> None:
    """Whenever ``affine`` gives ``(p, c)``, the formula is ``p . v + c`` everywhere."""
    expr = parse(text, function_set="jfuzzylogic", variables=("x", "y"))
    form = affine(expr, ("x", "y"))
    if form is None:
        return
    (px, py), c = form
    x, y = np.array([0.3, -1.7, 2.0]), np.array([1.1, 0.4, -2.5])
    got = expr.evaluate({"x": x, "y": y})
    assert np.allclose(got, px * x + py * y + c, rtol=1e-9, atol=1e-9, equal_nan=True)


def test_an_input_named_x_is_the_input_in_a_function_term() -> None:
    """FuzzyLite's Function reads x as the rule's degree; jFuzzyLogic's FUNCTION as a variable."""
    text = (
        FCL.replace("    a : REAL;\n", "    x : REAL;\n")
        .replace("FUZZIFY a", "FUZZIFY x")
        .replace("2 * a - (b + 1) / 2 + exp(0)", "x * x")
        .replace("a * 3;", "b * b;")
        .replace("IF a IS", "IF x IS")
    )
    s = loads(text, format="fcl")
    # x = 0.5, b = 0.5: w = (0.5, 0.5, 0.5), z = (0.25, 14, 0.25): y = 14.5 / 3
    np.testing.assert_allclose(s.evaluate([[0.5, 0.5]]), [[14.5 / 3]], rtol=1e-12)


ACCU_MAX = """FUNCTION_BLOCK m
VAR_INPUT
    a : REAL;
END_VAR
VAR_OUTPUT
    y : REAL;
END_VAR
FUZZIFY a
    TERM lo := (0, 1) (1, 0);
    TERM hi := (0, 0) (1, 1);
END_FUZZIFY
DEFUZZIFY y
    TERM k := 2;
    TERM f := FUNCTION a * a;
    TERM g := FUNCTION a * a;
    METHOD : COGS;
END_DEFUZZIFY
RULEBLOCK r
    ACCU : MAX;
    RULE 1 : IF a IS lo THEN y IS k;
    RULE 2 : IF a IS hi THEN y IS k WITH 0.5;
    RULE 3 : IF a IS hi THEN y IS f;
    RULE 4 : IF a IS lo THEN y IS g;
END_RULEBLOCK
END_FUNCTION_BLOCK
"""


def test_function_terms_under_cogs_with_accu_max_combine_by_singleton() -> None:
    """jFuzzyLogic's DefuzzifierDiscrete: the degrees at one singleton combine by ACCU first.

    f and g are one formula, so one singleton (its value a^2). a = 0.3: w_k =
    max(0.7, 0.5 * 0.3) = 0.7, w_f = max(0.3, 0.7) = 0.7, y = (0.7 * 2 + 0.7 *
    0.09) / 1.4 = 1.045 (summed per rule it would be 1.49 / 1.7). a = 0.8: w_k =
    max(0.2, 0.4) = 0.4, w_f = max(0.8, 0.2) = 0.8, y = (0.8 + 0.8 * 0.64) / 1.2.
    """
    s = loads(ACCU_MAX, format="fcl")
    got = s.evaluate([[0.3], [0.8]])[:, 0]
    np.testing.assert_allclose(got, [1.045, (0.8 + 0.8 * 0.64) / 1.2], rtol=1e-12)
    back = loads(dumps(s, format="fcl"), format="fcl")  # dialect=jfuzzylogic keeps it
    np.testing.assert_allclose(back.evaluate([[0.3], [0.8]])[:, 0], got, rtol=1e-12)


def test_to_fuzzylite_renames_jfuzzylogic_functions() -> None:
    expr = parse("-LN(a) % 2 + log(b) ^ 2", function_set="jfuzzylogic", variables=("a", "b"))
    assert to_fuzzylite(expr) == "(fmod((-log(a)), 2.0) + (log10(b) ^ 2.0))"
    with pytest.raises(FuzzyError, match="expected 'jfuzzylogic'"):
        to_fuzzylite(parse("log(a)", function_set="fuzzylite", variables=("a",)))


BOUND = """FUNCTION_BLOCK f
VAR_INPUT
    a : REAL;
    p : REAL;
END_VAR
VAR_OUTPUT
    y : REAL;
END_VAR
FUZZIFY a
    TERM lo := (0, 1) (1, 0);
    TERM hi := (0, 0) (1, 1);
END_FUZZIFY
DEFUZZIFY y
    TERM t := FUNCTION a * p;
    TERM u := FUNCTION sin(a) * p - p % 2;
    METHOD : COGS;
END_DEFUZZIFY
RULEBLOCK r
    RULE 1 : IF a IS lo THEN y IS t;
    RULE 2 : IF a IS hi THEN y IS u;
END_RULEBLOCK
END_FUNCTION_BLOCK
"""


def test_function_terms_take_a_bound_parameter_s_value() -> None:
    """jFuzzyLogic reads a variable's current value; p bound to 3 (no FUZZIFY): a parameter.

    t = 3 a (affine: linear), u = 3 sin(a) - 1; a = 0.5: y = 0.5 * 1.5 + 0.5 * (3 sin 0.5 - 1).
    """
    s = loads_fcl(BOUND, parameters={"p": 3.0})
    assert s.input_names == ("a",)
    t, u = s.outputs[0].terms
    assert (t.mf, t.params) == ("linear", (3.0, 0.0))
    assert (u.mf, u.expression.names) == ("function", frozenset({"a"}))
    np.testing.assert_allclose(
        s.evaluate([[0.5]]), [[0.5 * 1.5 + 0.5 * (3 * np.sin(0.5) - 1)]], rtol=1e-12
    )

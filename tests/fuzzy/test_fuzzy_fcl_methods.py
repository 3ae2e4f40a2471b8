"""FCL's per-output METHOD and jFuzzyLogic's recovery of ``DEFAULT = v`` (issue 22).

Every DEFUZZIFY block of FCL (IEC 61131-7; jFuzzyLogic's grammar ``fcl/Fcl.g``
``defuzzify_block``) holds its own ``METHOD``, and jFuzzyLogic gives each
output variable its own defuzzifier; pipetrack reads them into
``FuzzySystem(defuzz_methods=...)`` (a block without METHOD: COG,
jFuzzyLogic's default). ``DEFAULT = v`` (no ``:=``) is not FCL: Fcl.g's lexer
has no ``=`` token (it reports the character and skips it) and its ANTLR 3
parser's single-token insertion supplies the missing ``:=`` and ``;``, so
jFuzzyLogic reads ``DEFAULT := v;``; pipetrack accepts exactly that. The
expected values are computed by hand from the definitions quoted beside them.
"""

from __future__ import annotations

import numpy as np
import pytest

from pipetrack.errors import FisFormatError
from pipetrack.fuzzy import FuzzySystem, Rule, Term, Variable, dumps, loads

TWO = """FUNCTION_BLOCK two
VAR_INPUT
    a : REAL;
END_VAR
VAR_OUTPUT
    y : REAL;
    z : REAL;
END_VAR
FUZZIFY a
    TERM lo := (0, 1) (1, 0);
    TERM hi := (0, 0) (1, 1);
END_FUZZIFY
DEFUZZIFY y
    TERM one := 1;
    TERM three := 3;
    METHOD : COGS;
    DEFAULT := 0;
END_DEFUZZIFY
DEFUZZIFY z
    TERM zlo := TRIAN 0 2 4;
    TERM zhi := TRIAN 4 6 8;
    RANGE := (0 .. 8);
    METHOD : MM;
END_DEFUZZIFY
RULEBLOCK r
    AND : MIN;
    ACT : MIN;
    ACCU : MAX;
    RULE 1 : IF a IS lo THEN y IS one, z IS zlo;
    RULE 2 : IF a IS hi THEN y IS three, z IS zhi;
END_RULEBLOCK
END_FUNCTION_BLOCK
"""


def test_each_defuzzify_block_keeps_its_method() -> None:
    s = loads(TWO, format="fcl", path="two.fcl")
    assert s.output_defuzz == ("wtaver", "mom")
    assert s.output_kinds == ("sugeno", "mamdani")
    # a = 0.25: w_lo = 0.75, w_hi = 0.25. y (COGS): (0.75 * 1 + 0.25 * 3) / 1 = 1.5.
    # z (MM): zlo clipped at 0.75 is the highest, its plateau [1.5, 2.5]: mean 2.
    np.testing.assert_allclose(s.evaluate([[0.25]]), [[1.5, 2.0]], rtol=0, atol=1e-9)
    # a = 0.75: y = 0.25 + 0.75 * 3 = 2.5; z: zhi's plateau [5.5, 6.5], mean 6
    np.testing.assert_allclose(s.evaluate([[0.75]]), [[2.5, 6.0]], rtol=0, atol=1e-9)
    back = loads(dumps(s, format="fcl"), format="fcl")
    assert back.output_defuzz == s.output_defuzz
    X = np.linspace(0.0, 1.0, 21)[:, None]
    np.testing.assert_allclose(back.evaluate(X), s.evaluate(X), rtol=0, atol=1e-12)


def test_a_block_without_method_is_cog_and_singletons_there_are_errors() -> None:
    text = TWO.replace("    METHOD : MM;\n", "")
    assert loads(text, format="fcl").output_defuzz == ("wtaver", "centroid")
    bad = text.replace("TERM zhi := TRIAN 4 6 8;", "TERM zhi := 6;")
    with pytest.raises(FisFormatError, match="term 'zhi' of output 'z' is a singleton") as info:
        loads(bad, format="fcl", path="two.fcl")
    assert info.value.line == bad.splitlines().index("    TERM zhi := 6;") + 1


NO_FIRE = """FUNCTION_BLOCK d
VAR_INPUT
    a : REAL;
END_VAR
VAR_OUTPUT
    y : REAL;
END_VAR
FUZZIFY a
    TERM mid := TRIAN 1 2 3;
END_FUZZIFY
DEFUZZIFY y
    DEFAULT = 7
    TERM two := 2;
    METHOD : COGS;
END_DEFUZZIFY
RULEBLOCK r
    RULE 1 : IF a IS mid THEN y IS two;
END_RULEBLOCK
END_FUNCTION_BLOCK
"""


@pytest.mark.parametrize("line", ["DEFAULT = 7", "DEFAULT=7;", "DEFAULT = +7.0e0", "default = 7"])
def test_default_equals_is_read_as_jfuzzylogic_recovers_it(line: str) -> None:
    s = loads(NO_FIRE.replace("DEFAULT = 7", line), format="fcl", path="d.fcl")
    assert s.no_fire_value == (7.0,)
    # a = 0 and a = 5: 'mid' is 0, no rule fires, the default; a = 2: the singleton 2
    np.testing.assert_allclose(s.evaluate([[0.0], [2.0], [5.0]])[:, 0], [7.0, 2.0, 7.0])


@pytest.mark.parametrize(
    "line",
    [
        "DEFAULT = NC",  # not a number: no value to keep
        "DEFAULT = 7 TERM x := 1;",  # more on its line
        "DEFAULT = 7.",  # not Fcl.g's REAL
        "DEFAULT == 7",
    ],
)
def test_other_default_lines_stay_errors_naming_the_line(line: str) -> None:
    text = NO_FIRE.replace("DEFAULT = 7", line)
    with pytest.raises(FisFormatError) as info:
        loads(text, format="fcl", path="d.fcl")
    assert info.value.line == text.splitlines().index(f"    {line}") + 1


def test_pipetrack_fcl_keeps_its_sugeno_sum_under_accu_max() -> None:
    """pipetrack's own FCL (its pragma, no dialect=): a Sugeno output sums per rule, as written.

    MATLAB's Sugeno ignores AggMethod: x = 0.25 gives w = (0.75, 0.25 * 0.5) on
    the same constant 2 and the weighted average 2 whatever ACCU says; the file
    used to be refused on reading ("conclude the same singleton").
    """
    x = Variable(
        "x", (0.0, 1.0), (Term("lo", "linzmf", (0.0, 1.0)), Term("hi", "linsmf", (0.0, 1.0)))
    )
    y = Variable(
        "y", (0.0, 4.0), (Term("two", "constant", (2.0,)), Term("four", "constant", (4.0,)))
    )
    rules = (Rule((1,), (1,)), Rule((2,), (1,), 0.5), Rule((2,), (2,)))
    s = FuzzySystem(
        "s", (x,), (y,), rules, kind="sugeno", agg_method="max", defuzz_method="wtaver"
    )
    text = dumps(s, format="fcl")
    assert "ACCU : MAX;" in text
    back = loads(text, format="fcl")
    # x = 0.25: (0.75 * 2 + 0.125 * 2 + 0.25 * 4) / (0.75 + 0.125 + 0.25) = 2.75 / 1.125
    np.testing.assert_allclose(back.evaluate([[0.25]]), [[2.75 / 1.125]], rtol=1e-12)
    np.testing.assert_allclose(back.evaluate([[0.25]]), s.evaluate([[0.25]]), rtol=1e-12)

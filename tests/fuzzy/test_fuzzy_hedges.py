"""FuzzyLite's hedges (issue 22): not, very, somewhat, extremely, seldom and any.

The formulas are FuzzyLite's own (``src/hedge/{Not,Very,Somewhat,Extremely,
Seldom,Any}.cpp`` in fuzzylite 7, ``fuzzylite/hedge.py`` in pyfuzzylite 8):
not ``1 - x``, very ``x^2``, somewhat ``sqrt(x)``, extremely ``2x^2`` for
``x <= 0.5`` else ``1 - 2(1 - x)^2``, seldom ``sqrt(x/2)`` for ``x <= 0.5`` else
``1 - sqrt((1 - x)/2)``, any ``1``; a proposition's hedges apply right to left,
the one next to the term first (``Antecedent.activation_degree``). The
corpus files ``fuzzylite/hedges_fl.fll`` and ``hedges_ts.fll`` are checked
against pyfuzzylite 8.0.6's outputs by ``test_fuzzy_corpus.py``; here the
formulas are pinned by hand.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import FisFormatError, FuzzyError
from pipetrack.fuzzy import Rule, dumps, load, loads
from pipetrack.fuzzy.rules import apply_hedge

CORPUS = Path(__file__).parent / "corpus" / "fuzzylite"


@pytest.mark.parametrize(
    ("words", "x", "expected"),
    [
        ("extremely", 0.2, 2 * 0.2**2),
        ("extremely", 0.5, 2 * 0.5**2),  # x <= 0.5 is the first branch
        ("extremely", 0.7, 1 - 2 * 0.3**2),
        ("seldom", 0.2, math.sqrt(0.1)),
        ("seldom", 0.7, 1 - math.sqrt(0.15)),
        ("very", 0.7, 0.49),
        ("somewhat", 0.49, 0.7),
        ("not", 0.7, 0.3),
        ("not very", 0.7, 1 - 0.49),  # right to left: very first
        ("very not", 0.7, 0.09),  # not first
        ("not extremely", 0.7, 2 * 0.3**2),
        ("somewhat extremely", 0.2, math.sqrt(0.08)),
    ],
)
def test_hedges_follow_fuzzylite_formulas(words: str, x: float, expected: float) -> None:
    assert apply_hedge(np.array([x]), words)[0] == pytest.approx(expected, abs=1e-15)


@settings(max_examples=50, deadline=None, derandomize=True)
@given(
    x=st.floats(0.0, 1.0),
    words=st.lists(
        st.sampled_from(["not", "very", "somewhat", "extremely", "seldom"]), max_size=4
    ),
)
def test_hedged_memberships_stay_in_unit_interval(x: float, words: list[str]) -> None:
    if not words:
        return
    v = apply_hedge(np.array([x]), " ".join(words))[0]
    assert -1e-12 <= v <= 1 + 1e-12


def test_extremely_and_seldom_are_inverse_s_curves() -> None:
    """seldom is extremely's inverse on [0, 1] (both FuzzyLite sources)."""
    x = np.linspace(0, 1, 101)
    assert np.allclose(apply_hedge(apply_hedge(x, "extremely"), "seldom"), x, atol=1e-12)


def _extremely(x: float) -> float:
    return 2 * x * x if x <= 0.5 else 1 - 2 * (1 - x) ** 2


def _seldom(x: float) -> float:
    return math.sqrt(x / 2) if x <= 0.5 else 1 - math.sqrt((1 - x) / 2)


@pytest.mark.parametrize("level", [0.2, 0.5, 0.75])
def test_hedges_ts_hand_computed(level: float) -> None:
    """``hedges_ts.fll`` from the formulas (no engine involved).

    A hedged conclusion hedges the rule's degree, and FuzzyLite carries the
    hedged degree on to the next conclusion (``Consequent.modify`` reassigns
    ``activation_degree``): rule 4's flow weight is extremely(somewhat(w)).
    """
    system = load(CORPUS / "hedges_ts.fll")
    low = min(max((0.6 - level) / 0.6, 0.0), 1.0)  # Ramp 0.6 0 (falling)
    high = min(max((level - 0.4) / 0.6, 0.0), 1.0)  # Ramp 0.4 1
    w1, w2 = _extremely(low), _seldom(high)
    w3 = 0.3 * math.sqrt(1 - _extremely(high))  # somewhat not extremely, weight 0.3
    w4 = high
    valve = (w1 * 90 + w2 * 5 + w3 * 50 + math.sqrt(w4) * 50) / (w1 + w2 + w3 + math.sqrt(w4))
    f1, f2, f4 = w1**2, w2, _extremely(math.sqrt(w4))  # very; none; extremely after somewhat
    flow = (f1 * 9 + f2 * 1 + f4 * 1) / (f1 + f2 + f4)
    got = system.evaluate([level])[0]
    assert got[0] == pytest.approx(valve, rel=1e-12)
    assert got[1] == pytest.approx(flow, rel=1e-12)


def _fll(rule: str) -> str:
    text = (CORPUS / "hedges_fl.fll").read_text(encoding="utf-8")
    head = text.partition("  rule:")[0]
    return f"{head}  rule: {rule}\n"


def test_any_is_a_dont_care_under_and() -> None:
    a = loads(_fll("if dist is near and speed is any then brake is hard"), format="fll")
    b = loads(_fll("if dist is near then brake is hard"), format="fll")
    assert a.rules == b.rules


@pytest.mark.parametrize(
    "rule",
    ["if dist is near or speed is any then brake is hard", "if speed is any then brake is hard"],
)
def test_any_alone_or_under_or_fires_with_degree_one(rule: str) -> None:
    # FuzzyLite's Any hedge is 1, and S(1, a) = 1 for every S-norm: the rule fires fully
    system = loads(_fll(rule), format="fll")
    assert system.rules[0].antecedent_hedges[1] == "any"
    X = np.random.default_rng(5).uniform([0, -1], [10, 1], size=(20, 2))
    np.testing.assert_array_equal(system.evaluate_full(X).firing, np.ones((20, 1)))
    again = loads(dumps(system, format="fll"), format="fll")
    assert again.rules == system.rules
    with pytest.raises(FuzzyError, match="FuzzyLite's words"):
        dumps(system, format="fis")


@pytest.mark.parametrize(
    ("rule", "fragment"),
    [
        ("if dist is near and speed is not any then brake is hard", "not any"),
        ("if dist is near then brake is very hard", "Takagi-Sugeno outputs only"),  # Mamdani
        ("if dist is near then brake is not hard", "Takagi-Sugeno outputs only"),
    ],
)
def test_hedge_constructs_pipetrack_cannot_hold_are_clear_errors(rule: str, fragment: str) -> None:
    with pytest.raises(FisFormatError) as info:
        loads(_fll(rule), format="fll", path="h.fll")
    assert fragment in str(info.value)
    assert info.value.line == _fll(rule).count("\n")


def test_hedge_words_round_trip_through_fll_and_are_refused_by_fis() -> None:
    system = load(CORPUS / "hedges_fl.fll")
    again = loads(dumps(system, format="fll"), format="fll")
    assert again.rules == system.rules
    X = np.random.default_rng(0).uniform([0, -1], [10, 1], size=(50, 2))
    assert np.allclose(again.evaluate(X), system.evaluate(X), equal_nan=True)
    with pytest.raises(FuzzyError, match="FuzzyLite's words"):
        dumps(system, format="fis")


def test_rule_checks_its_hedge_words() -> None:
    assert Rule((1,), (1,), antecedent_hedges=("not  extremely",)).antecedent_hedges == (
        "not extremely",
    )
    with pytest.raises(FuzzyError, match="chain of FuzzyLite hedges"):
        Rule((1,), (1,), antecedent_hedges=("rather",))
    assert Rule((1,), (1,), consequent_hedges=("very",)).consequent_hedges == ("very",)
    with pytest.raises(FuzzyError, match="chain of FuzzyLite hedges"):
        Rule((1,), (1,), consequent_hedges=("any",))


def test_degree_hedges_on_a_mamdani_output_are_refused_when_compiled() -> None:
    system = load(CORPUS / "hedges_fl.fll")
    rules = (Rule((1, 0), (3,), consequent_hedges=("very",)), *system.rules[1:])
    hedged = dataclasses.replace(system, rules=rules)
    with pytest.raises(FuzzyError, match="Takagi-Sugeno outputs only"):
        hedged.evaluate([1.0, 0.0])


def test_hedged_conclusions_round_trip_through_fll() -> None:
    system = load(CORPUS / "hedges_ts.fll")
    assert system.rules[3].consequent_hedges == ("somewhat", "extremely somewhat")
    again = loads(dumps(system, format="fll"), format="fll")
    assert again.rules == system.rules


FIS = """[System]
Name='fl'
Type='sugeno'
NumInputs=2
NumOutputs=1
NumRules=3
AndMethod='prod'
OrMethod='probor'
ImpMethod='prod'
AggMethod='sum'
DefuzzMethod='wtaver'

[Input1]
Name='e'
Enabled=1
Range=[-1 1]
NumMFs=2
MF1='n':'trimf',[-1 -0.5 0]
MF2='p':'trimf',[0 0.5 1]

[Input2]
Name='de'
Enabled=1
Range=[-1 1]
NumMFs=2
MF1='n':'zmf',[-0.8 0.2]
MF2='p':'smf',[-0.2 0.8]

[Output1]
Name='u'
Enabled=1
Range=[-1 1]
NumMFs=2
MF1='nb':'constant',[-1]
MF2='pb':'constant',[1]

[Rules]
1 1.30, 1 (1) : 1
-2.01 0.99, 2.20 (0.5) : 1
2 2.05, 2 (1) : 2
"""

FLL_TWIN = """Engine: fl
InputVariable: e
  range: -1 1
  term: n Triangle -1 -0.5 0
  term: p Triangle 0 0.5 1
InputVariable: de
  range: -1 1
  term: n ZShape -0.8 0.2
  term: p SShape -0.2 0.8
OutputVariable: u
  range: -1 1
  defuzzifier: WeightedAverage TakagiSugeno
  default: nan
  term: nb Constant -1
  term: pb Constant 1
RuleBlock: rules
  conjunction: AlgebraicProduct
  disjunction: AlgebraicSum
  rule: if e is n and de is extremely n then u is nb
  rule: if e is not seldom p and de is any then u is very pb with 0.5
  rule: if e is p or de is somewhat p then u is pb
"""


def test_fuzzylite_fis_hedge_codes_read_as_fuzzylite_reads_them() -> None:
    """FuzzyLite's ``FisImporter::translateProposition``: ``-2.01`` is ``not seldom``
    term 2, ``.3`` extremely, ``.05`` somewhat, ``.2`` very, ``.99`` any; the text
    then goes through FuzzyLite's own rule reading (the twin ``.fll`` here)."""
    fis = loads(FIS, format="fis", path="fl.fis")
    fll = loads(FLL_TWIN, format="fll", path="fl.fll")
    assert fis.dialect == "fuzzylite"
    assert fis.rules == fll.rules
    X = np.random.default_rng(2).uniform(-1, 1, size=(30, 2))
    assert np.allclose(fis.evaluate(X), fll.evaluate(X), equal_nan=True)


FCL_TWIN = """FUNCTION_BLOCK fl
VAR_INPUT
    e : REAL;
    de : REAL;
END_VAR
VAR_OUTPUT
    u : REAL;
END_VAR
FUZZIFY e
    RANGE := (-1.000 .. 1.000);
    TERM n := Triangle -1.000 -0.500 0.000;
    TERM p := Triangle 0.000 0.500 1.000;
END_FUZZIFY
FUZZIFY de
    RANGE := (-1.000 .. 1.000);
    TERM n := ZShape -0.800 0.200;
    TERM p := SShape -0.200 0.800;
END_FUZZIFY
DEFUZZIFY u
    RANGE := (-1.000 .. 1.000);
    TERM nb := Constant -1.000;
    TERM pb := Constant 1.000;
    METHOD : COGS;
    DEFAULT := nan;
END_DEFUZZIFY
RULEBLOCK rules
    AND : PROD;
    OR : ASUM;
    RULE 1 : if e is n and de is extremely n then u is nb;
    RULE 2 : if e is not seldom p and de is very not n then u is pb with 0.5;
    RULE 3 : if e is p or de is somewhat p then u is pb;
END_RULEBLOCK
END_FUNCTION_BLOCK
"""


def test_fuzzylite_fcl_rules_keep_their_hedges() -> None:
    """FuzzyLite's FCL holds its own rule text (``FclExporter``), hedges included."""
    fcl = loads(FCL_TWIN, format="fcl", path="fl.fcl")
    twin = FLL_TWIN.replace("de is any then u is very pb", "de is very not n then u is pb")
    fll = loads(twin, format="fll", path="fl.fll")
    assert fcl.dialect == "fuzzylite"
    assert fcl.rules == fll.rules
    with pytest.raises(FisFormatError, match="hedge on the conclusion"):
        loads(FCL_TWIN.replace("then u is nb", "then u is very nb"), format="fcl")

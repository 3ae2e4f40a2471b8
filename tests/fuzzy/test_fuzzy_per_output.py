"""Per-output defuzzifiers and Tsukamoto outputs (issue 22).

FuzzyLite gives every output variable its own defuzzifier, so one engine can
hold Mamdani and Takagi-Sugeno outputs side by side (its ``hybrid/``
examples); pipetrack holds that as ``FuzzySystem.defuzz_methods``, one
method per output, each output's kind following from its method. A
weighted defuzzifier over monotonic terms is Tsukamoto's (FuzzyLite 8
``WeightedDefuzzifier.infer_type``): ``y = sum_k w_k z_k / sum_k w_k`` with
``z_k = mu_k^-1(w_k)``, the point where the term reaches the degree
(``Term.tsukamoto``), the degrees of rules concluding one term summed first
(``Aggregated.grouped_terms``). ``corpus/fuzzylite/hybrid.fll`` and
``tsukamoto.fll`` are checked against pyfuzzylite 8.0.6 by
``test_fuzzy_corpus.py``; here the formulas are pinned by hand.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import FisFormatError, FuzzyError
from pipetrack.fuzzy import FuzzySystem, Rule, Term, Variable, dumps, loads, membership

X = Variable("x", (0.0, 1.0), (Term("lo", "linzmf", (0.0, 1.0)), Term("hi", "linsmf", (0.0, 1.0))))


def _tsukamoto(*, rules: tuple[Rule, ...] | None = None) -> FuzzySystem:
    # up: Ramp 0 10 (z = 10 w); down: Ramp 10 2 (z = 10 - 8 w)
    y = Variable(
        "y", (0.0, 10.0), (Term("up", "linsmf", (0.0, 10.0)), Term("down", "linzmf", (2.0, 10.0)))
    )
    rules = rules or (Rule((1,), (1,)), Rule((2,), (2,)))
    return FuzzySystem("t", (X,), (y,), rules, kind="sugeno", defuzz_method="wtaver")


def test_tsukamoto_weighted_average_of_the_inverses_by_hand() -> None:
    # x = 0.2: w_lo = 0.8, z_up = 10 * 0.8 = 8; w_hi = 0.2, z_down = 10 - 8 * 0.2 = 8.4
    # y = (0.8 * 8 + 0.2 * 8.4) / (0.8 + 0.2) = 8.08
    s = _tsukamoto()
    assert s.is_tsukamoto(0)
    np.testing.assert_allclose(s.evaluate([[0.2]]), [[8.08]], rtol=0, atol=1e-12)
    ws = FuzzySystem(
        "t", s.inputs, s.outputs, s.rules, kind="sugeno", defuzz_method="wtsum"
    )  # weighted sum: the same numerator over no denominator
    np.testing.assert_allclose(ws.evaluate([[0.2]]), [[8.08]], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ws.evaluate([[0.5]]), [[0.5 * 5 + 0.5 * 6]], rtol=0, atol=1e-12)


def test_tsukamoto_sums_the_degrees_of_one_term_before_inverting() -> None:
    # both rules conclude 'up' (Ramp 0 10): x = 0.3 gives w = 0.7 + 0.3 * 0.5 = 0.85
    # and y = 0.85 * z(0.85) / 0.85 = 8.5; per rule it would be (0.7*7 + 0.15*1.5)/0.85
    s = _tsukamoto(rules=(Rule((1,), (1,)), Rule((2,), (1,), 0.5)))
    np.testing.assert_allclose(s.evaluate([[0.3]]), [[8.5]], rtol=0, atol=1e-12)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    mf=st.sampled_from(sorted(membership.MONOTONIC_MFS)),
    w=st.floats(0.02, 0.98),
    flip=st.booleans(),
)
def test_tsukamoto_inverse_reaches_the_degree(mf: str, w: float, flip: bool) -> None:
    params = {
        "linsmf": (1.0, 3.0),
        "linzmf": (1.0, 3.0),
        "rampmf": (3.0, 1.0) if flip else (1.0, 3.0),
        "sigmf": (-4.0 if flip else 4.0, 2.0),
        "smf": (1.0, 3.0),
        "zmf": (1.0, 3.0),
        "concavemf": (3.0, 2.0) if flip else (1.0, 2.0),
        "arcmf": (3.0, 1.0) if flip else (1.0, 3.0),
    }[mf]
    z = membership.tsukamoto(mf, params, w)
    assert float(membership.evaluate(mf, params, z)) == pytest.approx(w, abs=1e-9)


def test_tsukamoto_rejects_a_non_monotonic_term() -> None:
    with pytest.raises(FuzzyError, match="not monotonic"):
        membership.tsukamoto("trimf", (0.0, 1.0, 2.0), 0.5)
    y = Variable("y", (0.0, 1.0), (Term("a", "linsmf", (0.0, 1.0)), Term("b", "constant", (1.0,))))
    with pytest.raises(FuzzyError, match="Tsukamoto output, only monotonic"):
        FuzzySystem("t", (X,), (y,), (Rule((1,), (1,)),), kind="sugeno", defuzz_method="wtaver")


def _hybrid(methods: tuple[str, ...] | None) -> FuzzySystem:
    a, b = Term("a", "trimf", (0.0, 2.0, 6.0)), Term("b", "trapmf", (3.0, 6.0, 8.0, 10.0))
    m = Variable("m", (0.0, 10.0), (a, b))
    g = Variable(
        "g", (0.0, 10.0), (Term("a", "constant", (2.0,)), Term("b", "linear", (4.0, 3.0)))
    )
    outs = (m, m.__class__("m2", m.range, m.terms), g) if methods else (m,)
    rules = (
        Rule((1,), (1, 2, 1) if methods else (1,)),
        Rule((2,), (2, 1, 2) if methods else (2,)),
    )
    return FuzzySystem("h", (X,), outs, rules, defuzz_methods=methods)  # type: ignore[arg-type]


def test_each_output_defuzzifies_with_its_own_method() -> None:
    s = _hybrid(("centroid", "mom", "wtaver"))
    assert s.output_kinds == ("mamdani", "mamdani", "sugeno")
    assert s.kind == "mamdani"  # the default stays
    assert s.defuzz_method == "centroid"
    X_ = np.linspace(0.0, 1.0, 11)[:, None]
    out = s.evaluate(X_)
    # each Mamdani output as its own one-method system, the same rules
    for o, method in ((0, "centroid"), (1, "mom")):
        alone = FuzzySystem(
            "a",
            (X,),
            (s.outputs[o],),
            tuple(Rule(r.antecedent, (r.consequent[o],)) for r in s.rules),
            defuzz_method=method,  # type: ignore[arg-type]
        )
        np.testing.assert_allclose(out[:, o], alone.evaluate(X_)[:, 0], rtol=0, atol=1e-12)
    # the Sugeno one by hand: (w_lo * 2 + w_hi * (4 x + 3)) / (w_lo + w_hi), w_lo + w_hi = 1
    x = X_[:, 0]
    np.testing.assert_allclose(out[:, 2], (1 - x) * 2 + x * (4 * x + 3), rtol=0, atol=1e-12)
    assert out.shape == (11, 3)
    assert s.explain([0.4]).grids[2].tolist() == [2.0, 4.6]  # the Sugeno output's values


def test_one_method_for_all_is_stored_as_none_and_bad_lists_are_errors() -> None:
    s = _hybrid(None)
    same = FuzzySystem("h", s.inputs, s.outputs, s.rules, defuzz_methods=("centroid",))
    assert same.defuzz_methods is None
    assert same == s
    with pytest.raises(FuzzyError, match="expected 1 \\(one per output\\)"):
        FuzzySystem("h", s.inputs, s.outputs, s.rules, defuzz_methods=("centroid", "mom"))
    with pytest.raises(FuzzyError, match="defuzz_methods entry for 'm'"):
        FuzzySystem("h", s.inputs, s.outputs, s.rules, defuzz_methods=("median",))  # type: ignore[arg-type]
    with pytest.raises(FuzzyError, match="Sugeno output 'm' term 'a' uses 'trimf'"):
        FuzzySystem("h", s.inputs, s.outputs, s.rules, defuzz_methods=("wtaver",))


def test_writers_hold_per_output_defuzzifiers_or_name_them() -> None:
    s = _hybrid(("centroid", "mom", "wtaver"))
    back = loads(dumps(s, format="fll"), format="fll")
    assert back.output_defuzz == s.output_defuzz
    X_ = np.linspace(0.0, 1.0, 7)[:, None]
    np.testing.assert_allclose(back.evaluate(X_), s.evaluate(X_), rtol=0, atol=1e-9)
    # FCL: each DEFUZZIFY block's METHOD is read back as that output's (io_fcl._methods)
    fcl = loads(dumps(s, format="fcl"), format="fcl")
    assert fcl.output_defuzz == s.output_defuzz
    np.testing.assert_allclose(fcl.evaluate(X_), s.evaluate(X_), rtol=0, atol=1e-9)
    with pytest.raises(FuzzyError, match=r"outputs defuzzify differently .* cannot"):
        dumps(s, format="fis")
    t = _tsukamoto()
    assert "defuzzifier: WeightedAverage Tsukamoto" in dumps(t, format="fll")
    for fmt in ("fis", "fcl"):
        with pytest.raises(FuzzyError, match=r"output 'y' is Tsukamoto's .* cannot"):
            dumps(t, format=fmt)  # type: ignore[arg-type]


FUNCTION_FLL = """Engine: f
InputVariable: a
  enabled: true
  range: 0.000 4.000
  lock-range: false
  term: lo Ramp 4.000 0.000
  term: hi Ramp 0.000 4.000
OutputVariable: y
  enabled: true
  range: 0.000 4.000
  lock-range: false
  aggregation: none
  defuzzifier: WeightedAverage TakagiSugeno
  default: nan
  lock-previous: false
  term: square Function a^2
  term: twice Function 2 * x
OutputVariable: q
  enabled: true
  range: 0.000 4.000
  lock-range: false
  aggregation: none
  defuzzifier: WeightedAverage TakagiSugeno
  default: 0.500
  lock-previous: false
  term: next Function y + 1
  term: root Function sqrt(a - 2)
RuleBlock:
  enabled: true
  conjunction: none
  disjunction: none
  implication: none
  activation: General
  rule: if a is lo then y is square
  rule: if a is hi then y is twice
  rule: if a is any then q is next
  rule: if a is lo then q is root
"""


def test_function_outputs_are_formulas_of_the_inputs_by_hand() -> None:
    # FuzzyLite's Function.membership(x): the formula at the engine's values, x the
    # rule's degree. a = 1: w_lo = 0.75, w_hi = 0.25, z_square = 1, z_twice = 2 * 0.25
    # y = (0.75 * 1 + 0.25 * 0.5) / 1 = 0.875. q: 'a is any' has degree 1, z = y + 1,
    # and sqrt(1 - 2) is NaN at w_lo = 0.75, so q is NaN: FuzzyLite's default, 0.5.
    # a = 3: w_lo = 0.25, w_hi = 0.75, y = (0.25 * 9 + 0.75 * 1.5) / 1 = 3.375 and
    # q = (1 * 4.375 + 0.25 * 1) / 1.25 = 3.7
    s = loads(FUNCTION_FLL, format="fll")
    np.testing.assert_allclose(
        s.evaluate([[1.0], [3.0]]), [[0.875, 0.5], [3.375, 3.7]], rtol=0, atol=1e-12
    )
    assert s.evaluate([3.0]).tolist() == s.evaluate([[3.0]]).tolist()  # one row, same path


def test_function_outputs_round_trip_through_fll_and_are_refused_elsewhere() -> None:
    s = loads(FUNCTION_FLL, format="fll")
    back = loads(dumps(s, format="fll"), format="fll")
    assert back.outputs == s.outputs
    assert back.rules == s.rules
    for fmt in ("fis", "fcl"):
        with pytest.raises(FuzzyError, match="Function term"):
            dumps(s, format=fmt)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("old", "new", "fragment"),
    [
        # a later output (or itself) would be the previous evaluation's value: state
        ("Function a^2", "Function q + a", "unknown name 'q'; expected e, pi, a, x"),
        # a membership's formula is in x only
        ("term: hi Ramp 0.000 4.000", "term: hi Function a / 4", "unknown name 'a'"),
    ],
)
def test_function_formulas_naming_what_they_cannot_are_clear_errors(
    old: str, new: str, fragment: str
) -> None:
    with pytest.raises(FisFormatError, match=fragment) as info:
        loads(FUNCTION_FLL.replace(old, new), format="fll", path="f.fll")
    assert "f.fll" in str(info.value)


def test_systems_built_in_code_check_what_function_terms_name() -> None:
    s = loads(FUNCTION_FLL, format="fll")

    later = Term("square", "function", (), formula="q + a", variables=("x", "a", "q"))
    with pytest.raises(FuzzyError, match="names q; expected x, the inputs or the outputs"):
        s.with_term("y", "square", later)
    a = s.inputs[0]
    on_input = Term("hi", "function", (), formula="a / 4", variables=("x", "a"))
    with pytest.raises(FuzzyError, match="uses x only"):
        s.with_term(a.name, "hi", on_input)


def test_weighted_output_combining_one_terms_degrees_by_max_is_a_clear_error() -> None:
    # FuzzyLite 8 combines the degrees of one term by the output's aggregation
    # first (Aggregated.grouped_terms): under 'aggregation: Maximum', two rules on
    # 'Constant 2' at degrees 0.7 and 0.3 beside one on 'Constant 8' at 0.3 give
    # (max(0.7, 0.3) * 2 + 0.3 * 8) / (0.7 + 0.3) = 3.8 (pyfuzzylite 8.0.6 gives it
    # too), not the 3.38 of summed weights; pipetrack refuses it, naming the rule
    text = FUNCTION_FLL.replace(
        "  rule: if a is hi then y is twice\n",
        "  rule: if a is hi then y is twice\n  rule: if a is hi then y is square\n",
    )
    assert loads(text, format="fll")  # no aggregation: the degrees add up, as pipetrack's
    text = text.replace("aggregation: none", "aggregation: Maximum", 1)
    with pytest.raises(FisFormatError, match=r"two rules conclude 'y' is 'square'") as info:
        loads(text, format="fll", path="f.fll")
    assert "y is square" in text.splitlines()[info.value.line - 1]

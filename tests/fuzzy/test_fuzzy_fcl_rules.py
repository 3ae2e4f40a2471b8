"""jFuzzyLogic FCL constructs met in its own files (issue 22), against hand-computed values.

Each case cites where jFuzzyLogic defines the construct (pcingola/jFuzzyLogic:
``fcl/Fcl.g`` for the grammar, ``membership/*.java`` for the terms) and
computes the expected value by hand from that formula. The files measured
(``tests/fuzzy/corpus/measure_jfl.py``) are jFuzzyLogic's own and not
committed; these cases are small files written for pipetrack in its style.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import FisFormatError, FuzzyError
from pipetrack.fuzzy import dumps, loads
from pipetrack.fuzzy.io_fcl import loads_fcl, loads_fcl_variables

CORPUS = Path(__file__).parent / "corpus"

MIXED = """FUNCTION_BLOCK mixed
VAR_INPUT x : REAL; z : REAL; END_VAR
VAR_OUTPUT y : REAL; END_VAR
FUZZIFY x TERM a := TRIAN 0 1 2; END_FUZZIFY
FUZZIFY z TERM b := TRIAN 0 1 2; TERM c := TRIAN 1 2 3; END_FUZZIFY
DEFUZZIFY y TERM lo := TRIAN 0 1 2; TERM hi := TRIAN 2 3 4; METHOD : COG; END_DEFUZZIFY
RULEBLOCK r
  AND : MIN; ACCU : {accu};
  RULE 1 : IF x IS a AND (z IS b OR z IS c) THEN y IS hi;
  RULE 2 : IF NOT x IS a THEN y IS lo;
END_RULEBLOCK
END_FUNCTION_BLOCK
"""


def _clipped_triangle_area(w: float) -> float:
    # a triangle of base 2 and height 1 clipped at w: a trapezoid of height w,
    # bases 2 and 2 (1 - w): w (2 - w)
    return w * (2.0 - w)


def test_mixed_and_or_splits_exactly_under_max_accumulation() -> None:
    # Fcl.g: condition : subcondition ((AND|OR) subcondition)*, so rule 1 is
    # a AND (b OR c); with AND MIN (OR MAX, its pair) its degree is
    # min(a, max(b, c)). x = 0.75: a = 0.75; z = 1.6: b = 0.4, c = 0.6 -> 0.6.
    # Rule 2: NOT a = 0.25. COG of the two disjoint clipped symmetric
    # triangles: (A(0.6) * 3 + A(0.25) * 1) / (A(0.6) + A(0.25)).
    s = loads(MIXED.format(accu="MAX"), format="fcl")
    a1, a2 = _clipped_triangle_area(0.6), _clipped_triangle_area(0.25)
    want = (3.0 * a1 + 1.0 * a2) / (a1 + a2)
    assert len(s.rules) == 3  # rule 1 read as two AND rules
    assert float(s.evaluate(np.array([[0.75, 1.6]]))[0, 0]) == pytest.approx(want, abs=1e-9)


def test_mixed_and_or_under_sum_accumulation_is_a_clear_error() -> None:
    with pytest.raises(FisFormatError, match=r"m\.fcl:9: rule mixes AND and OR.*ACCU sum"):
        loads(MIXED.format(accu="SUM"), format="fcl", path="m.fcl")


def test_or_repeating_an_input_splits_under_max() -> None:
    # qualify.fcl's "sel IS a OR sel IS b": max(a(x), b(x)); at x = 1.25
    # a = 0.75, b = 0.25 -> 0.75; one output term: the COG of a symmetric
    # triangle clipped at any height is its centre, so compare the degree by
    # a second rule on another term instead (as above): here y = centroid of
    # hi clipped at 0.75 alone = 3.
    text = MIXED.format(accu="MAX").replace("x IS a AND (z IS b OR z IS c)", "z IS b OR z IS c")
    s = loads(text, format="fcl")
    # z = 1.25: b = 0.75, c = 0.25 -> max 0.75; x = 2 (a = 0, NOT a = 1)
    a1, a2 = _clipped_triangle_area(0.75), _clipped_triangle_area(1.0)
    want = (3.0 * a1 + 1.0 * a2) / (a1 + a2)
    assert float(s.evaluate(np.array([[2.0, 1.25]]))[0, 0]) == pytest.approx(want, abs=1e-9)


JFL_INPUT = """FUNCTION_BLOCK t
VAR_INPUT x : REAL; END_VAR
VAR_OUTPUT y : REAL; END_VAR
FUZZIFY x {terms} END_FUZZIFY
DEFUZZIFY y TERM a := TRIAN 0 1 2; METHOD : COG; END_DEFUZZIFY
RULEBLOCK r RULE 1 : IF x IS p THEN y IS a; END_RULEBLOCK
END_FUNCTION_BLOCK
"""


def _sig(a: float, c: float, x: float) -> float:
    return 1.0 / (1.0 + math.exp(-a * (x - c)))


@pytest.mark.parametrize("x", [0.1, 4.0, 8.4, 9.3, 12.0])
def test_dsigm_is_the_difference_clipped_at_zero(x: float) -> None:
    # MembershipFunctionDifferenceSigmoidal.membership: max(s1 - s2, 0), where
    # MATLAB's dsigmf takes |s1 - s2|: at 9.3, s(1, 8) = 0.786 < s(5, 9) = 0.818
    s = loads(JFL_INPUT.format(terms="TERM p := DSIGM 1 8 5 9;"), format="fcl")
    want = max(_sig(1, 8, x) - _sig(5, 9, x), 0.0)
    assert float(s.inputs[0].terms[0].evaluate(x)) == pytest.approx(want, abs=1e-12)


def test_dsigm_keeps_its_universe_and_round_trips() -> None:
    # estimateUniverse: [min(c1 - 9/|a1|, c2 - 9/|a2|), max(c1 + 9/|a1|, c2 + 9/|a2|)]
    s = loads(JFL_INPUT.format(terms="TERM p := DSIGM 1 8 5 9;"), format="fcl")
    assert s.inputs[0].range == pytest.approx((-1.0, 17.0))
    text = dumps(s, format="fcl")
    assert "dsigm 1 8 5 9" in text
    back = loads(text, format="fcl")
    X = np.linspace(-1, 17, 37)[:, None]
    np.testing.assert_allclose(back.evaluate(X), s.evaluate(X), atol=1e-12)


def test_matlab_dsigmf_is_written_under_its_own_name_when_it_differs() -> None:
    # MATLAB's dsigmf is |s1 - s2|: written as "dsigm" only when s1 >= s2
    # everywhere (a1 == a2 and a1 (c2 - c1) >= 0), else as "dsigmf"
    fis = loads(JFL_INPUT.format(terms="TERM p := dsigmf 1 8 5 9;"), format="fcl")
    text = dumps(fis, format="fcl")
    assert "dsigmf 1 8 5 9" in text
    assert float(loads(text, format="fcl").inputs[0].terms[0].evaluate(9.3)) == pytest.approx(
        abs(_sig(1, 8, 9.3) - _sig(5, 9, 9.3))
    )
    same = loads(JFL_INPUT.format(terms="TERM p := DSIGM 2 1 2 5;"), format="fcl")
    assert same.inputs[0].terms[0].mf == "dsigmf"  # the two formulas agree there


def test_input_singleton_is_one_at_its_value_only() -> None:
    # MembershipFunctionSingleton.membership: 1 when in == x exactly, else 0;
    # the universe of {2, 5} is [2, 5] (estimateUniverse: the value)
    s = loads(JFL_INPUT.format(terms="TERM p := 2; TERM q := 5;"), format="fcl")
    p = s.inputs[0].terms[0]
    assert [float(p.evaluate(v)) for v in (1.99, 2.0, 2.01)] == [0.0, 1.0, 0.0]
    assert s.inputs[0].range == (2.0, 5.0)
    assert "TERM p := 2;" in dumps(s, format="fcl")


def test_var_input_may_carry_a_range_after_its_semicolon() -> None:
    # Fcl.g: var_def : ID ':' data_type ';' (range)?
    text = JFL_INPUT.format(terms="TERM p := TRIAN 0 1 2;").replace(
        "x : REAL;", "x : REAL; RANGE := (-3 .. 7);"
    )
    assert loads(text, format="fcl").inputs[0].range == (-3.0, 7.0)


def test_block_and_rule_block_names_are_optional() -> None:
    # Fcl.g: function_block : FUNCTION_BLOCK (ID)? ...; jFuzzyLogic's junit_functions.fcl
    # has "RULEBLOCK" with no name
    text = JFL_INPUT.format(terms="TERM p := TRIAN 0 1 2;")
    text = text.replace("FUNCTION_BLOCK t", "FUNCTION_BLOCK").replace("RULEBLOCK r", "RULEBLOCK")
    s = loads(text, format="fcl")
    assert s.name == "Untitled"  # MATLAB's default name
    assert len(s.rules) == 1


def test_membership_block_alone_is_read_as_variables() -> None:
    # jFuzzyLogic's JUnit files (junit_triang.fcl, ...) hold a FUZZIFY block and
    # no output: TRIAN 0 2.5 5 at 2.6 is (5 - 2.6) / 2.5 = 0.96
    text = (
        "FUNCTION_BLOCK m\nVAR_INPUT v : REAL; END_VAR\n"
        "FUZZIFY v TERM p := TRIAN 0 2.5 5; END_FUZZIFY\nEND_FUNCTION_BLOCK\n"
    )
    (v,) = loads_fcl_variables(text)
    assert float(v.terms[0].evaluate(2.6)) == pytest.approx(0.96)
    with pytest.raises(FisFormatError, match=r"m\.fcl:1: no VAR_OUTPUT.*loads_fcl_variables"):
        loads(text, format="fcl", path="m.fcl")


def test_unexpected_character_names_itself_and_its_line() -> None:
    # "DEFAULT = 0" alone is jFuzzyLogic's recovery (test_fuzzy_fcl_methods.py); "==" is not
    text = JFL_INPUT.format(terms="TERM p := TRIAN 0 1 2;").replace(
        "METHOD : COG;", "METHOD : COG;\nDEFAULT == 0\n"
    )
    with pytest.raises(
        FisFormatError, match=r"f\.fcl:6: unexpected character '=' in 'DEFAULT == 0'"
    ):
        loads(text, format="fcl", path="f.fcl")


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.sampled_from(["x IS a", "z IS b", "z IS c", "NOT x IS a"]), min_size=2, max_size=4
    ),
    st.lists(st.sampled_from(["AND", "OR"]), min_size=3, max_size=3),
)
def test_conditions_read_as_jfuzzylogic_evaluates_them(clauses: list[str], ops: list[str]) -> None:
    # Fcl.g reads a condition left to right on one level; with AND MIN / OR MAX
    # the degree is the fold of min/max in that order. Compare on a grid with the
    # fold computed here from the term formulas (one rule to 'hi', one to 'lo').
    cond = clauses[0]
    for op, c in zip(ops, clauses[1:], strict=False):
        cond = f"({cond}) {op} {c}"
    text = MIXED.format(accu="MAX").replace("x IS a AND (z IS b OR z IS c)", cond)
    # an input twice in one AND group is one piecewise-linear term under MIN (exact)
    s = loads(text, format="fcl")
    tri = lambda v, a, b, c: max(min((v - a) / (b - a), (c - v) / (c - b)), 0.0)  # noqa: E731
    for x in (0.3, 0.75, 1.5):
        for z in (0.5, 1.25, 1.6, 2.4):
            mu = {"x IS a": tri(x, 0, 1, 2), "z IS b": tri(z, 0, 1, 2), "z IS c": tri(z, 1, 2, 3)}
            mu["NOT x IS a"] = 1.0 - mu["x IS a"]
            w = mu[clauses[0]]
            for op, c in zip(ops, clauses[1:], strict=False):
                w = min(w, mu[c]) if op == "AND" else max(w, mu[c])
            w2 = 1.0 - mu["x IS a"]
            a1, a2 = _clipped_triangle_area(w), _clipped_triangle_area(w2)
            want = (3.0 * a1 + a2) / (a1 + a2) if a1 + a2 > 0 else 2.0
            got = float(s.evaluate(np.array([[x, z]]))[0, 0])
            assert got == pytest.approx(want, abs=1e-9), (cond, x, z)


def test_measure_jfl_reads_a_table_in_jfuzzylogic_style(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # a table written for pipetrack in the JUnit files' layout (values times 100):
    # TRIAN 0 2.5 5 at 1.0 -> 40, at 2.5 -> 100; TRIAN 2.5 5 7.5 at 4.0 -> 60
    (tmp_path / "junit_own.fcl").write_text(
        "FUNCTION_BLOCK t\nVAR_INPUT inVar : REAL; END_VAR\nFUZZIFY inVar\n"
        "TERM poor := TRIAN 0 2.5 5; TERM good := TRIAN 2.5 5 7.5;\nEND_FUZZIFY\n"
        "END_FUNCTION_BLOCK\n"
    )
    (tmp_path / "junit_own.txt").write_text(
        "inVar\tpoor\tgood\n100\t40\t0\n250\t100\t0\n400\t40\t60\n"
    )
    module = _script("measure_jfl")
    assert module.main(["tables", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "ok         junit_own.txt: 6 values" in out
    assert out.strip().endswith("total 1: ok 1")


COGS = """FUNCTION_BLOCK cogs
VAR_INPUT x : REAL; END_VAR
VAR_OUTPUT y : REAL; END_VAR
FUZZIFY x TERM a := TRIAN 0 1 2; TERM b := TRIAN 1 2 3; END_FUZZIFY
DEFUZZIFY y TERM s1 := 0; TERM s1b := 0; TERM s2 := 10; METHOD : {method}; END_DEFUZZIFY
RULEBLOCK r
  ACCU : {accu};
  RULE 1 : IF x IS a THEN y IS s1;
  RULE 2 : IF x IS b THEN y IS {second};
  RULE 3 : IF x IS NOT a THEN y IS s2;
END_RULEBLOCK
END_FUNCTION_BLOCK
"""


@pytest.mark.parametrize("second", ["s1", "s1b"])
@pytest.mark.parametrize("method", ["COGS", "COGF"])
def test_cogs_accumulates_the_rules_on_one_singleton(method: str, second: str) -> None:
    # DefuzzifierDiscrete keys the singletons by x and combines the degrees of
    # the rules landing there with ACCU; COGS (and COGF, the same sum) is then
    # sum(x w) / sum(w). x = 1.25: a = 0.75, b = 0.25, NOT a = 0.25.
    # ACCU MAX: (max(0.75, 0.25) * 0 + 0.25 * 10) / (0.75 + 0.25) = 2.5;
    # ACCU SUM: (1.0 * 0 + 0.25 * 10) / (1.0 + 0.25) = 2.0. s1b = 0 is s1's x.
    X = np.array([[1.25]])
    s = loads(COGS.format(method=method, accu="MAX", second=second), format="fcl")
    assert float(s.evaluate(X)[0, 0]) == pytest.approx(2.5, abs=1e-12)
    s = loads(COGS.format(method=method, accu="SUM", second=second), format="fcl")
    assert float(s.evaluate(X)[0, 0]) == pytest.approx(2.0, abs=1e-12)


def test_cogs_accumulation_survives_every_writer_that_can_hold_it() -> None:
    s = loads(COGS.format(method="COGS", accu="MAX", second="s1"), format="fcl")
    X = np.linspace(0, 3, 31)[:, None]
    for fmt in ("fis", "fcl"):  # .fis: Octave's "##" reading; FCL: the pragma's dialect=
        back = loads(dumps(s, format=fmt), format=fmt)
        np.testing.assert_allclose(back.evaluate(X), s.evaluate(X), atol=1e-12, err_msg=fmt)
    with pytest.raises(FuzzyError, match="Sugeno aggregation \\(max\\) has no FLL form"):
        dumps(s, format="fll")


def test_two_conclusions_on_one_output_are_two_activations() -> None:
    # jFuzzyLogic's junit3.fcl: "THEN valve IS drainage, valve IS closed": each
    # conclusion gets the rule's degree. x = 1.25, one rule IF x IS a (0.75)
    # THEN y IS s1, y IS s2, ACCU SUM: (0.75 * 0 + 0.75 * 10) / 1.5 = 5.
    text = COGS.format(method="COGS", accu="SUM", second="s1")
    text = text.replace("THEN y IS s1;\n  RULE 2", "THEN y IS s1, y IS s2;\n  RULE 2")
    text = text.replace(
        "  RULE 2 : IF x IS b THEN y IS s1;\n  RULE 3 : IF x IS NOT a THEN y IS s2;\n", ""
    )
    s = loads(text, format="fcl")
    assert len(s.rules) == 2
    assert float(s.evaluate(np.array([[1.25]]))[0, 0]) == pytest.approx(5.0, abs=1e-12)


def test_cogf_function_terms_are_sugeno_outputs_of_the_inputs() -> None:
    # TSQoSFewRules.fcl-style FUNCTION terms under COGF: one rule, y = 0.8 x
    text = COGS.format(method="COGF", accu="SUM", second="s1").replace(
        "TERM s1 := 0;", "TERM s1 := FUNCTION (x * 0.8);"
    )
    s = loads(text, format="fcl")
    # x = 1.25, y = 0.8 x = 1.0 for s1: rules 1 (a = 0.75) and 2 (b = 0.25) on s1,
    # rule 3 (NOT a = 0.25) on s2 = 10; ACCU SUM: (0.75 + 0.25 + 2.5) / 1.25 = 2.8
    want = (0.75 * 1.0 + 0.25 * 1.0 + 0.25 * 10) / (0.75 + 0.25 + 0.25)
    assert float(s.evaluate(np.array([[1.25]]))[0, 0]) == pytest.approx(want, abs=1e-12)


def test_a_universe_of_one_point_is_widened() -> None:
    # jFuzzyLogic's testDeMorgan files: TERM value := (0, 1) (0, 1), a membership
    # of 1 everywhere (PieceWiseLinear holds its end values) on a universe [0, 0]
    s = loads(JFL_INPUT.format(terms="TERM p := (0, 1) (0, 1);"), format="fcl")
    assert s.inputs[0].range == (-0.5, 0.5)
    assert [float(s.inputs[0].terms[0].evaluate(v)) for v in (-3.0, 0.0, 3.0)] == [1.0] * 3


def test_singleton_under_the_default_cog_names_its_line() -> None:
    # FunctionBlock.fclTreeDefuzzify: METHOD defaults to COG (junit1.fcl has
    # singletons and no METHOD)
    text = COGS.format(method="COGS", accu="SUM", second="s1").replace(" METHOD : COGS;", "")
    with pytest.raises(FisFormatError, match=r"c\.fcl:5: term 's1' of output 'y' is a singleton"):
        loads(text, format="fcl", path="c.fcl")


DYNAMIC = """FUNCTION_BLOCK dyn
VAR_INPUT lo : REAL; hi : REAL; x : REAL; END_VAR
VAR_OUTPUT y : REAL; END_VAR
FUZZIFY x TERM p := (lo, 0) (hi, 1); TERM q := GAUSS hi 2; END_FUZZIFY
DEFUZZIFY y TERM s := FUNCTION 2 * x + lo; METHOD : COGS; END_DEFUZZIFY
RULEBLOCK r RULE 1 : IF x IS p THEN y IS s; END_RULEBLOCK
END_FUNCTION_BLOCK
"""


def test_dynamic_parameters_are_read_bound_to_values() -> None:
    # jFuzzyLogic's Value: a term parameter may name an input (on_line_variable.fcl,
    # cinthia.fcl); bound here to lo = 1, hi = 3: p = (1, 0) (3, 1) is linsmf [1 3],
    # q = GAUSS 3 2, and y = 2 x + 1 with lo dropped from the inputs (no FUZZIFY)
    s = loads_fcl(DYNAMIC, parameters={"lo": 1.0, "hi": 3.0})
    assert s.input_names == ("x",)
    p, q = s.inputs[0].terms
    assert (p.mf, p.params) == ("linsmf", (1.0, 3.0))
    assert (q.mf, q.params) == ("gaussmf", (2.0, 3.0))
    # one rule: COGS of one singleton is its value, 2 x + 1
    assert float(s.evaluate(np.array([[2.0]]))[0, 0]) == pytest.approx(5.0)


def test_an_unbound_dynamic_parameter_names_the_input() -> None:
    with pytest.raises(FisFormatError, match=r"d\.fcl:4: a point's x is input 'lo'.*parameters="):
        loads(DYNAMIC, format="fcl", path="d.fcl")


@pytest.mark.parametrize(("x", "want"), [(0.5, 0.5), (1.25, 0.25), (1.5, 0.5), (2.5, 0.5), (4, 1)])
def test_one_input_twice_under_min_is_one_piecewise_linear_term(x: float, want: float) -> None:
    # jFuzzyLogic's ip2.fcl: "dphidt IS NOT NB AND dphidt IS NOT NS" under AND MIN is
    # min(1 - a(x), 1 - b(x)); a = TRIAN 0 1 2, b = TRIAN 1 2 3: at 1.25,
    # min(0.25, 0.75) = 0.25; at 2.5, min(1, 0.5) = 0.5
    text = (
        MIXED.format(accu="MAX")
        .replace("x IS a AND (z IS b OR z IS c)", "x IS NOT a AND x IS NOT b AND z IS b")
        .replace(
            "FUZZIFY x TERM a := TRIAN 0 1 2;",
            "FUZZIFY x TERM a := TRIAN 0 1 2; TERM b := TRIAN 1 2 3;",
        )
    )
    s = loads(text, format="fcl")
    merged = s.inputs[0].terms[-1]
    assert merged.name == "not_a_and_not_b"
    assert float(merged.evaluate(x)) == pytest.approx(want, abs=1e-12)


def test_one_input_twice_under_prod_stays_a_clear_error() -> None:
    text = (
        MIXED.format(accu="MAX")
        .replace("x IS a AND (z IS b OR z IS c)", "x IS NOT a AND x IS a")
        .replace("AND : MIN;", "AND : PROD;")
    )
    with pytest.raises(FisFormatError, match="rule uses input 'x' twice"):
        loads(text, format="fcl")


def _script(name: str) -> Any:
    spec = importlib.util.spec_from_file_location(name, CORPUS / f"{name}.py")
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def test_octave_twin_states_matlab_reading_of_the_text() -> None:
    # MATLAB's readfis: '%' comments skipped, MF lines by position, the old FIS
    # matrix's zero padding dropped, numbers evaluated; a Sugeno system sums
    twins = _script("make_octave_twins")
    text = (
        "% a comment\n[System]\nName = 't'\nType = 'sugeno'\nNumInputs = 1\nNumOutputs = 1\n"
        "NumRules = 1\nAggMethod = 'max'\n\n[Input1]\nName = 'x'\nRange = [-pi/4 pi/4]\n"
        "NumMFs = 2\nMF1='a':'trimf',[-1 0 1 0]\nMF1='b':'gaussmf',[0.5 0 0 0]\n"
    )
    out = twins.twin(text)
    assert "Type='sugeno'\nVersion=2.0\n" in out
    assert "AggMethod='sum'" in out
    assert f"Range=[{-math.pi / 4!r} {math.pi / 4!r}]" in out
    assert "MF1='a':'trimf',[-1.0 0.0 1.0]\nMF2='b':'gaussmf',[0.5 0.0]" in out
    with pytest.raises(ValueError, match="non-zero padding"):
        twins.twin(text.replace("[-1 0 1 0]", "[-1 0 1 2]"))


def test_semantics_says_how_grouped_sugeno_rules_combine() -> None:
    s = loads(COGS.format(method="COGS", accu="MAX", second="s1"), format="fcl")
    assert s.semantics()["aggregation"] == (
        "Sugeno wtaver (rules concluding one term combine by max first)"
    )

"""Real-style fuzzy files of every dialect load and agree with the engine that wrote them.

The corpus (``tests/fuzzy/corpus``, listed in ``manifest.csv`` with each
file's source, licence and how its reference was made) holds files written
for pipetrack in each tool's style: the tools' own example files are GPL-3
(FuzzyLite, Octave's toolkit) or carry no licence in their repository
(jFuzzyLogic), so they are measured locally instead (``measure.py``), not
copied. References come from running the engines: pyfuzzylite 8.0.6
(``make_refs_fuzzylite.py``) and Octave 7.3 with fuzzy-logic-toolkit 0.4.6
(``make_refs_octave.m``). A file agrees when every reference row is within
2e-3 of the output's range (the issue's goal); NaN must match NaN.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from pipetrack.errors import FisFormatError, FuzzyError
from pipetrack.fuzzy import dumps, load, loads

CORPUS = Path(__file__).parent / "corpus"
TOLERANCE = 2e-3

with (CORPUS / "manifest.csv").open(encoding="utf-8") as _fh:
    MANIFEST = list(csv.DictReader(_fh))


def _reference(name: str) -> tuple[list[str], np.ndarray, np.ndarray, int]:
    with (CORPUS / name).open(encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]]), np.array([]), 0


def _agree(system_outputs: np.ndarray, ref: np.ndarray, spans: list[float]) -> float:
    worst = 0.0
    for o, span in enumerate(spans):
        for a, b in zip(system_outputs[:, o], ref[:, o], strict=True):
            if math.isnan(b) or math.isnan(a):
                assert math.isnan(a), (a, b)
                assert math.isnan(b), (a, b)
                continue
            worst = max(worst, abs(a - b) / span)
    return worst


def test_manifest_names_source_licence_and_reference_of_every_file() -> None:
    files = {
        p.relative_to(CORPUS).as_posix()
        for p in CORPUS.rglob("*")
        if p.suffix in (".fis", ".fcl", ".fll")
    }
    listed = {row["file"] for row in MANIFEST}
    twins = {row["file"] for row in MANIFEST if "twin" in row["file"]}
    assert listed <= files
    # every file is listed, the twins made only for the reference engines included
    unlisted = files - listed
    assert all("twin" in f for f in unlisted), unlisted
    assert twins <= files
    for row in MANIFEST:
        assert row["licence"]
        assert row["source"]
        assert row["how the reference was made"]
        assert (CORPUS / row["reference"]).is_file(), row["reference"]


@pytest.mark.parametrize("row", MANIFEST, ids=[r["file"] for r in MANIFEST])
def test_corpus_file_loads_and_agrees_with_its_engine(row: dict[str, str]) -> None:
    system = load(CORPUS / row["file"])
    assert system.dialect == row["dialect"]
    header, table, _, _ = _reference(row["reference"])
    n_in = len(system.inputs)
    assert header[:n_in] == list(system.input_names)
    assert header[n_in:] == list(system.output_names)
    out = system.evaluate(table[:, :n_in])
    spans = [v.range[1] - v.range[0] for v in system.outputs]
    if row["dialect"] == "matlab" and system.kind == "sugeno":
        spans = [1.0] * len(spans)  # a Sugeno range is unused (Range=[0 0]): absolute error
    assert _agree(out, table[:, n_in:], spans) <= TOLERANCE


@pytest.mark.parametrize("row", MANIFEST, ids=[r["file"] for r in MANIFEST])
def test_corpus_file_round_trips_through_every_writer_that_can_hold_it(
    row: dict[str, str], tmp_path: Path
) -> None:
    system = load(CORPUS / row["file"])
    X = np.random.default_rng(22).uniform(
        [v.range[0] for v in system.inputs],
        [v.range[1] for v in system.inputs],
        (40, len(system.inputs)),
    )
    want = system.evaluate(X)
    written = 0
    for fmt in ("fis", "fcl", "fll"):
        try:
            text = dumps(system, format=fmt)  # type: ignore[arg-type]
        except FuzzyError as exc:
            # a clear, one-line error naming the construct the format lacks
            message = str(exc)
        else:
            message = ""
        if message:
            assert "\n" not in message
            assert any(w in message for w in ("cannot", "has no", "no FLL")), message
            continue
        back = loads(text, format=fmt)  # type: ignore[arg-type]
        np.testing.assert_allclose(back.evaluate(X), want, rtol=0, atol=1e-9, err_msg=fmt)
        written += 1
    assert written >= 1


# ---------------------------------------------------------------- hand-computed


JFL_TERMS = """FUNCTION_BLOCK t
VAR_INPUT x : REAL; END_VAR
VAR_OUTPUT y : REAL; END_VAR
FUZZIFY x
{terms}
END_FUZZIFY
DEFUZZIFY y TERM a := trian 0 1 2; METHOD : COG; END_DEFUZZIFY
RULEBLOCK r {ops} RULE 1 : IF x IS {first} THEN y IS a; END_RULEBLOCK
END_FUNCTION_BLOCK
"""


@pytest.mark.parametrize(
    ("term", "universe"),
    [
        # jFuzzyLogic's estimateUniverse (membership/*.java): GAUSS mean +- 4 sigma
        ("GAUSS 5 1.5", (-1.0, 11.0)),
        # GBELL a b mean: mean +- a 999^(1/(2b))
        ("GBELL 2 1 10", (10 - 2 * 999**0.5, 10 + 2 * 999**0.5)),
        # SIGM gain t0: t0 +- 9 / |gain|
        ("SIGM 3 4", (1.0, 7.0)),
        # COSINE t c: c +- t
        ("COSINE 2 8", (6.0, 10.0)),
        # TRAPE a b c d: [a, d]; a point list: its x range, flat points kept
        ("TRAPE 1 2 3 4", (1.0, 4.0)),
        ("(1, 0) (2, 1) (5, 1)", (1.0, 5.0)),
    ],
)
def test_jfuzzylogic_universe_is_estimated_from_the_terms(
    term: str, universe: tuple[float, float]
) -> None:
    s = loads(JFL_TERMS.format(terms=f"TERM t := {term};", ops="", first="t"), format="fcl")
    assert s.inputs[0].range == pytest.approx(universe)
    assert s.dialect == "jfuzzylogic"


def test_jfuzzylogic_shipped_triangle_table() -> None:
    # pcingola/jFuzzyLogic tests/junit_triang.fcl with its table tests/junit_triang.txt
    # (x and memberships times 100): x=2.6 -> poor 96, good 4; x=6.3 -> good 48, excellent 52
    terms = (
        "TERM poor := TRIAN 0 2.5 5; TERM good := TRIAN 2.5 5 7.5; "
        "TERM excellent := TRIAN 5 7.5 10;"
    )
    s = loads(JFL_TERMS.format(terms=terms, ops="", first="poor"), format="fcl")
    x = s.inputs[0]
    got = np.array([[float(t.evaluate(v)) * 100 for t in x.terms] for v in (2.6, 6.3, 10.0)])
    np.testing.assert_allclose(got, [[96, 4, 0], [0, 48, 52], [0, 0, 0]], atol=1e-9)


def test_jfuzzylogic_and_or_pairs_the_later_line_wins() -> None:
    # RuleBlock.fclTree: "AND : PROD" sets OR to ASUM; a later "OR : MAX" sets AND to MIN
    base = dict(terms="TERM a := TRIAN 0 1 2;", first="a")
    s = loads(JFL_TERMS.format(ops="AND : PROD;", **base), format="fcl")
    assert (s.and_method, s.or_method, s.agg_method) == ("prod", "probor", "sum")
    s = loads(JFL_TERMS.format(ops="AND : PROD; OR : MAX;", **base), format="fcl")
    assert (s.and_method, s.or_method) == ("min", "max")
    s = loads(JFL_TERMS.format(ops="OR : EINSTEIN;", **base), format="fcl")
    assert (s.and_method, s.or_method) == ("hamacher_product", "einstein_sum")


def test_jfuzzylogic_mixed_connectives_are_a_clear_error() -> None:
    # (a OR b) AND a splits into one AND rule per OR branch only under OR MAX and
    # ACCU MAX; jFuzzyLogic's default ACCU is SUM (test_fuzzy_fcl_rules.py has the exact case)
    text = JFL_TERMS.format(
        terms="TERM a := TRIAN 0 1 2; TERM b := TRIAN 1 2 3;",
        ops="",
        first="a OR x IS b AND x IS a",
    )
    with pytest.raises(FisFormatError, match=r"mixed.fcl:8: rule mixes AND and OR.*ACCU : MAX"):
        loads(text, format="fcl", path="mixed.fcl")


def test_de_morgan_on_a_negated_group() -> None:
    # NOT (a AND b) = NOT a OR NOT b, exact for the dual pair min/max
    text = JFL_TERMS.format(
        terms="TERM a := TRIAN 0 1 2; TERM b := TRIAN 1 2 3;", ops="AND : MIN;", first="a"
    ).replace("IF x IS a THEN", "IF NOT (x IS a AND x IS NOT b) THEN")
    # NOT a OR b on one input: two rules, exact only under ACCU MAX (jFuzzyLogic's default
    # is SUM), so a clear error here
    with pytest.raises(FisFormatError, match=r"repeats an input under OR.*ACCU : MAX"):
        loads(text, format="fcl")


OCTAVE_RULES = """[System]
Name='h'
Type='mamdani'
NumInputs=1
NumOutputs=1
NumRules=1
AndMethod='min'
OrMethod='max'
ImpMethod='min'
AggMethod='max'
DefuzzMethod='centroid'

[Input1]
Name='x'
Range=[0 1]
NumMFs=2
MF1='a':'trimf',[0 0.5 1]
MF2='b':'linsmf',[0 1]

[Output1]
Name='y'
Range=[0 1]
NumMFs=1
MF1='c':'trimf',[0 0.5 1]

[Rules]
{rule}
"""


@pytest.mark.parametrize(
    ("code", "index", "h"),
    # Octave's evalfis_private: index fix(|c|), NOT c < 0, h = round(100 (|c| - index)) / 10
    [("1.05", 1, 0.5), ("1.2", 1, 2.0), ("-2.3", -2, 3.0), ("2.40", 2, 4.0), ("1.0", 1, 1.0)],
)
def test_octave_hedge_codes(code: str, index: int, h: float) -> None:
    s = loads(OCTAVE_RULES.format(rule=f"{code}, 1 (1) : 1"), format="fis")
    rule = s.rules[0]
    assert rule.antecedent == (index,)
    assert (rule.antecedent_hedges or (1.0,)) == (h,)
    assert s.dialect == ("matlab" if h == 1.0 else "octave")
    # firing = (mu ** h), then NOT: 1 - mu ** h (mu of 'b' = x, of 'a' the triangle)
    x = 0.3
    mu = x if abs(index) == 2 else 0.6
    expected = (1 - mu**h) if index < 0 else mu**h
    assert s.evaluate_full([x]).firing[0, 0] == pytest.approx(expected)


def test_matlab_padding_and_its_errors() -> None:
    text = OCTAVE_RULES.format(rule="1, 1 (1) : 1")
    s = loads(text.replace("[0 0.5 1]\nMF2", "[0 0.5 1 0]\nMF2"), format="fis")
    assert s.inputs[0].terms[0].params == (0.0, 0.5, 1.0)
    with pytest.raises(FisFormatError, match="not MATLAB's zero padding"):
        loads(text.replace("[0 0.5 1]\nMF2", "[0 0.5 1 2]\nMF2"), format="fis")


@pytest.mark.parametrize(
    ("old", "new", "fragment"),
    [
        ("Range=[0 1]\nNumMFs=2", "Range=[0 exp(1)]\nNumMFs=2", "is not a number"),
        ("Type='mamdani'", "Type='tsukamoto'", "Type='tsukamoto' is not supported"),
        ("Name='y'", "Name='y'\nLockPrevious=1", "LockPrevious=1 keeps the previous output"),
        ("'trimf',[0 0.5 1]\nMF2", "'mymf',[0 0.5 1]\nMF2", "unknown membership function"),
        ("1, 1 (1) : 1", "1, 1 (2) : 1", "expected a number in [0, 1]"),
        ("1, 1 (1) : 1", "3, 1 (1) : 1", "which has 2 terms"),
    ],
)
def test_fis_constructs_that_stay_clear_errors(old: str, new: str, fragment: str) -> None:
    text = OCTAVE_RULES.format(rule="1, 1 (1) : 1")
    assert old in text
    with pytest.raises(FisFormatError) as info:
        loads(text.replace(old, new, 1), format="fis", path="x.fis")
    assert fragment in str(info.value)
    assert info.value.line is not None


@pytest.mark.parametrize(
    ("old", "new", "fragment"),
    [
        ("METHOD : COG;", "METHOD : COG; DEFAULT := NC;", "needs state"),
        ("METHOD : COG;", "METHOD : COG; DEFAULT := 0 | NC;", "needs state"),
        ("METHOD : COG;", "METHOD : COG; LOCK : PREVIOUS;", "LOCK : PREVIOUS"),
        (
            "TERM a := trian 0 1 2;",
            "TERM a := 1; RANGE := (0 .. 2);",
            "is a singleton, but METHOD is COG",
        ),
        (
            "TERM t := TRIAN 0 1 2;",
            "TERM t := FUNCTION x * 2;",
            "a FUNCTION of the inputs in FUZZIFY",
        ),
        ("TERM t := TRIAN 0 1 2;", "TERM t := TRIAN 0 1 2; TERM u := someVar;", "dynamic ID"),
    ],
)
def test_fcl_constructs_that_stay_clear_errors(old: str, new: str, fragment: str) -> None:
    text = JFL_TERMS.format(terms="TERM t := TRIAN 0 1 2;", ops="", first="t")
    assert old in text
    with pytest.raises(FisFormatError) as info:
        loads(text.replace(old, new, 1), format="fcl", path="x.fcl")
    assert fragment in str(info.value)

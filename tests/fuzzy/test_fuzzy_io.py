"""File formats: golden round trips, readers of foreign files, malformed input.

Golden files live in ``tests/fuzzy/data/``. Hand-written sources
(``handwritten.fcl``, ``obstacle.fll``, ``approximation.fll``) are inputs;
every other file there is generated. Regenerate the generated ones with::

    .venv/bin/python tests/fuzzy/test_fuzzy_io.py --regenerate

Outputs on fixed inputs are kept in ``outputs.csv`` and compared at 1e-9.
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from pipetrack.errors import ConfigError, FisFormatError, SourceError
from pipetrack.fuzzy import FuzzySystem, Rule, Term, Variable, dumps, load, loads, save
from pipetrack.fuzzy.examples import paper_shaped, tipper

DATA = Path(__file__).parent / "data"


def sugeno_example() -> FuzzySystem:
    """A first-order Sugeno system with OR rules, NOT clauses and policies."""
    a = Variable(
        "a",
        (-1.0, 1.0),
        (Term("neg", "sigmf", (-6.0, 0.0)), Term("pos", "sigmf", (6.0, 0.0)),
         Term("zero", "gbellmf", (0.3, 2.0, 0.0))),
    )  # fmt: skip
    b = Variable(
        "b", (0.0, 2.0), (Term("low", "zmf", (0.2, 1.2)), Term("high", "smf", (0.8, 1.8)))
    )
    out = Variable(
        "u",
        (-5.0, 5.0),
        (Term("k", "constant", (1.25,)), Term("plane", "linear", (2.0, -1.0, 0.5))),
    )
    rules = (
        Rule((1, 1), (1,)),
        Rule((2, -1), (2,), 0.6),
        Rule((3, 2), (2,), 1.0, "or"),
    )
    return FuzzySystem(
        "sugeno_example", (a, b), (out,), rules, kind="sugeno", and_method="prod",
        or_method="probor", imp_method="prod", agg_method="sum", defuzz_method="wtaver",
        no_fire_value=(float("nan"),), range_policy="error",
    )  # fmt: skip


def mamdani_example() -> FuzzySystem:
    """Every MF kind, negated consequent, two outputs, non-default resolution."""
    x = Variable(
        "x",
        (0.0, 1.0),
        (Term("a", "gauss2mf", (0.1, 0.2, 0.2, 0.4)), Term("b", "psigmf", (20, 0.3, -20, 0.8)),
         Term("c", "dsigmf", (20, 0.5, 20, 0.9)), Term("d", "linsmf", (0.5, 0.9)),
         Term("e", "pwlmf", (0.0, 0.0, 0.3, 1.0, 0.6, 0.4, 1.0, 0.0))),
    )  # fmt: skip
    y = Variable(
        "y",
        (0.0, 10.0),
        (Term("lo", "linzmf", (2.0, 6.0)), Term("hi", "trapmf", (4.0, 7.0, 10.0, 10.0))),
    )
    o1 = Variable("o1", (0.0, 100.0), (Term("s", "smf", (10, 60)), Term("z", "zmf", (30, 90))))
    o2 = Variable(
        "o2",
        (-1.0, 1.0),
        (Term("m", "trimf", (-1, 0, 1)), Term("p", "pimf", (-0.5, 0.0, 0.2, 0.9))),
    )
    rules = (
        Rule((1, 1), (1, 2)),
        Rule((2, 0), (-2, 1), 0.5),
        Rule((3, -2), (2, 0)),
        Rule((4, 2), (0, -1), 0.9, "or"),
        Rule((5, 0), (1, 1), 0.7),
    )
    return FuzzySystem(
        "mamdani_example", (x, y), (o1, o2), rules, and_method="prod", or_method="probor",
        imp_method="prod", agg_method="probor", defuzz_method="bisector", resolution=2001,
    )  # fmt: skip


SYSTEMS = {
    "tipper": tipper,
    "paper_shaped": paper_shaped,
    "sugeno_example": sugeno_example,
    "mamdani_example": mamdani_example,
}
FOREIGN = {
    "handwritten_fcl": "handwritten.fcl",
    "obstacle_fll": "obstacle.fll",
    "approximation_fll": "approximation.fll",
}
INPUTS = {
    "tipper": [[1, 2], [2, 1], [4, 5], [7, 8], [10, 10]],
    "paper_shaped": [[0.1] * 6, [0.5] * 6, [0.9, 0.1, 0.3, 0.6, 0.2, 0.8]],
    "sugeno_example": [[-0.5, 0.3], [0.2, 1.5], [0.9, 1.9]],
    "mamdani_example": [[0.1, 1.0], [0.45, 5.0], [0.8, 9.0]],
    "handwritten_fcl": [[1, 2], [5, 5], [8, 9]],
    "obstacle_fll": [[0.0], [0.25], [0.5], [1.0]],
    "approximation_fll": [[1.0, -0.8], [5.0, 0.0], [9.0, 0.6]],
}


def _system(name: str) -> FuzzySystem:
    if name in SYSTEMS:
        return SYSTEMS[name]()
    return load(DATA / FOREIGN[name])


def regenerate() -> None:
    """Rewrite every generated golden file from the current code."""
    for name, make in SYSTEMS.items():
        s = make()
        (DATA / f"{name}.fis").write_text(dumps(s), encoding="utf-8")
        (DATA / f"{name}.fcl").write_text(dumps(s, format="fcl"), encoding="utf-8")
    for name, file in FOREIGN.items():
        (DATA / f"{name}.fis").write_text(dumps(load(DATA / file)), encoding="utf-8")
    with (DATA / "outputs.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["system", "row", "output", "value"])
        for name, rows in INPUTS.items():
            out = _system(name).evaluate(np.array(rows, dtype=float))
            for r in range(out.shape[0]):
                for o in range(out.shape[1]):
                    w.writerow([name, r, o, repr(float(out[r, o]))])


# ------------------------------------------------------------------ goldens


@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_fis_golden_and_lossless_round_trip(name: str) -> None:
    s = SYSTEMS[name]()
    golden = (DATA / f"{name}.fis").read_text(encoding="utf-8")
    assert dumps(s) == golden
    back = loads(golden, format="fis")
    assert dumps(back) == golden
    assert back.rules == s.rules
    assert back.inputs == s.inputs
    assert back.outputs == s.outputs
    assert (back.nan_policy, back.range_policy, back.resolution) == (
        s.nan_policy,
        s.range_policy,
        s.resolution,
    )


@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_fcl_golden_and_round_trip(name: str) -> None:
    s = SYSTEMS[name]()
    golden = (DATA / f"{name}.fcl").read_text(encoding="utf-8")
    assert dumps(s, format="fcl") == golden
    back = loads(golden, format="fcl")
    assert dumps(back, format="fcl") == golden
    assert dumps(back) == dumps(s)  # the same system, as MATLAB text


@pytest.mark.parametrize("name", sorted(FOREIGN))
def test_foreign_files_read_to_golden(name: str) -> None:
    s = load(DATA / FOREIGN[name])
    assert dumps(s) == (DATA / f"{name}.fis").read_text(encoding="utf-8")


def test_golden_outputs() -> None:
    with (DATA / "outputs.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert rows
    by_system: dict[str, list[dict[str, str]]] = {}
    for row in rows:
        by_system.setdefault(row["system"], []).append(row)
    assert set(by_system) == set(INPUTS)
    for name, expected in by_system.items():
        out = _system(name).evaluate(np.array(INPUTS[name], dtype=float))
        for row in expected:
            want = float(row["value"])
            got = out[int(row["row"]), int(row["output"])]
            if math.isnan(want):
                assert math.isnan(got)
            else:
                assert got == pytest.approx(want, abs=1e-9), (name, row)


def test_tipper_matches_matlab_documentation() -> None:
    # MATLAB's evalfis page (https://www.mathworks.com/help/fuzzy/mamfis.evalfis.html)
    # with tipper.fis: [2 1] -> 7.0169, [4 5] -> 14.4585, [7 8] -> 20.3414; the
    # older page gives [1 2] -> 5.5586. MATLAB samples the output on 101 points
    # and takes the discrete centroid; redo exactly that with pipetrack's firing
    # strengths to check memberships and rules, then check the exact centroid
    # is within MATLAB's discretisation error (up to ~2e-4 of the range here;
    # 1e-3 of the range allowed).
    s = load(DATA / "tipper.fis")
    X = np.array([[2.0, 1.0], [4.0, 5.0], [7.0, 8.0], [1.0, 2.0]])
    matlab = [7.0169, 14.4585, 20.3414, 5.5586]
    ev = s.evaluate_full(X)
    y = np.linspace(0, 30, 101)
    shapes = np.array([t.evaluate(y) for t in s.outputs[0].terms])
    for i, want in enumerate(matlab):
        agg = np.zeros_like(y)
        for r, rule in enumerate(s.rules):
            agg = np.maximum(agg, np.minimum(ev.firing[i, r], shapes[rule.consequent[0] - 1]))
        assert (agg @ y) / agg.sum() == pytest.approx(want, abs=5e-5)
        assert ev.outputs[i, 0] == pytest.approx(want, abs=1e-3 * 30)


def test_obstacle_avoidance_like_fuzzylite() -> None:
    # FuzzyLite's documented answers for ObstacleAvoidance: obstacle 0 -> 2/3
    # (centroid of the right ramp), 0.5 -> 0.5, 1 -> 1/3 (the left ramp).
    s = load(DATA / "obstacle.fll")
    out = s.evaluate([[0.0], [0.5], [1.0]])[:, 0]
    assert out == pytest.approx([2 / 3, 0.5, 1 / 3], abs=1e-9)


def test_handwritten_fcl_semantics() -> None:
    s = load(DATA / "handwritten.fcl")
    assert s.nan_policy == "ignore"
    assert s.or_method == "max"  # dual of AND : MIN
    assert s.no_fire_value == (0.0,)
    poor = s.inputs[0].terms[0]
    assert (poor.mf, poor.params) == ("linzmf", (0.0, 4.0))
    rancid = s.inputs[1].terms[0]
    assert (rancid.mf, rancid.params) == ("linzmf", (1.0, 3.0))  # flat lead point dropped
    assert s.inputs[1].terms[1].params == (1.5, 9.0)  # jFuzzyLogic gauss mean sigma
    assert s.rules[3].antecedent == (-1, 2)
    assert s.rules[2].weight == 0.8


def test_save_and_load_by_suffix(tmp_path: Path) -> None:
    s = paper_shaped()
    for suffix in (".fis", ".fcl"):
        p = save(s, tmp_path / f"sys{suffix}")
        assert dumps(load(p)) == dumps(s)
    # .fll states the no-rule value explicitly (FuzzyLite's default is NaN)
    back = load(save(s, tmp_path / "sys.fll"))
    X = np.random.default_rng(3).uniform(0, 1, (50, len(s.inputs)))
    np.testing.assert_allclose(back.evaluate(X), s.evaluate(X), rtol=0, atol=1e-9)
    with pytest.raises(ConfigError, match="unknown fuzzy-system file suffix"):
        load(tmp_path / "x.txt")
    with pytest.raises(SourceError, match="no such"):
        load(tmp_path / "missing.fis")


def test_fcl_writer_rejects_non_identifiers() -> None:
    s = tipper().with_term("service", "poor", Term("very poor", "gaussmf", (1.5, 0.0)))
    with pytest.raises(Exception, match="cannot be written as FCL"):
        dumps(s, format="fcl")


# ---------------------------------------------------------------- malformed

TIPPER = (
    (DATA / "tipper.fis").read_text(encoding="utf-8") if (DATA / "tipper.fis").exists() else ""
)


def _lineof(text: str, fragment: str) -> int:
    return next(i for i, ln in enumerate(text.splitlines(), start=1) if fragment in ln)


FIS_BAD = [
    ("Range=[0 10]", "Range=[0 ten]", "is not a number"),
    ("MF1='poor':'gaussmf',[1.5 0]", "MF1='poor':'gaussmf',[0 0]", "sigma != 0"),
    ("MF1='poor':'gaussmf',[1.5 0]", "MF1='poor':'mymf',[1.5 0]", "unknown membership"),
    (
        "MF1='poor':'gaussmf',[1.5 0]",
        "MF1='poor':'gaussmf',[__import__('os').system('true') 0]",
        "is not a number",
    ),
    ("1 1, 1 (1) : 2", "1 1 1, 1 (1) : 2", "expected 2 (NumInputs)"),
    ("1 1, 1 (1) : 2", "1 4, 1 (1) : 2", "which has 2 terms"),
    ("1 1, 1 (1) : 2", "1 1, 1 (1) : 3", "expected 1 (AND) or 2 (OR)"),
    ("1 1, 1 (1) : 2", "1 1, 1 (1.5) : 2", "expected a number in [0, 1]"),
    ("1 1, 1 (1) : 2", "1 x, 1 (1) : 2", "is not 'i1 .. in, o1 .. om"),
    ("NumRules=3", "NumRules=4", "NumRules=4 but [Rules] has 3"),
    ("NumMFs=3", "NumMFs=4", "NumMFs=4 but [Input1] has 3 MFk= lines; expected NumMFs=3"),
    ("AndMethod='min'", "AndMethod='mymin'", "custom MATLAB functions"),
    ("AndMethod='min'", "AndMethd='min'", "unknown key 'AndMethd'"),
    ("Name='service'", "Name=service", "is not a quoted string"),
    ("[Rules]", "[Rulez]", "unknown section"),
]


@pytest.mark.parametrize(("old", "new", "fragment"), FIS_BAD)
def test_malformed_fis_names_file_and_line(old: str, new: str, fragment: str) -> None:
    text = TIPPER.replace(old, new, 1)
    line = _lineof(text, new)
    with pytest.raises(FisFormatError) as info:
        loads(text, format="fis", path="tipper.fis")
    err = info.value
    assert fragment in str(err)
    assert err.path == "tipper.fis"
    assert err.line == line or (fragment.startswith("NumRules") and err.line is not None)
    assert str(err).startswith(f"tipper.fis:{err.line}: ")


FCL = (DATA / "handwritten.fcl").read_text(encoding="utf-8")

FCL_BAD = [
    ("TERM delicious := gauss 9 1.5;", "TERM delicious := wavy 9 1.5;", "unknown membership"),
    ("food IS rancid THEN", "food IS rotten THEN", "no term 'rotten'"),
    (
        "IF service IS good THEN",
        # (good OR rancid) AND delicious: under ACCU MAX one AND rule per OR branch,
        # and the second holds 'food' twice with a gauss term (no piecewise-linear min)
        "IF service IS good OR food IS rancid AND food IS delicious THEN",
        "input 'food' twice",
    ),
    ("DEFAULT := 0;", "DEFAULT := NC;", "needs state"),
    ("METHOD : COG;", "METHOD : XYZ;", "METHOD 'XYZ' is not supported"),
    ("ACCU : MAX;", "ACCU : BSUMX;", "ACCU : BSUMX is not supported"),
    ("RULE 2 : IF service IS good", "RULE 2 : IF waiter IS good", "not an input"),
    # one input twice: merged into one term under MIN when piecewise linear, not gauss
    ("RULE 2 : IF service IS good", "RULE 2 : IF food IS rancid AND food IS delicious", "twice"),
    ("TERM poor := (0, 1) (4, 0);", "TERM poor := (0, 1) (4 0);", "expected ','"),
]


@pytest.mark.parametrize(("old", "new", "fragment"), FCL_BAD)
def test_malformed_fcl_names_line(old: str, new: str, fragment: str) -> None:
    assert old in FCL
    text = FCL.replace(old, new, 1)
    line = _lineof(text, new)
    with pytest.raises(FisFormatError) as info:
        loads(text, format="fcl", path="x.fcl")
    assert fragment in str(info.value)
    assert info.value.line == line


def test_unclosed_fcl_comment() -> None:
    with pytest.raises(FisFormatError, match="never closed"):
        loads("FUNCTION_BLOCK a (* oops", format="fcl")


FLL = (DATA / "obstacle.fll").read_text(encoding="utf-8")

FLL_BAD = [
    ("term: left Ramp 1.000000000 0.000000000", "term: left Wiggle 1 0", "not supported"),
    ("lock-previous: false", "lock-previous: true", "needs state"),
    ("then mSteer is right", "then mSteer is very right", "hedge on the conclusion"),
    ("activation: General", "activation: Highest", "activation 'Highest'"),
    ("range: 0.000000000 1.000000000", "range: 0 one", "is not a number"),
    ("term: left Ramp 1.000000000 0.000000000", "term: left Ramp 1 0 0.5", "height 0.5"),
    ("enabled: true", "enabld: true", "unknown key 'enabld'"),
]


@pytest.mark.parametrize(("old", "new", "fragment"), FLL_BAD)
def test_malformed_fll_names_line(old: str, new: str, fragment: str) -> None:
    text = FLL.replace(old, new, 1)
    line = _lineof(text, new)
    with pytest.raises(FisFormatError) as info:
        loads(text, format="fll", path="x.fll")
    assert fragment in str(info.value)
    assert info.value.line == line


if __name__ == "__main__":
    if sys.argv[1:] == ["--regenerate"]:
        regenerate()
        print(f"regenerated the golden files in {DATA}")
    else:
        print("usage: python tests/fuzzy/test_fuzzy_io.py --regenerate")

"""FuzzyLite's chained rules: an output variable in a rule's condition (issue 22).

FuzzyLite's engine (``Engine.process``: the rule blocks in order;
``General.activate``: each block's rules in order, each activated then
triggered) reads a proposition on an output variable as the degree of that
term's activations so far, combined by the output's aggregation (pyfuzzylite
8 ``Aggregated.activation_degree`` over ``grouped_terms``). pipetrack reads a
chained rule as the earlier rules whose degrees it combines, each with its
condition and the product of the weights, exact in two cases: one earlier
rule concludes the one term (its degree is ``v * condition``), or every
combination is a maximum (``or`` under ``disjunction: Maximum``, several
earlier rules under ``aggregation: Maximum``, Mamdani targets aggregated by
Maximum), since ``max_k I(d_k, g) = I(max_k d_k, g)`` for every
non-decreasing implication ``I``. ``fuzzylite/chained.fll`` and
``fuzzylite/chained_or.fll`` are checked against pyfuzzylite 8.0.6 by
``test_fuzzy_corpus.py``; here the reading is pinned.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipetrack.errors import FisFormatError
from pipetrack.fuzzy import load, loads

CHAINED = Path(__file__).parent / "corpus" / "fuzzylite" / "chained.fll"
TEXT = CHAINED.read_text(encoding="utf-8")


def test_a_chained_rule_takes_the_condition_of_the_rule_that_concludes_its_term() -> None:
    system = load(CHAINED)
    direct = loads(
        TEXT.replace(
            "rule: if lamp is full then fan is fast",
            "rule: if light is dark and motion is moving then fan is fast",
        ).replace(
            "rule: if lamp is off then fan is slow with 0.500",
            "rule: if light is bright or motion is still then fan is slow with 0.500",
        ),
        format="fll",
    )
    assert system.rules == direct.rules
    X = np.random.default_rng(3).uniform([0, 0], [1, 10], size=(40, 2))
    assert np.array_equal(system.evaluate(X), direct.evaluate(X), equal_nan=True)


def test_a_chained_rule_on_an_aggregate_of_maxima_is_one_rule_per_source() -> None:
    # 'lamp is off' concluded by two rules (aggregation Maximum), the second one
    # weighted: 'if lamp is off then fan is slow with 0.5' is one rule per source,
    # weights multiplied (FuzzyLite's degree: weight times condition)
    text = TEXT.replace("then lamp is dim", "then lamp is off with 0.8")
    system = loads(text, format="fll")
    direct = loads(
        text.replace(
            "rule: if lamp is full then fan is fast",
            "rule: if light is dark and motion is moving then fan is fast",
        ).replace(
            "rule: if lamp is off then fan is slow with 0.500",
            "rule: if light is bright or motion is still then fan is slow with 0.500\n"
            "  rule: if light is very dark and motion is still then fan is slow with 0.4",
        ),
        format="fll",
    )
    assert system.rules == direct.rules
    X = np.random.default_rng(4).uniform([0, 0], [1, 10], size=(40, 2))
    assert np.array_equal(system.evaluate(X), direct.evaluate(X), equal_nan=True)


@pytest.mark.parametrize(
    ("old", "new"),
    [
        # an 'and' of two chained clauses: a minimum of maxima, no one-connective form
        ("if lamp is full then", "if lamp is full and lamp is off then"),
        # 'or' under AlgebraicSum: not a maximum of the sources' degrees
        ("if lamp is full then", "if lamp is full or lamp is off then"),
        # two sources aggregated by a sum: not a maximum (and the copies would add up)
        ("then lamp is dim", "then lamp is off"),
        # hedged or negated chained clauses, or with another clause
        ("if lamp is full then", "if lamp is very full then"),
        ("if lamp is full then", "if lamp is not full then"),
        ("if lamp is full then", "if lamp is full and motion is still then"),
        # no earlier rule concludes it (the rules fire in order)
        ("if lamp is full then fan is fast", "if fan is slow then lamp is dim"),
    ],
)
def test_other_chained_rules_are_clear_errors(old: str, new: str) -> None:
    assert old in TEXT
    text = TEXT.replace(old, new, 1)
    if "or lamp is off" in new:
        text = text.replace("disjunction: Maximum", "disjunction: AlgebraicSum")
    if "then lamp is off" in new:
        text = text.replace("aggregation: Maximum", "aggregation: UnboundedSum")
    with pytest.raises(FisFormatError) as info:
        loads(text, format="fll", path="c.fll")
    assert "chained rule" in str(info.value)
    assert info.value.line is not None
    assert "rule:" in text.splitlines()[info.value.line - 1]


def test_a_term_of_an_output_without_aggregation_adds_its_degrees_up() -> None:
    # FuzzyLite 8's grouped_terms combines a term's degrees by UnboundedSum when the
    # output has no aggregation: two rules on 'lamp is off' are then no maximum
    text = TEXT.replace("then lamp is dim", "then lamp is off").replace(
        "aggregation: Maximum", "aggregation: none", 1
    )
    with pytest.raises(FisFormatError, match="chained rule"):
        loads(text, format="fll", path="c.fll")
    assert loads(TEXT.replace("aggregation: Maximum", "aggregation: none", 1), format="fll")

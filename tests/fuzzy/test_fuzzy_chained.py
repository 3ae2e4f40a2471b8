"""FuzzyLite's chained rules: an output variable in a rule's condition (issue 22).

FuzzyLite's engine (``Engine.process``: the rule blocks in order;
``General.activate``: each block's rules in order, each activated then
triggered) reads a proposition on an output variable as the aggregated
degree of that term's activations so far (pyfuzzylite 8
``Aggregated.activation_degree``: the output's aggregation over the earlier
rules that concluded the term, starting from 0). When exactly one earlier
rule concludes the term, unhedged and with weight 1, that is S(0, a) = a, the
earlier rule's condition: pipetrack reads the chained rule with that
condition, which is exact. ``fuzzylite/chained.fll`` is checked against
pyfuzzylite 8.0.6 by ``test_fuzzy_corpus.py``; here the reading is pinned.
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


@pytest.mark.parametrize(
    ("old", "new"),
    [
        # two earlier rules conclude 'lamp is off': an aggregate, not one condition
        ("then lamp is dim", "then lamp is off"),
        # a weighted source: its degree is not its condition
        ("motion is moving then lamp is full", "motion is moving then lamp is full with 0.5"),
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
    with pytest.raises(FisFormatError) as info:
        loads(text, format="fll", path="c.fll")
    assert "chained rule" in str(info.value)
    assert info.value.line is not None
    assert "rule:" in text.splitlines()[info.value.line - 1]

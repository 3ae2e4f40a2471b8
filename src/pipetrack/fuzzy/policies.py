"""Operator names and edge-case policies of a fuzzy system.

Policies (each a field of :class:`~pipetrack.fuzzy.FuzzySystem`):

``no_fire_value``
    What an output is when no rule fires for a sample (the aggregated set is
    empty, or every Sugeno weight is 0, or the system has no rules at all):
    ``None`` (default) gives the midpoint
    of the output's range, as MATLAB does; otherwise a tuple with one float
    per output, NaN allowed. Either way the sample's ``fired`` flag in
    :class:`~pipetrack.fuzzy.Evaluation` is ``False``: never an exception,
    never an unflagged value.
``nan_policy``
    ``"error"`` (default): a NaN input raises
    :class:`~pipetrack.errors.FuzzyError` naming the input and the row.
    ``"ignore"``: every clause on a NaN input is ignored (treated as the
    identity of the rule's connective: 1 for AND, 0 for OR); a rule whose
    clauses all refer to NaN inputs does not fire. A Sugeno ``linear``
    output that uses a NaN input is NaN when its rule fires.
``range_policy``
    ``"clip"`` (default): inputs outside their variable's range are clipped
    into it before fuzzification. ``"error"``: they raise
    :class:`~pipetrack.errors.FuzzyError` naming the input, the value, the
    range and the row. ``"none"``: evaluated at the raw value, as MATLAB,
    FuzzyLite (without ``lock-range``) and jFuzzyLogic do; the readers of
    those dialects set it, and the steering controller asks for ``"clip"``
    explicitly (its policy, not a reader default).
"""

from __future__ import annotations

from typing import Literal

from pipetrack.fuzzy.norms import S_NORMS, T_NORMS

__all__ = [
    "AGG_METHODS",
    "AND_METHODS",
    "DEFUZZ_MAMDANI",
    "DEFUZZ_METHODS",
    "DEFUZZ_SUGENO",
    "DIALECTS",
    "IMP_METHODS",
    "KINDS",
    "NAN_POLICIES",
    "OR_METHODS",
    "RANGE_POLICIES",
    "AggMethod",
    "AndMethod",
    "DefuzzMethod",
    "ImpMethod",
    "Kind",
    "NanPolicy",
    "OrMethod",
    "RangePolicy",
]

Kind = Literal["mamdani", "sugeno"]
_TNorm = Literal[
    "min",
    "prod",
    "bounded_difference",
    "drastic_product",
    "einstein_product",
    "hamacher_product",
    "nilpotent_minimum",
]
_SNorm = Literal[
    "max",
    "probor",
    "bounded_sum",
    "drastic_sum",
    "einstein_sum",
    "hamacher_sum",
    "nilpotent_maximum",
    "normalized_sum",
]
AndMethod = _TNorm
OrMethod = _SNorm
ImpMethod = _TNorm
AggMethod = Literal[
    "max",
    "sum",
    "probor",
    "bounded_sum",
    "drastic_sum",
    "einstein_sum",
    "hamacher_sum",
    "nilpotent_maximum",
    "normalized_sum",
]
DefuzzMethod = Literal["centroid", "bisector", "mom", "som", "lom", "wtaver", "wtsum"]
NanPolicy = Literal["error", "ignore"]
RangePolicy = Literal["clip", "error", "none"]

KINDS: tuple[str, ...] = ("mamdani", "sugeno")
AND_METHODS: tuple[str, ...] = T_NORMS
OR_METHODS: tuple[str, ...] = S_NORMS
IMP_METHODS: tuple[str, ...] = T_NORMS
AGG_METHODS: tuple[str, ...] = ("max", "sum", "probor", *S_NORMS[2:])
DEFUZZ_MAMDANI: tuple[str, ...] = ("centroid", "bisector", "mom", "som", "lom")
DEFUZZ_SUGENO: tuple[str, ...] = ("wtaver", "wtsum")
DEFUZZ_METHODS: tuple[str, ...] = DEFUZZ_MAMDANI + DEFUZZ_SUGENO
NAN_POLICIES: tuple[str, ...] = ("error", "ignore")
RANGE_POLICIES: tuple[str, ...] = ("clip", "error", "none")

DIALECTS: dict[str, str] = {
    "pipetrack": "pipetrack's own file or a system built in code",
    "matlab": "MATLAB samples 101 points, min + j (max - min) / 100; agrees within its "
    "discretisation error",
    "octave": "Octave's fuzzy-logic-toolkit samples 101 points like MATLAB (centroid) or "
    "integrates by trapezoids (centroid_integral); agrees within its discretisation error",
    "fuzzylite": "FuzzyLite samples the midpoints of 100 (7.0) or 1000 (8.0) intervals; "
    "agrees within its discretisation error",
    "jfuzzylogic": "jFuzzyLogic samples 1000 points from min, max excluded; agrees within "
    "its discretisation error",
}
"""Engines a system can be read from, with how that engine samples outputs.

pipetrack integrates the output sets exactly (:mod:`pipetrack.fuzzy.defuzzify`)
whatever the dialect; the engines sample, so their centroids differ from
pipetrack's by their discretisation error (about 1e-4 to 1e-3 of the output
range on the corpus, ``tests/fuzzy/corpus``).
"""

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
    range and the row.
"""

from __future__ import annotations

from typing import Literal

__all__ = [
    "AGG_METHODS",
    "AND_METHODS",
    "DEFUZZ_MAMDANI",
    "DEFUZZ_METHODS",
    "DEFUZZ_SUGENO",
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
AndMethod = Literal["min", "prod"]
OrMethod = Literal["max", "probor"]
ImpMethod = Literal["min", "prod"]
AggMethod = Literal["max", "sum", "probor"]
DefuzzMethod = Literal["centroid", "bisector", "mom", "som", "lom", "wtaver", "wtsum"]
NanPolicy = Literal["error", "ignore"]
RangePolicy = Literal["clip", "error"]

KINDS: tuple[str, ...] = ("mamdani", "sugeno")
AND_METHODS: tuple[str, ...] = ("min", "prod")
OR_METHODS: tuple[str, ...] = ("max", "probor")
IMP_METHODS: tuple[str, ...] = ("min", "prod")
AGG_METHODS: tuple[str, ...] = ("max", "sum", "probor")
DEFUZZ_MAMDANI: tuple[str, ...] = ("centroid", "bisector", "mom", "som", "lom")
DEFUZZ_SUGENO: tuple[str, ...] = ("wtaver", "wtsum")
DEFUZZ_METHODS: tuple[str, ...] = DEFUZZ_MAMDANI + DEFUZZ_SUGENO
NAN_POLICIES: tuple[str, ...] = ("error", "ignore")
RANGE_POLICIES: tuple[str, ...] = ("clip", "error")

"""pipetrack's fuzzy inference engine (Mamdani and Takagi-Sugeno).

Imports only NumPy and the standard library. A system is an immutable
:class:`FuzzySystem`; ``system.evaluate(X)`` maps rows of inputs, shape
(n, n_inputs), to rows of outputs, shape (n, n_outputs). Systems are read and
written as MATLAB ``.fis``, IEC 61131-7 FCL and (read only) FuzzyLite ``.fll``
text with :func:`load`, :func:`loads`, :func:`save` and :func:`dumps`.

See ``docs/fuzzy.md`` for the engine, the policies and the file formats.
"""

from __future__ import annotations

from pipetrack.fuzzy import membership
from pipetrack.fuzzy.inference import Evaluation, Explanation
from pipetrack.fuzzy.io import dumps, load, loads, save
from pipetrack.fuzzy.rules import Rule
from pipetrack.fuzzy.system import (
    DEFAULT_RESOLUTION,
    MAX_RESOLUTION,
    MIN_RESOLUTION,
    FuzzySystem,
)
from pipetrack.fuzzy.variable import RANGE_LIMIT, Term, Variable

__all__ = [
    "DEFAULT_RESOLUTION",
    "MAX_RESOLUTION",
    "MIN_RESOLUTION",
    "RANGE_LIMIT",
    "Evaluation",
    "Explanation",
    "FuzzySystem",
    "Rule",
    "Term",
    "Variable",
    "dumps",
    "load",
    "loads",
    "membership",
    "save",
]

"""T-norms and S-norms (fuzzy AND / OR), vectorised with pure-Python twins.

Names follow Octave's fuzzy-logic-toolkit and FuzzyLite's ``.fis`` export
(``einstein_product``, ``bounded_sum``, ...); ``prod`` and ``probor`` are
MATLAB's names for the algebraic product and sum. Formulas (FuzzyLite
``src/norm/t/*``, ``src/norm/s/*``; Octave ``inst/private/*``):

======================  ==============================================
T-norm                  ``t(a, b)``
======================  ==============================================
min                     ``min(a, b)``
prod                    ``a b``
bounded_difference      ``max(0, a + b - 1)``
drastic_product         ``min(a, b)`` if ``max(a, b) == 1`` else 0
einstein_product        ``a b / (2 - (a + b - a b))``
hamacher_product        ``a b / (a + b - a b)`` (0 at ``a = b = 0``)
nilpotent_minimum       ``min(a, b)`` if ``a + b > 1`` else 0
======================  ==============================================

======================  ==============================================
S-norm                  ``s(a, b)``
======================  ==============================================
max                     ``max(a, b)``
probor                  ``a + b - a b``
bounded_sum             ``min(1, a + b)``
drastic_sum             ``max(a, b)`` if ``min(a, b) == 0`` else 1
einstein_sum            ``(a + b) / (1 + a b)``
hamacher_sum            ``(a + b - 2 a b) / (1 - a b)`` (1 at ``a = b = 1``)
nilpotent_maximum       ``max(a, b)`` if ``a + b < 1`` else 1
normalized_sum          ``(a + b) / max(1, a + b)``
sum                     ``a + b`` (unbounded; aggregation only)
======================  ==============================================

Several operands fold left from the first, so the identity (1 for a
T-norm, 0 for an S-norm) never changes a result.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

__all__ = ["SCALAR_NORMS", "S_NORMS", "T_NORMS", "VECTOR_NORMS"]

FloatArray = npt.NDArray[np.float64]


def _t_min(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.minimum(a, b)


def _t_prod(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.multiply(a, b)


def _t_bdif(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.maximum(0.0, a + b - 1.0)


def _t_drastic(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.where(np.maximum(a, b) == 1.0, np.minimum(a, b), 0.0)


def _t_einstein(a: FloatArray, b: FloatArray) -> FloatArray:
    ab = a * b
    return np.asarray(ab / (2.0 - (a + b - ab)), dtype=np.float64)


def _t_hamacher(a: FloatArray, b: FloatArray) -> FloatArray:
    ab = a * b
    den = a + b - ab
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den != 0.0, ab / np.where(den != 0.0, den, 1.0), 0.0)


def _t_nilpotent(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.where(a + b > 1.0, np.minimum(a, b), 0.0)


def _s_max(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.maximum(a, b)


def _s_probor(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.asarray(a + b - a * b, dtype=np.float64)


def _s_bsum(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.minimum(1.0, a + b)


def _s_drastic(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.where(np.minimum(a, b) == 0.0, np.maximum(a, b), 1.0)


def _s_einstein(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.asarray((a + b) / (1.0 + a * b), dtype=np.float64)


def _s_hamacher(a: FloatArray, b: FloatArray) -> FloatArray:
    ab = a * b
    den = 1.0 - ab
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den != 0.0, (a + b - 2.0 * ab) / np.where(den != 0.0, den, 1.0), 1.0)


def _s_nilpotent(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.where(a + b < 1.0, np.maximum(a, b), 1.0)


def _s_nsum(a: FloatArray, b: FloatArray) -> FloatArray:
    s = a + b
    return np.asarray(s / np.maximum(1.0, s), dtype=np.float64)


def _s_sum(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.add(a, b)


VECTOR_NORMS: dict[str, Callable[[FloatArray, FloatArray], FloatArray]] = {
    "min": _t_min,
    "prod": _t_prod,
    "bounded_difference": _t_bdif,
    "drastic_product": _t_drastic,
    "einstein_product": _t_einstein,
    "hamacher_product": _t_hamacher,
    "nilpotent_minimum": _t_nilpotent,
    "max": _s_max,
    "probor": _s_probor,
    "bounded_sum": _s_bsum,
    "drastic_sum": _s_drastic,
    "einstein_sum": _s_einstein,
    "hamacher_sum": _s_hamacher,
    "nilpotent_maximum": _s_nilpotent,
    "normalized_sum": _s_nsum,
    "sum": _s_sum,
}
"""Every norm by name, on arrays."""


def _hp(a: float, b: float) -> float:
    den = a + b - a * b
    return a * b / den if den != 0.0 else 0.0


def _hs(a: float, b: float) -> float:
    den = 1.0 - a * b
    return (a + b - 2.0 * a * b) / den if den != 0.0 else 1.0


SCALAR_NORMS: dict[str, Callable[[float, float], float]] = {
    "min": min,
    "prod": lambda a, b: a * b,
    "bounded_difference": lambda a, b: max(0.0, a + b - 1.0),
    "drastic_product": lambda a, b: min(a, b) if max(a, b) == 1.0 else 0.0,
    "einstein_product": lambda a, b: a * b / (2.0 - (a + b - a * b)),
    "hamacher_product": _hp,
    "nilpotent_minimum": lambda a, b: min(a, b) if a + b > 1.0 else 0.0,
    "max": max,
    "probor": lambda a, b: a + b - a * b,
    "bounded_sum": lambda a, b: min(1.0, a + b),
    "drastic_sum": lambda a, b: max(a, b) if min(a, b) == 0.0 else 1.0,
    "einstein_sum": lambda a, b: (a + b) / (1.0 + a * b),
    "hamacher_sum": _hs,
    "nilpotent_maximum": lambda a, b: max(a, b) if a + b < 1.0 else 1.0,
    "normalized_sum": lambda a, b: (a + b) / max(1.0, a + b),
    "sum": lambda a, b: a + b,
}
"""Pure-Python twin of each norm in :data:`VECTOR_NORMS`."""

T_NORMS: tuple[str, ...] = (
    "min",
    "prod",
    "bounded_difference",
    "drastic_product",
    "einstein_product",
    "hamacher_product",
    "nilpotent_minimum",
)
"""T-norm names (AND, implication)."""

S_NORMS: tuple[str, ...] = (
    "max",
    "probor",
    "bounded_sum",
    "drastic_sum",
    "einstein_sum",
    "hamacher_sum",
    "nilpotent_maximum",
    "normalized_sum",
)
"""S-norm names (OR, aggregation; ``sum`` is aggregation only)."""

"""Linguistic terms and variables: immutable, validated at construction."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from pipetrack.errors import FuzzyError
from pipetrack.fuzzy import membership
from pipetrack.fuzzy.expression import Expression, parse

__all__ = ["RANGE_LIMIT", "Term", "Variable", "check_name"]

FloatArray = npt.NDArray[np.float64]

_FUNCTION_SETS = ("fuzzylite", "jfuzzylogic")
"""The function sets a ``function`` term's formula may be parsed with."""
_FORBIDDEN = set("'\"\n\r\t")

RANGE_LIMIT = 1e150
"""Largest magnitude of a variable's range ends; ``1 / RANGE_LIMIT`` is its smallest width.

The engine multiplies coordinates by widths (first moments ``y dy`` of the
output sets, ``dy^2`` terms of the exact clip tables) and sums those products
over the output grid. With both ends within +-1e150 every such product is
below 4e300 and the sums stay finite in float64 (largest 1.8e308): a range
such as ``[0 1e308]`` gave inf and NaN, ``[-1e308 1e308]`` a silent 0. A width
below 1e-150 makes the same products underflow (``[0 1e-160]`` gave a
centroid of exactly 0).
"""


def check_name(name: object, what: str) -> str:
    """Check a system, variable or term name.

    Parameters
    ----------
    name
        The candidate.
    what
        What it names, for the message (``"input 2 name"``).

    Returns
    -------
    str
        The name.

    Raises
    ------
    FuzzyError
        Not a string, empty, padded with spaces, or containing quotes,
        tabs or newlines (which no file format can hold).
    """
    if not isinstance(name, str) or not name:
        raise FuzzyError(f"{what}: {name!r} is not a non-empty string")
    if name != name.strip() or _FORBIDDEN & set(name):
        raise FuzzyError(
            f"{what}: {name!r} has leading/trailing spaces, quotes, tabs or newlines; "
            "expected a plain name such as 'Small' or 'turn_left'"
        )
    return name


@dataclass(frozen=True)
class Term:
    """A linguistic term: a named membership function.

    Parameters
    ----------
    name
        Term name, e.g. ``"Small"``.
    mf
        MATLAB membership-function name (``"gaussmf"``, ``"pimf"``, ...,
        ``"constant"``/``"linear"`` for Sugeno outputs); see
        :mod:`pipetrack.fuzzy.membership`.
    params
        Parameters in MATLAB's order; stored as a tuple of floats.
    formula
        For ``mf="function"`` (FuzzyLite's ``Function`` term) the membership
        as a formula in ``x`` (:mod:`pipetrack.fuzzy.expression`, parsed,
        never evaluated as code); empty for every other MF.
    variables
        The names the formula may use: ``("x",)`` (default) for a membership
        of ``x``; a Takagi-Sugeno output's ``Function`` term may also name the
        system's inputs (FuzzyLite: its value is the formula at the inputs,
        ``x`` the rule's activation degree; see :class:`FuzzySystem`).
    function_set
        The functions the formula may call (a key of
        :data:`pipetrack.fuzzy.expression.FUNCTION_SETS`): ``"fuzzylite"``
        (default, FuzzyLite's ``Function``) or ``"jfuzzylogic"`` (an FCL
        ``FUNCTION`` term, whose ``log`` is base 10 and ``ln`` natural).

    Raises
    ------
    FuzzyError
        Invalid name or parameters (the message names the term, the MF, the
        parameter and what was expected).
    """

    name: str
    mf: str
    params: tuple[float, ...]
    formula: str = field(default="", kw_only=True)
    variables: tuple[str, ...] = field(default=("x",), kw_only=True)
    function_set: str = field(default="fuzzylite", kw_only=True)

    def __post_init__(self) -> None:
        check_name(self.name, "term name")
        if not isinstance(self.mf, str):
            raise FuzzyError(f"term {self.name!r}: mf {self.mf!r} is not a string")
        p = membership.validate(self.mf, self.params, where=f"term {self.name!r}")
        object.__setattr__(self, "params", p)
        if self.mf == "function":
            if p:
                raise FuzzyError(
                    f"term {self.name!r}: a function term takes no parameters (its formula "
                    f"is the membership), got {len(p)}"
                )
            object.__setattr__(self, "variables", tuple(self.variables))
            if self.function_set not in _FUNCTION_SETS:
                raise FuzzyError(
                    f"term {self.name!r}: function_set {self.function_set!r} is unknown; "
                    f"expected one of {', '.join(_FUNCTION_SETS)}"
                )
            try:
                expr = parse(
                    self.formula, function_set=self.function_set, variables=self.variables
                )
            except FuzzyError as exc:
                raise FuzzyError(f"term {self.name!r}: {exc}") from None
            object.__setattr__(self, "_expression", expr)
        elif self.formula or tuple(self.variables) != ("x",) or self.function_set != "fuzzylite":
            raise FuzzyError(
                f"term {self.name!r}: only a 'function' term has a formula and variables, "
                f"not {self.mf!r}"
            )

    @property
    def expression(self) -> Expression:
        """The parsed formula of a ``function`` term.

        Returns
        -------
        Expression
            It (:mod:`pipetrack.fuzzy.expression`).

        Raises
        ------
        FuzzyError
            The term is not a ``function`` term.
        """
        if self.mf != "function":
            raise FuzzyError(f"term {self.name!r} ({self.mf}) has no formula")
        expr: Expression = object.__getattribute__(self, "_expression")
        return expr

    def evaluate(self, x: npt.ArrayLike) -> FloatArray:
        """Membership of each point of ``x``.

        Parameters
        ----------
        x
            Points (any shape). For a ``linear`` term the last axis holds
            the system's inputs and is reduced; for ``constant`` every point
            gets the constant.

        Returns
        -------
        numpy.ndarray
            Memberships (or Sugeno output values), float64, the shape of
            ``x`` (without its last axis for ``linear``).
        """
        xa = np.asarray(x, dtype=np.float64)
        if self.mf == "function":
            expr: Expression = object.__getattribute__(self, "_expression")
            y = np.broadcast_to(expr.evaluate({"x": xa}), xa.shape)
            return np.asarray(y, dtype=np.float64).copy()
        if self.mf == "constant":
            return np.full(xa.shape, self.params[0])
        if self.mf == "linear":
            coef = np.asarray(self.params[:-1], dtype=np.float64)
            if xa.shape[-1:] != coef.shape:
                raise FuzzyError(
                    f"term {self.name!r}: linear has {coef.size} coefficients but x has "
                    f"shape {xa.shape}; expected a last axis of {coef.size}"
                )
            return np.asarray(xa @ coef + self.params[-1], dtype=np.float64)
        return membership.evaluate(self.mf, self.params, xa)

    def with_params(self, params: Sequence[float]) -> Term:
        """A validated copy with other parameters.

        Parameters
        ----------
        params
            New parameters for the same MF.

        Returns
        -------
        Term
            The copy.
        """
        return Term(
            self.name,
            self.mf,
            tuple(params),
            formula=self.formula,
            variables=self.variables,
            function_set=self.function_set,
        )


@dataclass(frozen=True)
class Variable:
    """An input or output variable: a range (universe) and its terms.

    Parameters
    ----------
    name
        Variable name, e.g. ``"x1"``.
    range
        ``(low, high)``, both within +-:data:`RANGE_LIMIT` (1e150) and
        ``high - low >= 1 / RANGE_LIMIT``.
    terms
        The terms, in MATLAB's order (rule indices are 1-based into it).
    lock_range
        FuzzyLite's ``lock-range`` on an input: clip this input into its
        range even when the system's ``range_policy`` is ``"none"``.

    Raises
    ------
    FuzzyError
        Bad name or range, duplicate term names.
    """

    name: str
    range: tuple[float, float]
    terms: tuple[Term, ...] = field(default=())
    lock_range: bool = field(default=False, kw_only=True)

    def __post_init__(self) -> None:
        check_name(self.name, "variable name")
        try:
            lo, hi = (float(v) for v in self.range)
        except (TypeError, ValueError) as exc:
            raise FuzzyError(
                f"variable {self.name!r}: range {self.range!r} is not a pair of numbers"
            ) from exc
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise FuzzyError(
                f"variable {self.name!r}: range [{lo:g}, {hi:g}] is invalid; "
                "expected finite low < high"
            )
        if max(abs(lo), abs(hi)) > RANGE_LIMIT:
            raise FuzzyError(
                f"variable {self.name!r}: range [{lo:g}, {hi:g}] cannot be computed in "
                f"float64 (its moments overflow); expected both ends within +-{RANGE_LIMIT:g}"
            )
        if hi - lo < 1.0 / RANGE_LIMIT:
            raise FuzzyError(
                f"variable {self.name!r}: range [{lo:g}, {hi:g}] cannot be computed in "
                f"float64 (its moments underflow); expected a width of at least "
                f"{1.0 / RANGE_LIMIT:g}"
            )
        object.__setattr__(self, "range", (lo, hi))
        terms = tuple(self.terms)
        seen: set[str] = set()
        for t in terms:
            if not isinstance(t, Term):
                raise FuzzyError(f"variable {self.name!r}: {t!r} is not a Term")
            if t.name in seen:
                raise FuzzyError(f"variable {self.name!r}: duplicate term name {t.name!r}")
            seen.add(t.name)
        object.__setattr__(self, "terms", terms)

    @property
    def term_names(self) -> tuple[str, ...]:
        """The term names, in order."""
        return tuple(t.name for t in self.terms)

    def term_index(self, name: str) -> int:
        """0-based index of the term called ``name``.

        Parameters
        ----------
        name
            Term name.

        Returns
        -------
        int
            Its position.

        Raises
        ------
        FuzzyError
            No such term.
        """
        for i, t in enumerate(self.terms):
            if t.name == name:
                return i
        raise FuzzyError(
            f"variable {self.name!r} has no term {name!r}; expected one of "
            f"{', '.join(self.term_names) or '(none)'}"
        )

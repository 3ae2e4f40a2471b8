"""Rules in MATLAB's numeric form, and their rendering in words."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from pipetrack import _checks
from pipetrack.errors import FuzzyError
from pipetrack.fuzzy.variable import Variable

__all__ = ["FUZZYLITE_HEDGES", "HEDGE_WORDS", "Rule", "apply_hedge", "hedge_word", "rule_text"]

Connective = Literal["and", "or"]


@dataclass(frozen=True)
class Rule:
    """One rule, in MATLAB's numeric form.

    Parameters
    ----------
    antecedent
        Per input: the 1-based index of its term, 0 for "don't care", a
        negative index for "NOT that term" (MATLAB's convention).
    consequent
        Per output, the same convention (0: the rule says nothing about that
        output; negative: the complement ``1 - mu`` of the term, Mamdani only).
    weight
        Rule weight in [0, 1]; the firing strength is multiplied by it.
    connective
        How the antecedent's clauses combine: ``"and"`` (the system's AND
        method) or ``"or"`` (its OR method).
    antecedent_hedges
        Per input, a hedge as an exponent ``h`` (Octave's fuzzy-logic-toolkit
        math, ``inst/private/evalfis_private``): the clause's membership is
        ``mu ** h`` before any NOT (0.5 somewhat, 2 very, 3 extremely, 4 very
        very; 1 none); or FuzzyLite's hedges as words, ``"not extremely"``,
        applied right to left to the term's membership as FuzzyLite does
        (:func:`apply_hedge`; the index is then positive, a ``not`` is one of
        the words). Empty (the default): no hedges.
    consequent_hedges
        Per output, the same: a Mamdani output set becomes ``mu_out ** h``
        (before the complement of a negative index); a Sugeno rule's weight
        for that output becomes ``w ** (1 / h)``. Or FuzzyLite's words, which
        hedge the rule's activation degree for that output (``Consequent.modify``:
        ``H(w)``, Takagi-Sugeno outputs only; the FLL reader composes the
        hedges of earlier conclusions in, as FuzzyLite carries the degree
        from one conclusion to the next). Empty: none.

    Raises
    ------
    FuzzyError
        Non-integer indices, a weight outside [0, 1], an unknown connective,
        or a rule with no clause or no conclusion. Lengths and index bounds
        are checked by :class:`~pipetrack.fuzzy.FuzzySystem`.
    """

    antecedent: tuple[int, ...]
    consequent: tuple[int, ...]
    weight: float = 1.0
    connective: Connective = "and"
    antecedent_hedges: tuple[float | str, ...] = ()
    consequent_hedges: tuple[float | str, ...] = ()

    def __post_init__(self) -> None:
        if self._plain():
            return
        for name, idx, words in (
            ("antecedent_hedges", self.antecedent, True),
            ("consequent_hedges", self.consequent, True),
        ):
            object.__setattr__(self, name, _hedges(getattr(self, name), len(idx), name, words))
        object.__setattr__(self, "antecedent", _indices(self.antecedent, "antecedent"))
        object.__setattr__(self, "consequent", _indices(self.consequent, "consequent"))
        w = _checks.number("rule weight", self.weight, low=0.0, high=1.0, error=FuzzyError)
        object.__setattr__(self, "weight", w)
        _checks.choice("rule connective", self.connective, ("and", "or"), error=FuzzyError)
        if not any(self.antecedent):
            raise FuzzyError(
                f"rule {self.antecedent} has no clause (every input is 0, don't care); "
                "expected at least one nonzero index"
            )
        if not any(self.consequent):
            raise FuzzyError(
                f"rule {self.antecedent} -> {self.consequent} concludes nothing; "
                "expected at least one nonzero output index"
            )

    def _plain(self) -> bool:
        """True when the fields are already in their checked form (a reader's rules).

        The common case, tuples of ints, a float weight in [0, 1], no hedges,
        is checked in a few C-level calls: reading a 1,000-rule file builds
        1,000 rules.
        """
        a, c, w = self.antecedent, self.consequent, self.weight
        return (
            type(a) is tuple
            and type(c) is tuple
            and type(w) is float
            and 0.0 <= w <= 1.0
            and self.antecedent_hedges == ()
            and self.consequent_hedges == ()
            and self.connective in ("and", "or")
            and set(map(type, a + c)) == _INT_ONLY
            and any(a)
            and any(c)
        )


_INT_ONLY = {int}


def _hedges(
    values: Sequence[float | str], n: int, what: str, words: bool
) -> tuple[float | str, ...]:
    if not values:
        return ()
    h: list[float | str] = []
    for v in values:
        if isinstance(v, str) and words:
            chain = " ".join(v.split())
            bad = [w for w in chain.split() if w not in FUZZYLITE_HEDGES]
            if "any" in chain.split() and (chain != "any" or what != "antecedent_hedges"):
                raise FuzzyError(
                    f"rule {what} entry {v!r} is not a chain of FuzzyLite hedges: 'any' "
                    "(degree 1, FuzzyLite's 'v is any') stands alone, in a condition; "
                    "expected 'any' by itself"
                )
            if not chain or bad:
                raise FuzzyError(
                    f"rule {what} entry {v!r} is not a chain of FuzzyLite hedges; expected "
                    f"words among {', '.join(FUZZYLITE_HEDGES)}"
                )
            h.append(chain)
            continue
        try:
            h.append(float(v))
        except (TypeError, ValueError) as exc:
            expected = "exponents or FuzzyLite hedge words" if words else "exponents"
            raise FuzzyError(f"rule {what} {values!r} are not {expected}") from exc
    if not h or all(v == 1.0 for v in h):
        return ()
    if len(h) != n:
        raise FuzzyError(f"rule {what} has {len(h)} entries; expected {n} (one per index)")
    for v in h:
        if isinstance(v, float) and not (math.isfinite(v) and v > 0):
            _checks.fail(f"rule {what} entry", "an exponent > 0", v, error=FuzzyError)
    return tuple(h)


FUZZYLITE_HEDGES = ("not", "seldom", "somewhat", "very", "extremely", "any")
"""FuzzyLite's hedges of a membership (``src/hedge/*.cpp``); ``any`` (degree 1) only alone.

FuzzyLite's ``v is any`` has no term; pipetrack holds it as a clause on
``v``'s first term with the hedge ``"any"`` where it is not a don't care
(alone, or under ``or``, where 1 absorbs every S-norm).
"""


def apply_hedge(mu: npt.NDArray[np.float64], h: float | str) -> npt.NDArray[np.float64]:
    """A clause's membership after its hedge.

    Parameters
    ----------
    mu
        The term's membership values.
    h
        An exponent (Octave's hedge codes: ``mu ** h``), or FuzzyLite's hedge
        words, applied right to left (the word next to the term first), each
        as FuzzyLite 8 defines it (``fuzzylite/hedge.py``, ``src/hedge/*.cpp``):
        not ``1 - x``; very ``x^2``; somewhat ``sqrt(x)``; extremely ``2x^2``
        for ``x <= 0.5``, else ``1 - 2(1 - x)^2``; seldom ``sqrt(x/2)`` for
        ``x <= 0.5``, else ``1 - sqrt((1 - x)/2)``; any ``1``.

    Returns
    -------
    numpy.ndarray
        A new array.
    """
    if not isinstance(h, str):
        return np.power(mu, h)
    x = np.array(mu, dtype=np.float64, copy=True)
    with np.errstate(invalid="ignore"):
        for word in reversed(h.split()):
            if word == "not":
                x = 1.0 - x
            elif word == "very":
                x = x * x
            elif word == "somewhat":
                x = np.sqrt(x)
            elif word == "any":  # FuzzyLite's Any: 1 whatever the membership
                x = np.ones_like(x)
            elif word == "extremely":
                x = np.where(x <= 0.5, 2.0 * x * x, 1.0 - 2.0 * (1.0 - x) ** 2)
            else:  # seldom
                x = np.where(x <= 0.5, np.sqrt(0.5 * x), 1.0 - np.sqrt(0.5 * (1.0 - x)))
    return x


HEDGE_WORDS = {0.5: "somewhat", 2.0: "very", 3.0: "extremely", 4.0: "very very"}
"""Octave's hedge names for the exponents its rule codes give (.05, .2, .3, .4)."""


def hedge_word(h: float | str) -> str:
    """The hedge of exponent ``h`` in words (``"very"``), ``"^h"`` for others.

    Parameters
    ----------
    h
        The exponent, or FuzzyLite's hedge words (returned as they are).

    Returns
    -------
    str
        The word(s), with a trailing space, or ``""`` for 1.
    """
    if isinstance(h, str):
        return f"{h} "
    if h == 1.0:
        return ""
    return f"{HEDGE_WORDS.get(h, f'^{h:g}')} "


def _indices(values: Sequence[int], what: str) -> tuple[int, ...]:
    if type(values) is tuple and all(type(v) is int for v in values) and values:
        return values
    out: list[int] = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float) or int(v) != v:
            raise FuzzyError(f"rule {what} entry {v!r} is not an integer index")
        out.append(int(v))
    if not out:
        raise FuzzyError(f"rule {what} is empty; expected one index per variable")
    return tuple(out)


def rule_text(rule: Rule, inputs: Sequence[Variable], outputs: Sequence[Variable]) -> str:
    """The rule in words, FCL-like: ``IF x1 IS Small AND ... THEN y1 IS ...``.

    Parameters
    ----------
    rule
        The rule (already checked against the variables).
    inputs, outputs
        The system's variables.

    Returns
    -------
    str
        E.g. ``"IF x5 IS Left AND x6 IS NOT Center THEN y1 IS TurnLeft WITH 0.7"``.
    """
    clauses = []
    ah = rule.antecedent_hedges or (1.0,) * len(rule.antecedent)
    ch = rule.consequent_hedges or (1.0,) * len(rule.consequent)
    for var, idx, h in zip(inputs, rule.antecedent, ah, strict=True):
        if idx:
            neg = "NOT " if idx < 0 else ""
            clauses.append(f"{var.name} IS {neg}{hedge_word(h)}{var.terms[abs(idx) - 1].name}")
    concl = []
    for var, idx, h in zip(outputs, rule.consequent, ch, strict=True):
        if idx:
            neg = "NOT " if idx < 0 else ""
            concl.append(f"{var.name} IS {neg}{hedge_word(h)}{var.terms[abs(idx) - 1].name}")
    joiner = " AND " if rule.connective == "and" else " OR "
    text = f"IF {joiner.join(clauses)} THEN {', '.join(concl)}"
    if rule.weight != 1.0:
        text += f" WITH {rule.weight:g}"
    return text

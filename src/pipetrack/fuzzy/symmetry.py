"""Left-right mirror symmetry of fuzzy systems.

The steering problem is symmetric: a scene mirrored left-right must give the
mirrored set points. A :class:`MirrorSymmetry` says how a system's variables
map under the mirror; :data:`STEERING_MIRROR` is the steering interface's:
inputs 1 and 2 (upper left and right areas) swap, as do inputs 3 and 4, and
inputs 5, 6 (positions) and the output reflect about 0.5 (the image centre)
and 90 (straight ahead).

* :func:`mirror_system`: the system that answers the mirrored scene with the
  mirrored output; :func:`is_mirror_symmetric`: whether a system equals it;
  :func:`symmetrised`: the average of a system and its mirror image.
* :func:`symmetric_universes`: each reflected variable's universe made
  symmetric about its centre (the paper's position universe [0.1, 1.0]
  becomes [0, 1]).
* :data:`TERM_SHAPES`: how each membership-function type is described by a
  centre and a shape (widths), and how its mirror image is built; the
  tuner's search space (:mod:`pipetrack.tuning.parameters`) uses the same
  description.

Errors are :class:`~pipetrack.errors.TuningError` (the tuner is what asks for
a mirror; the type is kept from when this lived in :mod:`pipetrack.tuning`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from pipetrack.errors import TuningError
from pipetrack.fuzzy.rules import Rule
from pipetrack.fuzzy.system import FuzzySystem
from pipetrack.fuzzy.variable import Term, Variable

__all__ = [
    "STEERING_MIRROR",
    "TERM_SHAPES",
    "MirrorSymmetry",
    "TermShape",
    "is_mirror_symmetric",
    "mirror_mismatch",
    "mirror_system",
    "rule_orbits",
    "symmetric_universes",
    "symmetrised",
    "term_shape",
]


# ---------------------------------------------------------------------------
# Term shapes: params <-> (centre, shape)
# ---------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class TermShape:
    """How one membership-function type splits into a centre and a shape.

    Attributes
    ----------
    mf
        The membership-function type.
    shape_names
        The names of the shape entries (widths, all >= 0 for a valid term).
    mirror_mf
        The type of the term's mirror image (``smf`` <-> ``zmf``, others themselves).
    mirror_perm
        The mirror image's shape entry ``i`` is this term's ``mirror_perm[i]``.
    split
        ``params -> (centre, shape)``.
    join
        ``(centre, shape) -> params``.
    """

    mf: str
    shape_names: tuple[str, ...]
    mirror_mf: str
    mirror_perm: tuple[int, ...]
    split: Callable[[Sequence[float]], tuple[float, list[float]]]
    join: Callable[[float, Sequence[float]], tuple[float, ...]]


def _split_gauss(p: Sequence[float]) -> tuple[float, list[float]]:
    return float(p[1]), [float(p[0])]


def _join_gauss(c: float, s: Sequence[float]) -> tuple[float, ...]:
    return (s[0], c)


def _split_gauss2(p: Sequence[float]) -> tuple[float, list[float]]:
    s1, c1, s2, c2 = (float(v) for v in p)
    return (c1 + c2) / 2.0, [s1, (c2 - c1) / 2.0, s2]


def _join_gauss2(c: float, s: Sequence[float]) -> tuple[float, ...]:
    return (s[0], c - s[1], s[2], c + s[1])


def _split_four(p: Sequence[float]) -> tuple[float, list[float]]:
    a, b, c, d = (float(v) for v in p)
    return (b + c) / 2.0, [(c - b) / 2.0, b - a, d - c]


def _join_four(c: float, s: Sequence[float]) -> tuple[float, ...]:
    h, fl, fr = s
    return (c - h - fl, c - h, c + h, c + h + fr)


def _split_tri(p: Sequence[float]) -> tuple[float, list[float]]:
    a, b, c = (float(v) for v in p)
    return b, [b - a, c - b]


def _join_tri(c: float, s: Sequence[float]) -> tuple[float, ...]:
    return (c - s[0], c, c + s[1])


def _split_bell(p: Sequence[float]) -> tuple[float, list[float]]:
    a, b, c = (float(v) for v in p)
    return c, [a, b]


def _join_bell(c: float, s: Sequence[float]) -> tuple[float, ...]:
    return (s[0], s[1], c)


def _split_two(p: Sequence[float]) -> tuple[float, list[float]]:
    a, b = (float(v) for v in p)
    return (a + b) / 2.0, [(b - a) / 2.0]


def _join_two(c: float, s: Sequence[float]) -> tuple[float, ...]:
    return (c - s[0], c + s[0])


#: Membership-function type -> its centre/shape description.
TERM_SHAPES: dict[str, TermShape] = {
    "gaussmf": TermShape("gaussmf", ("sigma",), "gaussmf", (0,), _split_gauss, _join_gauss),
    "gauss2mf": TermShape(
        "gauss2mf",
        ("sigma_left", "half_plateau", "sigma_right"),
        "gauss2mf",
        (2, 1, 0),
        _split_gauss2,
        _join_gauss2,
    ),
    "pimf": TermShape(
        "pimf",
        ("half_plateau", "left_foot", "right_foot"),
        "pimf",
        (0, 2, 1),
        _split_four,
        _join_four,
    ),
    "trapmf": TermShape(
        "trapmf",
        ("half_plateau", "left_foot", "right_foot"),
        "trapmf",
        (0, 2, 1),
        _split_four,
        _join_four,
    ),
    "trimf": TermShape(
        "trimf", ("left_foot", "right_foot"), "trimf", (1, 0), _split_tri, _join_tri
    ),
    "gbellmf": TermShape(
        "gbellmf", ("half_width", "slope"), "gbellmf", (0, 1), _split_bell, _join_bell
    ),
    "smf": TermShape("smf", ("half_width",), "zmf", (0,), _split_two, _join_two),
    "zmf": TermShape("zmf", ("half_width",), "smf", (0,), _split_two, _join_two),
    "linsmf": TermShape("linsmf", ("half_width",), "linzmf", (0,), _split_two, _join_two),
    "linzmf": TermShape("linzmf", ("half_width",), "linsmf", (0,), _split_two, _join_two),
}


def term_shape(variable: Variable, term: Term) -> TermShape:
    """The centre/shape description of ``term`` (of ``variable``).

    Parameters
    ----------
    variable
        The variable the term belongs to (named in the error).
    term
        The term.

    Returns
    -------
    TermShape

    Raises
    ------
    TuningError
        A membership-function type with no centre/shape description.
    """
    try:
        return TERM_SHAPES[term.mf]
    except KeyError:
        raise TuningError(
            f"variable {variable.name!r}, term {term.name!r}: membership function {term.mf!r} "
            f"has no mirror image; expected one of {', '.join(sorted(TERM_SHAPES))}"
        ) from None


# ---------------------------------------------------------------------------
# Mirror symmetry
# ---------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class MirrorSymmetry:
    """A left-right mirror of a fuzzy system's inputs and outputs.

    Parameters
    ----------
    swap_inputs
        Pairs of 0-based input indices exchanged by the mirror (their terms
        must be identical for a symmetric system).
    reflect_inputs
        0-based input index -> the value the mirror reflects about
        (``v -> 2 p - v``); its terms are reversed (first <-> last).
    reflect_outputs
        0-based output index -> the value its universe reflects about.
    """

    swap_inputs: tuple[tuple[int, int], ...]
    reflect_inputs: tuple[tuple[int, float], ...]
    reflect_outputs: tuple[tuple[int, float], ...]

    def input_partner(self, index: int) -> int:
        """The input that ``index`` becomes under the mirror."""
        for a, b in self.swap_inputs:
            if index == a:
                return b
            if index == b:
                return a
        return index

    def reflect_about(self, kind: str, index: int) -> float | None:
        """The reflection centre of input/output ``index``, or None."""
        table = self.reflect_inputs if kind == "input" else self.reflect_outputs
        for i, p in table:
            if i == index:
                return p
        return None


#: The steering interface's mirror: x1 <-> x2, x3 <-> x4, x5 and x6 reflect
#: about 0.5 (the image centre), the set point about 90 (straight ahead).
STEERING_MIRROR = MirrorSymmetry(
    swap_inputs=((0, 1), (2, 3)),
    reflect_inputs=((4, 0.5), (5, 0.5)),
    reflect_outputs=((0, 90.0),),
)


def _mirror_term(term: Term, p: float, variable: Variable) -> Term:
    ts = term_shape(variable, term)
    centre, shape = ts.split(term.params)
    mirrored = [shape[i] for i in ts.mirror_perm]
    return Term(term.name, ts.mirror_mf, tuple(ts.join(2.0 * p - centre, mirrored)))


def _mirror_index(t: int, n_terms: int, reflected: bool) -> int:
    if t == 0 or not reflected:
        return t
    sign = 1 if t > 0 else -1
    return sign * (n_terms + 1 - abs(t))


def _mirror_rule(rule: Rule, system: FuzzySystem, sym: MirrorSymmetry) -> Rule:
    n_in = len(system.inputs)
    antecedent = [0] * n_in
    for i, t in enumerate(rule.antecedent):
        j = sym.input_partner(i)
        reflected = sym.reflect_about("input", i) is not None
        antecedent[j] = _mirror_index(t, len(system.inputs[i].terms), reflected)
    consequent = [
        _mirror_index(t, len(system.outputs[k].terms), sym.reflect_about("output", k) is not None)
        for k, t in enumerate(rule.consequent)
    ]
    return dataclasses.replace(rule, antecedent=tuple(antecedent), consequent=tuple(consequent))


def _rule_key(rule: Rule) -> tuple[tuple[int, ...], tuple[int, ...], str]:
    return (tuple(rule.antecedent), tuple(rule.consequent), rule.connective)


def mirror_mismatch(system: FuzzySystem, sym: MirrorSymmetry) -> str | None:
    """Why ``sym`` cannot apply to ``system`` at all, or None.

    Parameters
    ----------
    system
        The fuzzy system.
    sym
        The mirror.

    Returns
    -------
    str or None
        The reason (variable counts, term counts or a reflection centre
        outside a range), or None when the mirror fits the system's shape.
    """
    n_in, n_out = len(system.inputs), len(system.outputs)
    for a, b in sym.swap_inputs:
        if max(a, b) >= n_in:
            return f"the mirror swaps inputs {a + 1} and {b + 1} but the system has {n_in}"
        ta, tb = system.inputs[a].terms, system.inputs[b].terms
        if len(ta) != len(tb):
            return f"inputs {a + 1} and {b + 1} have {len(ta)} and {len(tb)} terms"
    for kind, table, n in (
        ("input", sym.reflect_inputs, n_in),
        ("output", sym.reflect_outputs, n_out),
    ):
        for i, p in table:
            if i >= n:
                return f"the mirror reflects {kind} {i + 1} but the system has {n} {kind}s"
            var = system.inputs[i] if kind == "input" else system.outputs[i]
            lo, hi = var.range
            if not lo <= p <= hi:
                return f"{kind} {var.name!r}: reflection centre {p} is outside its range"
    return None


def mirror_system(system: FuzzySystem, sym: MirrorSymmetry = STEERING_MIRROR) -> FuzzySystem:
    """The system that answers the mirrored scene with the mirrored output.

    Parameters
    ----------
    system
        The fuzzy system.
    sym
        The mirror (default: the steering interface's).

    Returns
    -------
    FuzzySystem
        Same structure; swapped inputs exchange their terms, reflected
        variables have their terms mirrored (and kept in left-to-right order
        by name position: term k takes the mirror of term K+1-k), and every
        rule is replaced by its mirror image.
    """
    why = mirror_mismatch(system, sym)
    if why is not None:
        raise TuningError(f"mirror symmetry: {why}")
    inputs = list(system.inputs)
    for i, var in enumerate(system.inputs):
        j = sym.input_partner(i)
        source = system.inputs[j]
        p = sym.reflect_about("input", i)
        terms = list(source.terms)
        if p is not None:
            terms = [
                dataclasses.replace(_mirror_term(t, p, var), name=var.terms[k].name)
                for k, t in enumerate(reversed(source.terms))
            ]
        else:
            terms = [dataclasses.replace(t, name=var.terms[k].name) for k, t in enumerate(terms)]
        inputs[i] = dataclasses.replace(var, terms=tuple(terms))
    outputs = list(system.outputs)
    for k, var in enumerate(system.outputs):
        p = sym.reflect_about("output", k)
        if p is not None:
            terms = [
                dataclasses.replace(_mirror_term(t, p, var), name=var.terms[m].name)
                for m, t in enumerate(reversed(var.terms))
            ]
            outputs[k] = dataclasses.replace(var, terms=tuple(terms))
    rules = tuple(_mirror_rule(r, system, sym) for r in system.rules)
    return dataclasses.replace(system, inputs=tuple(inputs), outputs=tuple(outputs), rules=rules)


def rule_orbits(system: FuzzySystem, sym: MirrorSymmetry) -> list[list[int]] | None:
    """Pairs (or singletons) of rules that are each other's mirror, or None.

    Parameters
    ----------
    system
        The fuzzy system.
    sym
        The mirror.

    Returns
    -------
    list of list of int or None
        Rule indices, each orbit sorted; None when some rule's mirror image
        is not a rule of the system.
    """
    keys = {_rule_key(r): i for i, r in enumerate(system.rules)}
    seen: set[int] = set()
    orbits: list[list[int]] = []
    for i, rule in enumerate(system.rules):
        if i in seen:
            continue
        j = keys.get(_rule_key(_mirror_rule(rule, system, sym)))
        if j is None:
            return None
        orbit = sorted({i, j})
        seen.update(orbit)
        orbits.append(orbit)
    return orbits


def is_mirror_symmetric(
    system: FuzzySystem, sym: MirrorSymmetry = STEERING_MIRROR, *, atol: float = 1e-9
) -> bool:
    """Whether the system equals its mirror image (to ``atol`` relative to each range).

    Parameters
    ----------
    system
        The fuzzy system.
    sym
        The mirror (default: the steering interface's).
    atol
        Tolerance on membership parameters, as a fraction of the variable's range.

    Returns
    -------
    bool
    """
    if mirror_mismatch(system, sym) is not None:
        return False
    try:
        mirrored = mirror_system(system, sym)
    except TuningError:
        return False
    for a, b in zip(
        system.inputs + system.outputs, mirrored.inputs + mirrored.outputs, strict=True
    ):
        width = a.range[1] - a.range[0]
        for ta, tb in zip(a.terms, b.terms, strict=True):
            if ta.mf != tb.mf or len(ta.params) != len(tb.params):
                return False
            diff = np.abs(np.asarray(ta.params, float) - np.asarray(tb.params, float))
            if np.any(diff > atol * width):
                return False
    orbits = rule_orbits(system, sym)
    if orbits is None:
        return False
    return all(abs(system.rules[o[0]].weight - system.rules[o[-1]].weight) <= atol for o in orbits)


def symmetric_universes(system: FuzzySystem, sym: MirrorSymmetry = STEERING_MIRROR) -> FuzzySystem:
    """``system`` with each reflected variable's universe widened to be symmetric.

    A variable that ``sym`` reflects about ``p`` with universe ``(lo, hi)``
    gets ``(min(lo, 2 p - hi), max(hi, 2 p - lo))``: the paper's position
    universe [0.1, 1.0] about 0.5 becomes [0, 1]. Terms and rules are kept,
    so for inputs inside the old universe the decisions are the same.

    Parameters
    ----------
    system
        The system.
    sym
        The mirror.

    Returns
    -------
    FuzzySystem
        ``system`` itself when every reflected universe is already symmetric.
    """

    def widen(var: Variable, p: float | None) -> Variable:
        if p is None:
            return var
        lo, hi = var.range
        new = (min(lo, 2.0 * p - hi), max(hi, 2.0 * p - lo))
        return var if new == (lo, hi) else dataclasses.replace(var, range=new)

    inputs = tuple(widen(v, sym.reflect_about("input", i)) for i, v in enumerate(system.inputs))
    outputs = tuple(widen(v, sym.reflect_about("output", i)) for i, v in enumerate(system.outputs))
    if inputs == system.inputs and outputs == system.outputs:
        return system
    return dataclasses.replace(system, inputs=inputs, outputs=outputs)


def symmetrised(system: FuzzySystem, sym: MirrorSymmetry) -> FuzzySystem:
    """Average of a system and its mirror image, parameter by parameter.

    Parameters
    ----------
    system
        The fuzzy system (the mirror must fit it: :func:`mirror_mismatch`).
    sym
        The mirror.

    Returns
    -------
    FuzzySystem
        Mirror-symmetric under ``sym``: membership parameters averaged with
        the mirror's, and mirrored rules given their mean weight.
    """
    mirrored = mirror_system(system, sym)

    def avg(a: Variable, b: Variable) -> Variable:
        terms = tuple(
            dataclasses.replace(
                ta,
                params=tuple((x + y) / 2.0 for x, y in zip(ta.params, tb.params, strict=True)),
            )
            for ta, tb in zip(a.terms, b.terms, strict=True)
        )
        return dataclasses.replace(a, terms=terms)

    inputs = tuple(avg(a, b) for a, b in zip(system.inputs, mirrored.inputs, strict=True))
    outputs = tuple(avg(a, b) for a, b in zip(system.outputs, mirrored.outputs, strict=True))
    orbits = rule_orbits(system, sym) or []
    weights = [r.weight for r in system.rules]
    for orbit in orbits:
        w = float(np.mean([system.rules[i].weight for i in orbit]))
        for i in orbit:
            weights[i] = w
    rules = tuple(
        dataclasses.replace(r, weight=w) for r, w in zip(system.rules, weights, strict=True)
    )
    return dataclasses.replace(system, inputs=inputs, outputs=outputs, rules=rules)

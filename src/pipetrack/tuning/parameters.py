"""Which numbers of a fuzzy system are tuned, and how a vector maps to a valid system.

A :class:`ParameterSpace` is built from a base system. It lists the free
numbers (membership parameters of the chosen variables, optionally the rule
weights), each with a lower and an upper bound, and maps a vector ``z`` in the
unit cube ``[0, 1]^n`` (what CMA-ES searches) to a new system and back.

Every vector in the cube decodes to a valid system: the constraints are built
into the parameterisation, not checked afterwards.

* Each term is described by its **centre** (the peak or the middle of the
  plateau) and its **shape** (widths, all >= 0; a Gaussian's sigma and a
  foot's width are at least ``min_width_frac`` of the universe, so they never
  reach 0). Corners are rebuilt from centre and widths, so pi-shape, trapezoid
  and triangle corners are always ordered (``a < b <= c < d``).
* Centres stay **within the universe** of the variable (corners and feet may
  reach past it, as the shipped systems' shoulder terms do; inputs are
  clipped into the universe by the engine anyway).
* Terms stay **ordered left to right**: the free centres of a variable are
  sorted before they are given back to the terms, in the order the base
  system had them. Sorting is continuous, so the search sees no jumps.
* Rule weights stay in ``weight_bounds`` (default [0, 1]).
* The **rule structure** (antecedents, consequents, connectives, the terms'
  names and membership-function types) is never changed.

Mirror symmetry
---------------
The steering problem is symmetric: a scene mirrored left-right must give the
mirrored set points (:mod:`pipetrack.fuzzy.symmetry` holds the mirror itself:
:data:`~pipetrack.fuzzy.symmetry.STEERING_MIRROR`, ``mirror_system``,
``is_mirror_symmetric``, ``symmetric_universes``). With
``symmetry="mirror"`` the tuned system is mirror-symmetric by construction:
swapped variables share their terms, the right-hand terms of a reflected
variable are the mirror images of the left-hand ones, the middle term is
symmetric about the centre, and mirrored rules share one weight. That about
halves the number of free parameters. ``symmetry="auto"`` (the default) uses
it when the base system is itself mirror-symmetric.

A reflected variable's universe is made symmetric about its centre too
(:func:`~pipetrack.fuzzy.symmetry.symmetric_universes`): the paper's position
universe [0.1, 1.0] becomes [0, 1]. Otherwise a pipe at 0.95 (near the right
edge) and its mirror image at 0.05 would get different decisions, the left
one clipped to 0.1; with [0, 1] the tuned system steers as far to the left as
to the right. The terms and rules are unchanged by it; the base system's own
decisions inside its old universe are too.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from pipetrack import _checks
from pipetrack.errors import TuningError
from pipetrack.fuzzy import FuzzySystem, Rule, Term, Variable
from pipetrack.fuzzy.symmetry import (
    STEERING_MIRROR,
    TERM_SHAPES,
    MirrorSymmetry,
    is_mirror_symmetric,
    mirror_mismatch,
    rule_orbits,
    symmetric_universes,
    symmetrised,
)
from pipetrack.tuning.options import SymmetryMode

__all__ = [
    "TUNABLE_MFS",
    "ParameterSpace",
    "Slot",
    "SymmetryMode",
    "widened_outputs",
]

FloatArray = npt.NDArray[np.float64]


# ---------------------------------------------------------------------------
# Term codecs: params <-> (centre, shape), with the search bounds of the shape
# ---------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Codec:
    """How one membership-function type splits into centre and shape."""

    mf: str
    shape_names: tuple[str, ...]
    # bounds of each shape entry as (lo, hi) multiples of the universe width;
    # a lo of None means "min_width_frac".
    shape_bounds: tuple[tuple[float | None, float], ...]
    mirror_mf: str
    mirror_perm: tuple[int, ...]
    split: Callable[[Sequence[float]], tuple[float, list[float]]]
    join: Callable[[float, Sequence[float]], tuple[float, ...]]


_FOUR_BOUNDS: tuple[tuple[float | None, float], ...] = ((0.0, 0.5), (None, 1.0), (None, 1.0))
# bounds of each shape entry (fuzzy.symmetry.TERM_SHAPES names them)
_SHAPE_BOUNDS: dict[str, tuple[tuple[float | None, float], ...]] = {
    "gaussmf": ((None, 1.0),),
    "gauss2mf": ((None, 1.0), (0.0, 0.5), (None, 1.0)),
    "pimf": _FOUR_BOUNDS,
    "trapmf": _FOUR_BOUNDS,
    "trimf": ((None, 1.0), (None, 1.0)),
    "gbellmf": ((None, 1.0), (0.5, 10.0)),
    "smf": ((None, 0.5),),
    "zmf": ((None, 0.5),),
    "linsmf": ((None, 0.5),),
    "linzmf": ((None, 0.5),),
}
_CODECS: dict[str, _Codec] = {
    mf: _Codec(
        mf, ts.shape_names, _SHAPE_BOUNDS[mf], ts.mirror_mf, ts.mirror_perm, ts.split, ts.join
    )
    for mf, ts in TERM_SHAPES.items()
}
# slope bounds of gbellmf are absolute, not multiples of the width
_ABSOLUTE_SHAPE = {("gbellmf", 1)}

#: Membership-function types whose parameters can be tuned.
TUNABLE_MFS: tuple[str, ...] = tuple(sorted(_CODECS))


def _codec(variable: Variable, term: Term) -> _Codec:
    try:
        return _CODECS[term.mf]
    except KeyError:
        raise TuningError(
            f"variable {variable.name!r}, term {term.name!r}: membership function {term.mf!r} "
            f"cannot be tuned; expected one of {', '.join(TUNABLE_MFS)} "
            "(leave this variable out of `variables`)"
        ) from None


# ---------------------------------------------------------------------------
# The space
# ---------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Slot:
    """One free number of a parameter space.

    Attributes
    ----------
    name
        E.g. ``"x1.Medium.half_plateau"``; a tied slot names every variable
        it drives (``"x1=x2.Small.sigma"``), a rule weight ``"rule4=rule5.weight"``.
    lower, upper
        Bounds in the system's own units (``z = 0`` and ``z = 1``).
    """

    name: str
    lower: float
    upper: float

    def value(self, z: float) -> float:
        """The physical value at the normalised coordinate ``z`` in [0, 1]."""
        return self.lower + z * (self.upper - self.lower)


@dataclass(frozen=True, slots=True)
class _TermPlan:
    """Where one term of one variable gets its numbers from."""

    centre_slot: int | None  # None: fixed at ``fixed_centre``
    fixed_centre: float
    shape_slots: tuple[int, ...]  # slot per shape entry (entries may share a slot)
    mirror_of: int | None  # if set: mirror image of that term of the same variable
    codec: _Codec


@dataclass(frozen=True, slots=True)
class _VariablePlan:
    kind: Literal["input", "output"]
    index: int
    copy_of: int | None  # input index whose terms this (swapped) input shares
    reflect_p: float | None
    terms: tuple[_TermPlan, ...]
    # groups of terms whose centres are sorted together; each group is a
    # list of (term position in rank order)
    rank_order: tuple[int, ...]


def _shape_bound(
    codec: _Codec, k: int, width: float, min_width_frac: float, initial: float
) -> tuple[float, float]:
    lo_mult, hi_mult = codec.shape_bounds[k]
    if (codec.mf, k) in _ABSOLUTE_SHAPE:
        lo, hi = float(lo_mult if lo_mult is not None else 0.0), float(hi_mult)
    else:
        lo = min_width_frac * width if lo_mult is None else lo_mult * width
        hi = hi_mult * width
    if lo_mult is None or lo_mult > 0.0:
        # strictly positive entries stay so, even if the base went lower
        return lo, max(hi, initial)
    return min(lo, initial), max(hi, initial)


@dataclass(frozen=True, eq=False)
class ParameterSpace:
    """The tunable numbers of a base fuzzy system and the map to and from ``[0, 1]^n``.

    Build one with :meth:`from_system`. Immutable; :meth:`decode` is cheap
    enough to call for every candidate of every generation.

    Attributes
    ----------
    base
        The system the space was built from (its structure is kept), with
        symmetric universes under a mirror (:func:`~pipetrack.fuzzy.symmetry.symmetric_universes`).
    slots
        The free numbers, in vector order.
    variables
        Names of the variables whose terms are tuned (after symmetry ties).
    rule_weights
        Whether rule weights are tuned.
    rule_consequents
        Whether rule consequents are tuned (a change of the rule structure).
    symmetry
        The mirror used, or None.
    min_width_frac
        Smallest width of a membership function's foot, as a fraction of its
        universe (the module docstring).
    """

    base: FuzzySystem
    slots: tuple[Slot, ...]
    variables: tuple[str, ...]
    rule_weights: bool
    symmetry: MirrorSymmetry | None
    min_width_frac: float
    _plans: tuple[_VariablePlan, ...] = field(repr=False)
    _weight_slots: tuple[int, ...] = field(repr=False)  # per rule, -1 = fixed
    # per rule and output: (slot, mirrored) or None = fixed
    _consequent_slots: tuple[tuple[tuple[int, bool] | None, ...], ...] = field(repr=False)
    _lower: FloatArray = field(repr=False)
    _span: FloatArray = field(repr=False)
    rule_consequents: bool = False

    # -- construction --------------------------------------------------------

    # 98 lines: a 45-line docstring; the body delegates to the _wanted_variables,
    # _variable_plans, _weight_slots and _consequent_slots stages
    @classmethod
    def from_system(
        cls,
        system: FuzzySystem,
        *,
        variables: Sequence[str] | None = None,
        rule_weights: bool = False,
        weight_bounds: tuple[float, float] = (0.0, 1.0),
        symmetry: SymmetryMode | MirrorSymmetry = "auto",
        min_width_frac: float = 0.01,
        rule_consequents: bool = False,
    ) -> ParameterSpace:
        """Build the space of a system.

        Parameters
        ----------
        system
            The base system; :attr:`x0` encodes it.
        variables
            Names of the input/output variables whose membership parameters
            are tuned; ``None`` tunes every input and every Mamdani output.
        rule_weights
            Also tune the rule weights (the rules themselves never change).
        weight_bounds
            Bounds of a tuned rule weight, within [0, 1].
        symmetry
            ``"auto"``: :data:`STEERING_MIRROR` if the base system is
            mirror-symmetric under it, else none; ``"mirror"``: require it
            (a base that is not symmetric is symmetrised: :attr:`x0` decodes
            to the mirror-average); ``"none"``; or a :class:`MirrorSymmetry`.
        min_width_frac
            Smallest Gaussian sigma, foot or half-width, as a fraction of the
            variable's range (> 0 keeps every term non-degenerate).
        rule_consequents
            Also tune which output term each rule concludes (the one change
            of the rule structure the tuner makes, and only when asked). A
            slot in [0, 1] picks term ``1 + floor(z K)`` of the ``K`` output
            terms; a NOT-consequent stays negated and a 0 (no conclusion)
            stays 0. Under symmetry a mirrored pair of rules shares one slot
            (the partner takes the mirror term), and a rule that is its own
            mirror keeps its consequent.

        Returns
        -------
        ParameterSpace

        Raises
        ------
        TuningError
            Unknown variable name, an untunable membership function, bad
            bounds, or a symmetry the system's structure does not allow.
        """
        w_bounds = _checked_bounds(min_width_frac, weight_bounds)
        sym = _resolve_symmetry(system, symmetry)
        if sym is not None:
            system = symmetric_universes(system, sym)
        wanted = _wanted_variables(system, variables, sym)
        layout = _layout(
            system,
            wanted,
            sym,
            min_width_frac=min_width_frac,
            weight_bounds=w_bounds if rule_weights else None,
            rule_consequents=rule_consequents,
        )
        slots_ = layout.slots
        return cls(
            base=system,
            slots=slots_,
            variables=layout.variables,
            rule_weights=rule_weights,
            symmetry=sym,
            min_width_frac=min_width_frac,
            _plans=layout.plans,
            _weight_slots=layout.weight_slots,
            _consequent_slots=layout.consequent_slots,
            rule_consequents=rule_consequents,
            _lower=np.array([s.lower for s in slots_], dtype=np.float64),
            _span=np.array([s.upper - s.lower for s in slots_], dtype=np.float64),
        )

    # -- properties ----------------------------------------------------------

    @property
    def size(self) -> int:
        """Number of free numbers."""
        return len(self.slots)

    @property
    def names(self) -> tuple[str, ...]:
        """Slot names, in vector order."""
        return tuple(s.name for s in self.slots)

    @property
    def x0(self) -> FloatArray:
        """The base system's normalised coordinates (a point of ``[0, 1]^n``)."""
        return self.encode(self.base)

    # -- maps ----------------------------------------------------------------

    def to_physical(self, z: npt.ArrayLike) -> FloatArray:
        """Slot values in the system's units for a normalised vector ``z``."""
        zz = self._check_vector(z)
        out: FloatArray = self._lower + np.clip(zz, 0.0, 1.0) * self._span
        return out

    def decode(self, z: npt.ArrayLike) -> FuzzySystem:
        """The valid system at normalised coordinates ``z``.

        Parameters
        ----------
        z
            Shape (:attr:`size`,). Values outside [0, 1] are clipped into it.

        Returns
        -------
        FuzzySystem
            The base system with the tuned terms (and weights) replaced.
        """
        v = self.to_physical(z)
        inputs = list(self.base.inputs)
        outputs = list(self.base.outputs)
        for plan in self._plans:
            target = inputs if plan.kind == "input" else outputs
            var = target[plan.index]
            if plan.copy_of is not None:
                continue
            target[plan.index] = dataclasses.replace(var, terms=tuple(_decode_terms(plan, var, v)))
        for plan in self._plans:
            if plan.copy_of is not None:
                src = inputs[plan.copy_of]
                var = inputs[plan.index]
                terms = tuple(
                    dataclasses.replace(t, name=var.terms[k].name) for k, t in enumerate(src.terms)
                )
                inputs[plan.index] = dataclasses.replace(var, terms=terms)
        rules = self.base.rules
        if self.rule_weights:
            rules = tuple(
                r if s < 0 else dataclasses.replace(r, weight=float(v[s]))
                for r, s in zip(self.base.rules, self._weight_slots, strict=True)
            )
        if self.rule_consequents:
            rules = tuple(
                self._decode_consequent(r, slots, v)
                for r, slots in zip(rules, self._consequent_slots, strict=True)
            )
        return dataclasses.replace(
            self.base, inputs=tuple(inputs), outputs=tuple(outputs), rules=rules
        )

    def _decode_consequent(
        self, rule: Rule, slots: tuple[tuple[int, bool] | None, ...], v: FloatArray
    ) -> Rule:
        if all(s is None for s in slots):
            return rule
        consequent = list(rule.consequent)
        for k, entry in enumerate(slots):
            if entry is None:
                continue
            slot, mirrored = entry
            n_terms = len(self.base.outputs[k].terms)
            z = (v[slot] - self._lower[slot]) / max(self._span[slot], 1e-300)
            index = min(n_terms, 1 + int(np.floor(z * n_terms)))
            if mirrored:
                index = n_terms + 1 - index
            consequent[k] = index if consequent[k] > 0 else -index
        return dataclasses.replace(rule, consequent=tuple(consequent))

    def encode(self, system: FuzzySystem) -> FloatArray:
        """Normalised coordinates of a system with the base's structure.

        Parameters
        ----------
        system
            A system with the same variables, terms (names and types) and
            rules as :attr:`base`, e.g. one :meth:`decode` returned.

        Returns
        -------
        numpy.ndarray
            Shape (:attr:`size`,), in [0, 1] (values past a bound are clipped).
            Tied numbers (symmetry) take the mean of what they tie.
        """
        self._check_structure(system)
        sums = np.zeros(self.size)
        counts = np.zeros(self.size)

        def put(slot: int, value: float) -> None:
            sums[slot] += value
            counts[slot] += 1.0

        variables = {"input": system.inputs, "output": system.outputs}
        for plan in self._plans:
            if plan.copy_of is not None:
                continue
            sources = [variables[plan.kind][plan.index]]
            # a swapped partner (symmetry) contributes to the same slots
            if plan.kind == "input":
                sources += [
                    system.inputs[o.index]
                    for o in self._plans
                    if o.copy_of == plan.index and o.kind == "input"
                ]
            for var in sources:
                for k, tp in enumerate(plan.terms):
                    centre, shape = tp.codec.split(var.terms[k].params)
                    centre_slot = tp.centre_slot
                    if tp.mirror_of is not None and plan.reflect_p is not None:
                        centre = 2.0 * plan.reflect_p - centre
                        shape = [shape[i] for i in tp.codec.mirror_perm]
                        centre_slot = plan.terms[tp.mirror_of].centre_slot
                    if centre_slot is not None:
                        put(centre_slot, centre)
                    for s_idx, slot in enumerate(tp.shape_slots):
                        put(slot, shape[s_idx])
        for rule, slot in zip(system.rules, self._weight_slots, strict=True):
            if slot >= 0:
                put(slot, rule.weight)
        for rule, slots in zip(system.rules, self._consequent_slots, strict=True):
            for k, entry in enumerate(slots):
                if entry is None:
                    continue
                slot, mirrored = entry
                n_terms = len(system.outputs[k].terms)
                index = abs(rule.consequent[k])
                if mirrored:
                    index = n_terms + 1 - index
                put(slot, (index - 0.5) / n_terms)
        values = np.where(counts > 0, sums / np.maximum(counts, 1.0), self._lower)
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.where(self._span > 0, (values - self._lower) / self._span, 0.0)
        out: FloatArray = np.clip(z, 0.0, 1.0)
        return out

    def describe(self, z: npt.ArrayLike) -> dict[str, float]:
        """Slot name -> physical value, for reports."""
        return {s.name: float(v) for s, v in zip(self.slots, self.to_physical(z), strict=True)}

    # -- checks --------------------------------------------------------------

    def _check_vector(self, z: npt.ArrayLike) -> FloatArray:
        zz = np.asarray(z, dtype=np.float64)
        if zz.shape != (self.size,):
            raise TuningError(
                f"parameter vector: got shape {zz.shape}, expected ({self.size},) "
                f"for this space of {self.size} numbers"
            )
        if not np.all(np.isfinite(zz)):
            raise TuningError("parameter vector: got a non-finite value, expected finite numbers")
        return zz

    def _check_structure(self, system: FuzzySystem) -> None:
        base = self.base
        ok = (
            len(system.inputs) == len(base.inputs)
            and len(system.outputs) == len(base.outputs)
            and len(system.rules) == len(base.rules)
            and all(
                a.name == b.name and [t.name for t in a.terms] == [t.name for t in b.terms]
                for a, b in zip(
                    system.inputs + system.outputs, base.inputs + base.outputs, strict=True
                )
            )
        )
        if not ok:
            raise TuningError(
                f"system {system.name!r} does not have the structure of the space's base "
                f"system {base.name!r} (same variables, term names and number of rules expected)"
            )


class _SlotList:
    """The free numbers of a space as they are added, in vector order."""

    def __init__(self) -> None:
        self.slots: list[Slot] = []

    def add(self, name: str, lo: float, hi: float, initial: float) -> int:
        """A new slot; its index."""
        del initial  # the starting point is the base system's encoding (ParameterSpace.x0)
        self.slots.append(Slot(name, lo, hi))
        return len(self.slots) - 1


def _checked_bounds(
    min_width_frac: float, weight_bounds: tuple[float, float]
) -> tuple[float, float]:
    """The rule-weight bounds as floats, after checking both options of :meth:`from_system`."""
    _checks.number(
        "min_width_frac",
        min_width_frac,
        low=0,
        high=0.5,
        low_open=True,
        high_open=True,
        error=TuningError,
    )
    w_lo, w_hi = (float(v) for v in weight_bounds)
    if not 0.0 <= w_lo < w_hi <= 1.0:
        _checks.fail(
            "weight_bounds", "(lo, hi) with 0 <= lo < hi <= 1", weight_bounds, error=TuningError
        )
    return w_lo, w_hi


@dataclass(frozen=True, slots=True)
class _Layout:
    """Where every tuned number of a space sits in the vector."""

    slots: tuple[Slot, ...]
    variables: tuple[str, ...]  # the tuned variables, inputs then outputs
    plans: tuple[_VariablePlan, ...]
    weight_slots: tuple[int, ...]  # per rule; -1 = the weight is fixed
    consequent_slots: tuple[tuple[tuple[int, bool] | None, ...], ...]


def _layout(
    system: FuzzySystem,
    wanted: set[str],
    sym: MirrorSymmetry | None,
    *,
    min_width_frac: float,
    weight_bounds: tuple[float, float] | None,
    rule_consequents: bool,
) -> _Layout:
    """The slots of the variables, then the rule weights (with bounds), then the consequents.

    Raises
    ------
    TuningError
        No slot at all (an empty space).
    """
    slots = _SlotList()
    sym_base = symmetrised(system, sym) if sym is not None else system
    plans = _variable_plans(sym_base, wanted, sym, min_width_frac, slots)
    weight_slots = [-1] * len(system.rules)
    if weight_bounds is not None:
        weight_slots = _weight_slots(system, sym_base, sym, weight_bounds, slots)
    consequent_slots: list[tuple[tuple[int, bool] | None, ...]] = [
        tuple(None for _ in system.outputs) for _ in system.rules
    ]
    if rule_consequents:
        consequent_slots = _consequent_slots(system, sym, slots)
    if not slots.slots:
        raise TuningError("the parameter space is empty: no variable and no weight tuned")
    all_names = [v.name for v in system.inputs] + [v.name for v in system.outputs]
    return _Layout(
        tuple(slots.slots),
        tuple(n for n in all_names if n in wanted),
        tuple(plans),
        tuple(weight_slots),
        tuple(consequent_slots),
    )


def _wanted_variables(
    system: FuzzySystem, variables: Sequence[str] | None, sym: MirrorSymmetry | None
) -> set[str]:
    """The names of the variables to tune (a swapped pair is tuned together)."""
    all_names = [v.name for v in system.inputs] + [v.name for v in system.outputs]
    if variables is None:
        wanted = set(v.name for v in system.inputs)
        wanted |= {v.name for v in system.outputs if not _is_sugeno_output(v)}
    else:
        wanted = set()
        for name in variables:
            expected = "names among " + ", ".join(all_names)
            _checks.choice("variables", name, all_names, expected=expected, error=TuningError)
            wanted.add(name)
    if sym is not None:  # a swapped pair is tuned together
        for a, b in sym.swap_inputs:
            na, nb = system.inputs[a].name, system.inputs[b].name
            if na in wanted or nb in wanted:
                wanted |= {na, nb}
    return wanted


def _variable_plans(
    sym_base: FuzzySystem,
    wanted: set[str],
    sym: MirrorSymmetry | None,
    min_width_frac: float,
    slots: _SlotList,
) -> list[_VariablePlan]:
    """The plan of every tuned variable, its slots added (a swapped input shares its partner's)."""
    plans: list[_VariablePlan] = []
    for kind, variables_ in (("input", sym_base.inputs), ("output", sym_base.outputs)):
        role: Literal["input", "output"] = "input" if kind == "input" else "output"
        for index, var in enumerate(variables_):
            if var.name not in wanted:
                continue
            if kind == "output" and _is_sugeno_output(var):
                raise TuningError(
                    f"variables: output {var.name!r} has Sugeno terms (constant/linear), "
                    "which cannot be tuned; leave it out of `variables`"
                )
            copy_of = None
            if sym is not None and kind == "input":
                partner = sym.input_partner(index)
                if partner < index:
                    copy_of = partner
            if copy_of is not None:
                partner_name = variables_[copy_of].name
                plans.append(_VariablePlan(role, index, copy_of, None, (), ()))
                _rename_slots(slots.slots, partner_name, f"{partner_name}={var.name}")
                continue
            p = sym.reflect_about(kind, index) if sym is not None else None
            plans.append(_plan_variable(role, index, var, p, min_width_frac, slots.add))
    return plans


def _orbits(system: FuzzySystem, sym: MirrorSymmetry | None) -> list[list[int]]:
    """Rules that share a slot: mirrored pairs under ``sym``, else each rule alone."""
    return (rule_orbits(system, sym) if sym is not None else None) or [
        [i] for i in range(len(system.rules))
    ]


def _weight_slots(
    system: FuzzySystem,
    sym_base: FuzzySystem,
    sym: MirrorSymmetry | None,
    bounds: tuple[float, float],
    slots: _SlotList,
) -> list[int]:
    """The weight slot of every rule (a mirrored pair shares one), the slots added."""
    w_lo, w_hi = bounds
    weight_slots = [-1] * len(system.rules)
    for orbit in _orbits(system, sym):
        initial = float(np.mean([sym_base.rules[i].weight for i in orbit]))
        name = "=".join(f"rule{i + 1}" for i in orbit) + ".weight"
        slot = slots.add(name, min(w_lo, initial), max(w_hi, initial), initial)
        for i in orbit:
            weight_slots[i] = slot
    return weight_slots


def _consequent_slots(
    system: FuzzySystem, sym: MirrorSymmetry | None, slots: _SlotList
) -> list[tuple[tuple[int, bool] | None, ...]]:
    """Per rule and output: (slot, mirrored) or None (fixed), the slots added."""
    consequent_slots: list[tuple[tuple[int, bool] | None, ...]] = [
        tuple(None for _ in system.outputs) for _ in system.rules
    ]
    for orbit in _orbits(system, sym):
        first = orbit[0]
        for k, out_var in enumerate(system.outputs):
            c = system.rules[first].consequent[k]
            reflected = sym is not None and sym.reflect_about("output", k) is not None
            if c == 0 or (len(orbit) == 1 and reflected):
                continue
            n_terms = len(out_var.terms)
            initial = (abs(c) - 0.5) / n_terms
            name = "=".join(f"rule{i + 1}" for i in orbit) + f".consequent[{out_var.name}]"
            slot = slots.add(name, 0.0, 1.0, initial)
            for i in orbit:
                row = list(consequent_slots[i])
                row[k] = (slot, reflected and i != first)
                consequent_slots[i] = tuple(row)
    return consequent_slots


def _is_sugeno_output(var: Variable) -> bool:
    return any(t.mf in ("constant", "linear") for t in var.terms)


def _rename_slots(slots: list[Slot], old_prefix: str, new_prefix: str) -> None:
    for i, s in enumerate(slots):
        if s.name.startswith(old_prefix + "."):
            slots[i] = dataclasses.replace(s, name=new_prefix + s.name[len(old_prefix) :])


def _resolve_symmetry(
    system: FuzzySystem, symmetry: SymmetryMode | MirrorSymmetry
) -> MirrorSymmetry | None:
    if isinstance(symmetry, MirrorSymmetry):
        sym = symmetry
    elif symmetry == "none":
        return None
    elif symmetry == "auto":
        return STEERING_MIRROR if is_mirror_symmetric(system, STEERING_MIRROR) else None
    elif symmetry == "mirror":
        sym = STEERING_MIRROR
    else:
        _checks.fail(
            "symmetry", "'auto', 'mirror', 'none' or a MirrorSymmetry", symmetry, error=TuningError
        )
    why = mirror_mismatch(system, sym)
    if why is not None:
        raise TuningError(f"symmetry: {why}")
    if rule_orbits(system, sym) is None:
        raise TuningError(
            f"symmetry: the rules of {system.name!r} are not closed under the mirror "
            "(some rule's mirror image is not a rule); use symmetry='none'"
        )
    for kind, table in (("input", sym.reflect_inputs), ("output", sym.reflect_outputs)):
        for i, _ in table:
            var = system.inputs[i] if kind == "input" else system.outputs[i]
            mfs = [t.mf for t in var.terms]
            k = len(mfs)
            for m in range(k):
                mirror_mf = _CODECS[mfs[m]].mirror_mf if mfs[m] in _CODECS else None
                if mirror_mf != mfs[k - 1 - m]:
                    raise TuningError(
                        f"symmetry: {kind} {var.name!r}: term {var.terms[m].name!r} "
                        f"({mfs[m]}) has no mirror partner of type {mirror_mf}"
                    )
    return sym


def widened_outputs(system: FuzzySystem, margin: float) -> FuzzySystem:
    """``system`` with each output's universe widened by ``margin`` on both sides.

    The terms and rules are kept; only the universe the centroid is taken
    over grows (and with it the room :class:`ParameterSpace` gives the
    output terms' centres). A steering system's set point is its output
    clipped into [0, 180] (:func:`pipetrack.steering.set_points_from_features`),
    so a wider universe lets the tuner put the outer terms' mass beyond the
    ends, where a centroid taken inside [0, 180] can only approach them
    (docs/tuning.md, "Output margin"). Decisions change where a term reaches
    past the old universe (the paper's ``TurnLeft`` Gaussian does).

    Parameters
    ----------
    system
        The system.
    margin
        Output units added below and above each output's range, >= 0.

    Returns
    -------
    FuzzySystem
        ``system`` itself when ``margin`` is 0.

    Raises
    ------
    TuningError
        A negative or non-finite margin.
    """
    _checks.number("output margin", margin, low=0, error=TuningError)
    if margin == 0:
        return system
    outputs = tuple(
        dataclasses.replace(v, range=(v.range[0] - margin, v.range[1] + margin))
        for v in system.outputs
    )
    return dataclasses.replace(system, outputs=outputs)


def _plan_variable(
    kind: Literal["input", "output"],
    index: int,
    var: Variable,
    p: float | None,
    min_width_frac: float,
    add: Callable[[str, float, float, float], int],
) -> _VariablePlan:
    lo, hi = (float(v) for v in var.range)
    width = hi - lo
    n = len(var.terms)
    codecs = [_codec(var, t) for t in var.terms]
    splits = [c.split(t.params) for c, t in zip(codecs, var.terms, strict=True)]
    plans: list[_TermPlan | None] = [None] * n

    if p is None:
        free = list(range(n))
        c_lo, c_hi = lo, hi
    else:
        free = list(range(n // 2))
        c_lo, c_hi = max(lo, 2.0 * p - hi), p

    centre_slots: dict[int, int] = {}
    for k in free:
        centre = splits[k][0]
        clo, chi = min(c_lo, centre), max(c_hi, centre)
        centre_slots[k] = add(f"{var.name}.{var.terms[k].name}.centre", clo, chi, centre)
    for k in range(n):
        codec = codecs[k]
        centre, shape = splits[k]
        if p is not None and k >= n - n // 2:  # right half: mirror of term n-1-k
            left = plans[n - 1 - k]
            assert left is not None  # the left half is planned first
            plans[k] = _TermPlan(None, 0.0, left.shape_slots, n - 1 - k, codec)
            continue
        if p is not None and n % 2 == 1 and k == n // 2:  # middle: symmetric about p
            orbit_slot: dict[int, int] = {}
            shape_slots = []
            for s in range(len(shape)):
                partner = codec.mirror_perm[s]
                key = min(s, partner)
                if key not in orbit_slot:
                    initial = (shape[s] + shape[partner]) / 2.0
                    b_lo, b_hi = _shape_bound(codec, s, width, min_width_frac, initial)
                    orbit_slot[key] = add(
                        f"{var.name}.{var.terms[k].name}.{codec.shape_names[s]}",
                        b_lo,
                        b_hi,
                        initial,
                    )
                shape_slots.append(orbit_slot[key])
            plans[k] = _TermPlan(None, p, tuple(shape_slots), None, codec)
            continue
        shape_slots = []
        for s in range(len(shape)):
            b_lo, b_hi = _shape_bound(codec, s, width, min_width_frac, shape[s])
            shape_slots.append(
                add(f"{var.name}.{var.terms[k].name}.{codec.shape_names[s]}", b_lo, b_hi, shape[s])
            )
        plans[k] = _TermPlan(centre_slots[k], 0.0, tuple(shape_slots), None, codec)

    # rank order of the free centres, from the base (stable on ties)
    rank = tuple(sorted(free, key=lambda k: (splits[k][0], k)))
    terms = tuple(tp for tp in plans if tp is not None)
    return _VariablePlan(kind, index, None, p, terms, rank)


def _slot(slot: int | None) -> int:
    assert slot is not None  # free centres always have a slot
    return slot


def _decode_terms(plan: _VariablePlan, var: Variable, v: FloatArray) -> list[Term]:
    n = len(plan.terms)
    centres: dict[int, float] = {}
    free = list(plan.rank_order)
    if free:
        values = sorted(float(v[_slot(plan.terms[k].centre_slot)]) for k in free)
        for k, value in zip(free, values, strict=True):
            centres[k] = value
    out: list[Term] = []
    for k in range(n):
        tp = plan.terms[k]
        shape = [float(v[s]) for s in tp.shape_slots]
        if tp.mirror_of is not None:
            assert plan.reflect_p is not None
            src = plan.terms[tp.mirror_of]
            src_shape = [float(v[s]) for s in src.shape_slots]
            shape = [src_shape[i] for i in src.codec.mirror_perm]
            centre = 2.0 * plan.reflect_p - centres[tp.mirror_of]
        elif tp.centre_slot is None:
            centre = tp.fixed_centre
        else:
            centre = centres[k]
        params = tp.codec.join(centre, shape)
        out.append(Term(var.terms[k].name, var.terms[k].mf, tuple(float(x) for x in params)))
    return out

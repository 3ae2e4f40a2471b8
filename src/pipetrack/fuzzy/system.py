"""The fuzzy system: an immutable, validated value that evaluates its inputs."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import KW_ONLY, dataclass, field, fields, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from pipetrack import _checks
from pipetrack.errors import FuzzyError
from pipetrack.fuzzy import inference as _inference
from pipetrack.fuzzy import policies
from pipetrack.fuzzy.membership import INPUT_MFS, MONOTONIC_MFS, SUGENO_MFS
from pipetrack.fuzzy.policies import (
    AggMethod,
    AndMethod,
    DefuzzMethod,
    ImpMethod,
    Kind,
    NanPolicy,
    OrMethod,
    RangePolicy,
)
from pipetrack.fuzzy.rules import Rule, rule_text
from pipetrack.fuzzy.variable import Term, Variable, check_name

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.fuzzy.inference import Evaluation, Explanation, Layout

__all__ = ["DEFAULT_RESOLUTION", "MAX_RESOLUTION", "MIN_RESOLUTION", "FuzzySystem"]

FloatArray = npt.NDArray[np.float64]

DEFAULT_RESOLUTION = 1001
"""Default number of evenly spaced points on each Mamdani output's range."""

MIN_RESOLUTION = 11
"""Fewest points on a Mamdani output's range."""

MAX_RESOLUTION = 10_001
"""Most points on a Mamdani output's range.

Ten times the default and a hundred times MATLAB's 101 (FuzzyLite and
jFuzzyLogic use 1000). The centroid's error is O(h^2), about 1e-6 of the
range at the default already, so more points buy no accuracy; they cost
compile time and memory that grow linearly: an output with six terms takes
about 3 s and 0.5 GB at 10,001 points and 19 s and 4 GB at 100,001
(``docs/fuzzy.md``).
"""


def _choice(value: object, allowed: tuple[str, ...], what: str, where: str) -> None:
    _checks.choice(f"{where}: {what}", value, allowed, error=FuzzyError)


def _membership_formula(t: Term, where: str) -> None:
    """A membership ``function`` term may use ``x`` only (not the inputs)."""
    if t.mf == "function" and t.expression.names - {"x"}:
        raise FuzzyError(
            f"{where} term {t.name!r}: its formula names "
            f"{', '.join(sorted(t.expression.names - {'x'}))}; a membership function's "
            "formula uses x only (the inputs are for Takagi-Sugeno output terms)"
        )


@dataclass(frozen=True)
class FuzzySystem:
    """A Mamdani or Takagi-Sugeno fuzzy inference system (immutable).

    Parameters
    ----------
    name
        System name.
    inputs
        Input variables.
    outputs
        Output variables (Sugeno outputs have ``constant``/``linear`` terms).
    rules
        Rules in MATLAB's numeric form.
    kind
        ``"mamdani"`` or ``"sugeno"``.
    and_method
        ``"min"`` or ``"prod"``.
    or_method
        ``"max"`` or ``"probor"`` (``a + b - a b``).
    imp_method
        Mamdani implication, ``"min"`` (clip) or ``"prod"`` (scale). Sugeno
        systems always weight by the firing strength (MATLAB ignores the
        field too); it is kept for the file round trip.
    agg_method
        Mamdani aggregation over rules, ``"max"``, ``"sum"`` or ``"probor"``;
        kept but unused for Sugeno (which always sums).
    defuzz_method
        Mamdani: ``"centroid"``, ``"bisector"``, ``"mom"``, ``"som"``,
        ``"lom"``; Sugeno: ``"wtaver"`` (weighted average) or ``"wtsum"``.
    no_fire_value
        Output when no rule fires; ``None``: each output's range midpoint (as
        MATLAB), else one float per output (NaN allowed). See
        :mod:`pipetrack.fuzzy.policies`.
    nan_policy
        ``"error"`` or ``"ignore"`` (ignore clauses on NaN inputs).
    range_policy
        ``"clip"`` or ``"error"`` for inputs outside their range.
    resolution
        Evenly spaced points per Mamdani output range (plus the terms'
        characteristic points), an int in
        [:data:`MIN_RESOLUTION`, :data:`MAX_RESOLUTION`] (11 to 10,001); see
        :mod:`pipetrack.fuzzy.defuzzify`.
    defuzz_methods
        One defuzzification method per output, for systems whose outputs
        defuzzify differently (FuzzyLite's per-output defuzzifiers, its
        hybrid Mamdani + Takagi-Sugeno engines); ``None`` (default): every
        output uses ``defuzz_method`` (a tuple equal to that is stored as
        ``None``). An output with ``"wtaver"``/``"wtsum"`` is a Takagi-Sugeno
        output, any other a Mamdani one (:attr:`output_kinds`); ``kind``
        and ``defuzz_method`` stay the system's default.
    dialect
        Which engine's file the system was read from (``"pipetrack"``,
        ``"matlab"``, ``"fuzzylite"``, ``"jfuzzylogic"``; see
        :data:`pipetrack.fuzzy.policies.DIALECTS`): provenance, shown by
        :meth:`semantics` and ``pipetrack fis show``; not compared.

    Raises
    ------
    FuzzyError
        Anything inconsistent: unknown methods, duplicate names, term kinds
        that do not fit the system kind, rules of the wrong length or with
        out-of-range indices, a bad policy value or resolution.
    """

    name: str
    inputs: tuple[Variable, ...]
    outputs: tuple[Variable, ...]
    rules: tuple[Rule, ...]
    _: KW_ONLY
    kind: Kind = "mamdani"
    and_method: AndMethod = "min"
    or_method: OrMethod = "max"
    imp_method: ImpMethod = "min"
    agg_method: AggMethod = "max"
    defuzz_method: DefuzzMethod = "centroid"
    no_fire_value: tuple[float, ...] | None = None
    nan_policy: NanPolicy = "error"
    range_policy: RangePolicy = "clip"
    resolution: int = DEFAULT_RESOLUTION
    defuzz_methods: tuple[DefuzzMethod, ...] | None = None
    dialect: str = field(default="pipetrack", compare=False)
    _cache: dict[str, Any] = field(
        default_factory=dict, init=False, repr=False, compare=False, hash=False
    )

    def __post_init__(self) -> None:
        check_name(self.name, "system name")
        where = f"fuzzy system {self.name!r}"
        self._check_choices(where)
        inputs = tuple(self.inputs)
        outputs = tuple(self.outputs)
        rules = tuple(self.rules)
        object.__setattr__(self, "inputs", inputs)
        object.__setattr__(self, "outputs", outputs)
        object.__setattr__(self, "rules", rules)
        self._check_variables(where)
        self._check_defuzz_methods(where)
        self._check_output_terms(where)
        if not self._rules_fit(rules):  # else find the first bad rule, for its message
            for r, rule in enumerate(rules, start=1):
                if not isinstance(rule, Rule):
                    raise FuzzyError(f"{where}: rule {r} ({rule!r}) is not a Rule")
                self._check_rule(r, rule, where)
        self._check_no_fire_value(where)

    def _check_choices(self, where: str) -> None:
        """The method names, policies, dialect and resolution are among the allowed values."""
        _choice(self.kind, policies.KINDS, "kind", where)
        _choice(self.and_method, policies.AND_METHODS, "and_method", where)
        _choice(self.or_method, policies.OR_METHODS, "or_method", where)
        _choice(self.imp_method, policies.IMP_METHODS, "imp_method", where)
        _choice(self.agg_method, policies.AGG_METHODS, "agg_method", where)
        allowed = policies.DEFUZZ_MAMDANI if self.kind == "mamdani" else policies.DEFUZZ_SUGENO
        _choice(self.defuzz_method, allowed, f"defuzz_method for a {self.kind} system", where)
        _choice(self.nan_policy, policies.NAN_POLICIES, "nan_policy", where)
        _choice(self.range_policy, policies.RANGE_POLICIES, "range_policy", where)
        _choice(self.dialect, tuple(policies.DIALECTS), "dialect", where)
        expected = f"an int in {MIN_RESOLUTION}..{MAX_RESOLUTION} (points on each output's range)"
        if not isinstance(self.resolution, int):  # an int, not any integral: it sizes tables
            _checks.fail(f"{where}: resolution", expected, self.resolution, error=FuzzyError)
        _checks.integer(
            f"{where}: resolution",
            self.resolution,
            low=MIN_RESOLUTION,
            high=MAX_RESOLUTION,
            expected=expected,
            error=FuzzyError,
        )

    def _check_variables(self, where: str) -> None:
        """At least one input and output, all Variables, names unique, inputs of input MFs."""
        if not self.inputs:
            raise FuzzyError(f"{where}: has no inputs; expected at least one")
        if not self.outputs:
            raise FuzzyError(f"{where}: has no outputs; expected at least one")
        names: set[str] = set()
        for role, group in (("input", self.inputs), ("output", self.outputs)):
            for var in group:
                if not isinstance(var, Variable):
                    raise FuzzyError(f"{where}: {role} {var!r} is not a Variable")
                if var.name in names:
                    raise FuzzyError(f"{where}: duplicate variable name {var.name!r}")
                names.add(var.name)
        for var in self.inputs:
            for t in var.terms:
                if t.mf not in INPUT_MFS:
                    raise FuzzyError(
                        f"{where}: input {var.name!r} term {t.name!r} uses {t.mf!r}, "
                        "which is only for Sugeno outputs"
                    )
                _membership_formula(t, f"{where}: input {var.name!r}")

    def _check_defuzz_methods(self, where: str) -> None:
        """``defuzz_methods``: None or one known method per output (None if all the default)."""
        if self.defuzz_methods is None:
            return
        methods = tuple(self.defuzz_methods)
        if len(methods) != len(self.outputs):
            raise FuzzyError(
                f"{where}: defuzz_methods {methods!r} has {len(methods)} entries; expected "
                f"{len(self.outputs)} (one per output) or None"
            )
        for var, m in zip(self.outputs, methods, strict=True):
            _choice(m, policies.DEFUZZ_METHODS, f"defuzz_methods entry for {var.name!r}", where)
        if all(m == self.defuzz_method for m in methods):
            methods = None  # type: ignore[assignment]
        object.__setattr__(self, "defuzz_methods", methods)

    def _check_output_terms(self, where: str) -> None:
        """Each output's terms fit its kind (Mamdani sets; Sugeno constant/linear or Tsukamoto)."""
        n_in = len(self.inputs)
        for var, kind in zip(self.outputs, self.output_kinds, strict=True):
            if kind == "mamdani":
                for t in var.terms:
                    if t.mf not in INPUT_MFS:
                        raise FuzzyError(
                            f"{where}: Mamdani output {var.name!r} term {t.name!r} uses "
                            f"{t.mf!r}; expected a membership function (constant/linear are "
                            "Sugeno outputs)"
                        )
                    _membership_formula(t, f"{where}: Mamdani output {var.name!r}")
                continue
            mfs = {t.mf for t in var.terms}
            if mfs and mfs <= MONOTONIC_MFS:
                continue  # Tsukamoto: each term's inverse at its degree (membership.tsukamoto)
            # FuzzyLite reads the engine's variables' current values: the inputs and
            # the outputs defuzzified before this one (later ones would be state)
            before = self.outputs[: self.outputs.index(var)]
            allowed = {*(v.name for v in self.inputs), *(v.name for v in before)}
            for t in var.terms:
                if t.mf == "function":  # FuzzyLite: z is the formula at the inputs
                    # x is the rule's activation in FuzzyLite's formulas, not in FCL's
                    known = allowed | ({"x"} if t.function_set == "fuzzylite" else set())
                    extra = sorted(t.expression.names - known)
                    if extra:
                        raise FuzzyError(
                            f"{where}: Sugeno output {var.name!r} term {t.name!r} names "
                            f"{', '.join(extra)}; expected {'x, ' if 'x' in known else ''}"
                            "the inputs or the outputs "
                            f"before it ({', '.join(sorted(known))})"
                        )
                    continue
                if t.mf not in SUGENO_MFS:
                    raise FuzzyError(
                        f"{where}: Sugeno output {var.name!r} term {t.name!r} uses "
                        f"{t.mf!r}; expected 'constant', 'linear' or 'function' (or, for a "
                        "Tsukamoto output, only monotonic terms: "
                        f"{', '.join(sorted(MONOTONIC_MFS))})"
                    )
                if t.mf == "linear" and len(t.params) != n_in + 1:
                    raise FuzzyError(
                        f"{where}: output {var.name!r} term {t.name!r} is linear with "
                        f"{len(t.params)} parameters; expected {n_in + 1} "
                        f"(one per input, then the constant)"
                    )

    def _check_no_fire_value(self, where: str) -> None:
        """``no_fire_value``: None or one finite-or-NaN float per output (stored as a tuple)."""
        if self.no_fire_value is None:
            return
        try:
            nf = tuple(float(v) for v in self.no_fire_value)
        except (TypeError, ValueError):
            nf = ()
        if len(nf) != len(self.outputs) or any(math.isinf(v) for v in nf):
            _checks.fail(
                f"{where}: no_fire_value",
                f"{len(self.outputs)} finite or NaN numbers (one per output) or None",
                self.no_fire_value,
                error=FuzzyError,
            )
        object.__setattr__(self, "no_fire_value", nf)

    def _rules_fit(self, rules: tuple[Rule, ...]) -> bool:
        """True when every rule fits the variables (what ``_check_rule`` checks), in array form.

        Reading a 1,000-rule file checks 1,000 rules: as one array per side
        this costs about a tenth of the per-rule loop.
        """
        if not rules or not all(type(r) is Rule for r in rules):
            return False
        n_in, n_out = len(self.inputs), len(self.outputs)
        if {len(r.antecedent) for r in rules} != {n_in}:
            return False
        if {len(r.consequent) for r in rules} != {n_out}:
            return False
        try:
            ante = np.abs(np.array([r.antecedent for r in rules], dtype=np.int64))
            cons = np.array([r.consequent for r in rules], dtype=np.int64)
        except OverflowError:  # an index beyond int64: the loop names it
            return False
        if not np.all(ante <= np.array([len(v.terms) for v in self.inputs])):
            return False
        if not np.all(np.abs(cons) <= np.array([len(v.terms) for v in self.outputs])):
            return False
        sugeno = np.array([k == "sugeno" for k in self.output_kinds])
        return not bool(np.any((cons < 0) & sugeno))

    def _check_rule(self, r: int, rule: Rule, where: str) -> None:
        if len(rule.antecedent) != len(self.inputs):
            raise FuzzyError(
                f"{where}: rule {r} has {len(rule.antecedent)} antecedent indices; "
                f"expected {len(self.inputs)} (one per input)"
            )
        if len(rule.consequent) != len(self.outputs):
            raise FuzzyError(
                f"{where}: rule {r} has {len(rule.consequent)} consequent indices; "
                f"expected {len(self.outputs)} (one per output)"
            )
        kinds = self.output_kinds
        for role, group, idx in (
            ("input", self.inputs, rule.antecedent),
            ("output", self.outputs, rule.consequent),
        ):
            for k, (var, i) in enumerate(zip(group, idx, strict=True)):
                if abs(i) > len(var.terms):
                    raise FuzzyError(
                        f"{where}: rule {r} refers to term {i} of {role} {var.name!r}, "
                        f"which has {len(var.terms)} terms; expected 0 or +-1..{len(var.terms)}"
                    )
                if role == "output" and i < 0 and kinds[k] == "sugeno":
                    raise FuzzyError(
                        f"{where}: rule {r} negates Sugeno output {var.name!r} ({i}); "
                        "expected a positive term index (NOT has no meaning for Sugeno outputs)"
                    )

    def __getstate__(self) -> dict[str, Any]:
        # the compiled layout (index arrays, tables, a generated function) is a
        # cache: it is rebuilt on first use, so pickles stay small and portable
        state = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "_cache"}
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        for key, value in state.items():
            object.__setattr__(self, key, value)
        object.__setattr__(self, "_cache", {})

    # ------------------------------------------------------------------ names

    @property
    def input_names(self) -> tuple[str, ...]:
        """Input variable names, in order."""
        return tuple(v.name for v in self.inputs)

    @property
    def output_names(self) -> tuple[str, ...]:
        """Output variable names, in order."""
        return tuple(v.name for v in self.outputs)

    @property
    def output_defuzz(self) -> tuple[DefuzzMethod, ...]:
        """Each output's defuzzification method (``defuzz_methods`` or ``defuzz_method``)."""
        if self.defuzz_methods is not None:
            return self.defuzz_methods
        return (self.defuzz_method,) * len(self.outputs)

    @property
    def output_kinds(self) -> tuple[Kind, ...]:
        """Each output's kind: ``"sugeno"`` for a weighted defuzzifier, else ``"mamdani"``."""
        if self.defuzz_methods is None:
            return (self.kind,) * len(self.outputs)
        return tuple(
            "sugeno" if m in policies.DEFUZZ_SUGENO else "mamdani" for m in self.defuzz_methods
        )

    def is_tsukamoto(self, o: int) -> bool:
        """True when output ``o`` is Tsukamoto's (Takagi-Sugeno with monotonic terms).

        Parameters
        ----------
        o
            Output position.

        Returns
        -------
        bool
            Whether its weighted defuzzifier takes each term's inverse.
        """
        terms = self.outputs[o].terms
        return (
            self.output_kinds[o] == "sugeno"
            and bool(terms)
            and all(t.mf in MONOTONIC_MFS for t in terms)
        )

    @property
    def no_fire_values(self) -> tuple[float, ...]:
        """The effective no-rule-fired output values (``no_fire_value`` or midpoints)."""
        if self.no_fire_value is not None:
            return self.no_fire_value
        return tuple(0.5 * (v.range[0] + v.range[1]) for v in self.outputs)

    def semantics(self) -> dict[str, str]:
        """How this system treats the edge cases, in words (``pipetrack fis show``).

        Returns
        -------
        dict of str to str
            ``dialect``, ``out_of_range``, ``no_rule``, ``nan``,
            ``aggregation`` and ``sampling``, each a short sentence.
        """
        out_of_range = {
            "clip": "inputs are clipped into their ranges",
            "error": "an input outside its range is an error",
            "none": "inputs are evaluated at their raw values (no clipping)",
        }[self.range_policy]
        if self.no_fire_value is None:
            no_rule = "midpoint of each output's range (MATLAB)"
        else:
            no_rule = ", ".join(
                f"{v.name} = {x:g}" for v, x in zip(self.outputs, self.no_fire_value, strict=True)
            )
        aggregation, sampling = self._semantics_outputs()
        return {
            "dialect": self.dialect,
            "out_of_range": out_of_range,
            "no_rule": no_rule,
            "nan": {"error": "a NaN input is an error", "ignore": "NaN clauses are ignored"}[
                self.nan_policy
            ],
            "aggregation": aggregation,
            "sampling": sampling,
        }

    def _semantics_outputs(self) -> tuple[str, str]:
        """The ``aggregation`` and ``sampling`` sentences of :meth:`semantics`."""
        mamdani = (
            f"implication {self.imp_method}, aggregation {self.agg_method}, {self.defuzz_method}"
        )
        sugeno = f"Sugeno {self.defuzz_method} (rules concluding the same value add up)"
        if self.dialect in ("octave", "jfuzzylogic") and self.agg_method != "sum":
            sugeno = (
                f"Sugeno {self.defuzz_method} (rules concluding one term combine by "
                f"{self.agg_method} first)"
            )
        sampling = (
            f"exact integration on {self.resolution} points plus every term's "
            f"breakpoints ({policies.DIALECTS[self.dialect]})"
        )
        if self.defuzz_methods is None and not any(
            self.is_tsukamoto(o) for o in range(len(self.outputs))
        ):
            if self.kind == "mamdani":
                return mamdani, sampling
            return sugeno, "none (Sugeno)"
        parts = []
        for o, (v, m, k) in enumerate(
            zip(self.outputs, self.output_defuzz, self.output_kinds, strict=True)
        ):
            if k == "mamdani":
                parts.append(f"{v.name}: implication {self.imp_method}, {self.agg_method}, {m}")
            elif self.is_tsukamoto(o):
                parts.append(f"{v.name}: Tsukamoto {m} (each term's inverse at its degree)")
            else:
                parts.append(f"{v.name}: Sugeno {m}")
        if "mamdani" not in self.output_kinds:
            sampling = "none (Sugeno)"
        return "; ".join(parts), sampling

    def rule_texts(self) -> tuple[str, ...]:
        """Every rule in words (see :func:`pipetrack.fuzzy.rules.rule_text`).

        Returns
        -------
        tuple of str
            One string per rule.
        """
        return tuple(rule_text(r, self.inputs, self.outputs) for r in self.rules)

    # ------------------------------------------------------------- evaluation

    def _layout(self) -> Layout:
        layout: Layout | None = self._cache.get("layout")
        if layout is None:
            layout = _inference.compile_system(self, self._cache.pop("hint", None))
            self._cache["layout"] = layout
        return layout

    def evaluate(self, X: npt.ArrayLike) -> FloatArray:
        """Crisp outputs for each row of ``X``.

        Parameters
        ----------
        X
            Shape (n, n_inputs), or (n_inputs,) for one sample, columns in
            :attr:`input_names` order.

        Returns
        -------
        numpy.ndarray
            Shape (n, n_outputs), float64. Rows where no rule fired hold the
            no-fire value (see :attr:`no_fire_values`); use
            :meth:`evaluate_full` to get the flags.

        Raises
        ------
        FuzzyError
            Wrong shape, or a NaN / out-of-range input under an ``"error"``
            policy.
        """
        return _inference.outputs(self._cache.get("layout") or self._layout(), X)

    def evaluate_full(self, X: npt.ArrayLike) -> Evaluation:
        """Outputs with per-sample flags and firing strengths.

        Parameters
        ----------
        X
            As for :meth:`evaluate`.

        Returns
        -------
        Evaluation
            ``outputs`` (n, n_out), ``fired`` (n, n_out) bool, ``firing``
            (n, n_rules), ``clipped`` and ``nan_inputs`` (n, n_in) bool.
        """
        return _inference.evaluate(self._layout(), X, full=True)

    def evaluate_fired(self, X: npt.ArrayLike) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
        """Outputs and whether any rule fired, without the firing strengths.

        The same ``outputs`` and ``fired`` as :meth:`evaluate_full`, for less
        (the steering controller's per-frame call).

        Parameters
        ----------
        X
            As for :meth:`evaluate`.

        Returns
        -------
        tuple of numpy.ndarray
            ``outputs`` (n, n_out) float64 and ``fired`` (n, n_out) bool.
        """
        ev = _inference.evaluate(self._cache.get("layout") or self._layout(), X, full=False)
        return ev.outputs, ev.fired

    def explain(self, x: npt.ArrayLike) -> Explanation:
        """Everything a rule viewer shows for one sample.

        Parameters
        ----------
        x
            Shape (n_inputs,) (or (1, n_inputs)).

        Returns
        -------
        Explanation
            Memberships, firing strengths, each rule's implied output set and
            the aggregated set on the output grid, and the crisp outputs.
        """
        return _inference.explain(self, self._layout(), x)

    # ------------------------------------------------------------ tuning API

    def variable(self, name: str) -> Variable:
        """The input or output variable called ``name``.

        Parameters
        ----------
        name
            Variable name.

        Returns
        -------
        Variable
            It.

        Raises
        ------
        FuzzyError
            No such variable.
        """
        for v in self.inputs + self.outputs:
            if v.name == name:
                return v
        raise FuzzyError(
            f"fuzzy system {self.name!r} has no variable {name!r}; expected one of "
            f"{', '.join(self.input_names + self.output_names)}"
        )

    def with_term_params(self, variable: str, term: str, params: Sequence[float]) -> FuzzySystem:
        """A validated copy with one term's parameters changed.

        Parameters
        ----------
        variable
            Input or output name.
        term
            Term name within it.
        params
            New parameters (same MF).

        Returns
        -------
        FuzzySystem
            The copy; output tables of untouched outputs are reused.
        """
        var = self.variable(variable)
        j = var.term_index(term)
        new_term = var.terms[j].with_params(params)
        new_var = replace(var, terms=(*var.terms[:j], new_term, *var.terms[j + 1 :]))
        if var in self.inputs:
            k = self.inputs.index(var)
            new = replace(self, inputs=(*self.inputs[:k], new_var, *self.inputs[k + 1 :]))
        else:
            k = self.outputs.index(var)
            new = replace(self, outputs=(*self.outputs[:k], new_var, *self.outputs[k + 1 :]))
        self._hand_over(new)
        return new

    def with_rule_weights(self, weights: Sequence[float]) -> FuzzySystem:
        """A validated copy with new rule weights.

        Parameters
        ----------
        weights
            One weight in [0, 1] per rule.

        Returns
        -------
        FuzzySystem
            The copy.
        """
        w = list(weights)
        if len(w) != len(self.rules):
            raise FuzzyError(
                f"fuzzy system {self.name!r}: got {len(w)} rule weights; "
                f"expected {len(self.rules)} (one per rule)"
            )
        rules = tuple(replace(r, weight=float(v)) for r, v in zip(self.rules, w, strict=True))
        new = replace(self, rules=rules)
        self._hand_over(new)
        return new

    def _hand_over(self, new: FuzzySystem) -> None:
        layout = self._cache.get("layout")
        if layout is not None:
            new._cache["hint"] = layout.output_tables()

    def with_term(self, variable: str, term: str, new: Term) -> FuzzySystem:
        """A validated copy with one term replaced (name and MF may change).

        Parameters
        ----------
        variable
            Input or output name.
        term
            Name of the term to replace.
        new
            The replacement.

        Returns
        -------
        FuzzySystem
            The copy.
        """
        var = self.variable(variable)
        j = var.term_index(term)
        new_var = replace(var, terms=(*var.terms[:j], new, *var.terms[j + 1 :]))
        if var in self.inputs:
            k = self.inputs.index(var)
            return replace(self, inputs=(*self.inputs[:k], new_var, *self.inputs[k + 1 :]))
        k = self.outputs.index(var)
        return replace(self, outputs=(*self.outputs[:k], new_var, *self.outputs[k + 1 :]))

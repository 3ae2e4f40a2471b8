"""Evaluation of a fuzzy system: a compiled layout, batch and small-batch paths.

A :class:`~pipetrack.fuzzy.FuzzySystem` is compiled once (lazily, on first
use) into a :class:`Layout`: index arrays for the rules, the terms grouped by
membership function so that all terms of one kind are evaluated in one NumPy
call, and for each Mamdani output its grid and exact clip-level tables (see
:mod:`pipetrack.fuzzy.defuzzify`).

Rows are samples all the way through. Batches are processed in chunks of
:data:`CHUNK_ROWS` rows, so memory stays bounded for any ``n``. Batches of at
most :data:`SMALL_BATCH` clean rows (no NaN) go through a pure-Python
evaluation of the same layout, formulas and tables, because for one sample
NumPy's per-call overhead costs more than the arithmetic; the tests check that
both paths agree to rounding.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from pipetrack.errors import FuzzyError
from pipetrack.fuzzy import membership
from pipetrack.fuzzy.defuzzify import (
    MAX_UNION_TERMS,
    ClipTable,
    FastTables,
    clip_table,
    diff_tables,
    fast_tables,
    flush,
    grid_defuzzify,
    trapezoid_weights,
)
from pipetrack.fuzzy.membership import tsukamoto
from pipetrack.fuzzy.norms import VECTOR_NORMS
from pipetrack.fuzzy.rules import apply_hedge

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.fuzzy.expression import Expression
    from pipetrack.fuzzy.rules import Rule
    from pipetrack.fuzzy.system import FuzzySystem
    from pipetrack.fuzzy.variable import Term, Variable

__all__ = [
    "CHUNK_ROWS",
    "SMALL_BATCH",
    "Evaluation",
    "Explanation",
    "Layout",
    "compile_system",
    "evaluate",
    "explain",
    "outputs",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.intp]

CHUNK_ROWS = 4096
"""Rows evaluated per chunk on the batch path."""

SMALL_BATCH = 16
"""Batches up to this many clean rows use the pure-Python path."""

_GRID_BUDGET = 1 << 21  # floats per grid-path block (16 MB)


@dataclass(frozen=True)
class Evaluation:
    """Result of :meth:`FuzzySystem.evaluate_full`.

    Attributes
    ----------
    outputs
        Shape (n, n_outputs): crisp outputs (the no-fire value where no rule
        fired).
    fired
        Shape (n, n_outputs), bool: whether any rule fired for that output
        (its aggregated set has positive area, or some Sugeno weight > 0).
    firing
        Shape (n, n_rules): each rule's firing strength, times its weight.
    clipped
        Shape (n, n_inputs), bool: input values that were outside their
        range and clipped into it.
    nan_inputs
        Shape (n, n_inputs), bool: NaN inputs (only possible under the
        ``"ignore"`` NaN policy).
    """

    outputs: FloatArray
    fired: BoolArray
    firing: FloatArray
    clipped: BoolArray
    nan_inputs: BoolArray


@dataclass(frozen=True)
class Explanation:
    """One sample, explained (MATLAB's rule viewer, in data).

    Attributes
    ----------
    inputs
        Shape (n_in,): the values given.
    used_inputs
        Shape (n_in,): after the range policy (clipped), NaN kept.
    memberships
        Per input, shape (n_terms,): membership of the used value in each term
        (NaN for a NaN input).
    firing
        Shape (n_rules,): firing strengths, times the rule weights.
    grids
        Per output, shape (m,): the output grid (Mamdani), or the sorted
        distinct rule output values (Sugeno).
    rule_sets
        Per output, shape (n_rules, m): each rule's implied output set on the
        grid (zeros for rules that do not concern the output). For Sugeno,
        ``rule_values`` holds what the rules conclude instead.
    aggregated
        Per output, shape (m,): the aggregated output set (Mamdani), or the
        total weight at each grid value (Sugeno).
    rule_values
        Shape (n_rules, n_out): each rule's Sugeno output value (NaN where the
        rule says nothing about the output, and for Mamdani systems).
    outputs
        Shape (n_out,): crisp outputs, equal to ``evaluate(x)[0]``.
    fired
        Shape (n_out,), bool.
    system
        The system explained (for :meth:`plot`).
    """

    inputs: FloatArray
    used_inputs: FloatArray
    memberships: tuple[FloatArray, ...]
    firing: FloatArray
    grids: tuple[FloatArray, ...]
    rule_sets: tuple[FloatArray, ...]
    aggregated: tuple[FloatArray, ...]
    rule_values: FloatArray
    outputs: FloatArray
    fired: BoolArray
    system: FuzzySystem = field(repr=False, compare=False)

    def plot(self, *, ax: Any = None) -> Any:
        """Draw this sample in a rule viewer (:func:`pipetrack.plots.fuzzy.plot_rules`).

        Parameters
        ----------
        ax
            Axes whose area the viewer fills, or ``None`` for a new figure.

        Returns
        -------
        matplotlib.figure.Figure
            The figure.
        """
        from pipetrack.plots.fuzzy import plot_rules

        return plot_rules(self.system, self.inputs, ax=ax)


# ---------------------------------------------------------------------------
# compiled layout
# ---------------------------------------------------------------------------
# compiled layout


@dataclass(frozen=True)
class _Family:
    """Input terms of one membership function, evaluated in one call.

    ``rows`` is the slice of the membership matrix they fill; ``cols`` the
    input of each term; ``params`` one (G, 1) column per parameter.
    ``fast`` is ``"gauss"`` or ``"pi"`` for the two specialised kernels.
    """

    mf: str
    fast: str
    cols: IntArray
    rows: slice
    params: tuple[Any, ...]
    fn: Callable[..., FloatArray]
    raw: tuple[tuple[float, ...], ...]


def _pi_fast_ok(p: tuple[float, ...]) -> bool:
    a, b, c, d = p
    return a < b <= c < d and math.isfinite(1.0 / (b - a)) and math.isfinite(1.0 / (d - c))


def _gauss_fast_ok(p: tuple[float, ...]) -> bool:
    # 1 / sigma must be finite: a subnormal sigma would give 0 * inf at the centre
    return math.isfinite(1.0 / p[0])


def _make_family(mf: str, items: list[tuple[int, tuple[float, ...]]], start: int) -> _Family:
    cols = np.array([c for c, _ in items], dtype=np.intp)
    P = np.array([p for _, p in items], dtype=np.float64)
    rows = slice(start, start + len(items))
    fast = ""
    if mf == "gaussmf" and all(_gauss_fast_ok(p) for _, p in items):
        fast = "gauss"
        params: tuple[Any, ...] = (P[:, 1:2].copy(), (1.0 / P[:, 0:1]).copy())
    elif mf == "pimf" and all(_pi_fast_ok(p) for _, p in items):
        fast = "pi"
        params = (
            P[:, 0:1].copy(),
            (1.0 / (P[:, 1:2] - P[:, 0:1])).copy(),
            P[:, 3:4].copy(),
            (1.0 / (P[:, 3:4] - P[:, 2:3])).copy(),
        )
    elif mf == "pwlmf":  # one term per family; points as plain floats
        params = tuple(np.float64(v) for v in items[0][1])
    else:
        params = tuple(P[:, k : k + 1].copy() for k in range(P.shape[1]))
    raw = tuple(p for _, p in items)
    return _Family(mf, fast, cols, rows, params, membership.VECTOR[mf], raw)


def _sorting_codes(
    K: int, table_of: dict[tuple[int, int], int]
) -> tuple[list[tuple[int, int]], npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Comparison code -> (descending order, table of each step) for K sets.

    The code has one bit per pair ``l < k``: set when ``w_l >= w_k``.
    """
    pairs = [(i, k) for k in range(K) for i in range(k)]
    n_codes = 1 << len(pairs)
    orders = np.zeros((K, n_codes), dtype=np.int64)
    tables = np.zeros((K, n_codes), dtype=np.int64)
    for code in range(n_codes):
        before = {(i, k): bool(code >> p & 1) for p, (i, k) in enumerate(pairs)}
        rank = [0] * K
        for (i, k), i_first in before.items():
            if i_first:
                rank[k] += 1
            else:
                rank[i] += 1
        order = sorted(range(K), key=lambda k: (rank[k], k))
        mask = 0
        for j, k in enumerate(order):
            orders[j, code] = k
            tables[j, code] = table_of[(mask, k)]
            mask |= 1 << k
    return pairs, orders, tables


class _MamdaniOut:
    """Layout of one Mamdani output."""

    def __init__(
        self, system: FuzzySystem, o: int, hint: dict[tuple[Any, ...], Any] | None
    ) -> None:
        var = system.outputs[o]
        self.o = o
        self.var = var
        self.lo, self.hi = var.range
        self.rules = np.array(
            [r for r, rule in enumerate(system.rules) if rule.consequent[o] != 0], dtype=np.intp
        )
        self.rules_list: list[int] = self.rules.tolist()
        sets: list[tuple[int, bool, float]] = []
        set_of_rule: list[int] = []
        for r in self.rules_list:
            c = system.rules[r].consequent[o]
            ch = system.rules[r].consequent_hedges
            if ch and isinstance(ch[o], str):
                raise FuzzyError(
                    f"rule {r + 1} hedges its activation degree for Mamdani output "
                    f"{var.name!r} (FuzzyLite's {ch[o]!r}); expected such hedges on "
                    "Takagi-Sugeno outputs only"
                )
            key = (abs(c) - 1, c < 0, float(ch[o]) if ch else 1.0)
            if key not in sets:
                sets.append(key)
            set_of_rule.append(sets.index(key))
        self.sets: tuple[tuple[int, bool, float], ...] = tuple(sets)
        self.K = len(sets)
        self.set_of_rule = np.array(set_of_rule, dtype=np.intp)
        self.set_of_rule_list = set_of_rule
        self.rules_by_set: list[list[int]] = [[] for _ in range(self.K)]
        for pos, s in enumerate(set_of_rule):
            self.rules_by_set[s].append(pos)
        # rows of the firing matrix grouped by set, for max-aggregation by reduceat
        self.grouped_rules = np.array(
            [self.rules_list[p] for s in range(self.K) for p in self.rules_by_set[s]],
            dtype=np.intp,
        )
        sizes = [len(v) for v in self.rules_by_set]
        self.starts = np.array([sum(sizes[:s]) for s in range(self.K)], dtype=np.intp)
        self.one_rule_per_set = all(n == 1 for n in sizes)
        self.first_rule_of_set = np.array(
            [self.rules_list[v[0]] for v in self.rules_by_set], dtype=np.intp
        )
        self.more_rules_of_set = [
            (s, self.rules_list[p]) for s, v in enumerate(self.rules_by_set) for p in v[1:]
        ]
        imp, agg, dfz = system.imp_method, system.agg_method, system.output_defuzz[o]
        if dfz == "centroid" and imp == "min" and agg == "max" and self.K <= MAX_UNION_TERMS:
            self.mode = "union"
        elif dfz == "centroid" and imp == "min" and agg == "sum":
            self.mode = "sum_min"
        elif dfz == "centroid" and imp == "prod" and agg == "sum":
            self.mode = "sum_prod"
        else:
            self.mode = "grid"
        self.imp, self.agg, self.dfz = imp, agg, dfz
        self.default = system.no_fire_values[o]
        self.key = (var, self.sets, system.resolution, self.mode)
        self._hint = None if hint is None else hint.get(self.key)
        self._resolution = system.resolution
        self._grid: tuple[FloatArray, FloatArray, FloatArray] | None = None
        self._tables: _Tables | None = None

    def grid(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(y, set values (K, m), trapezoid weights)."""
        if self._grid is None:
            if self._hint is not None and self._hint[0] is not None:
                self._grid = self._hint[0]
            else:
                self._grid = _build_grid(self.var, self.sets, self._resolution)
        return self._grid

    def tables(self) -> _Tables:
        """The clip-level tables for the fast modes (built on first use)."""
        if self._tables is None:
            if self._hint is not None and self._hint[1] is not None:
                self._tables = self._hint[1]
            else:
                self._tables = _Tables(self)
        return self._tables

    def handover(self) -> tuple[Any, Any]:
        return (self._grid, self._tables)


class _Tables:
    """Clip-level tables of one Mamdani output (see :mod:`.defuzzify`)."""

    def __init__(self, m: _MamdaniOut) -> None:
        y, S, _ = m.grid()
        K = m.K
        flushed = flush(S)
        self._y, self._flushed = y, flushed
        if m.mode == "union":
            unions: dict[int, ClipTable] = {}
            for mask in range(1, 1 << K):
                members = [k for k in range(K) if mask >> k & 1]
                unions[mask] = clip_table(y, flushed[members].max(axis=0))
            # table of (mask, k): the union with k added, less the union of mask
            steps = [(mask, k) for mask in range(1 << K) for k in range(K) if not mask >> k & 1]
            diffs = iter(diff_tables([(unions[m | 1 << k], unions[m]) for m, k in steps if m]))
            tables: list[ClipTable] = [
                unions[1 << k] if mask == 0 else next(diffs) for mask, k in steps
            ]
            table_of = {step: i for i, step in enumerate(steps)}
            self.pairs, self.orders, self.code_tables = _sorting_codes(K, table_of)
            self.orders_list = self.orders.T.tolist()
            self.code_tables_list = self.code_tables.T.tolist()
        else:
            tables = [clip_table(y, flushed[k]) for k in range(K)]
        self.tables = tables
        self.singles_area = np.array([t.area for t in tables[:K]]) if m.mode != "union" else None
        self.singles_moment = (
            np.array([t.moment for t in tables[:K]]) if m.mode != "union" else None
        )
        self._fast: FastTables | None = None
        self.scalar: Any = None  # pipetrack.fuzzy._scalar.ScalarTables, built on first use

    @cached_property
    def areas(self) -> FloatArray:
        """Area of each output set on the grid (built on first use)."""
        y, flushed = self._y, self._flushed
        return np.array([np.sum(flushed[k] * trapezoid_weights(y)) for k in range(len(flushed))])

    @property
    def fast(self) -> FastTables:
        """The bucket index for the batch path (built on first use)."""
        if self._fast is None:
            self._fast = fast_tables(self.tables)
        return self._fast


def _build_grid(
    var: Variable, sets: Sequence[tuple[int, bool, float]], resolution: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    lo, hi = var.range
    pts = [np.linspace(lo, hi, resolution)]
    left: list[float] = []
    for k in sorted({s[0] for s in sets}):
        t = var.terms[k]
        bp, jump = membership.breakpoints(t.mf, t.params)
        inside = [p for p in bp if lo < p < hi]
        pts.append(np.asarray(inside, dtype=np.float64))
        if jump:
            left.extend(inside)
    y = np.unique(np.concatenate(pts))
    if left:
        lim = np.nextafter(np.asarray(left), -np.inf)
        y = np.sort(np.concatenate([y, lim]))
    S = np.empty((len(sets), y.size))
    for s, (k, neg, h) in enumerate(sets):
        g = var.terms[k].evaluate(y)
        if h != 1.0:  # Octave: the hedged output set mu_out ** h, then the complement
            g = np.power(g, h)
        S[s] = 1.0 - g if neg else g
    return y, S, trapezoid_weights(y)


class _SugenoOut:
    """Layout of one Sugeno output."""

    def __init__(self, system: FuzzySystem, o: int) -> None:
        var = system.outputs[o]
        self.o = o
        self.var = var
        self.lo, self.hi = var.range
        n_in = len(system.inputs)
        self.rules = np.array(
            [r for r, rule in enumerate(system.rules) if rule.consequent[o] != 0], dtype=np.intp
        )
        C = np.zeros((self.rules.size, n_in))
        c0 = np.zeros(self.rules.size)
        # Tsukamoto (FuzzyLite): z is each monotonic term's inverse at its degree
        self.tsukamoto = system.is_tsukamoto(o)
        # (position, formula, whether x is the rule's activation: FuzzyLite's, not FCL's)
        self.formulas: list[tuple[int, Expression, bool]] = []
        self.input_names = system.input_names
        self.output_refs = [(v.name, k) for k, v in enumerate(system.outputs[:o])]
        for i, r in enumerate(self.rules.tolist()):
            term = var.terms[system.rules[r].consequent[o] - 1]
            if term.mf == "constant":
                c0[i] = term.params[0]
            elif self.tsukamoto:
                pass  # z depends on the degree: _grouped_sugeno
            elif term.mf == "function":  # a Function (FUNCTION) of the inputs: _sugeno_output
                self.formulas.append((i, term.expression, term.function_set == "fuzzylite"))
            else:
                C[i] = term.params[:-1]
                c0[i] = term.params[-1]
        self.C = C
        self.c0 = c0
        self.c0_col = c0[:, None].copy()
        self.linear = bool(np.any(C != 0))
        self.uses = (C != 0).astype(np.float64)
        self.C_list = C.tolist()
        self.c0_list = c0.tolist()
        self.rules_list: list[int] = self.rules.tolist()
        self.wtsum = system.output_defuzz[o] == "wtsum"
        # FuzzyLite replaces any NaN output by the default (OutputVariable.defuzzify),
        # e.g. w z with z NaN at a point where the formula is undefined
        self.nan_to_default = system.dialect == "fuzzylite"
        self.default = system.no_fire_values[o]
        # Octave: a hedge h on a Sugeno consequent raises the weight to 1/h;
        # FuzzyLite's words hedge the weight itself (rules.apply_hedge)
        inv: list[float] = []
        self.word_hedges: list[tuple[int, str]] = []
        for pos, r in enumerate(self.rules.tolist()):
            h = system.rules[r].consequent_hedges[o] if system.rules[r].consequent_hedges else 1.0
            if isinstance(h, str):
                self.word_hedges.append((pos, h))
                h = 1.0
            inv.append(1.0 / h)
        self.inv_hedge = np.array(inv)[:, None] if any(v != 1.0 for v in inv) else None
        # Octave's fuzzy-logic-toolkit combines rules concluding the same output
        # term with AggMethod before the weighted average (MATLAB always sums);
        # so does jFuzzyLogic's COGS with ACCU (DefuzzifierDiscrete, by singleton)
        self.groups: list[IntArray] | None = None
        self.group_terms: list[Term] = []
        self.agg = system.agg_method
        if self.tsukamoto or (
            system.dialect in ("octave", "jfuzzylogic") and system.agg_method != "sum"
        ):
            # FuzzyLite 8 groups a Tsukamoto output's activations by term too
            # (Aggregated.grouped_terms, UnboundedSum when the output has no aggregation)
            if self.tsukamoto:
                self.agg = "sum"
            by_term: dict[int, list[int]] = {}
            for pos, r in enumerate(self.rules.tolist()):
                by_term.setdefault(system.rules[r].consequent[o], []).append(pos)
            self.groups = [np.array(v, dtype=np.intp) for v in by_term.values()]
            self.group_terms = [var.terms[k - 1] for k in by_term]


class Layout:
    """A fuzzy system compiled for evaluation (internal; built by :func:`compile_system`)."""

    def __init__(self, system: FuzzySystem, hint: dict[tuple[Any, ...], Any] | None) -> None:
        # A weak reference: the system keeps its layout (``system._cache``), and a strong
        # reference back would make a cycle that holds every candidate's tables (1-2 MB)
        # until the cyclic collector runs (issue 24).
        self._system = weakref.ref(system)
        self.kind: str = system.kind
        self.n_in = len(system.inputs)
        self.n_out = len(system.outputs)
        self.R = len(system.rules)
        self.nan_policy = system.nan_policy
        self.range_policy = system.range_policy
        self.and_method = system.and_method
        self.or_method = system.or_method
        self._row: Any = None
        self._lean: Any = None
        self._input_bounds(system)
        row_of, hedged = self._membership_rows(system)
        self._rule_rows(system.rules, row_of, hedged)
        self._outputs(system, hint)

    def _input_bounds(self, system: FuzzySystem) -> None:
        """Ranges and clipping bounds of the inputs, as arrays, columns and lists."""
        self.lo = np.array([v.range[0] for v in system.inputs])
        self.hi = np.array([v.range[1] for v in system.inputs])
        self.lo_col = self.lo[:, None].copy()
        self.hi_col = self.hi[:, None].copy()
        self.lo_list: list[float] = self.lo.tolist()
        self.hi_list: list[float] = self.hi.tolist()
        self.bounds = list(zip(self.lo_list, self.hi_list, strict=True))
        # clipping bounds: the ranges under "clip"; under "none" only the inputs
        # with lock_range (FuzzyLite), the others unbounded
        if system.range_policy == "none":
            locked = [v.lock_range for v in system.inputs]
            self.clip_bounds: list[tuple[float, float] | None] = [
                b if k else None for b, k in zip(self.bounds, locked, strict=True)
            ]
        else:
            self.clip_bounds = list(self.bounds)
        self.clip_lo_col = np.array([-np.inf if b is None else b[0] for b in self.clip_bounds])[
            :, None
        ]
        self.clip_hi_col = np.array([np.inf if b is None else b[1] for b in self.clip_bounds])[
            :, None
        ]
        self.clips = any(b is not None for b in self.clip_bounds)

    def _membership_rows(
        self, system: FuzzySystem
    ) -> tuple[dict[tuple[int, int], int], dict[tuple[int, int, float | str, bool], int]]:
        """Rows of the membership matrix: term families, negations, hedged clauses, 1, 0.

        Returns the row of each (input, term) (negated: ``(input, -1 - term)``)
        and of each hedged clause, for :meth:`_rule_rows`.
        """
        rules = system.rules
        self.T = sum(len(v.terms) for v in system.inputs)  # terms, for the scalar path
        # batch path: rows of the membership matrix for the terms rules use
        used: set[tuple[int, int]] = set()
        negated: set[tuple[int, int]] = set()
        for rule in rules:
            for i, a in enumerate(rule.antecedent):
                if a:
                    used.add((i, abs(a) - 1))
                    if a < 0:
                        negated.add((i, abs(a) - 1))
        groups: dict[str, list[tuple[int, int, tuple[float, ...]]]] = {}
        for i, v in enumerate(system.inputs):
            for j, t in enumerate(v.terms):
                if (i, j) in used:
                    groups.setdefault(t.mf, []).append((i, j, t.params))
        self.families: list[_Family] = []
        row_of: dict[tuple[int, int], int] = {}
        row = 0
        for mf, items in groups.items():
            chunks = [[it] for it in items] if mf in ("pwlmf", "function") else [items]
            for chunk in chunks:
                if mf == "function":  # a formula term: its own family, batch path only
                    i, j, _ = chunk[0]
                    fam = _Family(
                        mf, "", np.array([i], dtype=np.intp), slice(row, row + 1), (),
                        system.inputs[i].terms[j].evaluate, ((),),
                    )  # fmt: skip
                else:
                    fam = _make_family(mf, [(i, p) for i, _, p in chunk], row)
                self.families.append(fam)
                for i, j, _ in chunk:
                    row_of[(i, j)] = row
                    row += 1
        neg_list = sorted(negated)
        self.neg_src = np.array([row_of[k] for k in neg_list], dtype=np.intp)
        self.neg_rows = slice(row, row + len(neg_list))
        for k in neg_list:
            row_of[(k[0], -1 - k[1])] = row
            row += 1
        # hedged clauses (Octave: mu ** h, then NOT): one row per (input, term, h, NOT)
        hedged: dict[tuple[int, int, float | str, bool], int] = {}
        self.hedge_rows: list[tuple[int, float | str, bool, int]] = []
        for rule in rules:
            for i, (a, h) in enumerate(zip(rule.antecedent, rule.antecedent_hedges, strict=False)):
                key = (i, abs(a) - 1, h, a < 0)
                if a and h != 1.0 and key not in hedged:
                    hedged[key] = row
                    self.hedge_rows.append((row_of[(i, abs(a) - 1)], h, a < 0, row))
                    row += 1
        self.ONE = row
        self.ZERO = row + 1
        self.n_rows = row + 2
        return row_of, hedged

    def _rule_rows(
        self,
        rules: tuple[Rule, ...],
        row_of: dict[tuple[int, int], int],
        hedged: dict[tuple[int, int, float | str, bool], int],
    ) -> None:
        """Weights, each rule's clause rows, and the rules grouped by connective."""
        self.weights = np.array([r.weight for r in rules])
        self.weights_col = self.weights[:, None].copy()
        self.weights_list: list[float] = self.weights.tolist()
        self.unit_weights = bool(np.all(self.weights == 1.0))
        uses = np.zeros((self.R, self.n_in))
        clause_rows: list[list[int]] = []
        for r, rule in enumerate(rules):
            rows_r: list[int] = []
            ah = rule.antecedent_hedges or (1.0,) * len(rule.antecedent)
            for i, (a, h) in enumerate(zip(rule.antecedent, ah, strict=True)):
                if a:
                    uses[r, i] = 1.0
                    j = abs(a) - 1
                    if h != 1.0:
                        rows_r.append(hedged[(i, j, h, a < 0)])
                    else:
                        rows_r.append(row_of[(i, j) if a > 0 else (i, -1 - j)])
            clause_rows.append(rows_r)
        self.uses = uses
        self.clause_rows = clause_rows
        self.and_rules = np.array(
            [r for r in range(self.R) if rules[r].connective == "and"], dtype=np.intp
        )
        self.or_rules = np.array(
            [r for r in range(self.R) if rules[r].connective == "or"], dtype=np.intp
        )
        self.and_pos = self._positions(clause_rows, self.and_rules, self.ONE)
        self.or_pos = self._positions(clause_rows, self.or_rules, self.ZERO)
        self.all_and = self.or_rules.size == 0
        self.all_or = self.and_rules.size == 0

    def _outputs(self, system: FuzzySystem, hint: dict[tuple[Any, ...], Any] | None) -> None:
        """Each output's layout, in output order, and whether the one-row path fits."""
        rules = system.rules
        kinds = system.output_kinds
        self.mamdani: list[_MamdaniOut] = [
            _MamdaniOut(system, o, hint) for o in range(self.n_out) if kinds[o] == "mamdani"
        ]
        self.sugeno: list[_SugenoOut] = [
            _SugenoOut(system, o) for o in range(self.n_out) if kinds[o] == "sugeno"
        ]
        self.in_order: list[_MamdaniOut | _SugenoOut] = sorted(
            [*self.mamdani, *self.sugeno], key=lambda ob: ob.o
        )
        if self.mamdani and self.sugeno:
            self.kind = "hybrid"  # FuzzyLite: Mamdani and Takagi-Sugeno outputs, batch path only
        self.small_ok = (
            self.kind == "sugeno" or all(m.mode != "grid" for m in self.mamdani)
        ) and all(f.mf != "function" for f in self.families)
        self.small_ok = self.small_ok and self.kind != "hybrid"
        self.small_ok = self.small_ok and not any(s.tsukamoto or s.formulas for s in self.sugeno)
        # hedges and Octave's Sugeno aggregation run on the batch path only
        self.small_ok = self.small_ok and not any(
            r.antecedent_hedges or r.consequent_hedges for r in rules
        )
        if self.kind == "sugeno" and any(s.groups is not None for s in self.sugeno):
            self.small_ok = False

    def row_fn(self) -> Any:
        """The one-row evaluator, built on first use (see :mod:`pipetrack.fuzzy._scalar`)."""
        if self._row is None:
            from pipetrack.fuzzy._scalar import compile_row

            self._row = compile_row(self)
        return self._row

    def lean_fn(self) -> Any:
        """The one-row evaluator returning only the outputs."""
        if self._lean is None:
            from pipetrack.fuzzy._scalar import compile_row

            self._lean = compile_row(self, lean=True)
        return self._lean

    @staticmethod
    def _positions(clause_rows: list[list[int]], group: IntArray, ident: int) -> list[IntArray]:
        if group.size == 0:
            return []
        width = max(len(clause_rows[r]) for r in group.tolist())
        return [
            np.array(
                [clause_rows[r][p] if p < len(clause_rows[r]) else ident for r in group.tolist()],
                dtype=np.intp,
            )
            for p in range(width)
        ]

    @property
    def system(self) -> FuzzySystem:
        """The system this layout was compiled from (alive while it is used)."""
        system = self._system()
        if system is None:  # pragma: no cover - layouts are reached through their system
            raise FuzzyError("compiled layout used after its fuzzy system was freed")
        return system

    def output_tables(self) -> dict[tuple[Any, ...], Any]:
        """Grids and tables already built, keyed for reuse by a modified copy."""
        return {m.key: m.handover() for m in self.mamdani if m._grid is not None}


def compile_system(system: FuzzySystem, hint: dict[tuple[Any, ...], Any] | None = None) -> Layout:
    """Compile ``system`` for evaluation.

    Parameters
    ----------
    system
        The system.
    hint
        Grids and tables of a system this one was derived from; reused for
        outputs whose variable, rule sets and mode are unchanged.

    Returns
    -------
    Layout
        The compiled layout.
    """
    return Layout(system, hint)


# ---------------------------------------------------------------------------
# batch path: arrays are (feature, sample), so every operation runs on
# contiguous rows of the chunk


def _as_2d(L: Layout, X: npt.ArrayLike) -> FloatArray:
    try:
        A = np.asarray(X, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FuzzyError(
            f"fuzzy system {L.system.name!r}: inputs are not numeric; expected an array of "
            f"shape (n, {L.n_in})"
        ) from exc
    if A.ndim == 1:
        A = A.reshape(1, -1)
    if A.ndim != 2 or A.shape[1] != L.n_in:
        raise FuzzyError(
            f"fuzzy system {L.system.name!r}: inputs have shape {np.shape(X)}; expected "
            f"({L.n_in},) or (n, {L.n_in}) with columns {', '.join(L.system.input_names)}"
        )
    return A


def _prepare(L: Layout, XT: FloatArray, row0: int) -> tuple[FloatArray, BoolArray | None]:
    """Apply the NaN and range policies to a (n_in, n) chunk."""
    total = float(XT.sum())
    nan: BoolArray | None = None
    if total != total:
        isn = np.isnan(XT)
        if isn.any():
            if L.nan_policy == "error":
                c, r = np.argwhere(isn)[0]
                raise FuzzyError(
                    f"fuzzy system {L.system.name!r}: input {L.system.input_names[c]!r} is NaN "
                    f"in row {row0 + r}; expected a number (or nan_policy='ignore')"
                )
            nan = isn
    if L.range_policy == "error":
        out = (L.lo_col > XT) | (L.hi_col < XT)
        if out.any():
            c, r = np.argwhere(out)[0]
            raise FuzzyError(
                f"fuzzy system {L.system.name!r}: input {L.system.input_names[c]!r} = "
                f"{XT[c, r]:g} in row {row0 + r} is outside its range "
                f"[{L.lo[c]:g}, {L.hi[c]:g}]; expected a value in range (or range_policy='clip')"
            )
    if not L.clips:  # the raw value, as MATLAB and FuzzyLite evaluate it
        return XT.copy(), nan
    XC = np.maximum(XT, L.clip_lo_col)
    np.minimum(XC, L.clip_hi_col, out=XC)
    return XC, nan


def _memberships(L: Layout, XC: FloatArray) -> FloatArray:
    n = XC.shape[1]
    M = np.empty((L.n_rows, n))
    for f in L.families:
        x = XC.take(f.cols, axis=0)
        out = M[f.rows]
        if f.fast == "gauss":
            c, inv = f.params
            x -= c
            # far out in the tail (x - c) / sigma overflows: its square is inf and
            # exp(-inf) = 0 is the exact membership, so the overflow is no error
            with np.errstate(over="ignore"):
                x *= inv
                x *= x
            x *= -0.5
            np.exp(x, out=out)
        elif f.fast == "pi":
            a, inv1, d, inv2 = f.params
            t2 = d - x
            x -= a
            with np.errstate(over="ignore"):  # +-inf is clipped into [0, 1] below
                t2 *= inv2
                x *= inv1
            np.minimum(x, t2, out=x)
            np.maximum(x, 0.0, out=x)
            np.minimum(x, 1.0, out=x)
            np.subtract(1.0, x, out=t2)
            np.minimum(x, t2, out=t2)
            t2 *= t2
            t2 *= 2.0
            np.subtract(1.0, t2, out=out)
            np.copyto(out, t2, where=x <= 0.5)
        else:
            with np.errstate(over="ignore", invalid="ignore"):
                out[...] = f.fn(x, *f.params)
    if L.neg_src.size:
        np.subtract(1.0, M.take(L.neg_src, axis=0), out=M[L.neg_rows])
    for src, h, neg, dst in L.hedge_rows:
        v = apply_hedge(M[src], h)  # Octave's mu ** h, or FuzzyLite's hedge words
        M[dst] = 1.0 - v if neg else v
    M[L.ONE] = 1.0
    M[L.ZERO] = 0.0
    return M


def _combine(M: FloatArray, positions: list[IntArray], method: str) -> FloatArray:
    acc = M.take(positions[0], axis=0)
    for rows in positions[1:]:
        v = M.take(rows, axis=0)
        if method == "min":
            np.minimum(acc, v, out=acc)
        elif method == "max":
            np.maximum(acc, v, out=acc)
        elif method == "prod":
            acc *= v
        elif method == "probor":
            v -= acc * v
            acc += v
        else:  # the other norms (pipetrack.fuzzy.norms), folded left
            acc = VECTOR_NORMS[method](acc, v)
    return acc


def _firing(L: Layout, M: FloatArray, nan: BoolArray | None) -> FloatArray:
    """Firing strengths, shape (n_rules, n), weights applied."""
    if L.R == 0:  # no rules: nothing fires, every output takes its no-fire value
        return np.zeros((0, M.shape[1]))
    if nan is not None:
        isn = np.isnan(M)
        M_and = np.where(isn, 1.0, M)
        M_or = np.where(isn, 0.0, M)
    else:
        M_and = M_or = M
    if L.all_and:
        F = _combine(M_and, L.and_pos, L.and_method)
    elif L.all_or:
        F = _combine(M_or, L.or_pos, L.or_method)
    else:
        F = np.empty((L.R, M.shape[1]))
        F[L.and_rules] = _combine(M_and, L.and_pos, L.and_method)
        F[L.or_rules] = _combine(M_or, L.or_pos, L.or_method)
    if nan is not None:
        valid = (L.uses @ (~nan).astype(np.float64)) > 0
        F = np.where(valid, F, 0.0)
    if not L.unit_weights:
        F *= L.weights_col
    return F


def _mamdani_output(m: _MamdaniOut, F: FloatArray) -> tuple[FloatArray, BoolArray]:
    n = F.shape[1]
    if m.rules.size == 0:
        return np.full(n, m.default), np.zeros(n, dtype=bool)
    if m.mode == "grid":
        return _grid_output(m, F.take(m.rules, axis=0))
    tabs = m.tables()
    if m.mode == "union":
        W = F.take(m.first_rule_of_set, axis=0)
        for s, r in m.more_rules_of_set:
            np.maximum(W[s], F[r], out=W[s])
        area, moment = _union(W, m.K, tabs)
    elif m.mode == "sum_min":
        Wr = F.take(m.rules, axis=0)
        t = np.broadcast_to(m.set_of_rule[:, None], Wr.shape).astype(np.int64)
        Fq, Gq = tabs.fast(Wr, t)
        area = Fq.sum(axis=0)
        moment = Gq.sum(axis=0)
    else:  # sum_prod
        Wr = F.take(m.rules, axis=0)
        assert tabs.singles_area is not None
        assert tabs.singles_moment is not None
        area = tabs.singles_area[m.set_of_rule] @ Wr
        moment = tabs.singles_moment[m.set_of_rule] @ Wr
    ok = area > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        crisp = moment / area
    np.maximum(crisp, m.lo, out=crisp)
    np.minimum(crisp, m.hi, out=crisp)
    crisp[~ok] = m.default
    return crisp, ok


# sorting networks (comparator pairs) for K <= MAX_UNION_TERMS levels
_NETWORKS: dict[int, list[tuple[int, int]]] = {
    2: [(0, 1)],
    3: [(0, 1), (1, 2), (0, 1)],
    4: [(0, 1), (2, 3), (0, 2), (1, 3), (1, 2)],
    5: [(0, 1), (3, 4), (2, 4), (2, 3), (0, 3), (0, 2), (1, 4), (1, 3), (1, 2)],
    6: [(1, 2), (4, 5), (0, 2), (3, 5), (0, 1), (3, 4), (2, 5), (0, 3), (1, 4), (2, 4),
        (1, 3), (2, 3)],
}  # fmt: skip


def _union(W: FloatArray, K: int, tabs: _Tables) -> tuple[FloatArray, FloatArray]:
    """Area and moment of ``max_k min(w_k, g_k)`` for (K, n) levels ``W``."""
    n = W.shape[1]
    if K == 1:
        Fq, Gq = tabs.fast(W, np.zeros(W.shape, dtype=np.int64))
        return Fq[0], Gq[0]
    # which table each step uses depends on the order of the levels: a code
    # with one bit per pair (ties broken by index, as on the small-batch path)
    code = np.zeros(n, dtype=np.int64)
    for p, (i, k) in enumerate(tabs.pairs):
        code |= (W[i] >= W[k]).astype(np.int64) << p
    ts = np.empty((K, n), dtype=np.int64)
    for j in range(K):
        ts[j] = tabs.code_tables[j].take(code)
    # the levels themselves, sorted in descending order by a sorting network
    ws = W.copy()
    tmp = np.empty(n)
    for i, k in _NETWORKS[K]:
        np.minimum(ws[i], ws[k], out=tmp)
        np.maximum(ws[i], ws[k], out=ws[i])
        ws[k] = tmp
    Fq, Gq = tabs.fast(ws, ts)
    return Fq.sum(axis=0), Gq.sum(axis=0)


def _implied(m: _MamdaniOut, Wr: FloatArray) -> FloatArray:
    """Each rule's implied set on the grid: shape (n, n_rules_of_output, m) for (R_o, n) ``Wr``."""
    _, S, _ = m.grid()
    shapes = S[m.set_of_rule]  # (R_o, m)
    levels = Wr.T[:, :, None]
    if m.imp == "min":
        return np.minimum(levels, shapes[None, :, :])
    if m.imp == "prod":
        return levels * shapes[None, :, :]
    return np.asarray(
        VECTOR_NORMS[m.imp](
            np.broadcast_to(levels, (*levels.shape[:2], shapes.shape[1])),
            np.broadcast_to(shapes[None, :, :], (levels.shape[0], *shapes.shape)),
        ),
        dtype=np.float64,
    )


def _aggregate(m: _MamdaniOut, implied: FloatArray) -> FloatArray:
    if m.agg == "max":
        return np.asarray(implied.max(axis=1), dtype=np.float64)
    if m.agg == "sum":
        return np.asarray(implied.sum(axis=1), dtype=np.float64)
    if m.agg == "probor":
        return np.asarray(1.0 - np.prod(1.0 - implied, axis=1), dtype=np.float64)
    fold = VECTOR_NORMS[m.agg]
    acc = np.zeros((implied.shape[0], implied.shape[2]))
    for r in range(implied.shape[1]):
        acc = fold(acc, implied[:, r, :])
    return np.asarray(acc, dtype=np.float64)


def _grid_output(m: _MamdaniOut, Wr: FloatArray) -> tuple[FloatArray, BoolArray]:
    y, _, wts = m.grid()
    n = Wr.shape[1]
    step = max(1, _GRID_BUDGET // max(1, Wr.shape[0] * y.size))
    crisp = np.empty(n)
    area = np.empty(n)
    for s in range(0, n, step):
        agg = _aggregate(m, _implied(m, Wr[:, s : s + step]))
        crisp[s : s + step], area[s : s + step] = grid_defuzzify(agg, y, wts, m.dfz)
    ok = area > 0
    crisp = np.clip(crisp, m.lo, m.hi)
    crisp[~ok] = m.default
    return crisp, ok


def _sugeno_output(
    s: _SugenoOut, F: FloatArray, XC: FloatArray, nan: BoolArray | None, done: FloatArray
) -> tuple[FloatArray, BoolArray]:
    n = F.shape[1]
    if s.rules.size == 0:
        return np.full(n, s.default), np.zeros(n, dtype=bool)
    w = F.take(s.rules, axis=0)
    if s.inv_hedge is not None:
        w = np.power(w, s.inv_hedge)
    for pos, words in s.word_hedges:
        w[pos] = apply_hedge(w[pos], words)
    if s.groups is not None:
        return _grouped_sugeno(s, w, XC, nan, done)
    if s.linear:
        if nan is not None:
            z = s.C @ np.where(nan, 0.0, XC) + s.c0_col
            hit = (s.uses @ nan.astype(np.float64)) > 0
            z = np.where(hit, np.nan, z)
        else:
            z = s.C @ XC + s.c0_col
        wz = np.where(w > 0, w * z, 0.0)
    else:
        wz = w * s.c0_col
    if s.formulas:  # as FuzzyLite's WeightedAverage: w z, also where w = 0 (0 * NaN is NaN)
        env = dict(zip(s.input_names, XC, strict=True))
        env.update((name, done[k]) for name, k in s.output_refs)  # defuzzified before
        for pos, expr, x_is_w in s.formulas:
            if x_is_w:
                env["x"] = w[pos]
            wz[pos] = w[pos] * np.broadcast_to(expr.evaluate(env), w[pos].shape)
    num = wz.sum(axis=0)
    den = w.sum(axis=0)
    ok = den > 0
    if s.wtsum:
        out = num
    else:
        with np.errstate(invalid="ignore", divide="ignore"):
            out = num / den
    out = np.where(ok & ~(s.nan_to_default & np.isnan(out)), out, s.default)
    return out, ok


def _grouped_sugeno(
    s: _SugenoOut, w: FloatArray, XC: FloatArray, nan: BoolArray | None, done: FloatArray
) -> tuple[FloatArray, BoolArray]:
    """A Sugeno output whose rules with the same term are combined first.

    Octave: the weights combined by AggMethod; FuzzyLite's Tsukamoto: summed,
    then ``z`` is the term's inverse at that degree and enters as
    ``w z`` whatever ``w`` is (as ``WeightedAverage.defuzzify``: a degree of
    exactly 0 whose inverse is infinite gives NaN there, as in FuzzyLite).
    """
    assert s.groups is not None
    X0 = np.where(nan, 0.0, XC) if nan is not None else XC
    z = s.C @ X0 + s.c0_col
    if s.formulas:  # an FCL FUNCTION term of the inputs (jFuzzyLogic's COGS with ACCU)
        env = dict(zip(s.input_names, XC, strict=True))
        env.update((name, done[k]) for name, k in s.output_refs)
        for pos, expr, _ in s.formulas:
            z[pos] = np.broadcast_to(expr.evaluate(env), z[pos].shape)
    num = np.zeros(w.shape[1])
    den = np.zeros(w.shape[1])
    for k, g in enumerate(s.groups):
        wg = w[g[0]]
        for pos in g[1:].tolist():
            wg = _combine_pair(wg, w[pos], s.agg)
        if s.tsukamoto:
            t = s.group_terms[k]
            with np.errstate(invalid="ignore", over="ignore"):
                num += wg * tsukamoto(t.mf, t.params, wg)
        else:
            num += np.where(wg > 0, wg * z[g[0]], 0.0)
        den += wg
    ok = den > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        out = num if s.wtsum else num / den
    return np.where(ok & ~(s.nan_to_default & np.isnan(out)), out, s.default), ok


def _combine_pair(a: FloatArray, b: FloatArray, method: str) -> FloatArray:
    if method == "sum":
        return np.asarray(a + b, dtype=np.float64)
    return np.asarray(VECTOR_NORMS[method](a, b), dtype=np.float64)


def _chunk(
    L: Layout, X: FloatArray, row0: int
) -> tuple[FloatArray, BoolArray, FloatArray, BoolArray | None]:
    """Outputs (n_out, n), fired (n_out, n), firing (R, n), NaN mask (n_in, n) or None."""
    XT = np.ascontiguousarray(X.T)
    XC, nan = _prepare(L, XT, row0)
    M = _memberships(L, XC)
    F = _firing(L, M, nan)
    n = X.shape[0]
    out = np.empty((L.n_out, n))
    fired = np.empty((L.n_out, n), dtype=bool)
    for ob in L.in_order:  # in output order: a Function term may read earlier outputs
        if isinstance(ob, _MamdaniOut):
            out[ob.o], fired[ob.o] = _mamdani_output(ob, F)
        else:
            out[ob.o], fired[ob.o] = _sugeno_output(ob, F, XC, nan, out)
    return out, fired, F, nan


# ---------------------------------------------------------------------------
# small-batch path (pure Python, same layout, formulas and tables)


# ---------------------------------------------------------------------------
# public entry points


_EMPTY_B = np.zeros((0, 0), dtype=bool)
_EMPTY_F = np.zeros((0, 0))


def outputs(L: Layout, X: npt.ArrayLike) -> FloatArray:
    """Crisp outputs only (the fast path behind :meth:`FuzzySystem.evaluate`).

    Parameters
    ----------
    L
        The layout.
    X
        Shape (n, n_in) or (n_in,).

    Returns
    -------
    numpy.ndarray
        Shape (n, n_out).
    """
    if (
        type(X) is np.ndarray
        and X.ndim == 1
        and X.dtype == np.float64
        and X.shape[0] == L.n_in
        and L.small_ok
    ):
        r = L.lean_fn()(X.tolist())
        if r is not None:
            return np.array([r])
    A = _as_2d(L, X)
    if A.shape[0] == 1 and L.small_ok:
        r = L.lean_fn()(A[0].tolist())
        if r is not None:
            return np.array([r])
    return evaluate(L, A, full=False).outputs


def evaluate(L: Layout, X: npt.ArrayLike, *, full: bool) -> Evaluation:
    """Evaluate a compiled system on rows of ``X``.

    Parameters
    ----------
    L
        The layout (:func:`compile_system`).
    X
        Shape (n, n_in) or (n_in,).
    full
        Also return firing strengths and flags (otherwise ``firing``,
        ``clipped`` and ``nan_inputs`` are empty).

    Returns
    -------
    Evaluation
        The result.
    """
    A = _as_2d(L, X)
    n = A.shape[0]
    if n <= SMALL_BATCH and L.small_ok:
        row = L.row_fn()
        results = [row(x) for x in A.tolist()]
        if None not in results:  # (the rows are lists: never equal to None)
            done: list[Any] = results
            if L.n_out == 1:  # (flat lists: cheaper for NumPy to read than lists of one)
                out = np.array([r[0][0] for r in done], dtype=np.float64).reshape(n, 1)
                fired = np.array([r[1][0] for r in done], dtype=bool).reshape(n, 1)
            else:
                out = np.array([r[0] for r in done], dtype=np.float64).reshape(n, L.n_out)
                fired = np.array([r[1] for r in done], dtype=bool).reshape(n, L.n_out)
            if not full:
                return Evaluation(out, fired, _EMPTY_F, _EMPTY_B, _EMPTY_B)
            firing = np.array([r[2] for r in done], dtype=np.float64).reshape(n, L.R)
            clipped = (L.lo > A) | (L.hi < A)
            return Evaluation(out, fired, firing, clipped, np.zeros(clipped.shape, dtype=bool))
    out = np.empty((n, L.n_out))
    fired = np.empty((n, L.n_out), dtype=bool)
    firing = np.empty((n, L.R)) if full else _EMPTY_F
    nans = np.zeros((n, L.n_in), dtype=bool) if full else _EMPTY_B
    for s in range(0, n, CHUNK_ROWS):
        o, f, F, nn = _chunk(L, A[s : s + CHUNK_ROWS], s)
        out[s : s + CHUNK_ROWS] = o.T
        fired[s : s + CHUNK_ROWS] = f.T
        if full:
            firing[s : s + CHUNK_ROWS] = F.T
            if nn is not None:
                nans[s : s + CHUNK_ROWS] = nn.T
    if not full:
        return Evaluation(out, fired, _EMPTY_F, _EMPTY_B, _EMPTY_B)
    clipped = (L.lo > A) | (L.hi < A)
    return Evaluation(out, fired, firing, clipped, nans)


def explain(system: FuzzySystem, L: Layout, x: npt.ArrayLike) -> Explanation:
    """Explain one sample (see :meth:`FuzzySystem.explain`).

    Parameters
    ----------
    system
        The system.
    L
        Its layout.
    x
        Shape (n_in,) or (1, n_in).

    Returns
    -------
    Explanation
        The explanation.
    """
    A = _as_2d(L, x)
    if A.shape[0] != 1:
        raise FuzzyError(
            f"fuzzy system {system.name!r}: explain() takes one sample; got {A.shape[0]} rows"
        )
    ev = evaluate(L, A, full=True)
    XC, nan = _prepare(L, np.ascontiguousarray(A.T), 0)
    used = XC[:, 0]
    memberships = tuple(
        np.array([float(t.evaluate(used[i])) for t in v.terms])
        for i, v in enumerate(system.inputs)
    )
    firing = ev.firing[0]
    rule_values = np.full((L.R, L.n_out), np.nan)
    isn = np.zeros(L.n_in, dtype=bool) if nan is None else nan[:, 0]
    per_output: dict[int, tuple[FloatArray, FloatArray, FloatArray]] = {}
    for m in L.mamdani:
        per_output[m.o] = _explain_mamdani(L, m, firing)
    for s in L.sugeno:
        per_output[s.o] = _explain_sugeno(L, s, firing, used, isn, rule_values, ev.outputs[0])
    grids = [per_output[o][0] for o in range(L.n_out)]
    rule_sets = [per_output[o][1] for o in range(L.n_out)]
    aggregated = [per_output[o][2] for o in range(L.n_out)]
    return Explanation(
        inputs=A[0].copy(),
        used_inputs=used.copy(),
        memberships=memberships,
        firing=firing.copy(),
        grids=tuple(grids),
        rule_sets=tuple(rule_sets),
        aggregated=tuple(aggregated),
        rule_values=rule_values,
        outputs=ev.outputs[0].copy(),
        fired=ev.fired[0].copy(),
        system=system,
    )


def _explain_mamdani(
    L: Layout, m: _MamdaniOut, firing: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(grid, each rule's implied set, the aggregated set) of one Mamdani output."""
    y, _, _ = m.grid()
    sets = np.zeros((L.R, y.size))
    if m.rules.size:
        imp = _implied(m, firing[m.rules][:, None])
        sets[m.rules] = imp[0]
        agg = _aggregate(m, imp)[0]
    else:
        agg = np.zeros(y.size)
    return y, sets, agg


def _explain_sugeno(
    L: Layout,
    s: _SugenoOut,
    firing: FloatArray,
    used: FloatArray,
    isn: BoolArray,
    rule_values: FloatArray,
    outputs: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(values, zeros, the weight at each value) of one Sugeno output; fills ``rule_values``."""
    w = firing[s.rules]
    if s.tsukamoto:
        z = np.array(
            [
                tsukamoto(t.mf, t.params, w[i])
                for i, t in enumerate(
                    s.var.terms[L.system.rules[r].consequent[s.o] - 1] for r in s.rules_list
                )
            ]
        ).reshape(-1)
    else:
        z = s.C @ np.where(isn, 0.0, used) + s.c0
        if isn.any():
            z = np.where(s.uses @ isn.astype(np.float64) > 0, np.nan, z)
        env = dict(zip(s.input_names, used, strict=True))
        env.update((name, outputs[k]) for name, k in s.output_refs)
        for pos, expr, x_is_w in s.formulas:
            z[pos] = float(expr.evaluate({**env, "x": w[pos]} if x_is_w else env))
    rule_values[s.rules, s.o] = z
    vals = np.unique(z[(w > 0) & ~np.isnan(z)])
    weight = np.array([w[z == v].sum() for v in vals])
    return vals, np.zeros((L.R, vals.size)), weight

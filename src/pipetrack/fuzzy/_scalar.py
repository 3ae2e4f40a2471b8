"""The small-batch path: one row evaluated in plain Python.

For one sample NumPy's per-call overhead (about a microsecond a call) costs
more than all the arithmetic, so batches of a few rows go through plain
Python: the same membership formulas, rule operators and exact clip-level
tables as the batch path. :func:`compile_row` turns a layout into flat lists
of numbers and indices (a *plan*) once per system, and one fixed function
walks them; no source text is generated and nothing is ``exec``-uted, so no
value or name from a system file can reach the interpreter. The tests check
that this path and the batch path agree, and that it gives the bits the
generated-source evaluator it replaced gave (issue 20).

Why it exists at all: the batch path alone made ``run_mission`` over the
``small`` suite about 11 % slower and a short ``pipetrack tune`` 5-9 %, at
issue 20's 10 % line for keeping a second path, and it would cost one sample
about 500 us (90 x scikit-fuzzy, where ``make bench`` asks 250 x) and
``SteeringController.decide`` 0.49 ms instead of 0.28; see ``docs/fuzzy.md``.
"""

from __future__ import annotations

import bisect
import math
from array import array
from collections.abc import Callable
from operator import itemgetter
from typing import TYPE_CHECKING, Any

import numpy as np

from pipetrack.fuzzy import membership
from pipetrack.fuzzy.defuzzify import _TINY, ClipTable
from pipetrack.fuzzy.norms import SCALAR_NORMS

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.fuzzy.inference import Layout, _MamdaniOut

__all__ = ["compile_row"]


class ScalarTables:
    """The tables of one Mamdani output, for pure Python.

    Per table: its breakpoints as a list (``bisect`` on a list of floats is
    the fastest search from Python) and the offset of its rows in one flat
    ``array.array`` of coefficients. The interval found (the last breakpoint
    at or below the level) and the polynomial are the batch path's. Built
    once per set of tables, shared by every system derived from the same
    output.
    """

    def __init__(self, tables: list[ClipTable]) -> None:
        self.b: list[list[float]] = [t.b.tolist() for t in tables]
        offsets = np.cumsum([0] + [t.b.size for t in tables])
        self.base: list[int] = offsets[:-1].tolist()
        self.coef = array("d", np.concatenate([t.coef for t in tables]).tobytes())

    def lookup(self, w: float, t: int) -> tuple[float, float]:
        """``F`` and ``G`` of table ``t`` at level ``w`` in [0, 1]."""
        if w < _TINY:
            w = 0.0
        b = self.b[t]
        j = _bisect(b, w) - 1
        c = self.coef
        q = 7 * (self.base[t] + j)
        u = w - b[j]
        return (
            c[q] + u * (c[q + 1] + u * c[q + 2]),
            c[q + 3] + u * (c[q + 4] + u * (c[q + 5] + u * c[q + 6])),
        )


_bisect = bisect.bisect_right
_exp = math.exp


def scalar_tables(m: _MamdaniOut) -> ScalarTables:
    """The :class:`ScalarTables` of an output, cached with its tables."""
    tabs = m.tables()
    st: ScalarTables | None = tabs.scalar
    if st is None:
        st = ScalarTables(tabs.tables)
        tabs.scalar = st
    return st


# how a rule combines its clauses (the batch path's operators, in the same order)
_MIN2, _MAX2, _GET, _PROD, _PROBOR, _FOLD = range(6)


def _rule_op(method: str, n: int, *, connective: str) -> int:
    """The operator code of a rule with ``n`` clauses combined by ``method``."""
    if n == 2 and method in ("min", "max") and (connective == "and" or method == "max"):
        return _MIN2 if method == "min" else _MAX2  # ``a if a < b else b``
    if n == 1 or method == "max" or (connective == "and" and method == "min"):
        return _GET  # one clause, or min() / max() of several
    if connective == "and" and method == "prod":
        return _PROD
    if connective == "or" and method == "probor":
        return _PROBOR
    return _FOLD  # the other norms, folded left as on the batch path


class _Rules:
    """The rules of a layout grouped by operator: ``fire(M)`` gives the firing strengths."""

    def __init__(self, L: Layout) -> None:
        mins: list[tuple[int, int, float]] = []  # (i, j, weight): ``a if a < b else b``
        maxs: list[tuple[int, int, float]] = []
        gets: list[tuple[Any, Any, float]] = []  # (getter, min / max / None, weight)
        folds: list[tuple[tuple[int, ...], int, Any, float]] = []
        order: list[list[int]] = [[], [], [], []]
        for r, rule in enumerate(L.system.rules):
            method = L.and_method if rule.connective == "and" else L.or_method
            idx = tuple(L.clause_rows[r])
            op = _rule_op(method, len(idx), connective=rule.connective)
            w = float(rule.weight)  # f * 1.0 is f, bit for bit
            if op == _MIN2:
                mins.append((idx[0], idx[1], w))
                order[0].append(r)
            elif op == _MAX2:
                maxs.append((idx[0], idx[1], w))
                order[1].append(r)
            elif op == _GET:
                reduce = None if len(idx) == 1 else (min if method == "min" else max)
                gets.append((itemgetter(*idx), reduce, w))
                order[2].append(r)
            else:
                folds.append((idx, op, SCALAR_NORMS.get(method), w))
                order[3].append(r)
        self.mins, self.maxs, self.gets, self.folds = mins, maxs, gets, folds
        # the strengths come out grouped by operator; back to rule order (or none needed)
        where = [r for group in order for r in group]
        inverse = [where.index(r) for r in range(L.R)]
        self.reorder: Any = None if inverse == list(range(L.R)) else itemgetter(*inverse)
        if L.R == 1 and self.reorder is not None:  # pragma: no cover - one rule is in order
            self.reorder = None

    def fire_fn(self) -> Callable[[list[float]], Any]:
        """:meth:`fire`, or the shorter :meth:`fire_mins` when every rule is a 2-clause min."""
        if self.maxs or self.gets or self.folds or self.reorder is not None:
            return self.fire
        return self.fire_mins

    def fire_mins(self, M: list[float]) -> list[float]:
        """:meth:`fire` when every rule is ``min`` of two clauses (the same floats)."""
        return [(a if (a := M[i]) < (b := M[j]) else b) * w for i, j, w in self.mins]

    def fire(self, M: list[float]) -> Any:
        """Firing strength of every rule (weights applied) from the membership list ``M``."""
        F = [(a if (a := M[i]) < (b := M[j]) else b) * w for i, j, w in self.mins]
        if self.maxs:
            F += [(a if (a := M[i]) > (b := M[j]) else b) * w for i, j, w in self.maxs]
        if self.gets:
            F += [(get(M) if red is None else red(get(M))) * w for get, red, w in self.gets]
        for idx, op, norm, w in self.folds:
            f = M[idx[0]]
            for k in idx[1:]:
                v = M[k]
                if op == _PROD:
                    f = f * v
                elif op == _PROBOR:
                    f = f + v - f * v
                else:
                    f = norm(f, v)
            F.append(f * w)
        return F if self.reorder is None else list(self.reorder(F))


def _union_fn(m: _MamdaniOut) -> Callable[[list[float]], tuple[float, bool]]:
    """Centroid of ``max_k min(w_k, g_k)`` (min implication, max aggregation)."""
    tabs = m.tables()
    st = scalar_tables(m)
    coef = st.coef
    steps = [
        [(k, st.b[t], 7 * st.base[t]) for k, t in zip(order, tables, strict=True)]
        for order, tables in zip(tabs.orders_list, tabs.code_tables_list, strict=True)
    ]
    # each set's level: the max of its rules' strengths (a one-rule set reads its
    # rule twice). max() keeps the first of equal values where the generated code
    # kept the second; they differ only as -0.0 and 0.0, which the look-up reads as 0
    getters = [
        itemgetter(*[m.rules_list[p] for p in ps] * (2 if len(ps) == 1 else 1))
        for ps in m.rules_by_set
    ]
    pairs = [(i, k, 1 << p) for p, (i, k) in enumerate(tabs.pairs)]
    lo, hi, default = float(m.lo), float(m.hi), float(m.default)
    tiny = _TINY
    # the 7 coefficients of each interval met so far, as a tuple (cheaper to read than
    # 7 look-ups in the flat array; filled as they are met, so only those use memory)
    polys: dict[int, tuple[float, ...]] = {}

    def union(F: list[float]) -> tuple[float, bool]:
        W = [max(get(F)) for get in getters]
        code = 0
        for i, k, bit in pairs:
            if W[i] >= W[k]:
                code |= bit
        area = 0.0
        moment = 0.0
        for k, b, base in steps[code]:
            w = W[k]
            if w < tiny:
                w = 0.0
            j = _bisect(b, w) - 1
            q = base + 7 * j
            poly = polys.get(q)
            if poly is None:
                poly = polys[q] = tuple(coef[q : q + 7])
            u = w - b[j]
            area += poly[0] + u * (poly[1] + u * poly[2])
            moment += poly[3] + u * (poly[4] + u * (poly[5] + u * poly[6]))
        if area > 0.0:
            c = moment / area
            return (lo if c < lo else (hi if c > hi else c)), True
        return default, False

    return union


def _sum_min_fn(m: _MamdaniOut) -> Callable[[list[float]], tuple[float, bool]]:
    """Centroid of ``sum_r min(W[r], g_k(r))`` (min implication, sum aggregation)."""
    lookup = scalar_tables(m).lookup
    pairs = list(zip(m.rules_list, m.set_of_rule_list, strict=True))
    lo, hi, default = m.lo, m.hi, m.default

    def total(F: list[float]) -> tuple[float, bool]:
        area = 0.0
        moment = 0.0
        for r, t in pairs:
            fa, ga = lookup(F[r], t)
            area += fa
            moment += ga
        if area > 0.0:
            c = moment / area
            return (lo if c < lo else (hi if c > hi else c)), True
        return default, False

    return total


def _sum_prod_fn(m: _MamdaniOut) -> Callable[[list[float]], tuple[float, bool]]:
    """Centroid of ``sum_r W[r] g_k(r)`` (product implication, sum aggregation)."""
    tabs = m.tables()
    assert tabs.singles_area is not None
    assert tabs.singles_moment is not None
    terms = [
        (r, float(tabs.singles_area[s]), float(tabs.singles_moment[s]))
        for r, s in zip(m.rules_list, m.set_of_rule_list, strict=True)
    ]
    first, rest = terms[0], terms[1:]
    lo, hi, default = float(m.lo), float(m.hi), float(m.default)

    def total(F: list[float]) -> tuple[float, bool]:
        r, sa, sg = first
        a = F[r] * sa
        g = F[r] * sg
        for r, sa, sg in rest:
            f = F[r]
            a = a + f * sa
            g = g + f * sg
        if a > 0.0:
            c = g / a
            return (lo if c < lo else (hi if c > hi else c)), True
        return default, False

    return total


def _constant_fn(default: float) -> Callable[[list[float]], tuple[float, bool]]:
    """An output no rule concludes: its no-fire value."""

    def none_fired(F: list[float]) -> tuple[float, bool]:
        return default, False

    return none_fired


def _output_fns(L: Layout) -> list[Callable[..., tuple[float, bool]]]:
    """One function per output: ``fn(F)`` (Mamdani) or ``fn(F, x)`` (Sugeno)."""
    fns: list[Callable[..., tuple[float, bool]]] = []
    for m in L.mamdani:
        if m.rules.size == 0:
            fns.append(_constant_fn(float(m.default)))
        elif m.mode == "union":
            fns.append(_union_fn(m))
        elif m.mode == "sum_min":
            fns.append(_sum_min_fn(m))
        else:  # sum_prod
            fns.append(_sum_prod_fn(m))
    for s in L.sugeno:
        fns.append(_sugeno_fn(s))
    return fns


def _sugeno_fn(s: Any) -> Callable[[list[float], list[float]], tuple[float, bool]]:
    """Weighted average (or sum) of the rules' linear consequents."""
    rules = [
        (r, float(s.c0_list[i]), [(j, float(c)) for j, c in enumerate(s.C_list[i]) if c != 0.0])
        for i, r in enumerate(s.rules_list)
    ]
    wtsum, default = s.wtsum, float(s.default)

    def average(F: list[float], x: list[float]) -> tuple[float, bool]:
        num = 0.0
        den = 0.0
        for r, c0, linear in rules:
            f = F[r]
            if f > 0.0:
                z = c0
                for j, c in linear:
                    z = z + c * x[j]
                num += f * z
                den += f
        if den > 0.0:
            return (num if wtsum else num / den), True
        return default, False

    return average


def _pi(v: float, a: float, inv1: float, d: float, inv2: float) -> float:
    """The pi-shaped kernel of the batch path (``_memberships``), for one value."""
    t = (v - a) * inv1
    u = (d - v) * inv2
    if u < t:
        t = u
    if t <= 0.0:
        return 0.0
    if t >= 1.0:
        return 1.0
    if t <= 0.5:
        return 2.0 * t * t
    u = 1.0 - t
    return 1.0 - 2.0 * u * u


def _memberships_plan(L: Layout) -> list[tuple[str, list[Any]]]:
    """Per family, in row order: its kind and (input, constants...) of each term."""
    plan: list[tuple[str, list[Any]]] = []
    for f in L.families:
        cols = f.cols.tolist()
        if f.fast == "gauss":
            kind = "gauss"
            items = [(col, *(float(p[g, 0]) for p in f.params)) for g, col in enumerate(cols)]
        elif f.fast == "pi":
            kind = "pi"
            items = [(col, *(float(p[g, 0]) for p in f.params)) for g, col in enumerate(cols)]
        else:
            kind = "other"
            fn = membership.SCALAR[f.mf]
            items = [(fn, col, tuple(float(v) for v in f.raw[g])) for g, col in enumerate(cols)]
        plan.append((kind, items))
    return plan


def _row_bounds(
    L: Layout,
) -> tuple[bool, list[tuple[int, float, float]], list[tuple[float, float]] | None]:
    """``(strict, checks, clip)`` of the one-row path's range handling.

    ``strict``: out-of-range rows go to the batch path (``range_policy="error"``);
    ``checks``: the bounds to check, ``(input, lo, hi)``; ``clip``: every input's
    clipping bounds (+-inf where it is not clipped), None when none is clipped.
    """
    strict = L.range_policy == "error"
    checks = [
        (i, float(lo), float(hi))
        for i, ((lo, hi), clip) in enumerate(zip(L.bounds, L.clip_bounds, strict=True))
        if strict or clip is not None
    ]
    if not checks or strict:
        return strict, checks, None
    los = [-math.inf] * L.n_in
    his = [math.inf] * L.n_in
    for i, lo, hi in checks:
        los[i], his[i] = lo, hi
    return strict, checks, list(zip(los, his, strict=True))


def compile_row(L: Layout, *, lean: bool = False) -> Any:
    """The one-row evaluator of a layout.

    Parameters
    ----------
    L
        The compiled layout (no grid-mode outputs: ``L.small_ok``).
    lean
        Return only the outputs (for :meth:`FuzzySystem.evaluate`).

    Returns
    -------
    callable
        ``row(x)`` for a list of ``n_in`` floats: ``(outputs, fired, firing)``
        as lists (``lean=True``: the outputs list only), or ``None`` when the
        row needs the batch path (a NaN input, or an out-of-range input under
        ``range_policy="error"``, whose messages the batch path produces).
    """
    strict, checks, clip = _row_bounds(L)
    families = _memberships_plan(L)
    if [f.rows.start for f in L.families] != list(
        np.cumsum([0] + [len(f.cols) for f in L.families])[:-1]
    ) or L.neg_rows.start != sum(len(f.cols) for f in L.families):  # pragma: no cover
        raise AssertionError("membership rows out of family order")
    negs = itemgetter(*L.neg_src.tolist()) if L.neg_src.size else None
    one_neg = L.neg_src.size == 1
    fire = _Rules(L).fire_fn()
    outs = _output_fns(L)
    sugeno = L.kind == "sugeno"
    out0 = outs[0] if len(outs) == 1 and not sugeno else None

    def row(x: list[float]) -> Any:
        s = sum(x)
        if s != s:
            return None
        if strict:
            for i, lo, hi in checks:
                v = x[i]
                if v < lo or v > hi:
                    return None
        elif clip is not None:
            # (zip without strict=: both hold n_in values, and the check costs a fifth of this)
            x = [lo if v < lo else (hi if v > hi else v) for v, (lo, hi) in zip(x, clip)]  # noqa: B905
        # memberships, in the batch layout's row order: families, negations, 1, 0
        M: list[float] = []
        for kind, items in families:
            if kind == "gauss":
                M += [_exp(-0.5 * (t := (x[col] - c) * inv) * t) for col, c, inv in items]
            elif kind == "pi":
                M += [_pi(x[col], a, i1, d, i2) for col, a, i1, d, i2 in items]
            else:
                M += [fn(x[col], *args) for fn, col, args in items]
        if negs is not None:
            M += [1.0 - negs(M)] if one_neg else [1.0 - v for v in negs(M)]
        M.append(1.0)
        M.append(0.0)
        F = fire(M)
        if out0 is not None:
            o, ok = out0(F)
            return [o] if lean else ([o], [ok], F)
        done = [fn(F, x) for fn in outs] if sugeno else [fn(F) for fn in outs]
        if lean:
            return [o for o, _ in done]
        return [o for o, _ in done], [ok for _, ok in done], F

    return row

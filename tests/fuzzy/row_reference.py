"""The generated-source one-row evaluator that issue 20 replaced, kept verbatim as a reference.

A verbatim copy of ``src/pipetrack/fuzzy/_scalar.py`` at commit 97ad92b
(before issue 20, point 6): it generated the evaluator of each system as
Python source text and ran it with ``exec``. The library no longer does;
``tests/fuzzy/test_fuzzy_row_path.py`` checks that the plan-walking
evaluator that replaced it gives the same bits. Its original docstring
follows.

The small-batch path: one row evaluated in straight-line Python.

For one sample NumPy's per-call overhead (about a microsecond a call) costs
more than all the arithmetic, so batches of a few rows go through a plain
Python function specialised for the system: the same membership formulas,
rule operators and exact clip-level tables as the batch path, with every
constant in place. The function is generated as source text and compiled once
per system (lazily, on first use), the way :mod:`dataclasses` builds its
methods.

The generated text holds the system's *structure* only: fixed identifiers and
integer indices. Every number (ranges, parameters, weights, defaults) is
passed in as a default argument, so no value, name or other text from a
system file ever reaches the source, and systems of the same structure (a
tuner's candidates) share one compiled code object. The tests check that this
path and the batch path agree.
"""

from __future__ import annotations

import bisect
import math
from array import array
from collections.abc import Callable
from types import CodeType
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


def scalar_tables(m: _MamdaniOut) -> ScalarTables:
    """The :class:`ScalarTables` of an output, cached with its tables."""
    tabs = m.tables()
    st: ScalarTables | None = tabs.scalar
    if st is None:
        st = ScalarTables(tabs.tables)
        tabs.scalar = st
    return st


def _union_src(
    m: _MamdaniOut, o: int, ns: dict[str, Any], const: Callable[[float], str]
) -> list[str]:
    """Source computing the min/max/centroid of output ``o``: levels, sort code, look-ups."""
    tabs = m.tables()
    st = scalar_tables(m)
    ns[f"_c{o}"] = st.coef
    ns[f"_steps{o}"] = [
        [(k, st.b[t], 7 * st.base[t]) for k, t in zip(order, tables, strict=True)]
        for order, tables in zip(tabs.orders_list, tabs.code_tables_list, strict=True)
    ]
    ns["_bisect"] = _bisect
    ns["_tiny"] = _TINY
    src = []
    for s_, members in enumerate(m.rules_by_set):
        src.append(f"    w{s_} = {_join('max', [f'f{m.rules_list[p]}' for p in members])}")
    src.append(f"    W = ({', '.join(f'w{k}' for k in range(m.K))},)")
    bits = [f"((w{i} >= w{k}) << {p})" for p, (i, k) in enumerate(tabs.pairs)]
    src.append(f"    code = {' | '.join(bits) if bits else '0'}")
    c = f"_c{o}"
    lo, hi, default = const(m.lo), const(m.hi), const(m.default)
    src += [
        "    area = 0.0",
        "    moment = 0.0",
        f"    for k, b, base in _steps{o}[code]:",
        "        w = W[k]",
        "        if w < _tiny:",
        "            w = 0.0",
        "        j = _bisect(b, w) - 1",
        "        q = base + 7 * j",
        "        u = w - b[j]",
        f"        area += {c}[q] + u * ({c}[q + 1] + u * {c}[q + 2])",
        f"        moment += {c}[q + 3] + u * ({c}[q + 4] + u * ({c}[q + 5] + u * {c}[q + 6]))",
        "    if area > 0.0:",
        "        c = moment / area",
        f"        o{o} = {lo} if c < {lo} else ({hi} if c > {hi} else c)",
        f"        ok{o} = True",
        "    else:",
        f"        o{o} = {default}",
        f"        ok{o} = False",
    ]
    return src


def _sum_fn(m: _MamdaniOut) -> Callable[[list[float]], tuple[float, bool]]:
    """Centroid of ``sum_r min(W[r], g_k(r))`` (min implication, sum aggregation)."""
    lookup = scalar_tables(m).lookup
    sets = list(m.set_of_rule_list)
    lo, hi, default = m.lo, m.hi, m.default

    def total(W: list[float]) -> tuple[float, bool]:
        area = 0.0
        moment = 0.0
        for w, t in zip(W, sets, strict=True):
            fa, ga = lookup(w, t)
            area += fa
            moment += ga
        if area > 0.0:
            c = moment / area
            return (lo if c < lo else (hi if c > hi else c)), True
        return default, False

    return total


def _join(op: str, names: list[str]) -> str:
    if len(names) == 1:
        return names[0]
    if op == "min":
        if len(names) == 2:
            a, b = names
            return f"({a} if {a} < {b} else {b})"
        return f"min({', '.join(names)})"
    if op == "max":
        if len(names) == 2:
            a, b = names
            return f"({a} if {a} > {b} else {b})"
        return f"max({', '.join(names)})"
    if op == "prod":
        return " * ".join(names)
    # the other T-norms (pipetrack.fuzzy.norms), folded left as on the batch path
    expr = names[0]
    for nm in names[1:]:
        expr = f"_and({expr}, {nm})"
    return expr


def compile_row(L: Layout, *, lean: bool = False) -> Any:
    """Generate and compile the one-row evaluator of a layout.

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
    ns: dict[str, Any] = {}
    consts: list[float] = []

    def _f(v: float) -> str:
        consts.append(float(v))
        return f"k{len(consts) - 1}"

    n = L.n_in
    xs = [f"x{i}" for i in range(n)]
    src = ["def row(x):"]
    src.append(f"    {', '.join(xs)}{',' if n == 1 else ''} = x")
    src.append(f"    s = {' + '.join(xs)}")
    src.append("    if s != s:")
    src.append("        return None")
    for i, ((lo, hi), clip) in enumerate(zip(L.bounds, L.clip_bounds, strict=True)):
        if L.range_policy == "error":
            src.append(f"    if x{i} < {_f(lo)} or x{i} > {_f(hi)}:")
            src.append("        return None")
        elif clip is not None:
            src.append(f"    if x{i} < {_f(lo)}:")
            src.append(f"        x{i} = {_f(lo)}")
            src.append(f"    elif x{i} > {_f(hi)}:")
            src.append(f"        x{i} = {_f(hi)}")
    # memberships, in the batch layout's row order
    for f in L.families:
        start = f.rows.start
        for g, col in enumerate(f.cols.tolist()):
            r = start + g
            x = f"x{col}"
            if f.fast == "gauss":
                c, inv = (float(p[g, 0]) for p in f.params)
                src.append(f"    t = ({x} - {_f(c)}) * {_f(inv)}")
                src.append(f"    m{r} = _exp(-0.5 * t * t)")
            elif f.fast == "pi":
                a, inv1, d, inv2 = (float(p[g, 0]) for p in f.params)
                src.append(f"    t = ({x} - {_f(a)}) * {_f(inv1)}")
                src.append(f"    u = ({_f(d)} - {x}) * {_f(inv2)}")
                src.append("    if u < t:")
                src.append("        t = u")
                src.append("    if t <= 0.0:")
                src.append(f"        m{r} = 0.0")
                src.append("    elif t >= 1.0:")
                src.append(f"        m{r} = 1.0")
                src.append("    elif t <= 0.5:")
                src.append(f"        m{r} = 2.0 * t * t")
                src.append("    else:")
                src.append("        u = 1.0 - t")
                src.append(f"        m{r} = 1.0 - 2.0 * u * u")
            else:
                ns[f"_mf{r}"] = membership.SCALAR[f.mf]
                args = ", ".join(_f(v) for v in f.raw[g])
                src.append(f"    m{r} = _mf{r}({x}, {args})")
    for src_row, dst in zip(
        L.neg_src.tolist(), range(L.neg_rows.start, L.neg_rows.stop), strict=True
    ):
        src.append(f"    m{dst} = 1.0 - m{src_row}")
    src.append(f"    m{L.ONE} = 1.0")
    src.append(f"    m{L.ZERO} = 0.0")
    # rules
    rules = L.system.rules
    for r, rule in enumerate(rules):
        names = [f"m{k}" for k in L.clause_rows[r]]
        if rule.connective == "and":
            expr = _join(L.and_method, names)
            src.append(f"    f{r} = {expr}")
        elif L.or_method == "max":
            src.append(f"    f{r} = {_join('max', names)}")
        elif L.or_method == "probor":  # folded left as on the batch path
            src.append(f"    f{r} = {names[0]}")
            for nm in names[1:]:
                src.append(f"    f{r} = f{r} + {nm} - f{r} * {nm}")
        else:  # the other S-norms, folded left
            src.append(f"    f{r} = {names[0]}")
            for nm in names[1:]:
                src.append(f"    f{r} = _or(f{r}, {nm})")
        if rule.weight != 1.0:
            src.append(f"    f{r} *= {_f(rule.weight)}")
    # outputs
    outs: list[str] = []
    oks: list[str] = []
    if L.kind == "mamdani":
        for o, m in enumerate(L.mamdani):
            outs.append(f"o{o}")
            oks.append(f"ok{o}")
            if m.rules.size == 0:
                src.append(f"    o{o}, ok{o} = {_f(m.default)}, False")
            elif m.mode == "union":
                src += _union_src(m, o, ns, _f)
            elif m.mode == "sum_min":
                ns[f"_out{o}"] = _sum_fn(m)
                src.append(
                    f"    o{o}, ok{o} = _out{o}([{', '.join(f'f{r}' for r in m.rules_list)}])"
                )
            else:  # sum_prod
                tabs = m.tables()
                assert tabs.singles_area is not None
                assert tabs.singles_moment is not None
                terms_a = [
                    f"f{r} * {_f(tabs.singles_area[s])}"
                    for r, s in zip(m.rules_list, m.set_of_rule_list, strict=True)
                ]
                terms_g = [
                    f"f{r} * {_f(tabs.singles_moment[s])}"
                    for r, s in zip(m.rules_list, m.set_of_rule_list, strict=True)
                ]
                src.append(f"    a = {' + '.join(terms_a)}")
                src.append(f"    g = {' + '.join(terms_g)}")
                src.append("    if a > 0.0:")
                src.append("        c = g / a")
                src.append(
                    f"        o{o}, ok{o} = ({_f(m.lo)} if c < {_f(m.lo)} else "
                    f"({_f(m.hi)} if c > {_f(m.hi)} else c)), True"
                )
                src.append("    else:")
                src.append(f"        o{o}, ok{o} = {_f(m.default)}, False")
    else:
        for o, s in enumerate(L.sugeno):
            outs.append(f"o{o}")
            oks.append(f"ok{o}")
            src.append("    num = 0.0")
            src.append("    den = 0.0")
            for i, r in enumerate(s.rules_list):
                z = " + ".join(
                    [_f(s.c0_list[i])]
                    + [f"{_f(c)} * x{j}" for j, c in enumerate(s.C_list[i]) if c != 0.0]
                )
                src.append(f"    if f{r} > 0.0:")
                src.append(f"        num += f{r} * ({z})")
                src.append(f"        den += f{r}")
            value = "num" if s.wtsum else "num / den"
            src.append("    if den > 0.0:")
            src.append(f"        o{o}, ok{o} = {value}, True")
            src.append("    else:")
            src.append(f"        o{o}, ok{o} = {_f(s.default)}, False")
    firing = ", ".join(f"f{r}" for r in range(len(rules)))
    if lean:
        src.append(f"    return [{', '.join(outs)}]")
    else:
        src.append(f"    return [{', '.join(outs)}], [{', '.join(oks)}], [{firing}]")
    ns["_exp"] = math.exp
    ns["_and"] = SCALAR_NORMS.get(L.and_method)
    ns["_or"] = SCALAR_NORMS.get(L.or_method)
    ns["K"] = tuple(consts)
    # the constants are default arguments (fast locals), so the text is the
    # system's structure only and its compiled code is shared between systems
    defaults = "".join(f", k{i}=K[{i}]" for i in range(len(consts)))
    src[0] = f"def row(x{defaults}):"
    text = "\n".join(src) + "\n"
    code = _CODE.get(text)
    if code is None:
        if len(_CODE) >= _CODE_MAX:
            _CODE.clear()
        code = compile(text, "<pipetrack.fuzzy row>", "exec")
        _CODE[text] = code
    exec(code, ns)  # structure only, see the module docstring
    return ns["row"]


_CODE: dict[str, CodeType] = {}
_CODE_MAX = 256

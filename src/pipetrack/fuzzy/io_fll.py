"""FuzzyLite language (``.fll``): reader.

Example::

    Engine: ObstacleAvoidance
    InputVariable: obstacle
      enabled: true
      range: 0.000 1.000
      lock-range: false
      term: left Ramp 1.000 0.000
      term: right Ramp 0.000 1.000
    OutputVariable: mSteer
      enabled: true
      range: 0.000 1.000
      lock-range: false
      aggregation: Maximum
      defuzzifier: Centroid 100
      default: nan
      lock-previous: false
      term: left Ramp 1.000 0.000
      term: right Ramp 0.000 1.000
    RuleBlock: mamdani
      enabled: true
      conjunction: none
      disjunction: none
      implication: AlgebraicProduct
      activation: General
      rule: if obstacle is left then mSteer is right
      rule: if obstacle is right then mSteer is left

Terms map to MATLAB functions: ``Triangle`` trimf, ``Trapezoid`` trapmf,
``Rectangle`` trapmf with vertical sides, ``Gaussian mean sd`` gaussmf,
``GaussianProduct`` gauss2mf, ``Bell centre width slope`` gbellmf,
``Sigmoid inflection slope`` sigmf, ``SigmoidDifference`` dsigmf,
``SigmoidProduct`` psigmf, ``PiShape`` pimf, ``SShape`` smf, ``ZShape``
zmf, ``Ramp`` linsmf/linzmf, ``Discrete`` pwlmf, ``Constant`` and
``Linear`` for Takagi-Sugeno. Norms: ``Minimum``, ``AlgebraicProduct``,
``Maximum``, ``AlgebraicSum`` (probabilistic OR), ``UnboundedSum`` (sum,
aggregation). Defuzzifiers: ``Centroid``, ``Bisector``, ``MeanOfMaximum``,
``SmallestOfMaximum``, ``LargestOfMaximum``, ``WeightedAverage``,
``WeightedSum``; FuzzyLite's resolution number is ignored (pipetrack's
centroid is exact for its grid, see :mod:`pipetrack.fuzzy.defuzzify`).
``default:`` is the no-fire value (FuzzyLite's default is NaN, so a missing
``default:`` reads as NaN). Each output keeps its defuzzifier
(``FuzzySystem.defuzz_methods``: Mamdani and Takagi-Sugeno outputs in one
engine; a weighted one over monotonic terms is Tsukamoto's); a
Takagi-Sugeno ``Function`` term is a formula of the inputs and earlier
outputs; chained rules are read where exact (``_Chain``). Anything stateful
or not representable (``lock-previous: true``, activation other than
``General``, term heights other than 1, hedged Mamdani conclusions) is a
:class:`~pipetrack.errors.FisFormatError`; see ``docs/fuzzy.md``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path

from pipetrack.errors import FuzzyError
from pipetrack.fuzzy._text import NUMBER, Where, build, parse_num, parse_nums, plain_rule_shape
from pipetrack.fuzzy.expression import to_fuzzylite
from pipetrack.fuzzy.rules import Connective, Rule
from pipetrack.fuzzy.system import FuzzySystem
from pipetrack.fuzzy.variable import Term, Variable

__all__ = ["FLL_TERM_TYPES", "dumps_fll", "loads_fll", "parse_fll_term"]

_TNORM = {
    "Minimum": "min",
    "AlgebraicProduct": "prod",
    "BoundedDifference": "bounded_difference",
    "DrasticProduct": "drastic_product",
    "EinsteinProduct": "einstein_product",
    "HamacherProduct": "hamacher_product",
    "NilpotentMinimum": "nilpotent_minimum",
}
_SNORM = {
    "Maximum": "max",
    "AlgebraicSum": "probor",
    "BoundedSum": "bounded_sum",
    "DrasticSum": "drastic_sum",
    "EinsteinSum": "einstein_sum",
    "HamacherSum": "hamacher_sum",
    "NilpotentMaximum": "nilpotent_maximum",
    "NormalizedSum": "normalized_sum",
}
_AGG = {**_SNORM, "UnboundedSum": "sum"}
_DEFUZZ = {
    "Centroid": "centroid",
    "Bisector": "bisector",
    "MeanOfMaximum": "mom",
    "SmallestOfMaximum": "som",
    "LargestOfMaximum": "lom",
    "WeightedAverage": "wtaver",
    "WeightedSum": "wtsum",
}
# FuzzyLite name -> (MATLAB name, parameter count, FuzzyLite-order -> MATLAB-order)
_TERMS: dict[str, tuple[str, int, tuple[int, ...]]] = {
    "Triangle": ("trimf", 3, (0, 1, 2)),
    "Trapezoid": ("trapmf", 4, (0, 1, 2, 3)),
    "Gaussian": ("gaussmf", 2, (1, 0)),
    "GaussianProduct": ("gauss2mf", 4, (1, 0, 3, 2)),
    "Bell": ("gbellmf", 3, (1, 2, 0)),
    "Sigmoid": ("sigmf", 2, (1, 0)),
    "SigmoidDifference": ("dsigmf", 4, (1, 0, 2, 3)),
    "SigmoidProduct": ("psigmf", 4, (1, 0, 2, 3)),
    "PiShape": ("pimf", 4, (0, 1, 2, 3)),
    "SShape": ("smf", 2, (0, 1)),
    "ZShape": ("zmf", 2, (0, 1)),
    "Cosine": ("cosinemf", 2, (0, 1)),
    "Spike": ("spikemf", 2, (0, 1)),
    "Concave": ("concavemf", 2, (0, 1)),
    "Arc": ("arcmf", 2, (0, 1)),
    "SemiEllipse": ("semiellipsemf", 2, (0, 1)),
}
FLL_TERM_TYPES: frozenset[str] = frozenset(
    {*_TERMS, "Ramp", "Rectangle", "Discrete", "Constant", "Linear", "Binary", "Function"}
)
"""FuzzyLite term classes pipetrack reads."""


@dataclass
class _Block:
    kind: str
    name: str
    line: int
    props: dict[str, tuple[str, int]] = field(default_factory=dict)
    terms: list[tuple[str, int]] = field(default_factory=list)
    rules: list[tuple[str, int]] = field(default_factory=list)


def _blocks(text: str, where: Where) -> list[_Block]:
    blocks: list[_Block] = []
    for no, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        key, sep, value = line.partition(":")
        if not sep:
            raise where.error(f"{line!r} is not 'key: value'", no)
        key = key.strip()
        value = value.strip()
        if key in ("Engine", "InputVariable", "OutputVariable", "RuleBlock"):
            blocks.append(_Block(key, value, no))
            continue
        if not blocks:
            raise where.error(f"{key!r} before any 'Engine:' line", no)
        cur = blocks[-1]
        if key == "term":
            if cur.kind not in ("InputVariable", "OutputVariable"):
                raise where.error("term: outside a variable", no)
            cur.terms.append((value, no))
        elif key == "rule":
            if cur.kind != "RuleBlock":
                raise where.error("rule: outside a RuleBlock", no)
            cur.rules.append((value, no))
        else:
            if key in cur.props:
                raise where.error(f"{key!r} given twice in {cur.kind} {cur.name!r}", no)
            cur.props[key] = (value, no)
    return blocks


def parse_fll_term(
    text: str, line: int, n_inputs: int, where: Where, *, variables: tuple[str, ...] = ("x",)
) -> Term:
    """A term from FuzzyLite text ``name Class parameters...`` (FLL and FuzzyLite's FCL).

    Parameters
    ----------
    text
        The term's text.
    line
        Its line, for messages.
    n_inputs
        The system's input count (for ``Linear``).
    where
        The file.
    variables
        Names a ``Function`` formula may use: ``x`` for a membership; a
        Takagi-Sugeno output's also the inputs and the outputs before it.

    Returns
    -------
    Term
        The term, with pipetrack's MF name and MATLAB's parameter order.
    """
    parts = text.split()
    if len(parts) < 2:
        raise where.error(f"term {text!r} is not 'name Type parameters...'", line)
    name, kind, args = parts[0], parts[1], parts[2:]
    if kind == "Function":  # the rest of the line is the formula (parsed, never run)
        formula = text.split(None, 2)[2] if len(parts) > 2 else ""
        make = partial(Term, name, "function", (), formula=formula, variables=variables)
        return build(make, where, line)
    if kind == "Binary" and len(args) >= 2 and args[1].lower() in ("inf", "+inf", "-inf"):
        # FuzzyLite's direction is +-inf; only its side of the start matters
        start = parse_num(args[0], where, line, f"term {name!r} start")
        args = [args[0], repr(start + (-1.0 if args[1].startswith("-") else 1.0)), *args[2:]]
    nums = parse_nums(" ".join(args), where, line, f"term {name!r} parameters", allow_nan=False)
    return _numeric_term(name, kind, nums, line, n_inputs, where)


def _numeric_term(
    name: str, kind: str, nums: tuple[float, ...], line: int, n_inputs: int, where: Where
) -> Term:
    """A term of a FuzzyLite class with numeric parameters (an optional last height of 1)."""

    def height_ok(n: int) -> tuple[float, ...]:
        if len(nums) == n + 1:
            if nums[-1] != 1.0:
                raise where.error(
                    f"term {name!r} has height {nums[-1]:g}; expected 1 (heights are unsupported)",
                    line,
                )
            return nums[:n]
        if len(nums) != n:
            raise where.error(
                f"term {name!r} ({kind}) has {len(nums)} parameters; expected {n}", line
            )
        return nums

    if kind in _TERMS:
        mf, n, order = _TERMS[kind]
        p = height_ok(n)
        return build(partial(Term, name, mf, tuple(p[i] for i in order)), where, line)
    if kind == "Ramp":
        p = height_ok(2)
        if p[0] <= p[1]:
            return build(partial(Term, name, "linsmf", (p[0], p[1])), where, line)
        return build(partial(Term, name, "linzmf", (p[1], p[0])), where, line)
    if kind == "Binary":
        p = height_ok(2)
        return build(partial(Term, name, "binarymf", (p[0], p[1])), where, line)
    if kind == "Rectangle":
        p = height_ok(2)
        return build(partial(Term, name, "trapmf", (p[0], p[0], p[1], p[1])), where, line)
    if kind == "Discrete":
        p = nums if len(nums) % 2 == 0 else height_ok(len(nums) - 1)
        return build(partial(Term, name, "pwlmf", tuple(p)), where, line)
    if kind == "Constant":
        return build(partial(Term, name, "constant", height_ok(1)), where, line)
    if kind == "Linear":
        if len(nums) != n_inputs + 1:
            raise where.error(
                f"term {name!r} (Linear) has {len(nums)} coefficients; expected {n_inputs + 1}",
                line,
            )
        return build(partial(Term, name, "linear", nums), where, line)
    raise where.error(
        f"term {name!r}: type {kind!r} is not supported; expected one of "
        f"{', '.join([*_TERMS, 'Ramp', 'Rectangle', 'Discrete', 'Constant', 'Linear'])}",
        line,
    )


def _prop(b: _Block, key: str, default: str | None = None) -> tuple[str, int]:
    if key in b.props:
        return b.props[key]
    return (default or "", b.line)


def _check_enabled(b: _Block, where: Where) -> None:
    value, line = _prop(b, "enabled", "true")
    if value != "true":
        raise where.error(f"{b.kind} {b.name!r} is disabled; expected 'enabled: true'", line)


_KNOWN_VAR_KEYS = {"description", "enabled", "range", "lock-range"}
_KNOWN_OUT_KEYS = _KNOWN_VAR_KEYS | {"aggregation", "defuzzifier", "default", "lock-previous"}
_KNOWN_RB_KEYS = {
    "description",
    "enabled",
    "conjunction",
    "disjunction",
    "implication",
    "activation",
}


def loads_fll(text: str, *, path: str | Path | None = None) -> FuzzySystem:
    """Parse FuzzyLite ``.fll`` text.

    Parameters
    ----------
    text
        The text.
    path
        Where it came from, for error messages.

    Returns
    -------
    FuzzySystem
        The system.

    Raises
    ------
    FisFormatError
        Malformed or unsupported text, naming the file, the line and what was
        expected.
    """
    where = Where(path)
    blocks = _blocks(text, where)
    name = _engine_name(blocks, where)
    ins = [b for b in blocks if b.kind == "InputVariable"]
    outs = [b for b in blocks if b.kind == "OutputVariable"]
    rbs = [b for b in blocks if b.kind == "RuleBlock"]
    n_in = len(ins)
    inputs, range_policy = _inputs(ins, where)
    names = tuple(v.name for v in inputs)  # a Function output's formula may name these
    outputs = [
        _variable(b, _KNOWN_OUT_KEYS, n_in, where, names + tuple(o.name for o in outs[:k]))
        for k, b in enumerate(outs)
    ]
    if not outputs:
        raise where.error("no OutputVariable; expected at least one", None)
    settings = _output_settings(outs, where)
    ops, rules = _rule_blocks(rbs, inputs, outputs, settings, where)
    methods = settings.methods
    kind = "sugeno" if methods[0] in ("wtaver", "wtsum") else "mamdani"
    try:
        return FuzzySystem(
            name,
            tuple(inputs),
            tuple(outputs),
            tuple(rules),
            kind=kind,  # type: ignore[arg-type]
            and_method=ops.get("conjunction", ("min", 0))[0],  # type: ignore[arg-type]
            or_method=ops.get("disjunction", ("max", 0))[0],  # type: ignore[arg-type]
            imp_method=ops.get("implication", ("prod" if kind == "sugeno" else "min", 0))[0],  # type: ignore[arg-type]
            agg_method=settings.agg,  # type: ignore[arg-type]
            defuzz_method=methods[0],  # type: ignore[arg-type]
            defuzz_methods=tuple(methods),  # type: ignore[arg-type]
            no_fire_value=tuple(settings.defaults),
            range_policy=range_policy,  # type: ignore[arg-type]
            dialect="fuzzylite",
        )
    except FuzzyError as exc:
        raise where.error(str(exc), rbs[0].line if rbs else None) from exc


def _engine_name(blocks: list[_Block], where: Where) -> str:
    """The one ``Engine:`` block, first, with only a description: its name."""
    engines = [b for b in blocks if b.kind == "Engine"]
    if len(engines) != 1 or blocks[0].kind != "Engine":
        raise where.error(
            "expected exactly one 'Engine:' line, first", blocks[0].line if blocks else None
        )
    for key, (_, line) in engines[0].props.items():
        if key != "description":
            raise where.error(f"unknown Engine key {key!r}; expected description", line)
    return engines[0].name or "fll"


def _variable(
    b: _Block, known: set[str], n_in: int, where: Where, inputs: tuple[str, ...] = ()
) -> Variable:
    """An input or output variable block: its keys, range and terms."""
    for key, (_, line) in b.props.items():
        if key not in known:
            raise where.error(
                f"unknown key {key!r} in {b.kind} {b.name!r}; expected one of "
                f"{', '.join(sorted(known))}",
                line,
            )
    _check_enabled(b, where)
    rtext, rline = _prop(b, "range")
    if not rtext:
        raise where.error(f"{b.kind} {b.name!r} has no range; expected 'range: low high'", b.line)
    rng = parse_nums(rtext, where, rline, "range")
    if len(rng) != 2:
        raise where.error(f"range has {len(rng)} numbers; expected 'range: low high'", rline)
    weighted = _prop(b, "defuzzifier", "")[0].startswith("Weighted")
    names = ("x", *inputs) if b.kind == "OutputVariable" and weighted else ("x",)
    parsed = [parse_fll_term(t, ln, n_in, where, variables=names) for t, ln in b.terms]
    # duplicate names: pyfuzzylite 8 resolves a rule's term to the last one
    # of that name (measured on its juggler.fll), so the earlier ones, which
    # no rule can reach, are kept under new names (name_k, k its position)
    seen: set[str] = set()
    for k in range(len(parsed) - 1, -1, -1):
        if parsed[k].name in seen:
            parsed[k] = replace(parsed[k], name=f"{parsed[k].name}_{k + 1}")
        seen.add(parsed[k].name)
    terms = tuple(parsed)
    lo, hi = rng
    dfz = _prop(b, "defuzzifier", "")[0]
    if b.kind == "OutputVariable" and lo == hi and dfz.startswith("Weighted"):
        # a Takagi-Sugeno output's range is unused (FuzzyLite's MATLAB exports
        # hold [0 0]); a width of 1 around it keeps the no-rule midpoint
        lo, hi = lo - 0.5, hi + 0.5
    return build(partial(Variable, b.name, (lo, hi), terms), where, rline)


def _inputs(ins: list[_Block], where: Where) -> tuple[list[Variable], str]:
    """The input variables and the range policy their ``lock-range`` keys give."""
    inputs = [_variable(b, _KNOWN_VAR_KEYS, len(ins), where) for b in ins]
    locks = [_prop(b, "lock-range", "false") for b in ins]
    lock_values = {v for v, _ in locks}
    if not lock_values <= {"true", "false"}:
        bad = next((v, ln) for v, ln in locks if v not in ("true", "false"))
        raise where.error(f"lock-range: {bad[0]!r}; expected true or false", bad[1])
    # FuzzyLite clips an input only with lock-range: true (all locked: "clip")
    range_policy = "clip" if inputs and lock_values == {"true"} else "none"
    if range_policy == "none":
        inputs = [
            replace(v, lock_range=True) if lock == "true" else v
            for v, (lock, _) in zip(inputs, locks, strict=True)
        ]
    return inputs, range_policy


@dataclass
class _OutputSettings:
    """Per output: its defuzzification method, aggregation and no-fire value."""

    methods: list[str]
    aggs: list[str]  # how FuzzyLite combines each output's degrees of one term ("sum": none)
    defaults: list[float]
    agg: str  # the system's agg_method: the Mamdani outputs' one ("sum" without any)


def _output_settings(outs: list[_Block], where: Where) -> _OutputSettings:
    """Each output's defuzzifier, aggregation and default; the Mamdani outputs' must agree."""
    methods: list[str] = []
    aggs: list[str] = []
    defaults: list[float] = []
    mamdani_aggs: dict[str, int] = {}
    for b in outs:
        lp, line = _prop(b, "lock-previous", "false")
        if lp != "false":
            raise where.error("lock-previous: true needs state; expected false", line)
        dtext, dline = _prop(b, "defuzzifier", "Centroid")
        dname = dtext.split()[0] if dtext.split() else ""
        if dname not in _DEFUZZ:
            raise where.error(
                f"defuzzifier {dtext!r} is not supported; expected one of {', '.join(_DEFUZZ)}",
                dline,
            )
        if len(dtext.split()) > 1 and dname in ("Centroid", "Bisector", "MeanOfMaximum"):
            parse_num(dtext.split()[1], where, dline, "defuzzifier resolution")
        methods.append(_DEFUZZ[dname])
        atext, aline = _prop(b, "aggregation", "none")
        if atext not in ("none", "") and atext not in _AGG:
            raise where.error(
                f"aggregation {atext!r} is not supported; expected one of {', '.join(_AGG)}", aline
            )
        # FuzzyLite 8 combines a term's degrees by UnboundedSum without an aggregation
        # (Aggregated.grouped_terms); a Mamdani set without one reads as Maximum
        aggs.append(_AGG.get(atext, "sum"))
        if not dname.startswith("Weighted"):
            mamdani_aggs.setdefault(_AGG.get(atext, "max"), b.line)
        vtext, vline = _prop(b, "default", "nan")
        defaults.append(parse_num(vtext, where, vline, "default", allow_nan=True))
    if len(mamdani_aggs) > 1:
        raise where.error(
            f"Mamdani outputs aggregate differently {sorted(mamdani_aggs)}; expected one method",
            max(mamdani_aggs.values()),
        )
    agg = next(iter(mamdani_aggs), "sum")
    return _OutputSettings(methods, aggs, defaults, agg)


def _rule_blocks(
    rbs: list[_Block],
    inputs: list[Variable],
    outputs: list[Variable],
    settings: _OutputSettings,
    where: Where,
) -> tuple[dict[str, tuple[str, int]], list[Rule]]:
    """The rule blocks' operators (which must agree) and their rules, in order."""
    ops: dict[str, tuple[str, int]] = {}
    rules: list[Rule] = []
    lines: list[int] = []  # each rule's line
    sugeno = tuple(m in ("wtaver", "wtsum") for m in settings.methods)
    for b in rbs:
        for key, (_, line) in b.props.items():
            if key not in _KNOWN_RB_KEYS:
                raise where.error(f"unknown RuleBlock key {key!r}", line)
        _check_enabled(b, where)
        act, aline = _prop(b, "activation", "General")
        if act not in ("General", "none", ""):
            raise where.error(f"activation {act!r} is not supported; expected General", aline)
        block_ops: dict[str, str] = {}
        for key, table in (
            ("conjunction", _TNORM),
            ("disjunction", _SNORM),
            ("implication", _TNORM),
        ):
            val, line = _prop(b, key, "none")
            if val in ("none", ""):
                continue
            if val not in table:
                raise where.error(
                    f"{key} {val!r} is not supported; expected one of {', '.join(table)}", line
                )
            if key in ops and ops[key][0] != table[val]:
                raise where.error(f"rule blocks disagree on {key}; expected one setting", line)
            ops[key] = (table[val], line)
            block_ops[key] = table[val]
        lookup = _Lookup(inputs, outputs)
        plain = _plain_rules(b.rules, lookup)
        if plain is not None:
            rules.extend(plain)
            lines.extend(line for _, line in b.rules)
            continue
        chain = _Chain(rules, settings.aggs, block_ops.get("disjunction"))
        for text, line in b.rules:
            rule = _plain_rule(text, lookup)
            read = [rule] if rule is not None else []
            read = read or _rules(text, line, inputs, outputs, where, sugeno=sugeno, chain=chain)
            rules.extend(read)
            lines.extend([line] * len(read))
    _check_weighted_groups(rules, lines, outputs, settings, where)
    return ops, rules


def _check_weighted_groups(
    rules: list[Rule],
    lines: list[int],
    outputs: list[Variable],
    settings: _OutputSettings,
    where: Where,
) -> None:
    """A weighted output with an aggregation has no two rules concluding one term.

    FuzzyLite 8 combines the degrees of one term by the output's aggregation
    before the weighted average (``Aggregated.grouped_terms``), UnboundedSum
    without one; pipetrack adds a Takagi-Sugeno output's weights up, the same
    unless two rules conclude one term under another aggregation.
    """
    for o, (var, method) in enumerate(zip(outputs, settings.methods, strict=True)):
        if method not in ("wtaver", "wtsum") or settings.aggs[o] == "sum":
            continue
        seen: set[int] = set()
        for rule, line in zip(rules, lines, strict=True):
            c = rule.consequent[o]
            if c and c in seen:
                raise where.error(
                    f"two rules conclude {var.name!r} is {var.terms[c - 1].name!r}, whose "
                    f"weights FuzzyLite combines by the output's aggregation "
                    f"({settings.aggs[o]}) first, which pipetrack cannot express (it adds "
                    "them up); expected 'aggregation: none' or one rule per term",
                    line,
                )
            seen.add(c)


_WORD = re.compile(r"\(|\)|[^\s()]+")

# A rule in its plain form (``if a is b and c is d then y is e with 0.5``: one
# connective, no hedge, no not, no parentheses) is read by ``_plain_rule`` in
# a few C-level calls; any other goes through ``_rules``
_KEYWORDS = frozenset(
    (
        "if",
        "is",
        "and",
        "or",
        "then",
        "with",
        "not",
        "very",
        "somewhat",
        "seldom",
        "extremely",
        "any",
        "(",
        ")",
    )
)
_AND_ONLY = frozenset(("and",))
_NUM = re.compile(NUMBER)


class _Lookup:
    """Per variable name its position and its terms' positions (1-based), for rule reading."""

    def __init__(self, inputs: list[Variable], outputs: list[Variable]) -> None:
        self.inputs = {
            v.name: (i, {t.name: j + 1 for j, t in enumerate(v.terms)})
            for i, v in enumerate(inputs)
        }
        self.outputs = {
            v.name: (i, {t.name: j + 1 for j, t in enumerate(v.terms)})
            for i, v in enumerate(outputs)
        }
        self.n_in = len(inputs)
        self.n_out = len(outputs)


def _plain_rules(lines: list[tuple[str, int]], lookup: _Lookup) -> list[Rule] | None:
    """A rule block whose rules all have one plain shape, read column by column; else None.

    Generated files hold rules of one shape (``if x0 is t1 and x1 is t2 then
    y is t3``): the words of all rules are split at once and checked per
    column, each clause column must name one variable, and its terms are
    looked up with one ``map``. None when anything differs (``_plain_rule``
    and ``_rules`` then read rule by rule, with their messages).
    """
    n = len(lines)
    if n < 2:
        return None
    first = _plain_rule(lines[0][0], lookup)
    if first is None:
        return None
    joined = " ; ".join(t for t, _ in lines) + " ;"
    w = joined.split()
    u = joined.lower().split()
    width = len(w) // n
    if len(w) != width * n or len(u) != len(w) or u.count(";") != n:
        return None
    if u[width - 1 :: width].count(";") != n:
        return None
    k = u.index("then")
    has_weight = width > 3 and u[width - 3] == "with"
    end = width - 3 if has_weight else width - 1
    fixed = [(0, "if"), (k, "then")]
    fixed += [(c, "is") for c in range(2, k, 4)] + [(c, "is") for c in range(k + 2, end, 4)]
    fixed += [(c, u[c]) for c in range(4, k, 4)] + [(c, "and") for c in range(k + 4, end, 4)]
    if has_weight:
        fixed.append((width - 3, "with"))
    for c, word in fixed:
        if u[c::width].count(word) != n:
            return None
    names = [*range(1, k, 2), *range(k + 1, end, 2)]  # variables and terms
    if not all(_KEYWORDS.isdisjoint(u[c::width]) for c in names):
        return None
    weights = [1.0] * n
    if has_weight:
        wt = w[width - 2 :: width]
        if not all(map(_NUM.fullmatch, wt)):
            return None
        weights = list(map(float, wt))
        if not all(0.0 <= v <= 1.0 for v in weights):
            return None
    sides = []
    for table, n_vars, cols in (
        (lookup.inputs, lookup.n_in, range(1, k, 4)),
        (lookup.outputs, lookup.n_out, range(k + 1, end, 4)),
    ):
        columns: list[list[int]] = [[0] * n for _ in range(n_vars)]
        for c in cols:
            found = set(w[c::width])
            entry = table.get(found.pop()) if len(found) == 1 else None
            if entry is None or columns[entry[0]][0]:
                return None  # several variables in one column, or one variable twice
            idx = list(map(entry[1].get, w[c + 2 :: width]))
            if None in idx:
                return None
            columns[entry[0]] = idx  # type: ignore[assignment]
        sides.append(zip(*columns, strict=True))
    conn: Connective = "or" if k > 4 and u[4] == "or" else "and"
    return [Rule(a, c, wt, conn) for a, c, wt in zip(sides[0], sides[1], weights, strict=True)]


def _plain_rule(text: str, lookup: _Lookup) -> Rule | None:
    """The rule, if ``text`` is a plain rule on known names; else None (``_rules`` reads it).

    None whenever anything is unusual (a name not found, a variable used twice,
    a bad weight), so every error is reported by ``_rules``, with its message.
    """
    w = text.split()
    u = text.lower().split()
    if len(w) < 7 or len(u) != len(w) or u[0] != "if" or "then" not in u:
        return None
    k = u.index("then")
    shape = plain_rule_shape(
        u[1:k],
        u[k + 1 :],
        is_word="is",
        with_word="with",
        connectives=("and", "or"),
        joins=_AND_ONLY,
        keywords=_KEYWORDS,
    )
    if shape is None:
        return None
    weight, conn, n = shape
    if not 0.0 <= weight <= 1.0:
        return None
    ante = [0] * lookup.n_in
    cons = [0] * lookup.n_out
    for words, table, idx in (
        (w[1:k], lookup.inputs, ante),
        (w[k + 1 : k + 1 + n], lookup.outputs, cons),
    ):
        for var, term in zip(words[0::4], words[2::4], strict=True):
            entry = table.get(var)
            if entry is None or idx[entry[0]]:
                return None
            j = entry[1].get(term)
            if j is None:
                return None
            idx[entry[0]] = j
    return Rule(tuple(ante), tuple(cons), weight, "or" if conn == "or" else "and")


def _rules(
    text: str,
    line: int,
    inputs: list[Variable],
    outputs: list[Variable],
    where: Where,
    *,
    sugeno: tuple[bool, ...] | None = None,
    chain: _Chain | None = None,
) -> list[Rule]:
    """One rule line: its rule, or for a chained rule the rules it stands for (``_Chain``)."""
    clauses, conns, concl, weight = _rule_parts(text, line, where)
    cons, cons_h = _consequent(concl, line, outputs, where, sugeno or (False,) * len(outputs))
    names_out = {v.name for v in outputs}
    if any(c[0] in names_out for c in clauses):
        chain = chain or _Chain([], ["sum"] * len(outputs), None)  # no earlier rules
        sources = chain.sources(clauses, conns, cons, line, outputs, where)
        return [
            build(
                partial(
                    Rule,
                    src.antecedent,
                    tuple(cons),
                    weight * src.weight,
                    src.connective,
                    src.antecedent_hedges,
                    tuple(cons_h),
                ),
                where,
                line,
            )
            for src in sources
        ]
    conn: Connective = "or" if conns and conns[0] == "or" else "and"
    ante, ante_h = _antecedent(clauses, conn, line, inputs, where)
    make = partial(Rule, tuple(ante), tuple(cons), weight, conn, tuple(ante_h), tuple(cons_h))
    return [build(make, where, line)]


def _rule_parts(
    text: str, line: int, where: Where
) -> tuple[list[_FllClause], list[str], list[_FllClause], float]:
    """A rule's condition clauses, their connectives (one kind), its conclusions and weight."""
    words = _WORD.findall(text)
    low = [w.lower() for w in words]
    if not low or low[0] != "if" or "then" not in low:
        raise where.error(f"rule {text!r} is not 'if ... then ...'", line)
    k = low.index("then")
    ante_w, rest = words[1:k], words[k + 1 :]
    weight = 1.0
    rl = [w.lower() for w in rest]
    if "with" in rl:
        j = rl.index("with")
        if j != len(rest) - 2:
            raise where.error("'with' must be followed by exactly one weight at the end", line)
        weight = parse_num(rest[j + 1], where, line, "rule weight")
        rest = rest[:j]
    ante_w = [w for w in ante_w if w not in ("(", ")")]
    clauses, conns = _clauses(ante_w, line, where)
    if len(set(conns)) > 1:
        raise where.error("rule mixes 'and' and 'or'; expected one connective per rule", line)
    concl, cconns = _clauses(rest, line, where)
    if any(c != "and" for c in cconns):
        raise where.error("conclusions must be joined by 'and'", line)
    return clauses, conns, concl, weight


def _consequent(
    concl: list[_FllClause],
    line: int,
    outputs: list[Variable],
    where: Where,
    sugeno: tuple[bool, ...],
) -> tuple[list[int], list[float | str]]:
    """Term index and hedge words (FuzzyLite's degree hedges, carried on) per output."""
    names_out = {v.name: i for i, v in enumerate(outputs)}
    cons = [0] * len(outputs)
    cons_h: list[float | str] = [1.0] * len(outputs)
    degree: list[str] = []  # FuzzyLite hedges the degree, and keeps it for the next conclusion
    for var, term, neg, h in concl:
        words = _words(neg, h)
        o = names_out.get(var)
        if (words and (o is None or not sugeno[o])) or term is None:
            raise where.error(
                f"hedge on the conclusion about {var!r}: FuzzyLite hedges the activation "
                "degree there, which pipetrack holds for Takagi-Sugeno outputs only; expected "
                "no hedge",
                line,
            )
        if o is None:
            raise where.error(f"rule concludes on {var!r}, which is not an output variable", line)
        j = build(partial(outputs[o].term_index, term), where, line) + 1
        cons[o] = j
        degree = words + degree  # applied right to left: this conclusion's hedges last
        cons_h[o] = " ".join(degree) if degree else 1.0
    return cons, cons_h


def _antecedent(
    clauses: list[_FllClause], conn: Connective, line: int, inputs: list[Variable], where: Where
) -> tuple[list[int], list[float | str]]:
    """Term index (negative: not) and hedge per input of a condition on inputs only."""
    ante = [0] * len(inputs)
    ante_h: list[float | str] = [1.0] * len(inputs)
    names_in = {v.name: i for i, v in enumerate(inputs)}
    anys = 0
    for var, term, neg, h in clauses:
        if var not in names_in:
            raise where.error(f"rule uses {var!r}, which is not an input variable", line)
        i = names_in[var]
        if ante[i] or (term is None and ante_h[i] == "any"):
            raise where.error(
                f"rule uses input {var!r} twice; expected one clause per input", line
            )
        if term is None:  # 'v is any': degree 1
            if h != "any":
                raise where.error(
                    f"'{var} is {h}' is a constant degree; pipetrack reads 'any' without "
                    "hedges only; expected no hedge before 'any'",
                    line,
                )
            ante_h[i] = "any"
            anys += 1
            continue
        j = build(partial(inputs[i].term_index, term), where, line) + 1
        ante[i] = -j if neg else j
        ante_h[i] = h
    # under 'and' beside a term, 1 is a don't care (index 0); alone or under
    # 'or' (1 absorbs every S-norm) a clause of degree 1 (``rules.apply_hedge``)
    clause_any = anys == len(clauses) or conn == "or"
    for i, h in enumerate(ante_h):
        if h == "any" and not ante[i]:
            if clause_any:
                ante[i] = 1
            else:
                ante_h[i] = 1.0
    return ante, ante_h


_CHAINED = (
    "rule names an output variable in its condition (a chained rule); pipetrack reads one "
    "only where it is exact: clauses on output terms only, unhedged, each concluded "
    "(unhedged) by earlier rules; one term concluded by one earlier rule, or else every "
    "combination a maximum (clauses joined by 'or' under disjunction Maximum, several "
    "earlier rules on a term of an output aggregated by Maximum, the rule concluding only "
    "Mamdani outputs aggregated by Maximum); expected input variables"
)


@dataclass
class _Chain:
    """What a chained rule (a condition on output terms) needs: the rules read so far.

    FuzzyLite's engine fires the rule blocks in order and each block's rules
    in order (``General`` activation: each rule activated, then triggered),
    and a proposition on an output's term is the degree of that term's
    activations so far, combined by the output's aggregation
    (``Aggregated.activation_degree``, ``grouped_terms``). pipetrack reads a
    chained rule as the earlier rules whose degrees it combines, each with
    its own condition and the product of the two weights (FuzzyLite's
    degree is the weight times the condition), which is exact when:

    * one clause, on a term exactly one earlier rule concludes: the degree is
      that rule's, so one rule (any outputs, any norms); or
    * every combination is a maximum: clauses joined by ``or`` under
      ``disjunction: Maximum``, several earlier rules concluding a clause's
      term of an output with ``aggregation: Maximum``, and the chained rule
      concluding Mamdani outputs with ``aggregation: Maximum`` only. The
      degree is then the maximum of the earlier rules' degrees ``d_k``, and
      as every implication is non-decreasing in the degree, ``max_k I(d_k,
      g) = I(max_k d_k, g)``: one rule per earlier rule gives the same
      aggregated set (``laundry.fll``: ``if Detergent is usual or Detergent
      is less_than_usual then Cycle is short`` becomes the three rules that
      conclude those terms, each concluding ``Cycle is short``).

    Anything else (an ``and`` of such clauses, whose minimum of maxima has
    no one-connective form, a hedge, a clause on an input beside one on an
    output, a term no earlier rule concludes, a hedged earlier conclusion,
    a Takagi-Sugeno or non-maximum target) is an error naming the line.
    """

    earlier: list[Rule]
    aggs: list[str]  # each output's aggregation ("max", "sum", ...)
    disjunction: str | None  # the rule block's

    def sources(
        self,
        clauses: list[_FllClause],
        conns: list[str],
        cons: list[int],
        line: int,
        outputs: list[Variable],
        where: Where,
    ) -> list[Rule]:
        """The earlier rules a chained condition stands for (see the class docstring)."""
        names_out = {v.name: i for i, v in enumerate(outputs)}
        found: list[Rule] = []
        multi = len(clauses) > 1
        for var, term, neg, h in clauses:
            if var not in names_out or term is None or neg or h != 1.0:
                raise where.error(_CHAINED, line)
            o = names_out[var]
            j = build(partial(outputs[o].term_index, term), where, line) + 1
            srcs = [r for r in self.earlier if r.consequent[o] == j]
            if not srcs or any(
                r.consequent_hedges and r.consequent_hedges[o] != 1.0 for r in srcs
            ):
                raise where.error(_CHAINED, line)
            if len(srcs) > 1 and self.aggs[o] != "max":
                raise where.error(_CHAINED, line)
            multi = multi or len(srcs) > 1
            found += [r for r in srcs if r not in found]
        if len(clauses) > 1 and (conns[0] != "or" or self.disjunction != "max"):
            raise where.error(_CHAINED, line)
        if multi and any(c and self.aggs[t] != "max" for t, c in enumerate(cons)):
            raise where.error(_CHAINED, line)
        return found


def _words(neg: bool, h: float | str) -> list[str]:
    """The hedge words of a clause's (NOT, hedge) form (``_hedge_form``'s inverse)."""
    if isinstance(h, str):
        return h.split()
    words = ["not"] if neg else []
    k = round(math.log2(h))  # very = x^2, somewhat = x^0.5: powers of two
    return words + (["very"] * k if k > 0 else ["somewhat"] * -k)


# FuzzyLite's hedges (src/hedge/*.cpp). Very (x^2) and somewhat (sqrt x) are
# powers, which multiply; a clause with only those (after its leading nots)
# keeps the exponent form, any other gets the words (``rules.apply_hedge``)
_HEDGES = {"very": 2.0, "somewhat": 0.5}
_ALL_HEDGES = ("not", "very", "somewhat", "seldom", "extremely", "any")

_FllClause = tuple[str, "str | None", bool, "float | str"]  # var, term (None: any), not, hedge


def _clauses(words: list[str], line: int, where: Where) -> tuple[list[_FllClause], list[str]]:
    clauses: list[_FllClause] = []
    conns: list[str] = []
    i = 0
    while i < len(words):
        if i + 2 > len(words):
            raise where.error(
                f"incomplete clause {' '.join(words[i:])!r}; expected 'var is term'", line
            )
        var = words[i]
        if i + 1 >= len(words) or words[i + 1].lower() != "is":
            raise where.error(f"expected 'is' after {var!r}", line)
        i += 2
        hedges: list[str] = []
        while i < len(words) and words[i].lower() in _ALL_HEDGES:
            hedges.append(words[i].lower())
            i += 1
            if hedges[-1] == "any":  # FuzzyLite: 'any' is not followed by a term
                break
        term: str | None = None
        if not hedges or hedges[-1] != "any":
            if i >= len(words):
                raise where.error(f"clause on {var!r} has no term", line)
            term = words[i]
            i += 1
        clauses.append((var, term, *_hedge_form(hedges)))
        if i < len(words):
            c = words[i].lower()
            if c not in ("and", "or"):
                raise where.error(f"found {words[i]!r}; expected 'and' or 'or'", line)
            conns.append(c)
            i += 1
            if i >= len(words):
                raise where.error(f"rule ends after {c!r}", line)
    return clauses, conns


def _hedge_form(hedges: list[str]) -> tuple[bool, float | str]:
    """(NOT, hedge) of a clause's hedge words: an exponent if they allow it, else the words."""
    lead = 0
    while lead < len(hedges) and hedges[lead] == "not":
        lead += 1
    rest = hedges[lead:]
    if all(w in _HEDGES for w in rest):
        h = 1.0
        for w in rest:
            h *= _HEDGES[w]  # very very = x^4: exponents multiply
        return lead % 2 == 1, h
    return False, " ".join(hedges)


# ---------------------------------------------------------------------------
# writer

_NAME_OK = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*$")
_TNORM_OUT = {v: k for k, v in _TNORM.items()}
_SNORM_OUT = {v: k for k, v in _SNORM.items()}
_AGG_OUT = {v: k for k, v in _AGG.items()}
_DEFUZZ_OUT = {v: k for k, v in _DEFUZZ.items()}
_HEDGE_OUT = {2.0: "very", 0.5: "somewhat", 4.0: "very very", 0.25: "somewhat somewhat"}


def _fll_name(name: str, what: str) -> str:
    if not _NAME_OK.match(name):
        raise FuzzyError(
            f"{what} {name!r} cannot be written as FLL; expected letters, digits, '_' or '.'"
        )
    return name


def _num(v: float) -> str:
    return "nan" if v != v else f"{v:.17g}"


def _fll_term(t: Term) -> str:
    p = t.params
    for kind, (mf, _, order) in _TERMS.items():
        if mf == t.mf:
            fll = [0.0] * len(order)
            for k, i in enumerate(order):
                fll[i] = p[k]
            return f"{kind} {' '.join(_num(v) for v in fll)}"
    if t.mf == "linsmf":
        return f"Ramp {_num(p[0])} {_num(p[1])}"
    if t.mf == "linzmf":
        return f"Ramp {_num(p[1])} {_num(p[0])}"
    if t.mf == "pwlmf":
        return f"Discrete {' '.join(_num(v) for v in p)}"
    if t.mf == "constant":
        return f"Constant {_num(p[0])}"
    if t.mf == "linear":
        return f"Linear {' '.join(_num(v) for v in p)}"
    if t.mf == "rampmf":
        return f"Ramp {_num(p[0])} {_num(p[1])}"
    if t.mf == "rectmf":
        return f"Rectangle {_num(p[0])} {_num(p[1])}"
    if t.mf == "binarymf":
        return f"Binary {_num(p[0])} {'inf' if p[1] > p[0] else '-inf'}"
    if t.mf == "function" and t.function_set == "jfuzzylogic":  # an FCL FUNCTION term
        return f"Function {to_fuzzylite(t.expression)}"
    if t.mf == "function":
        return f"Function {t.formula}"
    raise FuzzyError(f"term {t.name!r}: {t.mf!r} has no FuzzyLite term; expected another MF")


def dumps_fll(system: FuzzySystem) -> str:
    """Write a system as FuzzyLite ``.fll`` text (read back by :func:`loads_fll`).

    Parameters
    ----------
    system
        The system.

    Returns
    -------
    str
        The text.

    Raises
    ------
    FuzzyError
        A construct FLL cannot express, named: a name outside FuzzyLite's
        characters, ``range_policy="error"``, ``nan_policy="ignore"``, a
        complemented consequent, a consequent hedge or an antecedent hedge
        other than very/somewhat (and their doubles), Octave's Sugeno
        aggregation.
    """
    s = system
    if s.range_policy == "error":
        raise FuzzyError("range_policy='error' has no FLL form; expected 'clip' or 'none'")
    if s.nan_policy != "error":
        raise FuzzyError(f"nan_policy={s.nan_policy!r} has no FLL form; expected 'error'")
    if s.kind == "sugeno" and s.dialect in ("octave", "jfuzzylogic") and s.agg_method != "sum":
        raise FuzzyError(
            f"Octave's or jFuzzyLogic's Sugeno aggregation ({s.agg_method}) has no FLL form; "
            "expected 'sum'"
        )
    lines = [f"Engine: {_fll_name(s.name, 'system name')}"]
    for v in s.inputs:
        lock = s.range_policy == "clip" or v.lock_range
        lines += [
            f"InputVariable: {_fll_name(v.name, 'variable name')}",
            "  enabled: true",
            f"  range: {_num(v.range[0])} {_num(v.range[1])}",
            f"  lock-range: {'true' if lock else 'false'}",
        ]
        lines += [f"  term: {_fll_name(t.name, 'term name')} {_fll_term(t)}" for t in v.terms]
    lines += _fll_outputs(s)
    mamdani = "mamdani" in s.output_kinds
    lines += [
        "RuleBlock: rules",
        "  enabled: true",
        f"  conjunction: {_TNORM_OUT[s.and_method]}",
        f"  disjunction: {_SNORM_OUT[s.or_method]}",
        f"  implication: {_TNORM_OUT[s.imp_method] if mamdani else 'none'}",
        "  activation: General",
    ]
    lines += [_fll_rule(s, r, rule) for r, rule in enumerate(s.rules, start=1)]
    return "\n".join(lines) + "\n"


def _fll_outputs(s: FuzzySystem) -> list[str]:
    """The ``OutputVariable:`` blocks, each with its own defuzzifier."""
    lines: list[str] = []
    for o, (v, d) in enumerate(zip(s.outputs, s.no_fire_values, strict=True)):
        method = s.output_defuzz[o]
        if s.output_kinds[o] == "mamdani":
            defuzz = _DEFUZZ_OUT[method]
            if method not in ("som", "lom"):
                defuzz += f" {s.resolution}"
            agg = _AGG_OUT[s.agg_method]
        else:
            weighted = "Tsukamoto" if s.is_tsukamoto(o) else "TakagiSugeno"
            defuzz = f"{_DEFUZZ_OUT[method]} {weighted}"
            agg = "none"
        lines += [
            f"OutputVariable: {_fll_name(v.name, 'variable name')}",
            "  enabled: true",
            f"  range: {_num(v.range[0])} {_num(v.range[1])}",
            "  lock-range: false",
            f"  aggregation: {agg}",
            f"  defuzzifier: {defuzz}",
            f"  default: {_num(d)}",
            "  lock-previous: false",
        ]
        lines += [f"  term: {_fll_name(t.name, 'term name')} {_fll_term(t)}" for t in v.terms]
    return lines


def _fll_rule(s: FuzzySystem, r: int, rule: Rule) -> str:
    """One ``rule:`` line (``r`` its 1-based position, for messages)."""
    ch = rule.consequent_hedges or (1.0,) * len(rule.consequent)
    if any(not isinstance(h, str) and h != 1.0 for h in ch):
        raise FuzzyError(
            f"rule {r} hedges a conclusion with Octave's math (the output set), which FLL "
            "cannot express"
        )
    ah = rule.antecedent_hedges or (1.0,) * len(rule.antecedent)
    clauses = []
    for v, a, h in zip(s.inputs, rule.antecedent, ah, strict=True):
        if not a:
            continue
        if h == "any":  # degree 1: FuzzyLite's 'v is any', no term
            clauses.append(f"{v.name} is any")
            continue
        if isinstance(h, str):  # FuzzyLite's words, a 'not' among them
            clauses.append(f"{v.name} is {h} {v.terms[abs(a) - 1].name}")
            continue
        if h != 1.0 and h not in _HEDGE_OUT:
            raise FuzzyError(
                f"rule {r}: hedge exponent {h:g} has no FuzzyLite hedge; expected 2 (very), "
                "0.5 (somewhat), 4 or 0.25"
            )
        words = ("not " if a < 0 else "") + (f"{_HEDGE_OUT[h]} " if h != 1.0 else "")
        clauses.append(f"{v.name} is {words}{v.terms[abs(a) - 1].name}")
    concl: list[str] = []
    before: list[str] = []  # the degree's hedges so far (FuzzyLite carries them on)
    for v, c, h in zip(s.outputs, rule.consequent, ch, strict=True):
        if c < 0:
            raise FuzzyError(
                f"rule {r} concludes the complement of {v.name!r}'s term, which FLL cannot express"
            )
        if not c:
            continue
        said = h.split() if isinstance(h, str) else []
        own = said[: len(said) - len(before)]
        if said[len(own) :] != before:
            raise FuzzyError(
                f"rule {r}: the hedges of its conclusion about {v.name!r} do not carry on "
                "those of the conclusions before it, as FuzzyLite's degree does; FLL "
                "cannot express them"
            )
        before = said
        concl.append(f"{v.name} is {' '.join([*own, v.terms[c - 1].name])}")
    text = f"  rule: if {f' {rule.connective} '.join(clauses)} then {' and '.join(concl)}"
    if rule.weight != 1.0:
        text += f" with {_num(rule.weight)}"
    return text

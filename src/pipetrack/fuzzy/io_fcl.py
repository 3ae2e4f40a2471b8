"""IEC 61131-7 Fuzzy Control Language (FCL): reader and writer.

Supported structure::

    FUNCTION_BLOCK tipper
    VAR_INPUT  service : REAL; END_VAR
    VAR_OUTPUT tip : REAL; END_VAR
    FUZZIFY service
        RANGE := (0 .. 10);
        TERM poor := (0, 1) (4, 0);
        TERM good := gauss 5 1.5;
    END_FUZZIFY
    DEFUZZIFY tip
        RANGE := (0 .. 30);
        TERM cheap := (0, 0) (5, 1) (10, 0);
        METHOD : COG;
        DEFAULT := 15;
    END_DEFUZZIFY
    RULEBLOCK rules
        AND : MIN; OR : MAX; ACT : MIN; ACCU : MAX;
        RULE 1 : IF service IS poor OR service IS NOT good THEN tip IS cheap WITH 0.5;
    END_RULEBLOCK
    END_FUNCTION_BLOCK

Terms
    IEC point lists ``(x, mu) ...`` (read as ``trimf``, ``trapmf``,
    ``linsmf`` or ``linzmf`` when they have exactly that shape, otherwise as
    the piecewise-linear ``pwlmf``); singletons ``TERM a := 5;`` (Sugeno
    ``constant``); jFuzzyLogic's ``trian a b c``, ``trape a b c d``,
    ``gauss mean sigma``, ``gbell a b mean``, ``sigm gain centre``,
    ``dsigm g1 c1 g2 c2``; and, as a pipetrack extension, any MATLAB name
    with MATLAB's parameter order (``pimf 0.1 0.2 0.3 0.4``,
    ``linear p1 .. pn c``). jFuzzyLogic's ``FUNCTION formula``: a constant,
    ``linear`` or (any other formula of the inputs) ``function`` output term.
Methods
    ``METHOD`` (each ``DEFUZZIFY`` block's is its output's, ``COG`` when
    missing: ``FuzzySystem.defuzz_methods``): ``COG`` centroid, ``COA``
    bisector, ``MM`` mean of maximum,
    ``LM`` smallest (left) and ``RM`` largest (right) of maximum, ``COGS``
    Sugeno weighted average, ``WTSUM`` (extension) Sugeno weighted sum.
    ``AND``: ``MIN``/``PROD``; ``OR``: ``MAX``/``ASUM`` (= probabilistic OR,
    also read as ``PROBOR``); ``ACT``: ``MIN``/``PROD``; ``ACCU``: ``MAX``,
    ``SUM``, ``PROBOR`` (also ``ASUM``). A missing ``OR`` is the dual of
    ``AND`` and vice versa, as the standard says.
Policies
    ``DEFAULT := v`` (or ``NaN``) gives the no-fire value; a file without
    ``DEFAULT`` uses pipetrack's default (the range midpoint, as MATLAB).
    ``DEFAULT := NC`` (keep the last value) needs state and is rejected.
    ``DEFAULT = v`` alone on its line is read as jFuzzyLogic's parser
    recovers it, ``DEFAULT := v;`` (``_DEFAULT_EQ``). NaN policy, range
    policy and resolution, when not the defaults, are
    written as one comment ``(* pipetrack: nan_policy=ignore range_policy=error
    resolution=2001 *)`` which the reader understands and other tools ignore.
Rules
    Clauses joined by one kind of connective (all ``AND`` or all ``OR``),
    ``IS NOT`` (or ``NOT x IS a``) for negation, at most one clause per
    input (MATLAB's rule form); conclusions separated by ``,``; ``WITH w``.

Comments ``(* ... *)`` and ``// ...`` are skipped. Keywords are
case-insensitive.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import partial
from itertools import combinations, pairwise, repeat
from pathlib import Path
from typing import NamedTuple

from pipetrack.errors import FisFormatError, FuzzyError
from pipetrack.fuzzy._text import (
    NUMBER,
    Where,
    build,
    fmt_num,
    fmt_nums,
    parse_count,
    plain_rule_shape,
    shorten,
)
from pipetrack.fuzzy.expression import affine, bind_names, parse
from pipetrack.fuzzy.io_fll import FLL_TERM_TYPES, _hedge_form, parse_fll_term
from pipetrack.fuzzy.membership import MF_NAMES
from pipetrack.fuzzy.rules import Connective, Rule
from pipetrack.fuzzy.system import (
    DEFAULT_RESOLUTION,
    MAX_RESOLUTION,
    MIN_RESOLUTION,
    FuzzySystem,
)
from pipetrack.fuzzy.variable import Term, Variable

__all__ = ["dumps_fcl", "loads_fcl", "loads_fcl_variables"]

_TOKEN = re.compile(
    r"""
    [ \t\r\f\v]*  # spaces before a token are part of its match
    (?:
    (?P<nl>\n)
  | (?P<assign>:=)
  | (?P<range>\.\.)
  | (?P<num>[+-]?(?:\d+(?:\.(?!\.)\d*)?|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<sym>[:;(),|*/^%])
  | (?P<ws>$)
    )
    """,
    re.VERBOSE,
)
# ``DEFAULT = v`` on its own line (``;`` optional): jFuzzyLogic's lexer (fcl/Fcl.g)
# has no ``=`` token, so it reports the character and skips it, and the ANTLR 3
# parser's single-token insertion conjures the missing ``:=`` (and ``;``), which
# reads ``DEFAULT := v;``. pipetrack accepts exactly this recovery; v is Fcl.g's REAL.
_DEFAULT_EQ = re.compile(
    r"[ \t]*=[ \t]*([+-]?\d+(?:\.\d+)?(?:[eE][+-]?\d+)?)[ \t\r]*;?[ \t\r]*(?=\n|$)"
)
# A rule on one line in its plain form (``RULE 1 : IF a IS b AND c IS d THEN
# y IS e WITH 0.5;``: one connective, no NOT, no parentheses) is read as one
# token by the fast path of ``_tokens`` (``_plain_rule``); any other rule is
# tokenized as usual
# (FuzzyLite's hedges too: a rule holding one goes to the general parser)
_RULE_WORDS = frozenset(("NOT", "IS", "AND", "OR", "THEN", "WITH", "IF", "RULE", ",", ":")).union(
    ("VERY", "SOMEWHAT", "SELDOM", "EXTREMELY", "ANY")
)
_CONCL_JOINS = frozenset((",", "AND"))
# consecutive lines each holding one rule and ending at its ';'
_RULE_RUN = re.compile(r"(?:[ \t\f\v]*(?i:RULE)[ \t\f\v][^;\n]*;[ \t\r\f\v]*\n)+")
_ONE_NAME = r"(?:[0-9]+|[A-Za-z_][A-Za-z0-9_]*)"
_RULE_NAMES = re.compile(rf"{_ONE_NAME}(?: {_ONE_NAME})*")
_NUM = re.compile(NUMBER)
_COMMENT_START = re.compile(r"\(\*|/\*|//")
_PRAGMA = re.compile(r"^\s*pipetrack:\s*(.*?)\s*$", re.DOTALL)

_METHOD_IN = {
    "COG": "centroid",
    "COA": "bisector",
    "MM": "mom",
    "LM": "som",
    "RM": "lom",
    "COGS": "wtaver",
    "COGF": "wtaver",  # jFuzzyLogic: DefuzzifierCenterOfGravityFunctions, the same sum as COGS
    "WTSUM": "wtsum",
}
_METHOD_OUT = {
    "centroid": "COG",
    "bisector": "COA",
    "mom": "MM",
    "som": "LM",
    "lom": "RM",
    "wtaver": "COGS",
    "wtsum": "WTSUM",
}
# jFuzzyLogic (IEC 61131-7 and its extensions) and FuzzyLite's FCL names
# FuzzyLite's FCL: its defuzzifier class names after METHOD
_FUZZYLITE_METHODS = {
    "CENTROID": "COG",
    "BISECTOR": "COA",
    "MEANOFMAXIMUM": "MM",
    "SMALLESTOFMAXIMUM": "LM",
    "LARGESTOFMAXIMUM": "RM",
    "WEIGHTEDAVERAGE": "COGS",
    "WEIGHTEDSUM": "WTSUM",
}
_AND_IN = {
    "MIN": "min",
    "PROD": "prod",
    "BDIF": "bounded_difference",
    "DMIN": "drastic_product",
    "DPROD": "drastic_product",
    "NIPMIN": "nilpotent_minimum",
    "NMIN": "nilpotent_minimum",
    "HAMACHER": "hamacher_product",
    "HPROD": "hamacher_product",
    "EPROD": "einstein_product",
}
_OR_IN = {
    "MAX": "max",
    "ASUM": "probor",
    "PROBOR": "probor",
    "BSUM": "bounded_sum",
    "DMAX": "drastic_sum",
    "DSUM": "drastic_sum",
    "NIPMAX": "nilpotent_maximum",
    "NMAX": "nilpotent_maximum",
    "EINSTEIN": "einstein_sum",
    "ESUM": "einstein_sum",
    "HSUM": "hamacher_sum",
    "NSUM": "normalized_sum",
}
_ACT_IN = dict(_AND_IN)
_ACCU_IN = {**_OR_IN, "SUM": "sum"}
# jFuzzyLogic: "AND : X" also sets OR to X's partner and vice versa
_DUAL = {
    "min": "max",
    "prod": "probor",
    "bounded_difference": "bounded_sum",
    "drastic_product": "drastic_sum",
    "nilpotent_minimum": "nilpotent_maximum",
    "hamacher_product": "einstein_sum",
    "einstein_product": "einstein_sum",
}
_DUAL.update({v: k for k, v in list(_DUAL.items()) if k != "einstein_product"})
_JFL = {"trian": "trimf", "trape": "trapmf", "gauss": "gaussmf", "gbell": "gbellmf"}
_JFL.update({"sigm": "sigmf", "dsigm": "dsigmf", "gauss2": "gauss2mf", "cosine": "cosinemf"})

_Clause = tuple[str, str, bool, str]  # variable, term, NOT, FuzzyLite's hedge words ("")
_RawRule = tuple[list[_Clause], str, list[_Clause], float, int]


class _Tok(NamedTuple):
    kind: str
    text: str
    line: int
    up: str  # the text in capitals (keywords are case-insensitive)
    rules: tuple[_RawRule, ...] | _RuleRun | None = None  # kind "rules": read by the fast path


def _strip_comments(text: str, where: Where) -> tuple[str, list[tuple[str, int]]]:
    """Blank out comments (keeping line breaks) and collect pipetrack pragmas."""
    out: list[str] = []
    pragmas: list[tuple[str, int]] = []
    i = 0
    line = 1
    n = len(text)
    while i < n:
        # copy the text up to the next comment in one piece
        nxt = _COMMENT_START.search(text, i)
        j0 = n if nxt is None else nxt.start()
        if j0 > i:
            chunk = text[i:j0]
            out.append(chunk)
            line += chunk.count("\n")
            i = j0
            continue
        if text.startswith("(*", i):
            j = text.find("*)", i + 2)
            if j < 0:
                raise where.error("comment '(*' is never closed; expected '*)'", line)
            body = text[i + 2 : j]
            m = _PRAGMA.match(body)
            if m:
                pragmas.append((m.group(1), line))
            out.append("\n" * body.count("\n") + "  ")
            line += body.count("\n")
            i = j + 2
        elif text.startswith("/*", i):  # jFuzzyLogic's C comments
            j = text.find("*/", i + 2)
            if j < 0:
                raise where.error("comment '/*' is never closed; expected '*/'", line)
            body = text[i + 2 : j]
            out.append("\n" * body.count("\n") + "  ")
            line += body.count("\n")
            i = j + 2
        elif text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        else:
            ch = text[i]
            if ch == "\n":
                line += 1
            out.append(ch)
            i += 1
    return "".join(out), pragmas


def _tokens(text: str, where: Where, *, fast: bool = True) -> list[_Tok]:
    """The tokens of comment-free FCL text, each with its line.

    With ``fast``, a plain one-line rule (``_SIMPLE_RULE``) becomes a single
    token of kind ``"rule"`` holding the rule already read: a 1,000-rule file
    is then about 2,000 tokens instead of 20,000. Everything else is
    tokenized one token at a time, as with ``fast=False``.
    """
    toks: list[_Tok] = []
    append = toks.append
    line = 1
    pos = 0
    n = len(text)
    match = _TOKEN.match
    tried_until = 0
    while pos < n:
        m = match(text, pos)
        if m is None:
            break
        kind = m.lastgroup
        if kind == "nl":
            line += 1
        elif kind == "ws":
            pos = m.end()
            break
        elif kind is not None:
            text_ = m.group(kind)
            up = text_.upper()
            if fast and up == "RULE":
                start = m.start(kind)
                if start >= tried_until and (pos == 0 or text[pos - 1] == "\n"):
                    run = _RULE_RUN.match(text, pos)
                    if run is not None:
                        raws = _rule_run(run.group(), line)
                        if raws is not None:
                            append(_Tok("rules", run.group(), line, up, raws))
                            line += len(raws.lines)
                            pos = run.end()
                            continue
                        tried_until = run.end()  # not one shape: rule by rule
                end = text.find(";", pos)
                nl = text.find("\n", pos)
                if end >= 0 and (nl < 0 or end < nl):
                    raw = _plain_rule(text[start:end], line)
                    if raw is not None:
                        append(_Tok("rules", text[start : end + 1], line, up, (raw,)))
                        pos = end + 1
                        continue
            if up == "FUNCTION" and toks and toks[-1].kind == "assign":
                # jFuzzyLogic's FUNCTION term: the formula up to ';' is one token
                # (its + and - are no FCL tokens), parsed by the expression language
                end = text.find(";", m.end())
                if end >= 0:
                    append(_Tok(kind, text_, line, up))
                    formula = text[m.end() : end]
                    append(_Tok("formula", formula.strip(), line, formula.upper()))
                    line += formula.count("\n")
                    pos = end
                    continue
            if up == "DEFAULT" and (rec := _DEFAULT_EQ.match(text, m.end())) is not None:
                value = rec.group(1)
                append(_Tok(kind, text_, line, up))
                append(_Tok("assign", ":=", line, ":="))
                append(_Tok("num", value, line, value.upper()))
                append(_Tok("sym", ";", line, ";"))
                pos = rec.end()
                continue
            append(_Tok(kind, text_, line, up))
        pos = m.end()
    if pos < n and not text[pos:].isspace():
        bad = pos + len(text[pos:]) - len(text[pos:].lstrip(" \t\r\f\v"))
        start = text.rfind("\n", 0, bad) + 1
        end = text.find("\n", bad)
        here = text[start : n if end < 0 else end].strip()
        raise where.error(
            f"unexpected character {text[bad]!r} in {shorten(here, limit=60)!r}; expected an FCL "
            "token (a name, a number or one of := .. : ; ( ) , | * / ^ %)",
            line,
        )
    return toks


def _rule_run(text: str, line: int) -> _RuleRun | None:
    """The rules of a run of lines ``RULE ... ;`` (``_RULE_RUN``) all of one plain shape.

    Generated files (and the 1,000-rule bench file) hold rules of one shape,
    ``RULE n : IF v IS t AND v IS t THEN v IS t;``: all their words are split
    at once and checked column by column (every line's fourth word ``IF``,
    ...), so that no Python code runs per word. The first line's shape is
    checked by ``_plain_rule``; None if any line differs (the caller then
    reads the lines one by one).
    """
    n_lines = text.count("\n")
    spaced = text.replace(",", " , ").replace(":", " : ").replace(";", " ; ")
    w = spaced.split()
    u = spaced.upper().split()
    width = len(w) // n_lines
    if len(w) != width * n_lines or len(u) != len(w) or u.count(";") != n_lines:
        return None
    if u[width - 1 :: width].count(";") != n_lines:
        return None  # every line ends at its own ';' at the same place: one width
    first = _plain_rule(" ".join(w[: width - 1]), line)
    if first is None:
        return None
    k = u.index("THEN")
    has_weight = u[width - 3] == "WITH"
    end = width - 3 if has_weight else width - 1
    every = n_lines
    fixed = [(2, ":"), (3, "IF"), (k, "THEN")]
    fixed += [(c, "IS") for c in range(5, k, 4)] + [(c, "IS") for c in range(k + 2, end, 4)]
    fixed += [(c, u[c]) for c in range(7, k, 4)]  # the connective, as on the first line
    if has_weight:
        fixed.append((width - 3, "WITH"))
    for c, word in fixed:
        if u[c::width].count(word) != every:
            return None
    names = [c for c in range(4, k, 2)] + [c for c in range(k + 1, end, 2)]
    if not all(_RULE_WORDS.isdisjoint(u[c::width]) for c in names):
        return None
    if not all(_CONCL_JOINS.issuperset(u[c::width]) for c in range(k + 4, end, 4)):
        return None
    if _RULE_NAMES.fullmatch(" ".join(w[1::width])) is None:
        return None
    weights: list[float] = [1.0] * n_lines
    if has_weight:
        wt = u[width - 2 :: width]
        if not all(map(_NUM.fullmatch, wt)):
            return None
        weights = list(map(float, wt))
    return _RuleRun(
        [w[c::width] for c in range(4, k, 4)],
        [w[c::width] for c in range(6, k, 4)],
        [w[c::width] for c in range(k + 1, end, 4)],
        [w[c::width] for c in range(k + 3, end, 4)],
        first[1],
        weights,
        list(range(line, line + n_lines)),
    )


@dataclass
class _RuleRun:
    """Rules of one plain shape, as columns of words (``_rule_run``): clause k's variables
    are ``in_vars[k]``, one per rule, its terms ``in_terms[k]``; the same for the
    conclusions."""

    in_vars: list[list[str]]
    in_terms: list[list[str]]
    out_vars: list[list[str]]
    out_terms: list[list[str]]
    connective: str
    weights: list[float]
    lines: list[int]

    def expand(self) -> list[_RawRule]:
        """One raw rule per line, as the general parser gives them."""
        cond = [
            list(zip(vs, ts, repeat(False), repeat("")))
            for vs, ts in zip(
                zip(*self.in_vars, strict=True), zip(*self.in_terms, strict=True), strict=True
            )
        ]
        concl = [
            list(zip(vs, ts, repeat(False), repeat("")))
            for vs, ts in zip(
                zip(*self.out_vars, strict=True), zip(*self.out_terms, strict=True), strict=True
            )
        ]
        n = len(self.lines)
        return list(zip(cond, [self.connective] * n, concl, self.weights, self.lines, strict=True))


def _plain_rule(text: str, line: int) -> _RawRule | None:
    """The rule in ``text`` (up to its ``;``) if it has the plain form, else None.

    The words are checked as lists, in a few C-level calls: ``IS`` at every
    fourth place, one connective, no keyword where a name belongs (so a
    ``NOT`` or a parenthesis sends the rule to the general parser). Names are
    not checked here: one that is not a variable or a term fails in
    ``_assemble``, and ``loads_fcl`` then reads the file again token by token,
    so that the message is the general parser's.
    """
    spaced = text.replace(",", " , ").replace(":", " : ")
    w = spaced.split()
    u = spaced.upper().split()
    if len(w) < 11 or len(u) != len(w) or u[2] != ":" or u[3] != "IF" or "THEN" not in u:
        return None
    if not (w[1].isascii() and (w[1].isdigit() or w[1].isidentifier())):
        return None
    k = u.index("THEN")
    shape = plain_rule_shape(
        u[4:k],
        u[k + 1 :],
        is_word="IS",
        with_word="WITH",
        connectives=("AND", "OR"),
        joins=_CONCL_JOINS,
        keywords=_RULE_WORDS,
    )
    if shape is None:
        return None
    weight, conn, n = shape
    cw, rw = w[4:k], w[k + 1 : k + 1 + n]
    clauses = list(zip(cw[0::4], cw[2::4], repeat(False), repeat("")))
    concl = list(zip(rw[0::4], rw[2::4], repeat(False), repeat("")))
    return clauses, conn.lower(), concl, weight, line


class _Parser:
    def __init__(self, toks: list[_Tok], where: Where) -> None:
        self.toks = toks
        self.i = 0
        self.n = len(toks)
        self.where = where
        self.fuzzylite = False  # a FuzzyLite term class was read
        self.inputs: list[str] = []  # VAR_INPUT names so far (FUNCTION terms use them)
        # jFuzzyLogic's dynamic ID parameters (an input's name as a term parameter),
        # bound to values by the caller (loads_fcl(..., parameters=...))
        self.parameters: Mapping[str, float] = {}
        self.used_parameters: set[str] = set()
        self.point_extent: tuple[float, float] | None = None  # the last point list's x range

    @property
    def line(self) -> int | None:
        if self.i < len(self.toks):
            return self.toks[self.i].line
        return self.toks[-1].line if self.toks else None

    def peek(self, k: int = 0) -> _Tok | None:
        j = self.i + k
        return self.toks[j] if j < self.n else None

    def at(self, *words: str) -> bool:
        i = self.i
        return i < self.n and self.toks[i].up in words

    def next(self, what: str) -> _Tok:
        t = self.peek()
        if t is None:
            raise self.where.error(f"unexpected end of file; expected {what}", self.line)
        self.i += 1
        return t

    def expect(self, word: str) -> _Tok:
        t = self.next(repr(word))
        if t.up != word.upper():
            raise self.where.error(f"found {t.text!r}; expected {word!r}", t.line)
        return t

    def name(self, what: str) -> _Tok:
        t = self.next(what)
        if t.kind != "name":
            raise self.where.error(f"found {t.text!r}; expected {what}", t.line)
        return t

    def number(self, what: str) -> float:
        t = self.next(what)
        if t.kind == "num":
            return float(t.text)
        raise self.where.error(f"found {t.text!r}; expected {what} (a number)", t.line)

    def take_point_extent(self) -> tuple[float, float] | None:
        """The x range of the point list just read (None if the term was none), then reset."""
        extent, self.point_extent = self.point_extent, None
        return extent

    def value(self, what: str) -> float:
        """A number, or the name of a bound parameter (jFuzzyLogic's ``Value``: REAL or ID)."""
        t = self.peek()
        if t is not None and t.kind == "name":
            self.next(what)
            if t.text in self.parameters:
                self.used_parameters.add(t.text)
                return float(self.parameters[t.text])
            if t.text in self.inputs:
                raise self.where.error(
                    f"{what} is input {t.text!r}, a jFuzzyLogic dynamic parameter (its value at "
                    "evaluation time); pipetrack reads it bound to a value, "
                    f"loads_fcl(..., parameters={{{t.text!r}: value}}); expected a number",
                    t.line,
                )
            raise self.where.error(f"found {t.text!r}; expected {what} (a number)", t.line)
        return self.number(what)

    def error(self, message: str, line: int | None = None) -> Exception:
        return self.where.error(message, self.line if line is None else line)


@dataclass
class _VarSpec:
    name: str
    line: int
    output: bool
    range: tuple[float, float] | None = None
    range_line: int | None = None
    terms: list[tuple[Term, int]] | None = None
    method: tuple[str, int] | None = None
    default: float | None = None
    lock_range: bool = False
    extents: dict[str, tuple[float, float]] = field(default_factory=dict)


def _points_term(name: str, pts: list[tuple[float, float]], p: _Parser, line: int) -> Term:
    # drop flat leading/trailing points: FCL extends the end values anyway
    while len(pts) > 2 and pts[0][1] == pts[1][1]:
        pts = pts[1:]
    while len(pts) > 2 and pts[-1][1] == pts[-2][1]:
        pts = pts[:-1]
    xs = [x for x, _ in pts]
    ys = [y for _, y in pts]
    strictly = all(b > a for a, b in pairwise(xs))
    shape: tuple[str, tuple[float, ...]] | None = None
    if strictly and ys == [0.0, 1.0, 0.0]:
        shape = ("trimf", tuple(xs))
    elif strictly and ys == [0.0, 1.0, 1.0, 0.0]:
        shape = ("trapmf", tuple(xs))
    elif strictly and ys == [0.0, 1.0]:
        shape = ("linsmf", tuple(xs))
    elif strictly and ys == [1.0, 0.0]:
        shape = ("linzmf", tuple(xs))
    if shape is not None:
        mf, params = shape
        return build(partial(Term, name, mf, params), p.where, line)
    if len(pts) == 1:
        raise p.error(f"term {name!r} has a single point; expected two or more", line)
    flat = tuple(v for pt in pts for v in pt)
    return build(partial(Term, name, "pwlmf", flat), p.where, line)


def _function_term(name: str, formula: _Tok, p: _Parser) -> Term:
    """jFuzzyLogic's ``FUNCTION`` term: a singleton at the formula's value.

    ``MembershipFunctionFuncion`` evaluates the formula (numbers, the input
    variables' current values, ``+ - * / ^ %``, ``exp ln log sin cos tan
    abs``) and puts a singleton there. Without variables it is a constant
    singleton; affine in the inputs, a Sugeno ``linear`` output
    (``p . x + c``); any other formula of the inputs, a Takagi-Sugeno
    ``function`` term (as FuzzyLite's ``Function`` output, with
    jFuzzyLogic's functions). All three are exact under ``COGS``; in
    ``FUZZIFY`` or under ``COG`` the last two are errors (``_term_item``,
    ``_check_no_singleton``).
    """
    p.expect(";")
    return _formula_term(name, formula.text, tuple(p.inputs), p.where, formula.line)


def _formula_term(name: str, text: str, inputs: tuple[str, ...], where: Where, line: int) -> Term:
    """A FUNCTION's formula of ``inputs``: a constant, ``linear`` or ``function`` term."""
    try:
        expr = parse(text, function_set="jfuzzylogic", variables=inputs)
    except FuzzyError as exc:
        raise where.error(f"term {name!r}: FUNCTION {exc}", line) from exc
    form = affine(expr, inputs)
    if form is None:
        make = partial(
            Term,
            name,
            "function",
            (),
            formula=text,
            variables=inputs,
            function_set="jfuzzylogic",
        )
        return build(make, where, line)
    coeffs, c = form
    if not any(coeffs):
        return build(partial(Term, name, "constant", (c,)), where, line)
    return build(partial(Term, name, "linear", (*coeffs, c)), where, line)


def _term(p: _Parser) -> tuple[Term, int]:
    start = p.expect("TERM")
    name = p.name("a term name").text
    p.expect(":=")
    t = p.peek()
    if t is None:
        raise p.error(f"term {name!r} has no definition")
    if t.text == "(":
        pts: list[tuple[float, float]] = []
        while p.at("("):
            p.next("(")
            x = p.value("a point's x")
            p.expect(",")
            y = p.value("a point's membership")
            p.expect(")")
            pts.append((x, y))
        p.expect(";")
        p.point_extent = (min(x for x, _ in pts), max(x for x, _ in pts))
        return _points_term(name, pts, p, start.line), start.line
    if t.kind == "num":
        value = p.number("a singleton value")
        p.expect(";")
        return build(partial(Term, name, "constant", (value,)), p.where, start.line), start.line
    ftok = p.name("a membership function")
    fname = ftok.text
    low = fname.lower()
    if low == "function" and p.peek() is not None and p.peek().kind == "formula":  # type: ignore[union-attr]
        return _function_term(name, p.next("a formula"), p), start.line
    if low in ("function", "singletons"):
        raise p.error(
            f"term {name!r}: jFuzzyLogic's {fname.upper()} terms are not supported "
            "(expected a point list, a number or a named membership function)",
            start.line,
        )
    if p.at(";") and fname in p.parameters:  # a singleton at a bound parameter
        p.used_parameters.add(fname)
        value = float(p.parameters[fname])
        return build(partial(Term, name, "constant", (value,)), p.where, start.line), start.line
    if p.at(";") and low not in _JFL and low not in MF_NAMES and fname not in FLL_TERM_TYPES:
        raise p.error(
            f"term {name!r} := {fname}: a singleton named by a variable (jFuzzyLogic's dynamic "
            "ID parameter) is not supported; expected a number",
            start.line,
        )
    params: list[float] = []
    while not p.at(";"):
        params.append(p.value(f"a parameter of {fname}"))
    p.expect(";")
    if fname in FLL_TERM_TYPES:  # FuzzyLite's FCL: its class names, FLL parameter order
        p.fuzzylite = True
        text = f"{name} {fname} {' '.join(repr(v) for v in params)}"
        return parse_fll_term(text, start.line, 0, p.where), start.line
    if low in _JFL:
        mf = _JFL[low]
        if mf == "dsigmf" and len(params) == 4:
            return build(partial(_dsigm_term, name, *params), p.where, start.line), start.line
        if mf == "gaussmf" and len(params) == 2:  # jFuzzyLogic: mean, sigma
            params = params[::-1]
        elif mf == "gauss2mf" and len(params) == 4:  # mean1 sigma1 mean2 sigma2
            params = [params[1], params[0], params[3], params[2]]
        elif mf == "cosinemf" and len(params) == 2:  # COSINE t c: support c +- t
            params = [params[1], 2.0 * params[0]]
    elif low in MF_NAMES:
        mf = low
    else:
        raise p.error(
            f"term {name!r}: unknown membership function {fname!r}; expected a point list, "
            "a number, trian/trape/gauss/gauss2/gbell/sigm/dsigm/cosine, a FuzzyLite term "
            "class or a MATLAB name",
            start.line,
        )
    return build(partial(Term, name, mf, tuple(params)), p.where, start.line), start.line


def _dsigm_is_abs(a1: float, c1: float, a2: float, c2: float) -> bool:
    """Whether sigmoid 1 is never below sigmoid 2, so ``max(s1 - s2, 0) == |s1 - s2|``.

    ``s1 >= s2`` everywhere iff ``a1 (x - c1) >= a2 (x - c2)`` for every x,
    that is ``a1 == a2`` and ``a1 (c2 - c1) >= 0``.
    """
    return a1 == a2 and a1 * (c2 - c1) >= 0


def _dsigm_formula(a1: float, c1: float, a2: float, c2: float) -> str:
    s1 = f"1 / (1 + exp(-({a1!r}) * (x - ({c1!r}))))"
    s2 = f"1 / (1 + exp(-({a2!r}) * (x - ({c2!r}))))"
    return f"max({s1} - {s2}, 0)"


_NUM_RE = r"([-+0-9.eEinfa]+)"
_DSIGM_FORMULA = re.compile(
    rf"max\(1 / \(1 \+ exp\(-\({_NUM_RE}\) \* \(x - \({_NUM_RE}\)\)\)\) - "
    rf"1 / \(1 \+ exp\(-\({_NUM_RE}\) \* \(x - \({_NUM_RE}\)\)\)\), 0\)"
)
_SINGLETON_FORMULA = re.compile(rf"eq\(x, {_NUM_RE}\)")


def _dsigm_term(name: str, a1: float, c1: float, a2: float, c2: float) -> Term:
    """jFuzzyLogic's ``DSIGM a1 c1 a2 c2``: ``max(s1 - s2, 0)``.

    ``MembershipFunctionDifferenceSigmoidal.membership`` clips the difference
    at 0, where MATLAB's ``dsigmf`` takes its absolute value: the same when
    ``_dsigm_is_abs``, else a ``function`` term holding jFuzzyLogic's formula
    (which the FCL writer turns back into ``DSIGM``).
    """
    if _dsigm_is_abs(a1, c1, a2, c2):
        return Term(name, "dsigmf", (a1, c1, a2, c2))
    return Term(name, "function", (), formula=_dsigm_formula(a1, c1, a2, c2))


def _is_fcl_function(term: Term) -> bool:
    """Whether ``term`` is a jFuzzyLogic ``FUNCTION`` of the inputs (not constant or affine)."""
    return term.mf == "function" and term.function_set == "jfuzzylogic"


def _formula_params(term: Term) -> tuple[str, tuple[float, ...]] | None:
    """``("dsigm", params)`` or ``("singleton", (v,))`` for the reader's own formula terms."""
    if term.mf != "function" or term.function_set != "fuzzylite":
        return None
    m = _DSIGM_FORMULA.fullmatch(term.formula)
    if m:
        return "dsigm", tuple(float(g) for g in m.groups())
    m = _SINGLETON_FORMULA.fullmatch(term.formula)
    if m:
        return "singleton", (float(m.group(1)),)
    return None


def _range(p: _Parser) -> tuple[float, float]:
    p.expect("RANGE")
    if p.at(":="):
        p.next(":=")
    p.expect("(")
    lo = p.number("the range's low end")
    p.expect("..")
    hi = p.number("the range's high end")
    p.expect(")")
    p.expect(";")
    return lo, hi


def _term_universe(term: Term) -> tuple[float, float] | None:
    """A term's extent as jFuzzyLogic estimates it (``MembershipFunction*.estimateUniverse``)."""
    p = term.params
    mf = term.mf
    own = _formula_params(term)
    if own is not None:  # DSIGM or an input singleton
        mf, p = ("dsigmf", own[1]) if own[0] == "dsigm" else ("constant", own[1])
    elif _is_fcl_function(term):  # MembershipFunctionFuncion.estimateUniverse: its value
        at = float(term.expression.evaluate(dict.fromkeys(term.variables, 0.0)))
        return (at, at) if math.isfinite(at) else None  # the inputs at 0, as for linear
    elif mf == "function":
        return None
    if mf == "gaussmf":
        return p[1] - 4 * abs(p[0]), p[1] + 4 * abs(p[0])
    if mf == "gauss2mf":
        return p[1] - 4 * abs(p[0]), p[3] + 4 * abs(p[2])
    if mf == "gbellmf":
        half = abs(p[0]) * 999.0 ** (1.0 / (2.0 * p[1]))
        return p[2] - half, p[2] + half
    if mf == "sigmf":
        return p[1] - 9.0 / abs(p[0]) if p[0] else p[1], p[1] + 9.0 / abs(p[0]) if p[0] else p[1]
    if mf == "dsigmf":
        lo = min(p[1] - 9.0 / abs(p[0]), p[3] - 9.0 / abs(p[2])) if p[0] and p[2] else p[1]
        hi = max(p[1] + 9.0 / abs(p[0]), p[3] + 9.0 / abs(p[2])) if p[0] and p[2] else p[3]
        return lo, hi
    if mf == "cosinemf":
        return p[0] - 0.5 * p[1], p[0] + 0.5 * p[1]
    if mf == "pwlmf":
        return min(p[0::2]), max(p[0::2])
    if mf == "constant":
        return p[0], p[0]
    if mf == "linear":  # MembershipFunctionFuncion.estimateUniverse: its value, inputs at 0
        return p[-1], p[-1]
    return min(p), max(p)


def _inferred_range(spec: _VarSpec, where: Where) -> tuple[float, float]:
    """No RANGE: the union of the terms' extents (jFuzzyLogic's universe estimation)."""
    ends = [
        u
        for term, _ in spec.terms or []
        if (u := spec.extents.get(term.name) or _term_universe(term)) is not None
    ]
    if not ends:
        raise where.error(
            f"variable {spec.name!r} has no RANGE and no terms to estimate one from; "
            "expected RANGE := (low .. high); or terms",
            spec.line,
        )
    lo, hi = min(u[0] for u in ends), max(u[1] for u in ends)
    if lo == hi:
        # every term sits at one point (jFuzzyLogic's testDeMorgan files: "(0, 1) (0, 1)";
        # FUNCTION outputs evaluated at zero inputs): jFuzzyLogic keeps a zero-width
        # universe, where every sample is that point; pipetrack widens it to +-0.5, as
        # for MATLAB's Sugeno Range=[0 0]
        return lo - 0.5, hi + 0.5
    return lo, hi


def loads_fcl(
    text: str, *, path: str | Path | None = None, parameters: Mapping[str, float] | None = None
) -> FuzzySystem:
    """Parse FCL text (one ``FUNCTION_BLOCK``).

    Parameters
    ----------
    text
        The text.
    path
        Where it came from, for error messages.
    parameters
        Values for jFuzzyLogic's dynamic parameters: an input named where a
        term takes a number (``TERM good := (inputZeroMin, 0) ...``,
        ``GAUSS meanGood stdGood``) reads as the value given here. jFuzzyLogic
        reads the input's current value at every evaluation; pipetrack's
        systems are stateless, so the values are fixed when the file is read,
        and a bound input with no ``FUZZIFY`` block is not an input of the
        system. None: such a parameter is an error naming the input.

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
    clean, pragmas = _strip_comments(text, where)
    toks = _tokens(clean, where)
    bound = dict(parameters or {})
    try:
        return _parse(toks, pragmas, where, parameters=bound)
    except FisFormatError:
        if not any(t.rules is not None for t in toks):
            raise
        # a bad file: read it again token by token, so that the message is the
        # one the general parser gives (the fast path only shortens valid rules)
        return _parse(_tokens(clean, where, fast=False), pragmas, where, parameters=bound)


def loads_fcl_variables(
    text: str, *, path: str | Path | None = None, parameters: Mapping[str, float] | None = None
) -> tuple[Variable, ...]:
    """The variables of FCL text's first ``FUNCTION_BLOCK``, without building a system.

    jFuzzyLogic reads a block that only defines membership functions (a
    ``FUZZIFY`` block and no output or rules, as its JUnit test files do);
    a :class:`~pipetrack.fuzzy.system.FuzzySystem` needs an output, so
    :func:`loads_fcl` rejects such a file. This reads the same text with the
    same rules (terms, universes estimated as jFuzzyLogic does) and returns
    the variables that have a ``FUZZIFY`` or ``DEFUZZIFY`` block, in the order
    they were declared.

    Parameters
    ----------
    text
        The text.
    path
        Where it came from, for error messages.
    parameters
        Values for jFuzzyLogic's dynamic parameters, as in :func:`loads_fcl`.

    Returns
    -------
    tuple of Variable
        The inputs, then the outputs.

    Raises
    ------
    FisFormatError
        Malformed or unsupported text, naming the file, the line and what was
        expected.
    """
    where = Where(path)
    clean, _ = _strip_comments(text, where)
    p = _Parser(_tokens(clean, where, fast=False), where)
    p.parameters = dict(parameters or {})
    block = _read_block(p)
    names = block.order_in + block.order_out
    return tuple(_variable(block.specs[n], where) for n in names if block.specs[n].terms)


def _parse(
    toks: list[_Tok],
    pragmas: list[tuple[str, int]],
    where: Where,
    *,
    parameters: Mapping[str, float] | None = None,
) -> FuzzySystem:
    p = _Parser(toks, where)
    p.parameters = dict(parameters or {})
    first = _function_block(p, pragmas, where)
    # jFuzzyLogic files may hold several function blocks: the first is the
    # system, the others are read (so their errors are reported) and dropped
    while p.at("FUNCTION_BLOCK"):
        _function_block(p, [], where)
    if p.peek() is not None:
        raise p.error("text after END_FUNCTION_BLOCK; expected another FUNCTION_BLOCK or the end")
    return first


@dataclass
class _Block:
    """One FUNCTION_BLOCK as read, before it becomes a system (``_assemble``)."""

    name: str
    line: int
    specs: dict[str, _VarSpec] = field(default_factory=dict)
    order_in: list[str] = field(default_factory=list)
    order_out: list[str] = field(default_factory=list)
    ops: dict[str, tuple[str, int]] = field(default_factory=dict)
    rules_raw: list[_RawRule | _RuleRun | _DnfRule] = field(default_factory=list)
    fuzzylite: bool = False  # FuzzyLite's FCL constructs (ACCU or LOCK in DEFUZZIFY)
    parameters: Mapping[str, float] = field(default_factory=dict)  # bound dynamic parameters


_BLOCK_WORDS = ("VAR_INPUT", "VAR_OUTPUT", "FUZZIFY", "DEFUZZIFY", "RULEBLOCK")


def _function_block(p: _Parser, pragmas: list[tuple[str, int]], where: Where) -> FuzzySystem:
    """Read one FUNCTION_BLOCK and assemble it into a system."""
    block = _read_block(p)
    return _assemble(block, pragmas, where, _dialect(block, p, pragmas))


def _dialect(block: _Block, p: _Parser, pragmas: list[tuple[str, int]]) -> str:
    """``"pipetrack"`` (its pragma comment), ``"fuzzylite"`` or ``"jfuzzylogic"``."""
    if pragmas:  # written by pipetrack
        return "pipetrack"
    fuzzylite = block.fuzzylite or p.fuzzylite
    fuzzylite = fuzzylite or any(
        t.mf in ("spikemf", "concavemf", "rampmf", "rectmf")
        for spec in block.specs.values()
        for t, _ in spec.terms or []
    )
    return "fuzzylite" if fuzzylite else "jfuzzylogic"


def _read_block(p: _Parser) -> _Block:
    """The declarations of one FUNCTION_BLOCK, up to its END_FUNCTION_BLOCK."""
    start = p.expect("FUNCTION_BLOCK")
    name = "Untitled"  # no name: MATLAB's default
    nxt = p.peek()
    if (
        nxt is not None
        and nxt.kind == "name"
        and nxt.up not in (*_BLOCK_WORDS, "END_FUNCTION_BLOCK")
    ):
        name = p.next("the function block's name").text  # optional in jFuzzyLogic's Fcl.g
    block = _Block(name, start.line)
    while not p.at("END_FUNCTION_BLOCK"):
        t = p.next("VAR_INPUT, VAR_OUTPUT, FUZZIFY, DEFUZZIFY, RULEBLOCK or END_FUNCTION_BLOCK")
        word = t.text.upper()
        if word in ("VAR_INPUT", "VAR_OUTPUT"):
            _var_block(p, block, output=word == "VAR_OUTPUT")
        elif word in ("FUZZIFY", "DEFUZZIFY"):
            _fuzzify_block(p, block, word)
        elif word == "RULEBLOCK":
            _rule_block(p, block)
        else:
            raise p.error(
                f"found {t.text!r}; expected VAR_INPUT, VAR_OUTPUT, FUZZIFY, DEFUZZIFY, "
                "RULEBLOCK or END_FUNCTION_BLOCK",
                t.line,
            )
    p.expect("END_FUNCTION_BLOCK")
    block.parameters = dict(p.parameters)
    return block


def _var_block(p: _Parser, block: _Block, *, output: bool) -> None:
    """``VAR_INPUT`` / ``VAR_OUTPUT``: ``name : REAL;`` lines, each optionally with a RANGE."""
    while not p.at("END_VAR"):
        v = p.name("a variable name")
        p.expect(":")
        p.name("a type (REAL)")
        if p.at("RANGE"):  # VAR_INPUT x : REAL RANGE(...) is not IEC; be strict
            raise p.error("RANGE belongs in FUZZIFY/DEFUZZIFY or after the ';'")
        p.expect(";")
        if v.text in block.specs:
            raise p.error(f"variable {v.text!r} declared twice", v.line)
        spec = _VarSpec(v.text, v.line, output)
        if p.at("RANGE"):  # jFuzzyLogic's Fcl.g: var_def : ID ':' type ';' (range)?
            spec.range_line = p.line
            spec.range = _range(p)
        block.specs[v.text] = spec
        (block.order_out if output else block.order_in).append(v.text)
        p.inputs = list(block.order_in)
    p.expect("END_VAR")


def _fuzzify_block(p: _Parser, block: _Block, word: str) -> None:
    """``FUZZIFY v ... END_FUZZIFY`` or ``DEFUZZIFY v ... END_DEFUZZIFY``."""
    v = p.name("a variable name")
    spec = block.specs.get(v.text)
    if spec is None:
        raise p.error(f"{word} {v.text!r}: variable not declared in VAR_INPUT/VAR_OUTPUT", v.line)
    if spec.output != (word == "DEFUZZIFY"):
        raise p.error(
            f"{word} {v.text!r}: it is declared as an {'output' if spec.output else 'input'}",
            v.line,
        )
    if spec.terms is not None:
        raise p.error(f"{word} {v.text!r} given twice", v.line)
    spec.terms = []
    end = "END_" + word
    while not p.at(end):
        if p.at("TERM"):
            _term_item(p, spec, v.text)
        elif p.at("RANGE"):
            spec.range_line = p.line
            spec.range = _range(p)
        elif p.at("METHOD") and spec.output:
            _method_item(p, spec)
        elif p.at("DEFAULT") and spec.output:
            _default_item(p, spec)
        elif p.at("ACCU") and spec.output:  # FuzzyLite writes ACCU here
            _accu_item(p, block)
        elif p.at("LOCK"):  # FuzzyLite: LOCK : PREVIOUS | RANGE
            _lock_item(p, spec)
            block.fuzzylite = True
        else:
            tok = p.next("TERM, RANGE, METHOD or DEFAULT")
            raise p.error(
                f"found {tok.text!r} in {word}; expected TERM, RANGE, METHOD or DEFAULT", tok.line
            )
    p.expect(end)


def _term_item(p: _Parser, spec: _VarSpec, var: str) -> None:
    """One ``TERM``, with its extent when it is a point list (jFuzzyLogic's universe)."""
    assert spec.terms is not None
    p.point_extent = None
    spec.terms.append(_term(p))
    extent = p.take_point_extent()
    term, line = spec.terms[-1]
    if not spec.output and term.mf == "constant":
        # a singleton in FUZZIFY: membership 1 at exactly v, else 0
        # (MembershipFunctionSingleton.membership); FuzzyLite's eq(x, v)
        v = term.params[0]
        term = build(
            partial(Term, term.name, "function", (), formula=f"eq(x, {v!r})"), p.where, line
        )
        spec.terms[-1] = (term, line)
    if not spec.output and (term.mf == "linear" or _is_fcl_function(term)):
        raise p.error(
            f"term {term.name!r} of input {var!r}: a FUNCTION of the inputs in FUZZIFY (a "
            "singleton that moves with the inputs) is not supported; expected a formula of "
            "numbers only",
            line,
        )
    if extent is not None:  # a point list: jFuzzyLogic's universe is its x range
        spec.extents[term.name] = extent


def _method_item(p: _Parser, spec: _VarSpec) -> None:
    line = p.line or 0
    p.next("METHOD")
    p.expect(":")
    m = p.name("a defuzzification method").text.upper()
    m = _FUZZYLITE_METHODS.get(m, m)
    if m not in _METHOD_IN:
        raise p.error(
            f"METHOD {m!r} is not supported; expected one of {', '.join(_METHOD_IN)}", line
        )
    spec.method = (m, line)
    p.expect(";")


def _default_item(p: _Parser, spec: _VarSpec) -> None:
    line = p.line or 0
    p.next("DEFAULT")
    if not p.at(":="):
        tok = p.next("':='")
        raise p.error(
            f"DEFAULT {tok.text}...: expected 'DEFAULT := value;' (jFuzzyLogic's parser only "
            "recovers from this with an error message)",
            line,
        )
    p.expect(":=")
    tok = p.next("a default value")
    if tok.kind == "num":
        spec.default = float(tok.text)
    elif tok.text.upper() == "NAN":
        spec.default = float("nan")
    elif tok.text.upper() == "NC":
        raise p.error(
            "DEFAULT := NC (keep the previous value) needs state; expected a number or NaN", line
        )
    else:
        raise p.error(f"DEFAULT := {tok.text!r}; expected a number or NaN", line)
    if p.at("|"):  # FuzzyLite: DEFAULT := v | NC
        raise p.error(
            "DEFAULT := ... | NC (FuzzyLite: keep the previous value when no rule fires) needs "
            "state, which pipetrack's systems do not have; expected DEFAULT := value;",
            line,
        )
    p.expect(";")


def _accu_item(p: _Parser, block: _Block) -> None:
    """FuzzyLite's ``ACCU : X;`` in a DEFUZZIFY block: one setting for the system."""
    line = p.line or 0
    p.next("ACCU")
    p.expect(":")
    val = p.name("the ACCU method").text.upper()
    p.expect(";")
    if "ACCU" in block.ops and block.ops["ACCU"][0] != val:
        raise p.error(
            f"ACCU is {block.ops['ACCU'][0]} for one output and {val} for another; "
            "expected one setting for the whole system",
            line,
        )
    block.ops["ACCU"] = (val, line)
    block.fuzzylite = True


def _lock_item(p: _Parser, spec: _VarSpec) -> None:
    line = p.line or 0
    p.next("LOCK")
    p.expect(":")
    locks = [p.name("PREVIOUS or RANGE").text.upper()]
    while p.at(","):
        p.next(",")
        locks.append(p.name("PREVIOUS or RANGE").text.upper())
    p.expect(";")
    for lock in locks:
        if lock == "PREVIOUS":
            raise p.error(
                "LOCK : PREVIOUS keeps the previous output (state), which pipetrack's systems "
                "do not have; expected LOCK : RANGE or none",
                line,
            )
        if lock != "RANGE":
            raise p.error(f"LOCK : {lock}; expected PREVIOUS or RANGE", line)
    spec.lock_range = not spec.output


def _rule_block(p: _Parser, block: _Block) -> None:
    """``RULEBLOCK [name] ... END_RULEBLOCK``: operators and rules."""
    nxt = p.peek()
    operators = ("AND", "OR", "ACT", "ACCU", "RULE", "END_RULEBLOCK")
    if nxt is not None and nxt.kind == "name" and not p.at(*operators):
        p.next("the rule block's name")  # optional in practice (jFuzzyLogic's junit files)
    while not p.at("END_RULEBLOCK"):
        if p.at("AND", "OR", "ACT", "ACCU"):
            key_tok = p.next("an operator")
            key = key_tok.text.upper()
            p.expect(":")
            val = p.name(f"the {key} method").text.upper()
            p.expect(";")
            if key in block.ops and block.ops[key][0] != val:
                raise p.error(
                    f"{key} is {block.ops[key][0]} in one rule block and {val} in another; "
                    "expected one setting for the whole system",
                    key_tok.line,
                )
            block.ops[key] = (val, key_tok.line)
        elif p.at("RULE"):
            block.rules_raw.extend(_rules(p))
        else:
            tok = p.next("AND, OR, ACT, ACCU or RULE")
            raise p.error(
                f"found {tok.text!r} in RULEBLOCK; expected an operator or RULE", tok.line
            )
    p.expect("END_RULEBLOCK")


_FCL_HEDGES = ("NOT", "VERY", "SOMEWHAT", "SELDOM", "EXTREMELY")


def _simple_clause(p: _Parser) -> _Clause:
    var = p.name("a variable name")
    p.expect("IS")
    if p.fuzzylite:  # FuzzyLite's FCL: its rule text, hedges included (``x is not very t``)
        words: list[str] = []
        while (
            p.at(*_FCL_HEDGES)
            and (nxt := p.peek(1)) is not None
            and nxt.kind == "name"
            and nxt.up not in ("AND", "OR", "THEN", "WITH")
        ):
            words.append(p.next("a hedge").up.lower())
        term = p.name("a term name")
        if words and words != ["not"] * len(words):
            return var.text, term.text, False, " ".join(words)
        return var.text, term.text, len(words) % 2 == 1, ""
    neg = False
    while p.at("NOT"):
        p.next("NOT")
        neg = not neg
    term = p.name("a term name")
    return var.text, term.text, neg, ""


_Cond = tuple[list[list[_Clause]], bool]  # OR of ANDs of clauses (DNF), De Morgan used
_MAX_GROUPS = 64


class _DnfRule(NamedTuple):
    """A rule whose condition is no single-connective list: an OR of AND groups.

    Read (``_RuleReader.read_dnf``) as one AND rule per group, which is exact
    when OR is ``max`` and the outputs aggregate by ``max``: for every t-norm T,
    ``T(a, max(b, c)) = max(T(a, b), T(a, c))``, and clipping or scaling a set
    at ``max(w1, w2)`` is the max of the two.
    """

    groups: list[list[_Clause]]
    concl: list[_Clause]
    weight: float
    line: int
    demorgan: bool


def _negate(cond: _Cond, p: _Parser) -> _Cond:
    """NOT of a DNF, back in DNF (De Morgan, then distribute)."""
    groups, dm = cond
    out: list[list[_Clause]] = [[]]
    for g in groups:  # NOT (g1 OR g2) = NOT g1 AND NOT g2; NOT g = OR of negated clauses
        out = _and(out, [[(v, t, not n, h)] for v, t, n, h in g], p)
    return out, dm or sum(len(g) for g in groups) > 1


def _and(a: list[list[_Clause]], b: list[list[_Clause]], p: _Parser) -> list[list[_Clause]]:
    if len(a) * len(b) > _MAX_GROUPS:
        raise p.error(
            f"rule condition expands to more than {_MAX_GROUPS} AND groups; expected a simpler "
            "condition"
        )
    return [x + y for x in a for y in b]


def _unit(p: _Parser, depth: int) -> _Cond:
    if depth > _MAX_NESTING:
        raise p.error(f"condition nested more than {_MAX_NESTING} levels deep")
    if p.at("NOT"):
        p.next("NOT")
        return _negate(_unit(p, depth + 1), p)
    if p.at("("):
        p.next("(")
        cond = _condition(p, depth + 1)
        p.expect(")")
        return cond
    return [[_simple_clause(p)]], False


def _condition(p: _Parser, depth: int = 0) -> _Cond:
    """One precedence level, left to right (jFuzzyLogic, ``Fcl.g``), as a DNF."""
    groups, dm = _unit(p, depth)
    while p.at("AND", "OR"):
        word = p.next("AND/OR").up
        more, dm2 = _unit(p, depth)
        groups = _and(groups, more, p) if word == "AND" else groups + more
        dm = dm or dm2
    return groups, dm


def _rules(p: _Parser) -> tuple[_RawRule | _DnfRule, ...] | tuple[_RuleRun]:
    tok = p.peek()
    if tok is not None and tok.rules is not None:  # read by the tokenizer's fast path
        p.i += 1
        return (tok.rules,) if isinstance(tok.rules, _RuleRun) else tok.rules
    return (_rule(p),)


def _rule(p: _Parser) -> _RawRule | _DnfRule:
    start = p.expect("RULE")
    p.next("the rule's number or name")
    p.expect(":")
    p.expect("IF")
    groups, demorgan = _condition(p)
    p.expect("THEN")
    concl = [_simple_clause(p)]
    while p.at(",", "AND"):
        p.next(",")
        concl.append(_simple_clause(p))
    weight = 1.0
    if p.at("WITH"):
        p.next("WITH")
        weight = p.number("the rule weight")
    p.expect(";")
    mark = "!" if demorgan else ""
    if len(groups) == 1:  # one AND group (or one clause)
        return groups[0], "and" + mark, concl, weight, start.line
    if all(len(g) == 1 for g in groups):
        clauses = [g[0] for g in groups]
        names = [c[0] for c in clauses]
        if len(set(names)) == len(names):  # a plain OR rule
            return clauses, "or" + mark, concl, weight, start.line
    return _DnfRule(groups, concl, weight, start.line, demorgan)


_MAX_NESTING = 50
_TRUE_DUALS = {
    ("min", "max"),
    ("prod", "probor"),
    ("bounded_difference", "bounded_sum"),
    ("drastic_product", "drastic_sum"),
    ("nilpotent_minimum", "nilpotent_maximum"),
    ("einstein_product", "einstein_sum"),
    ("hamacher_product", "hamacher_sum"),
}


def _run_rules(
    run: _RuleRun,
    in_index: dict[str, int],
    in_terms: list[dict[str, int]],
    out_index: dict[str, int],
    out_terms: list[dict[str, int]],
    where: Where,
) -> list[Rule] | None:
    """The rules of a run, column by column: each clause column must name one variable.

    None when a column mixes variables, a variable is used twice or a name is
    unknown: ``_assemble`` then reads the rules one by one, with its messages.
    """
    n = len(run.lines)
    sides = []
    for var_cols, term_cols, index, terms, n_vars in (
        (run.in_vars, run.in_terms, in_index, in_terms, len(in_terms)),
        (run.out_vars, run.out_terms, out_index, out_terms, len(out_terms)),
    ):
        columns: list[list[int]] = [[0] * n for _ in range(n_vars)]
        used: set[int] = set()
        for vcol, tcol in zip(var_cols, term_cols, strict=True):
            names = set(vcol)
            i = index.get(names.pop()) if len(names) == 1 else None
            if i is None or i in used:
                return None
            used.add(i)
            found = list(map(terms[i].get, tcol))
            if None in found:
                return None
            columns[i] = [j + 1 for j in found]  # type: ignore[operator]
        sides.append(zip(*columns, strict=True))
    conn: Connective = "or" if run.connective == "or" else "and"
    out: list[Rule] = []
    for ante, cons, weight, line in zip(sides[0], sides[1], run.weights, run.lines, strict=True):
        try:
            out.append(Rule(ante, cons, weight, conn))
        except FuzzyError as exc:
            raise where.error(str(exc), line) from exc
    return out


def _variable(spec: _VarSpec, where: Where) -> Variable:
    """A declared variable with its terms and its range (given, or estimated as jFuzzyLogic)."""
    if spec.terms is None:
        kind = "DEFUZZIFY" if spec.output else "FUZZIFY"
        raise where.error(
            f"variable {spec.name!r} has no {kind} block (a file of membership functions "
            "alone is read by pipetrack.fuzzy.io_fcl.loads_fcl_variables)",
            spec.line,
        )
    rng = spec.range if spec.range is not None else _inferred_range(spec, where)
    terms = tuple(t for t, _ in spec.terms)
    return build(
        partial(Variable, spec.name, rng, terms, lock_range=spec.lock_range),
        where,
        spec.range_line or spec.line,
    )


class _Methods(NamedTuple):
    kind: str  # the first output's kind: the system's default (as FuzzyLite's reader)
    and_m: str
    or_m: str
    imp: str
    agg: str
    defuzz: str  # the first output's method: the system's default
    per_output: tuple[str, ...]  # each DEFUZZIFY block's METHOD (COG when it has none)

    def is_sugeno(self, o: int) -> bool:
        """Whether output ``o`` is a Takagi-Sugeno output (COGS: the weighted average)."""
        return self.per_output[o] in ("wtaver", "wtsum")


def _op(
    ops: dict[str, tuple[str, int]], key: str, table: dict[str, str], where: Where
) -> str | None:
    """The method ``key`` names (None when the file leaves it out)."""
    if key not in ops:
        return None
    val, line = ops[key]
    if val not in table:
        raise where.error(
            f"{key} : {val} is not supported; expected one of {', '.join(table)}", line
        )
    return table[val]


def _methods(block: _Block, where: Where, dialect: str) -> _Methods:
    """The system's methods from METHOD, AND, OR, ACT and ACCU, with each dialect's defaults.

    Each DEFUZZIFY block's METHOD is its output's (COG, jFuzzyLogic's default,
    when it has none): ``FuzzySystem(defuzz_methods=...)``, the first one the
    system's default.
    """
    per_output = tuple(
        _METHOD_IN[m[0] if (m := block.specs[n].method) is not None else "COG"]
        for n in block.order_out
    )
    defuzz = per_output[0]
    kind = "sugeno" if defuzz in ("wtaver", "wtsum") else "mamdani"
    # ACT and ACCU matter for the Mamdani outputs only when there is one
    any_mamdani = any(d not in ("wtaver", "wtsum") for d in per_output)
    ops = block.ops
    and_m = _op(ops, "AND", _AND_IN, where)
    or_m = _op(ops, "OR", _OR_IN, where)
    if and_m is None and or_m is None:
        and_m, or_m = "min", "max"
    elif and_m is None:
        and_m = _DUAL.get(or_m or "max", "min")
    elif or_m is None:
        or_m = _DUAL.get(and_m, "max")
    elif dialect == "jfuzzylogic":  # both given
        # jFuzzyLogic (RuleBlock.fclTree): each of AND/OR sets both, so the later wins
        if list(ops).index("OR") > list(ops).index("AND"):
            and_m = _DUAL.get(or_m, and_m)
        else:
            or_m = _DUAL.get(and_m, or_m)
    imp = _op(ops, "ACT", _ACT_IN, where) or ("min" if any_mamdani else "prod")
    # jFuzzyLogic's default accumulation is SUM (RuleBlock.fclTree), IEC's MAX
    default_agg = "sum" if not any_mamdani or dialect == "jfuzzylogic" else "max"
    agg = _op(ops, "ACCU", _ACCU_IN, where) or default_agg
    assert or_m is not None
    return _Methods(kind, and_m, or_m, imp, agg, defuzz, per_output)


class _RuleReader:
    """Raw rules (clauses by name) into pipetrack's rules (terms by index)."""

    def __init__(
        self,
        inputs: list[Variable],
        outputs: list[Variable],
        m: _Methods,
        where: Where,
        *,
        grouped: bool,
    ) -> None:
        self.inputs, self.outputs, self.m, self.where = inputs, outputs, m, where
        # Sugeno rules concluding one singleton combine by ACCU (jFuzzyLogic's COGS)
        self.grouped = grouped
        self.in_index = {v.name: i for i, v in enumerate(inputs)}
        self.out_index = {v.name: i for i, v in enumerate(outputs)}
        self.in_terms = [{t.name: j for j, t in enumerate(v.terms)} for v in inputs]
        self.out_terms = [{t.name: j for j, t in enumerate(v.terms)} for v in outputs]
        self.rules: list[Rule] = []
        self.lines: list[int] = []

    def read_all(self, rules_raw: list[_RawRule | _RuleRun | _DnfRule]) -> None:
        for raw in rules_raw:
            if isinstance(raw, _DnfRule):
                self.read_dnf(raw)
                continue
            if not isinstance(raw, _RuleRun):
                self.read(raw)
                continue
            run = _run_rules(
                raw, self.in_index, self.in_terms, self.out_index, self.out_terms, self.where
            )
            if run is None:  # the general loop names what is wrong
                for one in raw.expand():
                    self.read(one)
            else:
                self.rules.extend(run)
                self.lines.extend(raw.lines)

    def read_dnf(self, raw: _DnfRule) -> None:
        """A condition mixing AND and OR (or repeating an input under OR): one rule per group."""
        m = self.m
        sugeno = any(m.is_sugeno(o) for o in range(len(m.per_output)))
        if (sugeno and not self.grouped) or m.or_m != "max" or m.agg != "max":
            raise self.where.error(
                "rule mixes AND and OR, or repeats an input under OR; pipetrack reads it as one "
                f"AND rule per OR branch ({len(raw.groups)} rules), which is exact only with "
                f"OR : MAX and ACCU : MAX, not OR {m.or_m} with ACCU {m.agg}; expected one "
                "connective per rule",
                raw.line,
            )
        mark = "!" if raw.demorgan else ""
        for group in raw.groups:
            self.read((group, "and" + mark, raw.concl, raw.weight, raw.line))

    def read(self, raw: _RawRule) -> None:
        clauses, connective, concl, weight, line = raw
        names = [c[0] for c in concl]
        if len(set(names)) < len(names):
            # "THEN v IS a, v IS b": each conclusion is activated on its own (jFuzzyLogic's
            # RuleTerm list, FuzzyLite's Consequent list), so one rule per conclusion on v
            seen: dict[str, int] = {}
            parts: list[list[_Clause]] = []
            for c in concl:
                k = seen.get(c[0], 0)
                seen[c[0]] = k + 1
                if k == len(parts):
                    parts.append([])
                parts[k].append(c)
            for part in parts:
                self.read((clauses, connective, part, weight, line))
            return
        self.lines.append(line)
        if connective.endswith("!"):
            connective = connective[:-1]
            if (self.m.and_m, self.m.or_m) not in _TRUE_DUALS:
                raise self.where.error(
                    "rule negates a group of clauses (NOT (...)), which pipetrack reads by "
                    "De Morgan's law; that is exact only when OR is AND's dual, not for AND "
                    f"{self.m.and_m} with OR {self.m.or_m}",
                    line,
                )
        if connective == "and":
            clauses = self.merge_repeated_inputs(clauses, line)
        ante, ante_h = self.antecedent(clauses, line)
        cons = self.consequent(concl, line)
        conn: Connective = "or" if connective == "or" else "and"
        hedges = tuple(ante_h) if any(h != 1.0 for h in ante_h) else ()
        try:
            self.rules.append(Rule(tuple(ante), tuple(cons), weight, conn, hedges))
        except FuzzyError as exc:
            raise self.where.error(str(exc), line) from exc

    def merge_repeated_inputs(self, clauses: list[_Clause], line: int) -> list[_Clause]:
        """Clauses of an AND group on one input as one term: their min, piecewise linear.

        ``v IS NOT a AND v IS NOT b`` (jFuzzyLogic's ip2.fcl) under AND MIN is
        ``min(1 - a(v), 1 - b(v))``, piecewise linear when a and b are: a term
        added to the input (named after the clauses), exact. Other repeats stay
        the error ``antecedent`` gives.
        """
        by_var: dict[str, list[_Clause]] = {}
        for c in clauses:
            by_var.setdefault(c[0], []).append(c)
        repeated = [v for v, cs in by_var.items() if len(cs) > 1]
        if not repeated or self.m.and_m != "min":
            return clauses
        out = list(clauses)
        for var in repeated:
            group = by_var[var]
            if var not in self.in_index or any(c[3] for c in group):
                return clauses
            i = self.in_index[var]
            parts = []
            for _, term, neg, _ in group:
                j = self.in_terms[i].get(term)
                pts = None if j is None else _pwl_points(self.inputs[i].terms[j])
                if pts is None:
                    return clauses  # the general error names the repeat
                parts.append((pts, neg))
            name = "_and_".join(("not_" if n else "") + t for _, t, n, _ in group)
            if name not in self.in_terms[i]:
                flat = tuple(v for xy in _pwl_min(parts) for v in xy)
                term_ = build(partial(Term, name, "pwlmf", flat), self.where, line)
                self.inputs[i] = replace(self.inputs[i], terms=(*self.inputs[i].terms, term_))
                self.in_terms[i][name] = len(self.inputs[i].terms) - 1
            first = out.index(group[0])
            out = [c for c in out if c[0] != var]
            out.insert(min(first, len(out)), (var, name, False, ""))
        return out

    def antecedent(self, clauses: list[_Clause], line: int) -> tuple[list[int], list[float | str]]:
        ante = [0] * len(self.inputs)
        ante_h: list[float | str] = [1.0] * len(self.inputs)
        for var, term, neg, words in clauses:
            if var not in self.in_index:
                raise self.where.error(f"rule uses {var!r}, which is not an input", line)
            i = self.in_index[var]
            if ante[i]:
                raise self.where.error(
                    f"rule uses input {var!r} twice; expected at most one clause per input", line
                )
            j = self.in_terms[i].get(term)
            if j is None:  # the error naming the terms there are
                j = build(partial(self.inputs[i].term_index, term), self.where, line)
            j += 1
            if words:  # FuzzyLite's hedges, as its .fll reader holds them
                neg, ante_h[i] = _hedge_form(["not"] * neg + words.split())
            ante[i] = -j if neg else j
        return ante, ante_h

    def consequent(self, concl: list[_Clause], line: int) -> list[int]:
        cons = [0] * len(self.outputs)
        for var, term, neg, words in concl:
            if words:
                raise self.where.error(
                    f"hedge on the conclusion about {var!r}: FuzzyLite hedges the activation "
                    "degree there, which pipetrack's FCL reader does not hold; expected no "
                    "hedge (or the .fll file)",
                    line,
                )
            if var not in self.out_index:
                raise self.where.error(f"rule concludes on {var!r}, which is not an output", line)
            o = self.out_index[var]
            if cons[o]:
                raise self.where.error(f"rule concludes on output {var!r} twice", line)
            j = self.out_terms[o].get(term)
            if j is None:
                j = build(partial(self.outputs[o].term_index, term), self.where, line)
            j += 1
            cons[o] = -j if neg else j
        return cons

    def merge_equal_singletons(self) -> None:
        """jFuzzyLogic's COGS keys singletons by their value: equal terms are one singleton.

        ``DefuzzifierDiscrete`` accumulates (ACCU) the degrees of the rules whose
        singleton sits at one x, whichever term names it; pipetrack's engine
        combines the rules concluding one term, so a rule concluding a term
        equal to an earlier one (same constant, same FUNCTION) concludes that one.
        """
        for o, var in enumerate(self.outputs):
            if not self.m.is_sugeno(o):
                continue
            first: dict[tuple[str, tuple[float, ...], str], int] = {}
            same = {
                j + 1: first.setdefault((t.mf, t.params, t.formula), j) + 1
                for j, t in enumerate(var.terms)
            }
            if all(k == v for k, v in same.items()):
                continue
            for r, rule in enumerate(self.rules):
                c = rule.consequent[o]
                if c and same[c] != c:
                    cons = list(rule.consequent)
                    cons[o] = same[c]
                    self.rules[r] = replace(rule, consequent=tuple(cons))

    def check_sugeno_accu(self, ops: dict[str, tuple[str, int]]) -> None:
        """COGS with an ACCU other than SUM: exact only when no singleton is concluded twice."""
        if self.m.agg == "sum":
            return
        accu = ops["ACCU"][0] if "ACCU" in ops else self.m.agg.upper()
        seen: dict[tuple[int, object], int] = {}
        for r, rule in enumerate(self.rules):
            for o, c in enumerate(rule.consequent):
                if not c or not self.m.is_sugeno(o):
                    continue
                term = self.outputs[o].terms[abs(c) - 1]
                # singletons are keyed by their value: two equal terms are one singleton
                key: object = (term.mf, term.params, term.formula)
                if (o, key) in seen:
                    raise self.where.error(
                        f"COGS with ACCU {accu}: rules {seen[(o, key)] + 1} and {r + 1} "
                        "conclude the same singleton, which jFuzzyLogic combines by ACCU and "
                        "pipetrack's Sugeno engine by a sum; expected ACCU : SUM",
                        self.lines[r],
                    )
                seen.setdefault((o, key), r)


def _drop_bound_inputs(block: _Block, where: Where) -> None:
    """Inputs bound as parameters with no FUZZIFY block leave the system's inputs.

    A FUNCTION term affine in them keeps their fixed value in its constant;
    any other FUNCTION naming them is read again with their values in its
    formula (``expression.bind_names``), as jFuzzyLogic reads the variables'
    current values.
    """
    dropped = {
        n: float(block.parameters[n])
        for n in block.order_in
        if n in block.parameters and block.specs[n].terms is None
    }
    if not dropped:
        return
    every = list(block.order_in)
    block.order_in = [n for n in every if n not in dropped]
    for n in block.order_out:
        terms = block.specs[n].terms or []
        for k, (term, line) in enumerate(terms):
            if _is_fcl_function(term) and term.expression.names & dropped.keys():
                text = bind_names(term.expression, dropped)
                terms[k] = (
                    _formula_term(term.name, text, tuple(block.order_in), where, line),
                    line,
                )
            if term.mf != "linear":
                continue
            coeffs, c0 = term.params[:-1], term.params[-1]
            names = every[: len(coeffs)]
            c0 += sum(c * dropped[v] for c, v in zip(coeffs, names, strict=True) if v in dropped)
            kept = [c for c, v in zip(coeffs, names, strict=True) if v not in dropped]
            kept += [0.0] * (len(block.order_in) - len(kept))
            params = (*kept, c0)
            mf = "linear" if any(kept) else "constant"
            terms[k] = (Term(term.name, mf, params if any(kept) else (c0,)), line)


def _pwl_points(term: Term) -> list[tuple[float, float]] | None:
    """A term's points when it is piecewise linear without jumps (ends held), else None."""
    p = term.params
    pts: list[tuple[float, float]]
    if term.mf == "trimf":
        pts = [(p[0], 0.0), (p[1], 1.0), (p[2], 0.0)]
    elif term.mf == "trapmf":
        pts = [(p[0], 0.0), (p[1], 1.0), (p[2], 1.0), (p[3], 0.0)]
    elif term.mf == "linsmf":
        pts = [(p[0], 0.0), (p[1], 1.0)]
    elif term.mf == "linzmf":
        pts = [(p[0], 1.0), (p[1], 0.0)]
    elif term.mf == "pwlmf":
        pts = list(zip(p[0::2], p[1::2], strict=True))
    else:
        return None
    xs = [x for x, _ in pts]
    if term.mf == "trapmf":  # a flat top may be one point
        xs = [xs[0], xs[1], xs[3]] if xs[1] == xs[2] else xs
        pts = [pts[0], pts[1], pts[3]] if p[1] == p[2] else pts
    if any(b <= a for a, b in pairwise(xs)):
        return None
    return pts


def _pwl_min(parts: list[tuple[list[tuple[float, float]], bool]]) -> list[tuple[float, float]]:
    """The points of min over piecewise-linear functions (each ``1 - f`` when negated)."""

    def at(pts: list[tuple[float, float]], neg: bool, x: float) -> float:
        xs = [a for a, _ in pts]
        ys = [b for _, b in pts]
        if x <= xs[0]:
            y = ys[0]
        elif x >= xs[-1]:
            y = ys[-1]
        else:
            k = max(i for i in range(len(xs) - 1) if xs[i] <= x)
            y = ys[k] + (ys[k + 1] - ys[k]) * (x - xs[k]) / (xs[k + 1] - xs[k])
        return 1.0 - y if neg else y

    xs = sorted({x for pts, _ in parts for x, _ in pts})
    cuts = set(xs)
    for x0, x1 in pairwise(xs):  # between breakpoints every part is linear: add crossings
        for a, b in combinations(parts, 2):
            d0 = at(*a, x0) - at(*b, x0)
            d1 = at(*a, x1) - at(*b, x1)
            if d0 * d1 < 0:
                cuts.add(x0 + (x1 - x0) * d0 / (d0 - d1))
    return [(x, min(at(pts, neg, x) for pts, neg in parts)) for x in sorted(cuts)]


def _check_no_singleton(block: _Block, m: _Methods, where: Where) -> None:
    """A singleton output term needs COGS: name the term and the line when METHOD is COG."""
    for o, n in enumerate(block.order_out):
        spec = block.specs[n]
        if m.is_sugeno(o):
            continue
        for term, line in spec.terms or []:
            if term.mf in ("constant", "linear") or _is_fcl_function(term):
                method = spec.method[0] if spec.method else "COG (jFuzzyLogic's default)"
                raise where.error(
                    f"term {term.name!r} of output {n!r} is a singleton, but METHOD is {method}; "
                    "expected METHOD : COGS for singletons (or a membership function)",
                    line,
                )


class _Policies(NamedTuple):
    nan_policy: str
    range_policy: str
    resolution: int
    dialect: str | None  # the semantics a pipetrack-written file keeps (Sugeno grouping)


_PRAGMA_DIALECTS = ("octave", "jfuzzylogic")


def _pragma_policies(pragmas: list[tuple[str, int]], where: Where) -> _Policies:
    """Policies from pipetrack's comment, else FCL's defaults."""
    # jFuzzyLogic and FuzzyLite evaluate out-of-range inputs as they are
    nan_policy, range_policy, resolution = "error", "none", DEFAULT_RESOLUTION
    dialect: str | None = None
    for body, line in pragmas:
        for item in body.split():
            key, _, value = item.partition("=")
            if key == "nan_policy":
                nan_policy = value
            elif key == "range_policy":
                range_policy = value
            elif key == "dialect" and value in _PRAGMA_DIALECTS:
                dialect = value
            elif key == "resolution":
                resolution = parse_count(
                    value, where, line, "resolution", low=MIN_RESOLUTION, high=MAX_RESOLUTION
                )
            else:
                raise where.error(
                    f"pipetrack comment has {shorten(item)!r}; expected nan_policy=, "
                    f"range_policy=, resolution= or dialect={'|'.join(_PRAGMA_DIALECTS)}",
                    line,
                )
    return _Policies(nan_policy, range_policy, resolution, dialect)


def _assemble(
    block: _Block, pragmas: list[tuple[str, int]], where: Where, dialect: str
) -> FuzzySystem:
    """The system of one function block: variables, methods, rules, policies."""
    # an input bound as a dynamic parameter (loads_fcl(parameters=...)) with no
    # FUZZIFY block is a parameter, not an input of the system
    _drop_bound_inputs(block, where)
    inputs = [_variable(block.specs[n], where) for n in block.order_in]
    outputs = [_variable(block.specs[n], where) for n in block.order_out]
    if not outputs:
        raise where.error(
            "no VAR_OUTPUT variable: a pipetrack system needs at least one output (a block of "
            "membership functions alone, as jFuzzyLogic's test files hold, is read by "
            "pipetrack.fuzzy.io_fcl.loads_fcl_variables)",
            block.line,
        )
    m = _methods(block, where, dialect)
    _check_no_singleton(block, m, where)
    policies = _pragma_policies(pragmas, where)
    dialect = policies.dialect or dialect  # after the methods: pipetrack's AND/OR stay apart
    sugeno = any(m.is_sugeno(o) for o in range(len(outputs)))
    grouped = sugeno and m.agg != "sum" and dialect in _PRAGMA_DIALECTS
    reader = _RuleReader(inputs, outputs, m, where, grouped=grouped)
    reader.read_all(block.rules_raw)
    if grouped and dialect == "jfuzzylogic":
        reader.merge_equal_singletons()
    elif not grouped and dialect != "pipetrack":
        # pipetrack's own file (its pragma, no dialect=): its Sugeno outputs sum, as written
        reader.check_sugeno_accu(block.ops)
    defaults = [block.specs[n].default for n in block.order_out]
    no_fire: tuple[float, ...] | None = None
    if any(d is not None for d in defaults):
        no_fire = tuple(
            d if d is not None else 0.5 * (v.range[0] + v.range[1])
            for d, v in zip(defaults, outputs, strict=True)
        )
    try:
        return FuzzySystem(
            block.name,
            tuple(inputs),
            tuple(outputs),
            tuple(reader.rules),
            kind=m.kind,  # type: ignore[arg-type]
            and_method=m.and_m,  # type: ignore[arg-type]
            or_method=m.or_m,  # type: ignore[arg-type]
            imp_method=m.imp,  # type: ignore[arg-type]
            agg_method=m.agg,  # type: ignore[arg-type]
            defuzz_method=m.defuzz,  # type: ignore[arg-type]
            defuzz_methods=m.per_output,  # type: ignore[arg-type]
            no_fire_value=no_fire,
            nan_policy=policies.nan_policy,  # type: ignore[arg-type]
            range_policy=policies.range_policy,  # type: ignore[arg-type]
            resolution=policies.resolution,
            dialect=dialect,
        )
    except FuzzyError as exc:
        hit = re.search(r"rule (\d+)", str(exc))
        blame: int | None = None
        if hit and int(hit.group(1)) <= len(reader.lines):
            blame = reader.lines[int(hit.group(1)) - 1]
        raise where.error(str(exc), blame) from exc


# ---------------------------------------------------------------------------
# writer

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_KEYWORDS = {
    "AND", "OR", "NOT", "IS", "IF", "THEN", "WITH", "TERM", "RULE", "RANGE", "METHOD",
    "DEFAULT", "ACT", "ACCU", "END_VAR", "VAR_INPUT", "VAR_OUTPUT", "FUZZIFY", "DEFUZZIFY",
    "RULEBLOCK", "END_RULEBLOCK", "END_FUZZIFY", "END_DEFUZZIFY", "FUNCTION_BLOCK",
    "END_FUNCTION_BLOCK", "REAL", "NC", "NAN",
}  # fmt: skip


def _ident(name: str, what: str) -> str:
    if not _IDENT.match(name) or name.upper() in _KEYWORDS:
        raise FuzzyError(
            f"{what} {name!r} cannot be written as FCL; expected an identifier "
            "([A-Za-z_][A-Za-z0-9_]*) that is not an FCL keyword"
        )
    return name


def _term_text(t: Term) -> str:
    own = _formula_params(t)
    if own is not None:  # the reader's own formula terms: DSIGM, an input singleton
        return ("dsigm " if own[0] == "dsigm" else "") + fmt_nums(own[1])
    if _is_fcl_function(t):  # read from a FUNCTION term: its formula as read
        return f"FUNCTION {t.formula}"
    if t.mf == "function":
        raise FuzzyError(
            f"term {t.name!r} is a Function term: FCL (jFuzzyLogic's FUNCTION differs) cannot "
            "hold its formula here; expected .fll"
        )
    p = t.params
    if t.mf == "trimf" and p[0] < p[1] < p[2]:
        return f"({fmt_num(p[0])}, 0) ({fmt_num(p[1])}, 1) ({fmt_num(p[2])}, 0)"
    if t.mf == "trapmf" and p[0] < p[1] <= p[2] < p[3]:
        pts = [(p[0], 0), (p[1], 1), (p[2], 1), (p[3], 0)]
        return " ".join(f"({fmt_num(x)}, {y})" for x, y in pts)
    if t.mf == "linsmf" and p[0] < p[1]:
        return f"({fmt_num(p[0])}, 0) ({fmt_num(p[1])}, 1)"
    if t.mf == "linzmf" and p[0] < p[1]:
        return f"({fmt_num(p[0])}, 1) ({fmt_num(p[1])}, 0)"
    if t.mf == "pwlmf":
        return " ".join(f"({fmt_num(p[k])}, {fmt_num(p[k + 1])})" for k in range(0, len(p), 2))
    if t.mf == "constant":
        return fmt_num(p[0])
    if t.mf == "gaussmf":
        return f"gauss {fmt_num(p[1])} {fmt_num(p[0])}"
    if t.mf == "gbellmf":
        return f"gbell {fmt_nums(p)}"
    if t.mf == "sigmf":
        return f"sigm {fmt_nums(p)}"
    if t.mf == "dsigmf" and _dsigm_is_abs(*p):  # else MATLAB's name: |s1 - s2|
        return f"dsigm {fmt_nums(p)}"
    return f"{t.mf} {fmt_nums(p)}"


_AND_OUT = {
    "min": "MIN",
    "prod": "PROD",
    "bounded_difference": "BDIF",
    "drastic_product": "DMIN",
    "nilpotent_minimum": "NIPMIN",
    "hamacher_product": "HAMACHER",
    "einstein_product": "EPROD",
}
_OR_OUT = {
    "max": "MAX",
    "probor": "ASUM",
    "bounded_sum": "BSUM",
    "drastic_sum": "DMAX",
    "nilpotent_maximum": "NIPMAX",
    "einstein_sum": "EINSTEIN",
    "hamacher_sum": "HSUM",
    "normalized_sum": "NSUM",
}
_ACCU_OUT = {**_OR_OUT, "sum": "SUM", "probor": "PROBOR"}


def _check_fcl_outputs(s: FuzzySystem) -> None:
    """Outputs FCL can hold and pipetrack's reader reads back, or a clear error.

    FCL has a METHOD per DEFUZZIFY block: the writer writes each output's and
    the reader reads them back (per-output defuzzifiers); no METHOD is
    Tsukamoto's.
    """
    for o, v in enumerate(s.outputs):
        if s.is_tsukamoto(o):
            raise FuzzyError(
                f"output {v.name!r} is Tsukamoto's (monotonic terms under {s.output_defuzz[o]}): "
                "FCL has no METHOD that inverts the terms, so it cannot hold it; expected .fll"
            )


def dumps_fcl(system: FuzzySystem) -> str:
    """Write a system as FCL text.

    Parameters
    ----------
    system
        The system. Names must be FCL identifiers.

    Returns
    -------
    str
        The text.

    Raises
    ------
    FuzzyError
        A name is not an FCL identifier.
    """
    s = system
    _check_fcl_outputs(s)
    lines = [_fcl_pragma(s), f"FUNCTION_BLOCK {_ident(s.name, 'system name')}", ""]
    for label, group in (("VAR_INPUT", s.inputs), ("VAR_OUTPUT", s.outputs)):
        lines.append(label)
        for v in group:
            lines.append(f"    {_ident(v.name, 'variable name')} : REAL;")
        lines += ["END_VAR", ""]
    for v in s.inputs:
        lines += _fcl_variable_block(v, "FUZZIFY")
        if v.lock_range:  # FuzzyLite's FCL
            lines.insert(len(lines) - 2, "    LOCK : RANGE;")
    for o, v in enumerate(s.outputs):
        extra = [f"    METHOD : {_METHOD_OUT[s.output_defuzz[o]]};"]
        if s.no_fire_value is not None:
            d = s.no_fire_value[o]
            extra.append(f"    DEFAULT := {'NaN' if d != d else fmt_num(d)};")
        lines += _fcl_variable_block(v, "DEFUZZIFY", extra)
    lines += _fcl_rule_block(s)
    lines += ["", "END_FUNCTION_BLOCK"]
    return "\n".join(lines) + "\n"


def _fcl_pragma(s: FuzzySystem) -> str:
    """pipetrack's comment: its policies, and the dialect whose Sugeno grouping it keeps."""
    # the pragma is always written: it marks pipetrack's own FCL (AND and OR
    # independent, as FuzzyLite reads them; jFuzzyLogic pairs them)
    pragma = [f"range_policy={s.range_policy}"]
    if s.nan_policy != "error":
        pragma.append(f"nan_policy={s.nan_policy}")
    if s.resolution != DEFAULT_RESOLUTION:
        pragma.append(f"resolution={s.resolution}")
    sugeno = "sugeno" in s.output_kinds
    if sugeno and s.agg_method != "sum" and s.dialect in _PRAGMA_DIALECTS:
        pragma.append(f"dialect={s.dialect}")  # rules concluding one term combine by ACCU
    return f"(* pipetrack: {' '.join(pragma)} *)"


def _fcl_variable_block(v: Variable, word: str, extra: list[str] | None = None) -> list[str]:
    """``FUZZIFY v`` / ``DEFUZZIFY v`` with its range, terms and ``extra`` lines."""
    lines = [f"{word} {v.name}", f"    RANGE := ({fmt_num(v.range[0])} .. {fmt_num(v.range[1])});"]
    for t in v.terms:
        lines.append(f"    TERM {_ident(t.name, 'term name')} := {_term_text(t)};")
    return [*lines, *(extra or []), f"END_{word}", ""]


def _fcl_rule_block(s: FuzzySystem) -> list[str]:
    """``RULEBLOCK rules``: the methods and one ``RULE`` line per rule."""
    lines = [
        "RULEBLOCK rules",
        f"    AND : {_AND_OUT[s.and_method]};",
        f"    OR : {_OR_OUT[s.or_method]};",
        f"    ACT : {_AND_OUT[s.imp_method]};",
        f"    ACCU : {_ACCU_OUT[s.agg_method]};",
    ]
    for r, rule in enumerate(s.rules, start=1):
        if rule.antecedent_hedges or rule.consequent_hedges:
            raise FuzzyError(
                f"rule {r} has hedges, which FCL cannot express; expected .fis (Octave's hedge "
                "codes) or .fll"
            )
        clauses = []
        for v, a in zip(s.inputs, rule.antecedent, strict=True):
            if a:
                clauses.append(f"{v.name} IS {'NOT ' if a < 0 else ''}{v.terms[abs(a) - 1].name}")
        concl = []
        for v, c in zip(s.outputs, rule.consequent, strict=True):
            if c:
                concl.append(f"{v.name} IS {'NOT ' if c < 0 else ''}{v.terms[abs(c) - 1].name}")
        joiner = " AND " if rule.connective == "and" else " OR "
        text = f"    RULE {r} : IF {joiner.join(clauses)} THEN {', '.join(concl)}"
        if rule.weight != 1.0:
            text += f" WITH {fmt_num(rule.weight)}"
        lines.append(text + ";")
    return [*lines, "END_RULEBLOCK"]

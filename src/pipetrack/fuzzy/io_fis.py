"""MATLAB Fuzzy Logic Toolbox ``.fis`` text: reader and writer.

The format (as written by MATLAB's ``writeFIS``)::

    [System]
    Name='tipper'
    Type='mamdani'
    Version=2.0
    NumInputs=2
    NumOutputs=1
    NumRules=3
    AndMethod='min'
    OrMethod='max'
    ImpMethod='min'
    AggMethod='max'
    DefuzzMethod='centroid'

    [Input1]
    Name='service'
    Range=[0 10]
    NumMFs=3
    MF1='poor':'gaussmf',[1.5 0]
    ...

    [Output1]
    ...

    [Rules]
    1 1, 1 (1) : 2

A rule line lists one term index per input, a comma, one per output, the
weight in parentheses, a colon and the connective (1 = AND, 2 = OR); 0 is
"don't care" and a negative index is NOT. Lines starting with ``%`` or ``#``
are comments.

pipetrack's policies have no MATLAB key; when they differ from the defaults
the writer adds ``NoFireValue=[...]``, ``NanPolicy='...'``,
``RangePolicy='...'`` and ``Resolution=...`` to ``[System]`` (a default
system is written as plain MATLAB text), so a round trip loses nothing.
Numbers are written in the shortest form that reads back to the same float.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path

from pipetrack.errors import FuzzyError
from pipetrack.fuzzy import policies
from pipetrack.fuzzy._text import (
    Where,
    build,
    fmt_num,
    fmt_nums,
    parse_count,
    shorten,
)
from pipetrack.fuzzy.expression import parse_number
from pipetrack.fuzzy.rules import Connective, Rule
from pipetrack.fuzzy.system import (
    DEFAULT_RESOLUTION,
    MAX_RESOLUTION,
    MIN_RESOLUTION,
    FuzzySystem,
)
from pipetrack.fuzzy.variable import Term, Variable

__all__ = ["dumps_fis", "loads_fis"]

_SECTION = re.compile(r"^\[(System|Input(\d+)|Output(\d+)|Rules)\]$")
_KEYVAL = re.compile(r"^([A-Za-z][A-Za-z0-9]*)\s*=\s*(.*)$")
_QUOTED = re.compile(r"^'([^']*)'$")
_ARRAY = re.compile(r"^\[(.*)\]$")
_MF = re.compile(r"^'([^']*)'\s*:\s*'([^']*)'\s*,\s*\[(.*)\]$")
_RULE = re.compile(r"^([-+\d\s.]+?),\s*([-+\d\s.]+?)\s*\(\s*([^)]*?)\s*\)\s*:\s*(\S+)$")
# the plain form (integer indices, a decimal weight, ": 1" or ": 2"), which
# ``_rules`` reads without the general path's per-index work
_IDX = r"-?\d{1,9}"
_PLAIN_RULE = re.compile(
    rf"((?:{_IDX}[ \t]+)*{_IDX}),[ \t]*((?:{_IDX}[ \t]+)*{_IDX})[ \t]*"
    r"\([ \t]*(\d+(?:\.\d*)?)[ \t]*\)[ \t]*:[ \t]*([12])"
)

_SYSTEM_KEYS = {
    "Name",
    "Type",
    "Version",
    "NumInputs",
    "NumOutputs",
    "NumRules",
    "AndMethod",
    "OrMethod",
    "ImpMethod",
    "AggMethod",
    "DefuzzMethod",
    "NoFireValue",
    "NanPolicy",
    "RangePolicy",
    "Resolution",
}
_INDEX = re.compile(r"([-+]?)([0-9]+)(?:\.([0-9]*))?")
_IGNORED_KEYS = {"DisableStructuralChecks"}  # MATLAB keys without meaning here
# Octave's fuzzy-logic-toolkit names for MATLAB's methods
_OCTAVE_NAMES = {
    "algebraic_product": "prod",
    "algebraic_sum": "probor",
    "centroid_integral": "centroid",
}
# method names only Octave's toolkit (not MATLAB) writes: they select its semantics
_OCTAVE_ONLY = {
    "algebraic_product",
    "algebraic_sum",
    "bounded_difference",
    "bounded_sum",
    "einstein_product",
    "einstein_sum",
    "hamacher_product",
    "hamacher_sum",
    "drastic_product",
    "drastic_sum",
    "centroid_integral",
}


@dataclass
class _Section:
    kind: str
    index: int
    line: int
    values: dict[str, tuple[str, int]] = field(default_factory=dict)
    mfs: dict[int, tuple[str, int]] = field(default_factory=dict)


def _string(sec: _Section, key: str, where: Where, *, default: str | None = None) -> str:
    if key not in sec.values:
        if default is not None:
            return default
        raise where.error(f"[{sec.kind}] has no {key}= line; expected {key}='...'", sec.line)
    text, line = sec.values[key]
    m = _QUOTED.match(text)
    if not m:
        raise where.error(f"{key}: {text!r} is not a quoted string; expected {key}='...'", line)
    return m.group(1)


def _int(
    sec: _Section, key: str, where: Where, *, low: int = 0, high: int | None = None
) -> tuple[int, int]:
    if key not in sec.values:
        raise where.error(f"[{sec.kind}] has no {key}= line; expected {key}=<integer>", sec.line)
    text, line = sec.values[key]
    return parse_count(text, where, line, key, low=low, high=high), line


def _count(sec: _Section, key: str, where: Where, *, actual: int, holds: str) -> int:
    """A declared count, compared as text with what the file holds (nothing is allocated)."""
    if key not in sec.values:
        raise where.error(f"[{sec.kind}] has no {key}= line; expected {key}=<integer>", sec.line)
    text, line = sec.values[key]
    t = text.strip()
    if not re.fullmatch(r"[0-9]+", t):
        raise where.error(f"{key}: {shorten(t)!r} is not a non-negative integer", line)
    if (t.lstrip("0") or "0") != str(actual):
        raise where.error(
            f"{key}={shorten(t)} but {holds.format(actual)}; expected {key}={actual}", line
        )
    return actual


def _section_index(digits: str, where: Where, line: int, kind: str) -> int:
    return parse_count(
        digits, where, line, f"[{kind}N] index", expected=f"{kind}1..{kind}N (N = Num{kind}s)"
    )


def _strip_comment(raw: str) -> str:
    """The line without a ``%`` or ``#`` comment outside quotes (MATLAB, Octave, FuzzyLite)."""
    if "%" not in raw and "#" not in raw and "//" not in raw:
        return raw.strip()
    line = raw.strip()
    if line.startswith("//"):
        return ""
    quoted = False
    for i, ch in enumerate(line):
        if ch == "'":
            quoted = not quoted
        elif ch in "%#" and not quoted:
            return line[:i].strip()
    return line


def _split_sections(text: str, where: Where) -> list[_Section]:
    sections: list[_Section] = []
    cur: _Section | None = None
    for no, raw in enumerate(text.splitlines(), start=1):
        line = _strip_comment(raw)
        if not line:
            continue
        m = _SECTION.match(line)
        if m:
            if m.group(2):
                cur = _Section("Input", _section_index(m.group(2), where, no, "Input"), no)
            elif m.group(3):
                cur = _Section("Output", _section_index(m.group(3), where, no, "Output"), no)
            else:
                cur = _Section(m.group(1), 0, no)
            sections.append(cur)
            continue
        if line.startswith("["):
            raise where.error(
                f"unknown section {shorten(line)!r}; expected [System], [InputN], [OutputN] "
                "or [Rules]",
                no,
            )
        if cur is None:
            raise where.error(f"{shorten(line)!r} before any section; expected [System] first", no)
        if cur.kind == "Rules":
            cur.values[f"rule{len(cur.values)}"] = (line, no)
            continue
        kv = _KEYVAL.match(line)
        if not kv:
            raise where.error(f"{shorten(line)!r} is not a Key=value line", no)
        key, value = kv.group(1), kv.group(2).strip()
        mf = re.match(r"^MF(\d+)$", key)
        if mf and cur.kind in ("Input", "Output"):
            # MATLAB reads MF lines by position: the k of MFk is not checked
            # (a file with MF2 twice loads), so they are kept in file order
            cur.mfs[len(cur.mfs) + 1] = (value, no)
            continue
        if key in cur.values:
            raise where.error(f"{shorten(key)} given twice in this section", no)
        cur.values[key] = (value, no)
    return sections


# MF names FuzzyLite's FisExporter writes for its own terms (parameters in FLL order)
_FUZZYLITE_MFS = {
    "cosinemf": "cosinemf",
    "spikemf": "spikemf",
    "concavemf": "concavemf",
    "rampmf": "rampmf",
    "rectmf": "rectmf",
}
# where a Function term's formula can be written: FuzzyLite's, or jFuzzyLogic's FUNCTION
_FORMULA_FORMAT = {"fuzzylite": ".fll", "jfuzzylogic": "FCL or .fll"}
_FUZZYLITE_UNSUPPORTED = ("binarymf", "discretemf", "function")
# MATLAB's fixed parameter counts (the old FIS matrix padded every MF to 4 values)
_FIXED_COUNTS = {
    "gaussmf": 2,
    "gauss2mf": 4,
    "gbellmf": 3,
    "sigmf": 2,
    "dsigmf": 4,
    "psigmf": 4,
    "smf": 2,
    "zmf": 2,
    "pimf": 4,
    "trimf": 3,
    "trapmf": 4,
    "linsmf": 2,
    "linzmf": 2,
    "constant": 1,
    "cosinemf": 2,
    "spikemf": 2,
    "concavemf": 2,
    "rampmf": 2,
    "rectmf": 2,
}


def _numbers(text: str, where: Where, line: int, what: str) -> tuple[float, ...]:
    """A MATLAB vector: numbers or safe arithmetic (``-pi/4``) separated by spaces or commas."""
    tokens = [t for t in re.split(r"[\s,;]+", text.strip()) if t]
    out = []
    for tok in tokens:
        try:
            out.append(parse_number(tok))
        except FuzzyError as exc:
            raise where.error(
                f"{what}: {shorten(tok)!r} is not a number (or numeric arithmetic such as "
                f"-pi/4): {exc}",
                line,
            ) from None
    return tuple(out)


def _unpad(
    mf: str, params: tuple[float, ...], n_expected: int | None, where: Where, line: int, k: int
) -> tuple[float, ...]:
    """Drop MATLAB's zero padding (``trimf [-10 0 10 0]`` is ``[-10 0 10]``)."""
    n = n_expected if n_expected is not None else _FIXED_COUNTS.get(mf)
    if n is None or len(params) <= n:
        return params
    extra = params[n:]
    if any(v != 0 for v in extra):
        raise where.error(
            f"MF{k}: {mf} takes {n} parameters, got {len(params)}: the extra values "
            f"{fmt_nums(extra)} are not MATLAB's zero padding; expected {n} parameters",
            line,
        )
    return params[:n]


def _variable(
    sec: _Section, where: Where, *, n_in: int, sugeno_output: bool
) -> tuple[Variable, dict[str, float]]:
    """The variable of an [InputN]/[OutputN] section and its FuzzyLite options."""
    label = f"[{sec.kind}{sec.index}]"
    for key, (_, line) in sec.values.items():
        if key not in _VARIABLE_KEYS:
            raise where.error(
                f"unknown key {shorten(key)!r} in {label}; expected Name, Range, NumMFs, MFk"
                " (or FuzzyLite's Enabled, LockRange, Default, LockPrevious)",
                line,
            )
    options = _fuzzylite_options(sec, where, label)
    name = _string(sec, "Name", where).strip()
    if "Range" not in sec.values:
        raise where.error(f"{label} has no Range= line; expected Range=[low high]", sec.line)
    rtext, rline = sec.values["Range"]
    m = _ARRAY.match(rtext)
    if not m:
        raise where.error(f"Range: {rtext!r} is not [low high]", rline)
    rng = _numbers(m.group(1), where, rline, "Range")
    if len(rng) != 2:
        raise where.error(f"Range has {len(rng)} numbers; expected [low high]", rline)
    lo, hi = rng
    if sugeno_output and lo == hi:
        # MATLAB ignores a Sugeno output's range (real files hold [0 0]); its only
        # use here is the no-rule midpoint, which a width of 1 around it keeps
        lo, hi = lo - 0.5, hi + 0.5
    if "NumMFs" in sec.values:
        _count(sec, "NumMFs", where, actual=len(sec.mfs), holds=f"{label} has {{}} MFk= lines")
    terms: list[Term] = []
    seen: dict[str, int] = {}
    for k in range(1, len(sec.mfs) + 1):
        text, line = sec.mfs[k]
        mm = _MF.match(text)
        if not mm:
            raise where.error(f"MF{k}: {text!r} is not 'name':'type',[params]", line)
        tname, mf = mm.group(1).strip(), mm.group(2).strip()
        if mf in _FUZZYLITE_UNSUPPORTED:
            raise where.error(
                f"MF{k}: FuzzyLite's {mf!r} cannot be read from .fis (its parameters lose "
                "their structure there); expected the .fll file",
                line,
            )
        mf = _FUZZYLITE_MFS.get(mf, mf)
        params = _numbers(mm.group(3), where, line, f"MF{k} parameters")
        n_expected = n_in + 1 if (sugeno_output and mf == "linear") else None
        params = _unpad(mf, params, n_expected, where, line, k)
        if not tname:
            tname = f"mf{k}"
        if tname in seen:  # MATLAB allows duplicates (rules use indices): keep them apart
            seen[tname] += 1
            tname = f"{tname}_{k}"
        seen.setdefault(tname, 1)
        terms.append(build(partial(Term, tname, mf, params), where, line))
    var = build(lambda: Variable(name, (lo, hi), tuple(terms)), where, rline)
    return var, options


_VARIABLE_KEYS = {"Name", "Range", "NumMFs", "Enabled", "LockRange", "Default", "LockPrevious"}


def _fuzzylite_options(sec: _Section, where: Where, label: str) -> dict[str, float]:
    """FuzzyLite's FisExporter keys: Enabled, LockRange, Default, LockPrevious."""
    out: dict[str, float] = {}
    for key in ("Enabled", "LockRange", "LockPrevious"):
        if key in sec.values:
            text, line = sec.values[key]
            t = text.strip().strip("'").lower()
            if t not in ("0", "1", "true", "false"):
                raise where.error(f"{key}: {text!r} is not 0 or 1", line)
            out[key] = 1.0 if t in ("1", "true") else 0.0
            if key == "Enabled" and not out[key]:
                raise where.error(
                    f"{label} is disabled (Enabled=0); expected an enabled variable", line
                )
            if key == "LockPrevious" and out[key]:
                raise where.error(
                    "LockPrevious=1 keeps the previous output between evaluations (state), "
                    "which pipetrack's systems do not have; expected LockPrevious=0",
                    line,
                )
            if key == "LockRange" and out[key] and sec.kind == "Output":
                pass  # pipetrack keeps every Mamdani crisp output inside its range anyway
    if "Default" in sec.values:
        text, line = sec.values["Default"]
        try:
            out["Default"] = parse_number(text.strip().strip("'"))
        except FuzzyError:
            raise where.error(f"Default: {text!r} is not a number or nan", line) from None
    return out


def _rules(
    sec: _Section, n_in: int, n_out: int, where: Where
) -> tuple[list[tuple[Rule, int]], bool]:
    """The rules and whether any carries a hedge code (Octave's dialect)."""
    plain = _plain_rules(list(sec.values.values()), n_in, n_out, where)
    if plain is not None:
        return plain, False
    hedged = False
    out: list[tuple[Rule, int]] = []
    for text, line in sec.values.values():
        pm = _PLAIN_RULE.fullmatch(text)
        if pm is not None:
            ante = tuple(map(int, pm.group(1).split()))
            cons = tuple(map(int, pm.group(2).split()))
            if len(ante) == n_in and len(cons) == n_out:
                conn_p: Connective = "and" if pm.group(4) == "1" else "or"
                make = partial(Rule, ante, cons, float(pm.group(3)), conn_p)
                out.append((build(make, where, line), line))
                continue
        m = _RULE.match(text)
        if not m:
            raise where.error(
                f"rule {shorten(text, limit=60)!r} is not "
                "'i1 .. in, o1 .. om (weight) : connective'",
                line,
            )
        ante, ante_h = _indices(m.group(1), where, line, "antecedent")
        cons, cons_h = _indices(m.group(2), where, line, "consequent")
        hedged = hedged or any(h != 1.0 for h in ante_h + cons_h)
        if len(ante) != n_in:
            raise where.error(
                f"rule has {len(ante)} antecedent indices; expected {n_in} (NumInputs)", line
            )
        if len(cons) != n_out:
            raise where.error(
                f"rule has {len(cons)} consequent indices; expected {n_out} (NumOutputs)", line
            )
        try:
            weight = parse_number(m.group(3))
        except FuzzyError:
            raise where.error(f"rule weight: {m.group(3)!r} is not a number", line) from None
        conn = m.group(4)
        if conn not in ("1", "2"):
            raise where.error(
                f"rule connective {shorten(conn)!r}; expected 1 (AND) or 2 (OR)", line
            )
        connective: Connective = "and" if conn == "1" else "or"
        if all(h == 1.0 for h in ante_h):
            ante_h = ()
        if all(h == 1.0 for h in cons_h):
            cons_h = ()
        make = partial(Rule, ante, cons, weight, connective, ante_h, cons_h)
        out.append((build(make, where, line), line))
    return out, hedged


# FuzzyLite's FisImporter::translateProposition: the hedge of each code decimal,
# by the exponent Octave's decoding gives it (.01 -> 0.1, .3 -> 3, .99 -> 9.9)
_FUZZYLITE_CODES = {
    0.1: "seldom",
    0.5: "somewhat",
    2.0: "very",
    3.0: "extremely",
    4.0: "very very",
    9.9: "any",
}


def _fuzzylite_hedges(rule: Rule, line: int, kind: str, where: Where) -> Rule:
    """A FuzzyLite-written rule's hedge codes as FuzzyLite reads them.

    FuzzyLite turns ``-2.3`` into ``not extremely <term 2>`` and reads that
    with its own hedges (right to left: extremely, then not; very and
    somewhat are powers, where Octave's math is the same and stays); on a
    conclusion the words hedge the rule's degree, carried to the next
    conclusion (Takagi-Sugeno only here); ``.99`` is ``any`` (no term).
    """
    ah = list(rule.antecedent_hedges or (1.0,) * len(rule.antecedent))
    ante = list(rule.antecedent)
    for i, (a, h) in enumerate(zip(rule.antecedent, ah, strict=True)):
        if h == 1.0:
            continue
        word = _FUZZYLITE_CODES.get(float(h))
        if word is None:
            raise where.error(f"hedge code {float(h) / 10:g} has no FuzzyLite hedge", line)
        if word == "any":
            if a != 0 or rule.connective == "or" or sum(1 for v in ante if v) == 0:
                raise where.error(
                    "hedge code .99 (FuzzyLite's any) is read only on index 0 in an AND rule "
                    "with another clause (a don't care)",
                    line,
                )
            ah[i] = 1.0
            continue
        if word in ("seldom", "extremely"):  # not powers: FuzzyLite's words
            ah[i] = f"not {word}" if a < 0 else word
            ante[i] = abs(a)
    ch = list(rule.consequent_hedges or (1.0,) * len(rule.consequent))
    degree: list[str] = []
    cons = list(rule.consequent)
    for o, (c, h) in enumerate(zip(rule.consequent, ch, strict=True)):
        if not c:
            continue
        if h != 1.0:  # a hedge code on a conclusion: FuzzyLite hedges the degree
            word = _FUZZYLITE_CODES.get(float(h), "")
            if kind != "sugeno" or word in ("", "any"):
                raise where.error(
                    "hedged conclusion: FuzzyLite hedges the rule's degree there, which "
                    "pipetrack holds for Takagi-Sugeno outputs only; expected no hedge code",
                    line,
                )
            degree = ["not"] * (c < 0) + word.split() + degree
            cons[o] = abs(c)
        ch[o] = " ".join(degree) if degree else 1.0
    make = partial(
        Rule, tuple(ante), tuple(cons), rule.weight, rule.connective, tuple(ah), tuple(ch)
    )
    return build(make, where, line)


def _plain_rules(
    lines: list[tuple[str, int]], n_in: int, n_out: int, where: Where
) -> list[tuple[Rule, int]] | None:
    """Every rule line in the plain form (``_PLAIN_RULE``), read column by column; else None.

    The lines' words are split at once and checked per column (the ``,`` after
    the ``n_in`` antecedent indices on every line, ...), so that no Python
    code runs per index: a 1,000-rule file reads in milliseconds. None when
    any line is not plain, and ``_rules`` reads them one by one.
    """
    n = len(lines)
    if not n:
        return None
    texts = [t for t, _ in lines]
    spaced = " ; ".join(texts).replace(",", " , ").replace("(", " ( ").replace(")", " ) ")
    w = (spaced.replace(":", " : ") + " ;").split()
    width = n_in + n_out + 7  # indices , indices ( weight ) : connective ;
    if len(w) != width * n or w.count(";") != n or w[width - 1 :: width].count(";") != n:
        return None
    for c, word in ((n_in, ","), (n_in + n_out + 1, "("), (n_in + n_out + 3, ")")):
        if w[c::width].count(word) != n:
            return None
    if w[n_in + n_out + 4 :: width].count(":") != n:
        return None
    cols = [w[c::width] for c in (*range(n_in), *range(n_in + 1, n_in + 1 + n_out))]
    if not all(_INDEX_COLUMN.fullmatch(" ".join(col)) for col in cols):
        return None
    weights = w[n_in + n_out + 2 :: width]
    conns = w[n_in + n_out + 5 :: width]
    if not all(map(_PLAIN_WEIGHT.fullmatch, weights)) or not {"1", "2"}.issuperset(conns):
        return None
    ints = [list(map(int, col)) for col in cols]
    antes = zip(*ints[:n_in], strict=True)
    conss = zip(*ints[n_in:], strict=True)
    out: list[tuple[Rule, int]] = []
    for ante, cons, wt, cn, (_, line) in zip(antes, conss, weights, conns, lines, strict=True):
        try:
            out.append((Rule(ante, cons, float(wt), "and" if cn == "1" else "or"), line))
        except FuzzyError as exc:
            raise where.error(str(exc), line) from exc
    return out


_INDEX_COLUMN = re.compile(r"-?\d{1,9}(?: -?\d{1,9})*")
_PLAIN_WEIGHT = re.compile(r"\d+(?:\.\d*)?")


def _indices(
    text: str, where: Where, line: int, what: str
) -> tuple[tuple[int, ...], tuple[float, ...]]:
    """Term indices and hedge exponents of a rule's antecedent or consequent.

    Octave's hedge codes (``inst/private/evalfis_private``): for a code c,
    the index is ``fix(|c|)``, NOT is ``c < 0`` and the hedge exponent is
    ``round(100 (|c| - index)) / 10`` (.05 -> 0.5 somewhat, .2 -> 2 very,
    .3 -> 3 extremely, .4 -> 4 very very), 0 meaning none.
    """
    out = []
    hedges: list[float] = []
    for tok in text.split():
        # the common case, a short plain integer, without a regular expression
        digits = tok[1:] if tok[:1] == "-" else tok
        if digits.isascii() and digits.isdigit() and len(digits) < 10:
            out.append(int(tok))
            hedges.append(1.0)
            continue
        m = _INDEX.fullmatch(tok)
        if not m:
            raise where.error(f"rule {what} index {shorten(tok)!r} is not an integer", line)
        frac = (m.group(3) or "")[:6]
        code = round(100 * float("0." + frac)) / 10 if frac.strip("0") else 0.0
        if code >= 10:  # .995 and above round to a whole index
            raise where.error(
                f"rule {what} index {shorten(tok)!r} has a hedge code out of range; expected "
                "n.05 (somewhat), n.2 (very), n.3 (extremely), n.4 (very very)",
                line,
            )
        hedges.append(code if code else 1.0)
        index = parse_count(
            m.group(2),
            where,
            line,
            f"rule {what} index",
            expected="0 or +-1..NumMFs of its variable",
        )
        out.append(-index if m.group(1) == "-" else index)
    return tuple(out), tuple(hedges)


def loads_fis(text: str, *, path: str | Path | None = None) -> FuzzySystem:
    """Parse MATLAB ``.fis`` text.

    Parameters
    ----------
    text
        The file's text.
    path
        Where it came from, for error messages.

    Returns
    -------
    FuzzySystem
        The system.

    Raises
    ------
    FisFormatError
        Malformed text, naming the file, the line and what was expected.
    """
    where = Where(path)
    sections = _split_sections(text, where)
    sysec = _system_section(sections, where)
    name = _string(sysec, "Name", where)
    kind = _string(sysec, "Type", where, default="mamdani")
    if kind not in policies.KINDS:
        raise where.error(
            f"Type={kind!r} is not supported; expected 'mamdani' or 'sugeno'",
            sysec.values["Type"][1],
        )
    in_secs, out_secs, rule_sec, n_in, n_out = _counted_sections(sections, sysec, where)
    in_vars = _fis_variables("Input", in_secs, where, n_in=n_in, sugeno=False)
    out_vars = _fis_variables("Output", out_secs, where, n_in=n_in, sugeno=kind == "sugeno")
    outputs = [v for v, _ in out_vars]
    fuzzylite = any(o for _, o in in_vars + out_vars) or any(
        t.mf in _FUZZYLITE_MFS for v, _ in in_vars + out_vars for t in v.terms
    )
    rules, hedged = _rules(rule_sec, n_in, n_out, where) if rule_sec else ([], False)
    opts = _fis_methods(sysec, kind, where)
    # FuzzyLite's LockRange=1 on an input clips that input
    inputs = [replace(v, lock_range=True) if o.get("LockRange") else v for v, o in in_vars]
    dialect, octave_names = _fis_dialect(text, sysec, where, fuzzylite=fuzzylite, hedged=hedged)
    if fuzzylite and hedged and not octave_names:
        rules = [(_fuzzylite_hedges(r, line, kind, where), line) for r, line in rules]
    resolution = DEFAULT_RESOLUTION
    if "Resolution" in sysec.values:
        resolution, _ = _int(sysec, "Resolution", where, low=MIN_RESOLUTION, high=MAX_RESOLUTION)
    try:
        return FuzzySystem(
            name,
            tuple(inputs),
            tuple(outputs),
            tuple(r for r, _ in rules),
            kind=kind,  # type: ignore[arg-type]
            no_fire_value=_fis_no_fire(sysec, out_vars, where),
            resolution=resolution,
            dialect=dialect,
            **opts,  # type: ignore[arg-type]
        )
    except FuzzyError as exc:
        msg = str(exc)
        m = re.search(r"rule (\d+)", msg)
        line = rules[int(m.group(1)) - 1][1] if m and int(m.group(1)) <= len(rules) else sysec.line
        raise where.error(msg, line) from exc


def _system_section(sections: list[_Section], where: Where) -> _Section:
    """The one ``[System]`` section, its keys checked."""
    systems = [s for s in sections if s.kind == "System"]
    if len(systems) != 1:
        raise where.error(
            f"found {len(systems)} [System] sections; expected exactly one",
            systems[1].line if len(systems) > 1 else None,
        )
    sysec = systems[0]
    for key, (_, line) in sysec.values.items():
        if key not in _SYSTEM_KEYS | _IGNORED_KEYS:
            raise where.error(
                f"unknown key {shorten(key)!r} in [System]; expected one of "
                f"{', '.join(sorted(_SYSTEM_KEYS))}",
                line,
            )
    return sysec


def _counted_sections(
    sections: list[_Section], sysec: _Section, where: Where
) -> tuple[list[_Section], list[_Section], _Section | None, int, int]:
    """``[InputN]``, ``[OutputN]``, ``[Rules]`` and the counts, checked against [System].

    Every declared count is compared with what the file holds before anything
    of that size is built: ``NumInputs=1000000000`` is an error, not an allocation.
    """
    in_secs = sorted((s for s in sections if s.kind == "Input"), key=lambda s: s.index)
    out_secs = sorted((s for s in sections if s.kind == "Output"), key=lambda s: s.index)
    rule_secs = [s for s in sections if s.kind == "Rules"]
    if len(rule_secs) > 1:
        raise where.error("more than one [Rules] section", rule_secs[1].line)
    n_rule_lines = len(rule_secs[0].values) if rule_secs else 0
    n_in = _count(
        sysec, "NumInputs", where, actual=len(in_secs), holds="the file has {} [InputN] sections"
    )
    n_out = _count(
        sysec,
        "NumOutputs",
        where,
        actual=len(out_secs),
        holds="the file has {} [OutputN] sections",
    )
    _count(sysec, "NumRules", where, actual=n_rule_lines, holds="[Rules] has {} rule lines")
    return in_secs, out_secs, (rule_secs[0] if rule_secs else None), n_in, n_out


def _fis_variables(
    kind_: str, secs: list[_Section], where: Where, *, n_in: int, sugeno: bool
) -> list[tuple[Variable, dict[str, float]]]:
    """The variables of ``[Input1..n]`` or ``[Output1..n]`` (numbered without gaps)."""
    n = len(secs)
    for k, sec in enumerate(secs, start=1):
        if sec.index != k:
            names = shorten(f"{[f'{kind_}{s.index}' for s in secs]}", limit=80)
            raise where.error(
                f"Num{kind_}s={n} but the file has sections {names}; "
                f"expected {kind_}1..{kind_}{n}",
                sec.line,
            )
    return [_variable(s, where, n_in=n_in, sugeno_output=sugeno) for s in secs]


_FIS_KEYS = {
    "and_method": "AndMethod",
    "or_method": "OrMethod",
    "imp_method": "ImpMethod",
    "agg_method": "AggMethod",
    "defuzz_method": "DefuzzMethod",
    "nan_policy": "NanPolicy",
    "range_policy": "RangePolicy",
}
_FIS_ALLOWED = {
    "and_method": policies.AND_METHODS,
    "or_method": policies.OR_METHODS,
    "imp_method": policies.IMP_METHODS,
    "agg_method": policies.AGG_METHODS,
    "defuzz_method": policies.DEFUZZ_METHODS,
    "nan_policy": policies.NAN_POLICIES,
    "range_policy": policies.RANGE_POLICIES,
}


def _fis_methods(sysec: _Section, kind: str, where: Where) -> dict[str, str]:
    """The methods and policies of ``[System]``, MATLAB's defaults for each type."""

    def method(key: str, default: str) -> str:
        value = _string(sysec, key, where, default=default)
        return _OCTAVE_NAMES.get(value, value)

    sugeno = kind == "sugeno"
    opts = {
        "and_method": method("AndMethod", "prod" if sugeno else "min"),
        "or_method": method("OrMethod", "probor" if sugeno else "max"),
        "imp_method": method("ImpMethod", "prod" if sugeno else "min"),
        "agg_method": method("AggMethod", "sum" if sugeno else "max"),
        "defuzz_method": method("DefuzzMethod", "wtaver" if sugeno else "centroid"),
        "nan_policy": method("NanPolicy", "error"),
        # MATLAB evaluates an out-of-range input at its raw value (with a
        # warning), and so does FuzzyLite without LockRange: no clipping
        "range_policy": method("RangePolicy", "none"),
    }
    for key, allowed in _FIS_ALLOWED.items():
        if opts[key] not in allowed:
            fkey = _FIS_KEYS[key]
            raise where.error(
                f"{fkey}={opts[key]!r} is not supported; expected one of {', '.join(allowed)} "
                "(custom MATLAB functions cannot be read)",
                sysec.values[fkey][1],
            )
    return opts


def _fis_dialect(
    text: str, sysec: _Section, where: Where, *, fuzzylite: bool, hedged: bool
) -> tuple[str, bool]:
    """``(dialect, Octave's method names used)`` of a ``.fis`` file."""
    octave_names = any(
        _string(sysec, k, where, default="") in _OCTAVE_ONLY
        for k in ("AndMethod", "OrMethod", "ImpMethod", "AggMethod", "DefuzzMethod")
    )
    # Octave's dialect: hedge codes, method names only its toolkit has, or its
    # "##" comments (MATLAB's writefis writes no comments)
    octave = hedged or octave_names or re.search(r"^\s*##", text, re.MULTILINE) is not None
    own = any(k in sysec.values for k in ("NoFireValue", "NanPolicy", "RangePolicy", "Resolution"))
    dialect = (
        "fuzzylite" if fuzzylite else "octave" if octave else "pipetrack" if own else "matlab"
    )
    return dialect, octave_names


def _fis_no_fire(
    sysec: _Section, out_vars: list[tuple[Variable, dict[str, float]]], where: Where
) -> tuple[float, ...] | None:
    """pipetrack's ``NoFireValue``, else FuzzyLite's per-output ``Default`` (NaN if absent)."""
    if "NoFireValue" in sysec.values:
        text, line = sysec.values["NoFireValue"]
        m = _ARRAY.match(text)
        if not m:
            raise where.error(f"NoFireValue: {text!r} is not [v1 .. vm]", line)
        return _numbers(m.group(1), where, line, "NoFireValue")
    defaults = [o.get("Default") for _, o in out_vars]
    if any(d is not None for d in defaults):
        # FuzzyLite's no-rule value is Default (NaN when not given)
        return tuple(float("nan") if d is None else d for d in defaults)
    return None


def _h(hedges: tuple[float | str, ...], idx: tuple[int, ...]) -> tuple[float, ...]:
    for h in hedges:
        if isinstance(h, str):
            raise FuzzyError(
                f"hedge {h!r} (FuzzyLite's words) has no .fis hedge code with FuzzyLite's "
                "math; expected .fll"
            )
    return tuple(float(h) for h in hedges) or (1.0,) * len(idx)


def _code(index: int, h: float) -> str:
    """An index with Octave's hedge code (``-2.3``: NOT extremely term 2)."""
    if h == 1.0:
        return str(index)
    tenths = round(h * 10)
    if abs(h * 10 - tenths) > 1e-9 or not 1 <= tenths <= 99 or index == 0:
        raise FuzzyError(
            f"hedge exponent {h:g} cannot be written as an Octave .fis hedge code (a multiple "
            "of 0.1 from 0.1 to 9.9 on a nonzero index)"
        )
    return f"{'-' if index < 0 else ''}{abs(index)}.{tenths:02d}"


def _check_fis_outputs(s: FuzzySystem) -> None:
    """One DefuzzMethod for all outputs and no Tsukamoto output, or a clear error."""
    if s.defuzz_methods is not None:
        methods = ", ".join(
            f"{v.name} {m}" for v, m in zip(s.outputs, s.output_defuzz, strict=True)
        )
        raise FuzzyError(
            f"outputs defuzzify differently ({methods}): .fis has one DefuzzMethod for all "
            "outputs, so it cannot hold per-output defuzzifiers; expected .fll"
        )
    for o, v in enumerate(s.outputs):
        if s.is_tsukamoto(o):
            raise FuzzyError(
                f"output {v.name!r} is Tsukamoto's (monotonic terms under {s.output_defuzz[o]}): "
                ".fis Sugeno outputs are constant or linear, so it cannot hold it; expected .fll"
            )


def dumps_fis(system: FuzzySystem) -> str:
    """Write a system as MATLAB ``.fis`` text.

    Parameters
    ----------
    system
        The system.

    Returns
    -------
    str
        The text (ends with a newline).
    """
    s = system
    _check_fis_outputs(s)
    lines = []
    if s.kind == "sugeno" and s.agg_method != "sum" and s.dialect in ("octave", "jfuzzylogic"):
        # rules concluding one output term combine by AggMethod: Octave's reading,
        # which the reader takes from a "##" comment (MATLAB always sums)
        lines.append(
            "## Octave's fuzzy-logic-toolkit: Sugeno rules on one term combine by AggMethod"
        )
    lines += [
        "[System]",
        f"Name='{s.name}'",
        f"Type='{s.kind}'",
        "Version=2.0",
        f"NumInputs={len(s.inputs)}",
        f"NumOutputs={len(s.outputs)}",
        f"NumRules={len(s.rules)}",
        f"AndMethod='{s.and_method}'",
        f"OrMethod='{s.or_method}'",
        f"ImpMethod='{s.imp_method}'",
        f"AggMethod='{s.agg_method}'",
        f"DefuzzMethod='{s.defuzz_method}'",
    ]
    if s.no_fire_value is not None:
        lines.append(f"NoFireValue=[{fmt_nums(s.no_fire_value)}]")
    if s.nan_policy != "error":
        lines.append(f"NanPolicy='{s.nan_policy}'")
    # the .fis default is MATLAB's (no clipping), so any other policy is
    # written, except the clip a steering controller puts on a system read from
    # a MATLAB or Octave file (pipetrack.steering.load_steering_fis): that is
    # the controller's policy, not the file's, and the text stays the file's
    controller_clip = s.range_policy == "clip" and s.dialect in ("matlab", "octave")
    if s.range_policy != "none" and not controller_clip:
        lines.append(f"RangePolicy='{s.range_policy}'")
    if s.resolution != DEFAULT_RESOLUTION:
        lines.append(f"Resolution={s.resolution}")
    for label, group in (("Input", s.inputs), ("Output", s.outputs)):
        for i, var in enumerate(group, start=1):
            lines += [
                "",
                f"[{label}{i}]",
                f"Name='{var.name}'",
                f"Range=[{fmt_num(var.range[0])} {fmt_num(var.range[1])}]",
            ]
            if var.lock_range:  # FuzzyLite's key
                lines.append("LockRange=1")
            lines.append(f"NumMFs={len(var.terms)}")
            for k, t in enumerate(var.terms, start=1):
                if t.mf == "function":
                    raise FuzzyError(
                        f"term {t.name!r} of {var.name!r} is a Function term: .fis cannot hold "
                        f"its formula; expected {_FORMULA_FORMAT[t.function_set]}"
                    )
                lines.append(f"MF{k}='{t.name}':'{t.mf}',[{fmt_nums(t.params)}]")
    lines += ["", "[Rules]"]
    for r in s.rules:
        ante = " ".join(
            _code(i, h)
            for i, h in zip(r.antecedent, _h(r.antecedent_hedges, r.antecedent), strict=True)
        )
        cons = " ".join(
            _code(i, h)
            for i, h in zip(r.consequent, _h(r.consequent_hedges, r.consequent), strict=True)
        )
        conn = 1 if r.connective == "and" else 2
        lines.append(f"{ante}, {cons} ({fmt_num(r.weight)}) : {conn}")
    return "\n".join(lines) + "\n"

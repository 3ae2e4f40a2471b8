"""The readers' fast paths for plain rules read exactly what the general parsers read (issue 22).

A 1,000-rule file must read in under 50 ms (``benchmarks/bench_fuzzy.py``), so
each reader takes a rule in its plain form (one connective, no NOT, hedges or
parentheses) by a shortcut: FCL's tokenizer makes it one token
(``io_fcl._plain_rule``), the FLL reader splits it into words
(``io_fll._plain_rule``) and the ``.fis`` reader matches integer indices
(``io_fis._PLAIN_RULE``). Every shortcut must give the rule, or the error
(file, line and message), the general parser gives; these tests generate
rules near the edges of the plain form (keywords as names, NOT, parentheses,
mixed connectives, unknown names, weights out of range, odd spacing and case)
and compare both paths. Nothing here is timed.
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import FisFormatError
from pipetrack.fuzzy import FuzzySystem, Rule, Term, Variable, dumps, io_fcl, io_fll, loads
from pipetrack.fuzzy._text import Where


def _system() -> FuzzySystem:
    def var(name: str, names: tuple[str, ...]) -> Variable:
        terms = tuple(Term(n, "trimf", (k - 1.0, float(k), k + 1.0)) for k, n in enumerate(names))
        return Variable(name, (0.0, len(names) - 1.0), terms)

    inputs = (var("a", ("lo", "mid", "hi")), var("b", ("lo", "hi")))
    out = var("y", ("neg", "pos"))
    return FuzzySystem("s", inputs, (out,), (Rule((1, 1), (1,)),))


# words a rule may be made of: names, keywords in any case, symbols
_WORDS = st.sampled_from(
    ["a", "b", "y", "lo", "mid", "hi", "neg", "pos", "c", "IS", "is", "Is", "AND", "and", "OR",
     "or", "NOT", "not", "THEN", "then", "WITH", "with", "IF", "very", "(", ")", ",", "0.5", "2"]
)  # fmt: skip


@st.composite
def _clauses(draw: st.DrawFn, variables: list[str], terms: list[str], join: list[str]) -> str:
    n = draw(st.integers(1, 3))
    parts = []
    for k in range(n):
        if k:
            parts.append(draw(st.sampled_from(join)))
        neg = draw(st.sampled_from(["", "", "", "NOT ", "not "]))
        parts.append(f"{draw(st.sampled_from(variables))} {draw(st.sampled_from(['IS', 'is']))} "
                     f"{neg}{draw(st.sampled_from(terms))}")  # fmt: skip
    text = " ".join(parts)
    if draw(st.integers(0, 9)) == 0:
        text = f"({text})"
    return text


_IN = ["a", "b", "a", "b", "y", "c"]
_IN_TERMS = ["lo", "mid", "hi", "lo", "hi", "neg", "NOT", "x"]
_OUT = ["y", "y", "y", "a"]
_OUT_TERMS = ["neg", "pos", "neg", "pos", "lo", "z"]


@st.composite
def _rule_parts(draw: st.DrawFn, keywords: tuple[str, ...]) -> tuple[str, str, str]:
    if_, and_, or_, then, with_ = keywords
    cond = draw(_clauses(_IN, _IN_TERMS, [and_, or_, and_.lower(), or_.title()]))
    concl = draw(_clauses(_OUT, _OUT_TERMS, [and_]))
    weights = ["0.5", "1", "1.5", "1e-1", "x", ".25", "-0"]
    weight = draw(
        st.sampled_from(["", "", *(f" {with_} {w}" for w in weights), f" {with_.lower()} 1"])
    )
    if draw(st.integers(0, 7)) == 0:  # a few rules of random words
        cond = " ".join(draw(st.lists(_WORDS, min_size=1, max_size=8)))
    return f"{if_} {cond}", f"{then} {concl}", weight


def _outcome(fn: object) -> tuple[str, object]:
    try:
        system = fn()  # type: ignore[operator]
    except FisFormatError as exc:
        return "error", (str(exc), exc.line)
    return "ok", system.rules


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    parts=_rule_parts(("IF", "AND", "OR", "THEN", "WITH")), sep=st.sampled_from([" ", "  ", "\t"])
)
def test_fcl_fast_rules_read_as_the_general_parser(parts: tuple[str, str, str], sep: str) -> None:
    cond, concl, weight = parts
    base = dumps(_system(), format="fcl")
    head, _, tail = base.partition("    RULE 1 :")
    tail = tail.partition("\n")[2]
    second = "    RULE 2 : IF a IS hi THEN y IS pos;"
    text = f"{head}    RULE 1 :{sep}{cond}{sep}{concl}{weight};\n{second}\n{tail}"
    where = Where("x.fcl")
    clean, pragmas = io_fcl._strip_comments(text, where)
    fast = _outcome(lambda: loads(text, format="fcl", path="x.fcl"))
    slow = _outcome(
        lambda: io_fcl._parse(io_fcl._tokens(clean, where, fast=False), pragmas, where)
    )
    assert fast == slow


@settings(max_examples=60, deadline=None, derandomize=True)
@given(parts=_rule_parts(("if", "and", "or", "then", "with")))
def test_fll_fast_rules_read_as_the_general_parser(parts: tuple[str, str, str]) -> None:
    cond, concl, weight = parts
    text = f"{cond} {concl}{weight}"
    system = _system()
    inputs, outputs = list(system.inputs), list(system.outputs)
    old = "rule: if a is lo and b is lo then y is neg"
    fll = dumps(system, format="fll").replace(old, f"rule: {text}")
    line = next(
        k for k, ln in enumerate(fll.splitlines(), start=1) if ln.strip().startswith("rule:")
    )
    fast = io_fll._plain_rule(text, io_fll._Lookup(inputs, outputs))
    try:
        slow: object = io_fll._rules(text, line, inputs, outputs, Where("x.fll"))[0]
    except FisFormatError as exc:
        slow = exc
    if fast is not None:  # the shortcut took it: the general parser reads the same rule
        assert fast == slow
    # and the file reads the same either way
    expected = (
        ("error", (str(slow), slow.line)) if isinstance(slow, FisFormatError) else ("ok", (slow,))
    )
    assert _outcome(lambda: loads(fll, format="fll", path="x.fll")) == expected


@pytest.mark.parametrize(
    "line",
    ["1 2, 1 (1) : 1", "-1 0, 2 (0.5) : 2", "1 1, 1 (1.5) : 1", "0 0, 1 (1) : 1", "4 1, 1 (1) : 1",
     "1 1, -2 (1) : 1", "1, 1 (1) : 1", "1 1 1, 1 (1) : 1", "1 2, 1 (1) : 3", "1 2, 1 (1.) : 2"],
)  # fmt: skip
def test_fis_plain_rules_read_as_the_general_path(line: str) -> None:
    """``1 2, 1 (1) : 1`` takes the shortcut, ``1 2 , 1 (1) : 1`` (space, comma) does not."""
    base = dumps(_system(), format="fis")
    general = line.replace(",", " ,")
    plain = _outcome(lambda: loads(base.replace("1 1, 1 (1) : 1", line), format="fis"))
    other = _outcome(lambda: loads(base.replace("1 1, 1 (1) : 1", general), format="fis"))
    assert plain == other


def test_fcl_rule_token_keeps_its_line() -> None:
    """A rule read by the shortcut still blames its own line in later errors."""
    text = dumps(_system(), format="fcl").replace("y IS neg;", "y IS nope;")
    with pytest.raises(FisFormatError) as info:
        loads(text, format="fcl", path="x.fcl")
    assert "nope" in str(info.value)
    assert text.splitlines()[info.value.line - 1].strip().startswith("RULE 1")


def _many_rules(n_rules: int, *, weight: bool) -> FuzzySystem:
    base = _system()
    rules = tuple(
        Rule((k % 3 + 1, k % 2 + 1), (k % 2 + 1,), 0.2 * (k % 4 + 1) if weight else 1.0)
        for k in range(n_rules)
    )
    return FuzzySystem("s", base.inputs, base.outputs, rules)


def _fcl_both_ways(text: str) -> tuple[tuple[str, object], tuple[str, object]]:
    where = Where("x.fcl")
    clean, pragmas = io_fcl._strip_comments(text, where)
    fast = _outcome(lambda: loads(text, format="fcl", path="x.fcl"))
    slow = _outcome(
        lambda: io_fcl._parse(io_fcl._tokens(clean, where, fast=False), pragmas, where)
    )
    return fast, slow


@pytest.mark.parametrize("weight", [False, True])
@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("", ""),  # every line of one shape: the run is read column by column
        ("RULE 7 : IF a IS", "RULE 7 : IF a IS NOT"),  # one line differs: line by line
        ("RULE 7 : IF a IS", "RULE 7 : IF b IS"),  # input used twice: the general error
        ("IF a IS lo AND b IS lo THEN y IS neg", "IF b IS lo AND a IS lo THEN y IS neg"),  # swap
        ("RULE 7 : IF a IS", "RULE 7 : IF q IS"),  # not an input
        ("THEN y IS neg;\n    RULE 8", "THEN a IS neg;\n    RULE 8"),  # not an output
        ("RULE 7 : IF a IS lo AND", "RULE 7 : IF a IS lo OR"),  # mixed connectives
        ("RULE 7 :", "RULE x7 :"),  # a named rule
        ("RULE 7 :", "RULE 7a :"),  # not a rule name
        ("THEN y IS neg;", "THEN y IS neg, y IS pos;"),  # lines of two widths
        ("RULE 7 : IF a IS lo", "RULE 7 : IF a IS nope"),  # unknown term
        ("RULE 7 : IF a IS lo", "rule 7 : if a is lo"),  # lower case
        ("RULE 7 : IF a IS lo", "RULE 7 : IF a IS (lo"),  # a parenthesis
    ],
)
def test_fcl_rule_runs_read_as_the_general_parser(old: str, new: str, weight: bool) -> None:
    text = dumps(_many_rules(12, weight=weight), format="fcl")
    assert "RULE 7 : IF a IS lo AND b IS lo THEN y IS neg" in text
    fast, slow = _fcl_both_ways(text.replace(old, new))
    assert fast == slow
    if not old:
        assert fast == ("ok", _many_rules(12, weight=weight).rules)
        toks = io_fcl._tokens(io_fcl._strip_comments(text, Where(None))[0], Where(None))
        runs = [t.rules for t in toks if isinstance(t.rules, io_fcl._RuleRun)]
        assert [len(r.lines) for r in runs] == [12]  # one run, all 12 rules, by columns


def _both_fll(text: str) -> tuple[tuple[str, object], tuple[str, object]]:
    """The file read as is, and with its rules read one by one by ``_rules``."""
    fast = _outcome(lambda: loads(text, format="fll", path="x.fll"))
    saved = io_fll._plain_rules, io_fll._plain_rule
    io_fll._plain_rules = lambda *a: None  # type: ignore[assignment]
    io_fll._plain_rule = lambda *a: None  # type: ignore[assignment]
    try:
        slow = _outcome(lambda: loads(text, format="fll", path="x.fll"))
    finally:
        io_fll._plain_rules, io_fll._plain_rule = saved
    return fast, slow


@pytest.mark.parametrize("weight", [False, True])
@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("", ""),  # one shape: the block is read column by column
        ("if a is lo and b is lo then y is neg", "if a is not lo and b is lo then y is neg"),
        ("if a is lo and b is lo then", "if b is lo and a is lo then"),  # columns swap variables
        ("if a is lo and b is lo then", "if a is lo and a is lo then"),  # input used twice
        ("if a is lo and b is lo then", "if a is lo or b is lo then"),  # another connective
        ("if a is lo and b is lo then", "if a is nope and b is lo then"),  # unknown term
        ("if a is lo and b is lo then", "IF a IS lo AND b IS lo THEN"),  # capitals
        ("if a is lo and b is lo then", "if a is very lo then"),  # a hedge, another width
        ("then y is neg", "then y is not"),  # a keyword as a term name
    ],
)
def test_fll_rule_blocks_read_as_the_general_parser(old: str, new: str, weight: bool) -> None:
    text = dumps(_many_rules(12, weight=weight), format="fll")
    assert "rule: if a is lo and b is lo then y is neg" in text
    fast, slow = _both_fll(text.replace(old, new, 1))
    assert fast == slow
    if not old:
        assert fast == ("ok", _many_rules(12, weight=weight).rules)


@pytest.mark.parametrize("weight", [False, True])
@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("", ""),
        ("1 1, 1", "1 1.2, 1"),  # a hedge code: rule by rule
        ("1 1, 1", "0 0, 1"),  # no clause: the general error, with its line
        ("1 1, 1", "1 1 1, 1"),  # a column too many
        ("1 1, 1", "4 1, 1"),  # an index above NumMFs
        (": 1\n", ": 3\n"),  # no such connective
    ],
)
def test_fis_rule_sections_read_as_the_general_path(old: str, new: str, weight: bool) -> None:
    text = dumps(_many_rules(12, weight=weight), format="fis")
    fast = _outcome(lambda: loads(text.replace(old, new, 1), format="fis", path="x.fis"))
    general = text.replace(old, new, 1).replace(", ", " , ")  # not the plain form
    assert fast == _outcome(lambda: loads(general, format="fis", path="x.fis"))
    if not old:
        assert fast == ("ok", _many_rules(12, weight=weight).rules)

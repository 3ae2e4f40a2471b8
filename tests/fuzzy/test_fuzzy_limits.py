"""Hostile and degenerate input to the fuzzy readers and engine (issue 18).

Huge counts and indices, systems without rules, unbounded resolutions,
ranges float64 cannot integrate over, and text that is not UTF-8: each is a
one-line :mod:`pipetrack.errors` error naming the file and line, or (for a
system without rules) a well-defined evaluation. Counts such as
``NumInputs=100000000`` are compared with what the file holds before anything
is built, so these tests finish at once; none of them times anything.
"""

from __future__ import annotations

import codecs
import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import FisFormatError, FuzzyError, PipetrackError, SourceError
from pipetrack.fuzzy import (
    MAX_RESOLUTION,
    RANGE_LIMIT,
    FuzzySystem,
    Rule,
    Term,
    Variable,
    dumps,
    load,
    loads,
)

DATA = Path(__file__).parent / "data"
TIPPER = (DATA / "tipper.fis").read_text(encoding="utf-8")
FCL = (DATA / "handwritten.fcl").read_text(encoding="utf-8")
FLL = (DATA / "obstacle.fll").read_text(encoding="utf-8")
HUGE = "9" * 400
HUGER = "9" * 5000  # above Python's 4300-digit limit for int(str)


def _lineof(text: str, fragment: str) -> int:
    return next(i for i, ln in enumerate(text.splitlines(), start=1) if fragment in ln)


def _one_line_file_error(text: str, fmt: str = "fis") -> FisFormatError:
    path = f"x.{fmt}"
    with pytest.raises(FisFormatError) as info:
        loads(text, format=fmt, path=path)  # type: ignore[arg-type]
    message = str(info.value)
    assert "\n" not in message
    assert len(message) < 300  # a 5000-digit number is shortened, not echoed
    assert message.startswith(f"{path}:{info.value.line}: ")
    return info.value


def _load_and_evaluate(text: str, fmt: str) -> None:
    """Load and evaluate on both paths; only a one-line pipetrack error may escape."""
    message = ""
    try:
        system = loads(text, format=fmt, path=f"x.{fmt}")  # type: ignore[arg-type]
        system.evaluate(np.full((1, len(system.inputs)), 0.5))
        system.evaluate(np.full((20, len(system.inputs)), 0.5))
    except PipetrackError as exc:
        message = str(exc)
    assert "\n" not in message


# ----------------------------------------------------- 1. counts and indices

COUNTS = [
    ("NumInputs=2", "NumInputs=1000000000", "NumInputs=1000000000 but the file has 2 [InputN]"),
    ("NumInputs=2", "NumInputs=100000000", "expected NumInputs=2"),
    ("NumOutputs=1", f"NumOutputs={HUGE}", "but the file has 1 [OutputN] sections"),
    ("NumRules=3", f"NumRules={HUGER}", "but [Rules] has 3 rule lines; expected NumRules=3"),
    ("NumMFs=3", "NumMFs=100000000", "NumMFs=100000000 but [Input1] has 3 MFk= lines"),
    ("NumMFs=3", f"NumMFs={HUGER}", "expected NumMFs=3"),
    ("[Input2]", f"[Input{HUGE}]", "[InputN] index"),
    ("[Output1]", f"[Output{HUGER}]", "[OutputN] index"),
    # MATLAB reads MF lines by position (the k of MFk is not checked), so a
    # huge k is no longer an error
    ("1 1, 1 (1) : 2", f"1 {HUGE}, 1 (1) : 2", "rule antecedent index"),
    ("1 1, 1 (1) : 2", f"1 1, -{HUGER} (1) : 2", "rule consequent index"),
    ("1 1, 1 (1) : 2", "1 1, 100000000 (1) : 2", "which has 3 terms"),
]


@pytest.mark.parametrize(("old", "new", "fragment"), COUNTS)
def test_huge_fis_counts_and_indices_are_clean_errors(old: str, new: str, fragment: str) -> None:
    text = TIPPER.replace(old, new, 1)
    err = _one_line_file_error(text)
    assert fragment in str(err)
    assert err.line == _lineof(text, new[:12])


def test_huge_fcl_resolution_is_a_clean_error() -> None:
    for value in (HUGER, "1000000000"):
        text = f"(* pipetrack: resolution={value} *)\n" + FCL
        err = _one_line_file_error(text, "fcl")
        assert "resolution" in str(err)
        assert err.line == 1


_FIELDS = [
    ("NumInputs=2", "NumInputs={}"),
    ("NumOutputs=1", "NumOutputs={}"),
    ("NumRules=3", "NumRules={}"),
    ("NumMFs=3", "NumMFs={}"),
    ("NumMFs=2", "NumMFs={}"),
    ("[Input2]", "[Input{}]"),
    ("[Output1]", "[Output{}]"),
    ("MF2='good'", "MF{}='good'"),
    ("2 0, 2 (1) : 1", "{} 0, 2 (1) : 1"),
    ("3 2, 3 (1) : 2", "3 2, {} (1) : 2"),
    ("NumRules=3", "NumRules=3\nResolution={}"),
]
_NUMBERS = (
    st.integers(0, 12).map(str)
    | st.integers(-(10**30), 10**12).map(str)
    | st.text("0123456789", min_size=17, max_size=6000)  # up to 6000 digits
    | st.sampled_from(["007", "+1", "1.0", "2.5", "1e9", "", "-0", "\u0663", "0x10"])
)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.lists(st.tuples(st.sampled_from(_FIELDS), _NUMBERS), min_size=1, max_size=3))
def test_random_counts_and_indices_raise_only_pipetrack_errors(
    edits: list[tuple[tuple[str, str], str]],
) -> None:
    text = TIPPER
    for (old, template), number in edits:
        text = text.replace(old, template.format(number), 1)
    _load_and_evaluate(text, "fis")


_NUMBER_TOKEN = re.compile(r"[-+]?\d+(?:\.\d+)?")


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.sampled_from(["fis", "fcl", "fll"]), st.data())
def test_mutated_files_raise_only_pipetrack_errors(fmt: str, data: st.DataObject) -> None:
    """Numbers replaced by extreme ones, snippets by random text: never another exception."""
    text = {"fis": TIPPER, "fcl": FCL, "fll": FLL}[fmt]
    for _ in range(data.draw(st.integers(1, 3))):
        tokens = list(_NUMBER_TOKEN.finditer(text))
        if tokens and data.draw(st.booleans()):
            m = data.draw(st.sampled_from(tokens))
            new = data.draw(
                st.integers(-(10**40), 10**40).map(str)
                | st.floats().map(repr)
                | st.sampled_from(["1e308", "-1e308", "1e-320", "nan", HUGE, "0", "1e9"])
            )
            text = text[: m.start()] + new + text[m.end() :]
        else:
            i = data.draw(st.integers(0, len(text)))
            j = data.draw(st.integers(i, min(len(text), i + 20)))
            text = text[:i] + data.draw(st.text(max_size=10)) + text[j:]
    _load_and_evaluate(text, fmt)


# ------------------------------------------------------------- 2. no rules

NO_RULES = """[System]
Name='norule'
Type='mamdani'
NumInputs=1
NumOutputs=1
NumRules=0
ImpMethod='{imp}'
AggMethod='{agg}'
DefuzzMethod='{dfz}'

[Input1]
Name='x'
Range=[0 1]
NumMFs=1
MF1='a':'trimf',[0 0.5 1]

[Output1]
Name='y'
Range=[0 10]
NumMFs=1
MF1='b':'trimf',[0 5 10]

[Rules]
"""


@pytest.mark.parametrize("imp", ["min", "prod"])
@pytest.mark.parametrize("agg", ["max", "sum", "probor"])
@pytest.mark.parametrize("dfz", ["centroid", "bisector", "mom"])
def test_system_without_rules_gives_the_no_fire_value(imp: str, agg: str, dfz: str) -> None:
    """No rule can fire: the no-fire policy, as for a sample no rule fires on.

    MATLAB's fis.c aggregates nothing and its centroid of an empty set is the
    midpoint of the output range; that is pipetrack's default no-fire value.
    """
    s = loads(NO_RULES.format(imp=imp, agg=agg, dfz=dfz))
    for n in (1, 20, 5000):  # the small-batch path, the batch path, two chunks
        ev = s.evaluate_full(np.full((n, 1), 0.3))
        assert ev.outputs.shape == (n, 1)
        assert np.all(ev.outputs == 5.0)
        assert not ev.fired.any()
        assert ev.firing.shape == (n, 0)
        assert np.all(s.evaluate(np.full((n, 1), 0.3)) == 5.0)
    assert s.explain([0.3]).outputs.tolist() == [5.0]
    nan_default = dataclasses.replace(s, no_fire_value=(float("nan"),))
    assert np.isnan(nan_default.evaluate(np.zeros((20, 1)))).all()


def test_sugeno_system_without_rules_gives_the_no_fire_value() -> None:
    x = Variable("x", (0, 1), (Term("a", "trimf", (0, 0.5, 1)),))
    y = Variable("y", (-4, 2), (Term("c", "constant", (1.0,)),))
    s = FuzzySystem("s", (x,), (y,), (), kind="sugeno", defuzz_method="wtaver")
    for n in (1, 20):
        ev = s.evaluate_full(np.full((n, 1), 0.5))
        assert np.all(ev.outputs == -1.0)
        assert not ev.fired.any()


# ------------------------------------------------------------ 3. resolution


def test_resolution_is_bounded_in_files_and_in_code() -> None:
    for value in ("1000000000", "10000000", str(MAX_RESOLUTION + 1), HUGER):
        text = TIPPER.replace("NumRules=3", f"NumRules=3\nResolution={value}", 1)
        err = _one_line_file_error(text)
        assert f"11..{MAX_RESOLUTION}" in str(err)
        assert err.line == _lineof(text, "Resolution=")
    text = TIPPER.replace("NumRules=3", f"NumRules=3\nResolution={MAX_RESOLUTION}", 1)
    assert loads(text).resolution == MAX_RESOLUTION
    s = loads(TIPPER)
    with pytest.raises(FuzzyError, match=f"expected an int in 11..{MAX_RESOLUTION}"):
        dataclasses.replace(s, resolution=10**9)


# ---------------------------------------------------------------- 4. ranges

RANGES = [
    ("Range=[0 30]", "Range=[0 1e308]", "overflow"),
    ("Range=[0 30]", "Range=[-1e308 1e308]", "overflow"),
    ("Range=[0 30]", "Range=[0 1e-160]", "underflow"),
    ("Range=[0 10]", "Range=[-1e308 1e308]", "overflow"),  # an input
    ("Range=[0 10]", "Range=[0 1e151]", "overflow"),
]


@pytest.mark.parametrize(("old", "new", "fragment"), RANGES)
def test_ranges_float64_cannot_integrate_are_refused(old: str, new: str, fragment: str) -> None:
    text = TIPPER.replace(old, new, 1)
    err = _one_line_file_error(text)
    assert fragment in str(err)
    assert "cannot be computed in float64" in str(err)
    assert err.line == _lineof(text, new)


def _scaled(lo: float, hi: float, imp: str, agg: str, dfz: str) -> FuzzySystem:
    w = hi - lo
    x = Variable("x", (0, 1), (Term("a", "trimf", (0, 0.5, 1)), Term("b", "gaussmf", (0.2, 0.8))))
    y = Variable(
        "y",
        (lo, hi),
        (
            Term("c", "trimf", (lo, lo + w / 2, hi)),
            Term("d", "gaussmf", (w / 5, lo + 0.8 * w)),
        ),
    )
    rules = (Rule((1,), (1,)), Rule((2,), (2,)), Rule((-1,), (-2,)))
    return FuzzySystem("s", (x,), (y,), rules, imp_method=imp, agg_method=agg, defuzz_method=dfz)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("imp", "agg", "dfz"),
    [
        ("min", "max", "centroid"),
        ("prod", "max", "centroid"),
        ("min", "sum", "centroid"),
        ("prod", "sum", "centroid"),
        ("min", "probor", "centroid"),
        ("prod", "max", "bisector"),
        ("min", "max", "mom"),
    ],
)
@pytest.mark.parametrize(
    ("lo", "hi"),
    [(-RANGE_LIMIT, RANGE_LIMIT), (0.0, RANGE_LIMIT), (0.0, 1.0 / RANGE_LIMIT)],
)
def test_ranges_at_the_limit_compute_what_the_unit_range_does(
    lo: float, hi: float, imp: str, agg: str, dfz: str
) -> None:
    """Scaling the output's range scales the answer: no overflow, underflow or warning there.

    Every operation is linear in the output coordinate, so the relative position
    of the answer in its range is the same for [0, 1]; the tolerance is a few
    ulps of the accumulated sums (relative 1e-9).
    """
    X = np.linspace(0.0, 1.0, 40)[:, None]
    unit = _scaled(0.0, 1.0, imp, agg, dfz).evaluate(X)[:, 0]
    system = _scaled(lo, hi, imp, agg, dfz)
    for rows in (X[:1], X):  # the small-batch and the batch path
        got = (system.evaluate(rows)[:, 0] - lo) / (hi - lo)
        assert np.all(np.isfinite(got))
        np.testing.assert_allclose(got, unit[: len(rows)], rtol=1e-9, atol=1e-9)


def test_gaussian_far_tails_evaluate_without_warnings() -> None:
    """(x - c) / sigma overflows far in a tail; the membership there is exactly 0."""
    s = loads(TIPPER.replace("[1.5 0]", "[1e-200 3]", 1))
    X = np.array([[2.0, 1.0]] * 20)
    assert np.array_equal(s.evaluate(X[:1]), s.evaluate(X)[:1])
    expected = loads(TIPPER.replace("[1.5 0]", "[1e-9 3]", 1)).evaluate(X)
    np.testing.assert_allclose(s.evaluate(X), expected, rtol=0, atol=1e-12)


# ------------------------------------------------- 5. text that is not UTF-8


@pytest.mark.parametrize(("name", "text"), [("t.fis", TIPPER), ("h.fcl", FCL), ("o.fll", FLL)])
def test_readers_accept_a_utf8_byte_order_mark(tmp_path: Path, name: str, text: str) -> None:
    path = tmp_path / name
    path.write_bytes(codecs.BOM_UTF8 + text.encode("utf-8"))
    expected = dumps(loads(text, format=name[-3:]))  # type: ignore[arg-type]
    assert dumps(load(path)) == expected
    assert dumps(loads("\ufeff" + text, format=name[-3:])) == expected  # type: ignore[arg-type]


@pytest.mark.parametrize("name", ["t.fis", "h.fcl", "o.fll"])
@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        (b"[System]\nName='caf\xe9'\n", ":2: byte 0xe9 at column 10 is not UTF-8"),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", ":3: contains a NUL byte"),
        (TIPPER.encode("utf-16"), ": is UTF-16 text"),
        (bytes(range(256)) * 300, ":1: contains a NUL byte"),
    ],
)
def test_readers_refuse_binary_and_non_utf8_files(
    tmp_path: Path, name: str, data: bytes, fragment: str
) -> None:
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(SourceError) as info:
        load(path)
    assert str(info.value).startswith(f"{path}")
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


def test_reading_a_folder_or_a_missing_file(tmp_path: Path) -> None:
    folder = tmp_path / "dir.fis"
    folder.mkdir()
    with pytest.raises(SourceError, match="is a folder"):
        load(folder)
    with pytest.raises(SourceError, match="no such fuzzy-system file"):
        load(tmp_path / "missing.fis")

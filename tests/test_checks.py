"""pipetrack._checks: one message form, "name: expected ..., got ..." (issue 20)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pipetrack import _checks
from pipetrack.errors import ConfigError, PipetrackError, SourceError

FORM = re.compile(r"^[\w .\[\]-]+: expected .+, got .+$")


@pytest.mark.parametrize(
    ("call", "text"),
    [
        (
            lambda: _checks.number("tol_frac", 1.5, low=0, high=1),
            "tol_frac: expected a number in [0, 1], got 1.5",
        ),
        (lambda: _checks.number("x", "a"), "x: expected a finite number, got 'a'"),
        (lambda: _checks.number("x", math.nan), "x: expected a finite number, got nan"),
        (lambda: _checks.number("x", True), "x: expected a finite number, got True"),
        (
            lambda: _checks.number("q", 0.0, low=0, high=1, low_open=True),
            "q: expected a number in (0, 1], got 0.0",
        ),
        (
            lambda: _checks.number("fps", -1, low=0, low_open=True),
            "fps: expected a number > 0, got -1",
        ),
        (lambda: _checks.integer("n", 0, low=1), "n: expected an integer >= 1, got 0"),
        (lambda: _checks.integer("n", 2.0, low=1), "n: expected an integer >= 1, got 2.0"),
        (
            lambda: _checks.integer("k", 100, low=0, high=99),
            "k: expected an integer in [0, 99], got 100",
        ),
        (
            lambda: _checks.choice("fmt", "xml", ("jsonl", "csv")),
            "fmt: expected one of 'jsonl', 'csv', got 'xml'",
        ),
        (lambda: _checks.choice("fmt", [1], {"a"}), "fmt: expected one of 'a', got [1]"),
        (lambda: _checks.flag("letterbox", 1), "letterbox: expected True or False, got 1"),
        (lambda: _checks.path("out", 3), "out: expected a path, got 3"),
        (lambda: _checks.path("out", ""), "out: expected a path, got ''"),
    ],
)
def test_the_one_message_form(call, text: str) -> None:
    with pytest.raises(ConfigError) as info:
        call()
    assert str(info.value) == text
    assert FORM.match(str(info.value))


def test_numpy_scalars_are_numbers_and_the_value_comes_back() -> None:
    assert _checks.number("x", np.float32(0.5), low=0, high=1) == 0.5
    assert type(_checks.number("x", np.int64(3))) is float
    assert _checks.integer("n", np.int16(4), low=1) == 4
    assert type(_checks.integer("n", np.int16(4))) is int
    assert _checks.choice("m", "csv", ("jsonl", "csv")) == "csv"
    assert _checks.flag("f", False) is False


def test_the_error_class_and_expected_text_can_be_chosen() -> None:
    with pytest.raises(SourceError, match=r"^fps: expected a positive rate, got 0$"):
        _checks.number(
            "fps", 0, low=0, low_open=True, expected="a positive rate", error=SourceError
        )
    assert issubclass(SourceError, PipetrackError)


def test_paths(tmp_path: Path) -> None:
    assert _checks.path("p", str(tmp_path)) == tmp_path
    assert _checks.path("p", tmp_path, kind="dir") == tmp_path
    missing = tmp_path / "nope.txt"
    with pytest.raises(ConfigError, match=r"^p: expected an existing file, got '.*nope.txt'$"):
        _checks.path("p", missing, kind="file")
    with pytest.raises(ConfigError, match=r"^p: expected an existing path, got "):
        _checks.path("p", missing, must_exist=True)


@given(
    x=st.floats(allow_nan=True, allow_infinity=True),
    low=st.floats(-10, 10),
    width=st.floats(0, 10),
    low_open=st.booleans(),
    high_open=st.booleans(),
)
def test_number_accepts_exactly_the_interval(
    x: float, low: float, width: float, low_open: bool, high_open: bool
) -> None:
    high = low + width
    inside = (
        math.isfinite(x)
        and (low < x if low_open else low <= x)
        and (x < high if high_open else x <= high)
    )
    if inside:
        got = _checks.number("x", x, low=low, high=high, low_open=low_open, high_open=high_open)
        assert got == x
    else:
        with pytest.raises(ConfigError, match=r"^x: expected a number in [\[(].*, got ") as info:
            _checks.number("x", x, low=low, high=high, low_open=low_open, high_open=high_open)
        assert str(info.value).endswith(f"got {x!r}")

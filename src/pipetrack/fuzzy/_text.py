"""Shared helpers of the file readers and writers (no ``eval`` anywhere)."""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

from pipetrack.errors import FisFormatError, FuzzyError

__all__ = ["NUMBER", "Where", "build", "fmt_num", "fmt_nums", "parse_num", "parse_nums"]

NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_NUMBER_RE = re.compile(rf"^{NUMBER}$")
_NAN_RE = re.compile(r"^[+-]?nan$", re.IGNORECASE)

T = TypeVar("T")


class Where:
    """The file being parsed, for error messages."""

    def __init__(self, path: str | Path | None) -> None:
        self.path = path

    def error(self, message: str, line: int | None = None) -> FisFormatError:
        """A :class:`FisFormatError` at ``line``.

        Parameters
        ----------
        message
            What was expected.
        line
            1-based line, or ``None``.

        Returns
        -------
        FisFormatError
            The error (to raise).
        """
        return FisFormatError(message, path=self.path, line=line)


def parse_num(token: str, where: Where, line: int, what: str, *, allow_nan: bool = False) -> float:
    """Parse one decimal number (no ``inf``, no underscores, NaN only if allowed).

    Parameters
    ----------
    token
        The text.
    where
        The file.
    line
        Its line.
    what
        What the number is, for the message.
    allow_nan
        Accept ``nan``.

    Returns
    -------
    float
        The number.
    """
    t = token.strip()
    if _NUMBER_RE.match(t):
        return float(t)
    if allow_nan and _NAN_RE.match(t):
        return float("nan")
    raise where.error(f"{what}: {token!r} is not a number", line)


def parse_nums(
    text: str, where: Where, line: int, what: str, *, allow_nan: bool = False
) -> tuple[float, ...]:
    """Parse numbers separated by spaces and/or commas.

    Parameters
    ----------
    text
        The text.
    where
        The file.
    line
        Its line.
    what
        What they are.
    allow_nan
        Accept ``nan``.

    Returns
    -------
    tuple of float
        The numbers.
    """
    tokens = [t for t in re.split(r"[\s,]+", text.strip()) if t]
    return tuple(parse_num(t, where, line, what, allow_nan=allow_nan) for t in tokens)


def fmt_num(v: float) -> str:
    """Shortest text that reads back as exactly ``v`` (``1`` not ``1.0``).

    Parameters
    ----------
    v
        The number.

    Returns
    -------
    str
        The text.
    """
    if v != v:
        return "nan"
    if v == int(v) and abs(v) < 1e15:
        return str(int(v))
    return repr(float(v))


def fmt_nums(values: Sequence[float]) -> str:
    """Numbers separated by single spaces.

    Parameters
    ----------
    values
        The numbers.

    Returns
    -------
    str
        The text.
    """
    return " ".join(fmt_num(v) for v in values)


def build(make: Callable[[], T], where: Where, line: int | None) -> T:
    """Call a constructor and turn its :class:`FuzzyError` into a file error.

    Parameters
    ----------
    make
        The constructor call.
    where
        The file.
    line
        The line to blame.

    Returns
    -------
    object
        What ``make`` returned.
    """
    try:
        return make()
    except FuzzyError as exc:
        raise where.error(str(exc), line) from exc

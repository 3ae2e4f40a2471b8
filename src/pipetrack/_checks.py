"""Argument checks with one message form: ``"name: expected ..., got ..."``.

Every public function and option class that validates a number, an integer,
a flag, a choice or a path calls one of these, so that a bad value gives the
same kind of one-line error wherever it is passed::

    >>> number("tol_frac", 1.5, low=0, high=1)
    Traceback (most recent call last):
    ...
    pipetrack.errors.ConfigError: tol_frac: expected a number in [0, 1], got 1.5

The errors are :class:`pipetrack.errors.ConfigError` unless ``error=`` names
another :mod:`pipetrack.errors` class. NumPy scalars are accepted through the
standard library's numeric tower (:class:`numbers.Real`,
:class:`numbers.Integral`), so this module imports the standard library only.
Booleans are never numbers here (``True`` is not a step size).
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Collection
from pathlib import Path
from typing import NoReturn, TypeVar

from pipetrack.errors import ConfigError, PipetrackError

__all__ = ["choice", "fail", "flag", "integer", "message", "number", "path"]

T = TypeVar("T")


def message(name: str, expected: str, value: object) -> str:
    """The one message form: ``"name: expected ..., got <repr>"``.

    Parameters
    ----------
    name
        The parameter (or ``file:line: key``) that is wrong.
    expected
        What it should be, as a noun phrase (``"a number > 0"``).
    value
        The value that was given.

    Returns
    -------
    str
    """
    return f"{name}: expected {expected}, got {value!r}"


def fail(
    name: str, expected: str, value: object, *, error: type[PipetrackError] = ConfigError
) -> NoReturn:
    """Raise ``error`` with :func:`message`.

    Parameters
    ----------
    name, expected, value
        See :func:`message`.
    error
        The :mod:`pipetrack.errors` class to raise.

    Raises
    ------
    PipetrackError
        Always (``error``).
    """
    raise error(message(name, expected, value))


def _fmt(bound: float) -> str:
    return str(int(bound)) if float(bound).is_integer() else repr(float(bound))


def _range_text(
    kind: str, low: float | None, high: float | None, low_open: bool, high_open: bool
) -> str:
    if low is not None and high is not None:
        left, right = "(" if low_open else "[", ")" if high_open else "]"
        return f"{kind} in {left}{_fmt(low)}, {_fmt(high)}{right}"
    if low is not None:
        return f"{kind} {'>' if low_open else '>='} {_fmt(low)}"
    if high is not None:
        return f"{kind} {'<' if high_open else '<='} {_fmt(high)}"
    return kind


def _inside(
    x: float, low: float | None, high: float | None, low_open: bool, high_open: bool
) -> bool:
    if low is not None and (x < low or (low_open and x == low)):
        return False
    return not (high is not None and (x > high or (high_open and x == high)))


def number(
    name: str,
    value: object,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    expected: str | None = None,
    error: type[PipetrackError] = ConfigError,
) -> float:
    """``value`` as a finite float within the bounds, else an error naming ``name``.

    Parameters
    ----------
    name
        The parameter's name, for the message.
    value
        The candidate: an int or float (NumPy scalars too), not a bool.
    low, high
        Inclusive bounds (``None`` = unbounded on that side).
    low_open, high_open
        Make that bound exclusive (``low=0, low_open=True`` is "> 0").
    expected
        The message's "expected ..." text (default: from the bounds, e.g.
        ``"a number in [0, 1]"``, ``"a number > 0"``, ``"a finite number"``).
    error
        The :mod:`pipetrack.errors` class to raise.

    Returns
    -------
    float

    Raises
    ------
    PipetrackError
        ``error``, with the message ``"name: expected ..., got ..."``.
    """
    text = expected or (
        _range_text("a number", low, high, low_open, high_open)
        if low is not None or high is not None
        else "a finite number"
    )
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        fail(name, text, value, error=error)
    out = float(value)
    if not (math.isfinite(out) and _inside(out, low, high, low_open, high_open)):
        fail(name, text, value, error=error)
    return out


def integer(
    name: str,
    value: object,
    *,
    low: int | None = None,
    high: int | None = None,
    expected: str | None = None,
    error: type[PipetrackError] = ConfigError,
) -> int:
    """``value`` as an int within the inclusive bounds, else an error naming ``name``.

    Parameters
    ----------
    name
        The parameter's name, for the message.
    value
        The candidate: an int (NumPy integers too), not a bool nor a float.
    low, high
        Inclusive bounds (``None`` = unbounded on that side).
    expected
        The message's "expected ..." text (default from the bounds, e.g.
        ``"an integer >= 1"``, ``"an integer in [0, 99]"``).
    error
        The :mod:`pipetrack.errors` class to raise.

    Returns
    -------
    int

    Raises
    ------
    PipetrackError
        ``error``, with the message ``"name: expected ..., got ..."``.
    """
    text = expected or _range_text("an integer", low, high, False, False)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        fail(name, text, value, error=error)
    out = int(value)
    if not _inside(out, low, high, False, False):
        fail(name, text, value, error=error)
    return out


def flag(name: str, value: object, *, error: type[PipetrackError] = ConfigError) -> bool:
    """``value`` if it is a bool, else an error naming ``name``.

    Parameters
    ----------
    name
        The parameter's name.
    value
        The candidate.
    error
        The :mod:`pipetrack.errors` class to raise.

    Returns
    -------
    bool

    Raises
    ------
    PipetrackError
        ``"name: expected True or False, got ..."``.
    """
    if not isinstance(value, bool):
        fail(name, "True or False", value, error=error)
    return value


def choice(
    name: str,
    value: object,
    choices: Collection[T],
    *,
    expected: str | None = None,
    error: type[PipetrackError] = ConfigError,
) -> T:
    """``value`` if it is one of ``choices``, else an error naming ``name``.

    Parameters
    ----------
    name
        The parameter's name.
    value
        The candidate.
    choices
        The allowed values.
    expected
        The message's "expected ..." text (default ``"one of 'a', 'b'"``).
    error
        The :mod:`pipetrack.errors` class to raise.

    Returns
    -------
    object
        ``value`` (typed as the choices' type).

    Raises
    ------
    PipetrackError
        ``"name: expected one of ..., got ..."``.
    """
    try:
        ok = value in choices
    except TypeError:  # unhashable value against a set
        ok = False
    if not ok:
        fail(
            name,
            expected or "one of " + ", ".join(repr(c) for c in choices),
            value,
            error=error,
        )
    return value  # type: ignore[return-value] # it is one of the choices


def path(
    name: str,
    value: object,
    *,
    must_exist: bool = False,
    kind: str | None = None,
    error: type[PipetrackError] = ConfigError,
) -> Path:
    """``value`` as a :class:`~pathlib.Path`, else an error naming ``name``.

    Parameters
    ----------
    name
        The parameter's name.
    value
        A ``str`` or :class:`os.PathLike` (not empty).
    must_exist
        Also require the path to exist.
    kind
        ``"file"`` or ``"dir"``: require that kind (implies ``must_exist``).
    error
        The :mod:`pipetrack.errors` class to raise.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    PipetrackError
        ``"name: expected a path, got ..."``, ``"... an existing file ..."``.
    """
    if kind not in (None, "file", "dir"):
        fail("kind", "None, 'file' or 'dir'", kind)
    if not isinstance(value, str | os.PathLike) or not os.fspath(value):
        fail(name, "a path", value, error=error)
    out = Path(value)
    if kind == "file" and not out.is_file():
        fail(name, "an existing file", os.fspath(value), error=error)
    if kind == "dir" and not out.is_dir():
        fail(name, "an existing folder", os.fspath(value), error=error)
    if must_exist and not out.exists():
        fail(name, "an existing path", os.fspath(value), error=error)
    return out

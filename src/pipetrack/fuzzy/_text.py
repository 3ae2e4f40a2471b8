"""Shared helpers of the file readers and writers (no ``eval`` anywhere).

Reading text files is here too, for every reader in pipetrack (the fuzzy
files, ``pipetrack fis eval --input`` and the demonstrations CSV of
``pipetrack tune --expert``): :func:`read_text` and :func:`decode_text` accept
UTF-8 with or without a byte-order mark (Excel's "CSV UTF-8" writes one) and
turn binary, UTF-16 and other non-UTF-8 input into one-line errors naming
the file, the line and the byte. :mod:`pipetrack.fuzzy` is the lowest layer
that reads files, so the layers above (tuning, the CLI) import it from here.
"""

from __future__ import annotations

import codecs
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

from pipetrack.errors import FisFormatError, FuzzyError, PipetrackError, SourceError

__all__ = [
    "NUMBER",
    "Where",
    "build",
    "decode_text",
    "fmt_num",
    "fmt_nums",
    "parse_count",
    "parse_num",
    "parse_nums",
    "plain_rule_shape",
    "read_text",
    "shorten",
]

NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_NUMBER_RE = re.compile(rf"^{NUMBER}$")
_NAN_RE = re.compile(r"^[+-]?nan$", re.IGNORECASE)
_PLAIN_NUMBER = re.compile(NUMBER)

T = TypeVar("T")

_MAX_DIGITS = 18
"""Digits of the largest count or index a reader converts (no file holds more items)."""

_SNIFF_BYTES = 1 << 16
"""Bytes read first to recognise a binary file before reading the rest."""


def shorten(text: str, *, limit: int = 24) -> str:
    """``text`` for an error message: long text as its start and its length.

    Parameters
    ----------
    text
        The text (a number of 400 digits, a long line).
    limit
        Longest text shown whole.

    Returns
    -------
    str
        ``text``, or ``"99999999...(400 characters)"``.
    """
    if len(text) <= limit:
        return text
    return f"{text[: limit // 3]}...({len(text)} characters)"


def parse_count(
    text: str,
    where: Where,
    line: int,
    what: str,
    *,
    low: int = 0,
    high: int | None = None,
    expected: str | None = None,
) -> int:
    """Parse a non-negative decimal integer (a count, an index, a resolution).

    The digits are checked before they are converted, so a count of 400
    digits (or one above ``high``) is a one-line error, never a huge
    allocation or Python's int-conversion limit.

    Parameters
    ----------
    text
        The text, ASCII digits only (no sign, no ``e``).
    where
        The file.
    line
        Its line.
    what
        What the number is (``"NumInputs"``), for the message.
    low
        Smallest value allowed.
    high
        Largest value allowed, or ``None`` for any that fits in
        :data:`_MAX_DIGITS` digits.
    expected
        What was expected, for the message (default: the bounds).

    Returns
    -------
    int
        The value.

    Raises
    ------
    FisFormatError
        Not digits, too many digits, or outside ``[low, high]``.
    """
    t = text.strip()
    if not re.fullmatch(r"[0-9]+", t):
        raise where.error(f"{what}: {shorten(t)!r} is not a non-negative integer", line)
    digits = t.lstrip("0") or "0"
    if expected is None:
        expected = f"an integer >= {low}" if high is None else f"an integer in {low}..{high}"
    if len(digits) > _MAX_DIGITS:
        raise where.error(f"{what}: {shorten(t)} is too large; expected {expected}", line)
    value = int(digits)
    if value < low or (high is not None and value > high):
        raise where.error(f"{what}: {value} is out of range; expected {expected}", line)
    return value


def decode_text(
    data: bytes,
    *,
    source: str,
    what: str,
    error: Callable[[str], PipetrackError] = SourceError,
) -> str:
    """The UTF-8 text of a file's bytes, a leading byte-order mark dropped.

    Parameters
    ----------
    data
        The bytes.
    source
        The file (or ``"<stdin>"``), for the message.
    what
        What the file should be (``"fuzzy-system file"``), for the message.
    error
        The exception to raise, called with the one-line message.

    Returns
    -------
    str
        The text.

    Raises
    ------
    PipetrackError
        ``error(message)``: a NUL byte (a binary file), UTF-16 text or bytes
        that are not UTF-8; the message names the file, the line and the
        byte.
    """
    if data.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        raise error(f"{source}: is UTF-16 text; expected a UTF-8 {what} (save it as UTF-8)")
    if data.startswith(codecs.BOM_UTF8):
        data = data[len(codecs.BOM_UTF8) :]
    nul = data.find(b"\0")
    if nul >= 0:
        line = data.count(b"\n", 0, nul) + 1
        raise error(
            f"{source}:{line}: contains a NUL byte; expected a UTF-8 text {what}, "
            "not a binary file"
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - data.rfind(b"\n", 0, exc.start)
        raise error(
            f"{source}:{line}: byte 0x{data[exc.start]:02x} at column {col} is not UTF-8; "
            f"expected a UTF-8 text {what}"
        ) from None


def read_text(
    path: str | Path,
    *,
    what: str,
    error: Callable[[str], PipetrackError] = SourceError,
) -> str:
    """Read a UTF-8 text file (see :func:`decode_text`).

    A binary file is recognised from its first 64 KiB, before the rest is
    read, so ``/dev/zero`` or a large image is refused at once.

    Parameters
    ----------
    path
        The file.
    what
        What it should be (``"CSV file"``), for the message.
    error
        The exception to raise, called with the one-line message.

    Returns
    -------
    str
        The text.

    Raises
    ------
    PipetrackError
        ``error(message)``: no such file, a folder, unreadable, binary or
        not UTF-8.
    """
    try:
        with Path(path).open("rb") as fh:
            head = fh.read(_SNIFF_BYTES)
            if b"\0" in head or head.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
                data = head
            else:
                data = head + fh.read()
    except FileNotFoundError:
        raise error(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise error(f"{path}: is a folder; expected a {what}") from None
    except OSError as exc:
        raise error(f"{path}: cannot read the {what}: {exc.strerror or exc}") from None
    return decode_text(data, source=str(path), what=what, error=error)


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


def plain_rule_shape(
    cond: list[str],
    concl: list[str],
    *,
    is_word: str,
    with_word: str,
    connectives: tuple[str, str],
    joins: frozenset[str],
    keywords: frozenset[str],
) -> tuple[float, str, int] | None:
    """The shape of a plain rule from its case-folded words, or None if it is not plain.

    The fast path of the FCL and ``.fll`` rule readers: ``cond`` are the words
    between ``IF`` and ``THEN``, ``concl`` those after ``THEN``. A plain rule
    has ``v is t`` clauses joined by one connective, ``v is t`` conclusions
    joined by ``joins``, an optional ``with w`` at the end, and no keyword
    where a name belongs. The words are checked as lists, in a few C-level
    calls; anything unusual returns None, so that the general parser reads
    the rule and reports its errors.

    Parameters
    ----------
    cond, concl
        The condition's and the conclusion's words, case-folded.
    is_word, with_word
        The dialect's ``is`` and ``with`` in that case.
    connectives
        The dialect's ``and`` and ``or``; the first is taken for one clause.
    joins
        The words allowed between conclusions.
    keywords
        Words that cannot be names.

    Returns
    -------
    tuple or None
        ``(weight, connective, n)``: the weight (1.0 without ``with``), the
        connective (case-folded) and the number of conclusion words before
        ``with``.
    """
    weight = 1.0
    if len(concl) > 2 and concl[-2] == with_word:
        if _PLAIN_NUMBER.fullmatch(concl[-1]) is None:
            return None
        weight = float(concl[-1])
        concl = concl[:-2]
    n_c, n_r = len(cond) + 1, len(concl) + 1
    if n_c % 4 or n_r % 4:
        return None
    if cond[1::4].count(is_word) != n_c // 4 or concl[1::4].count(is_word) != n_r // 4:
        return None
    conns = cond[3::4]
    conn = conns[0] if conns else connectives[0]
    if conn not in connectives or conns.count(conn) != len(conns):
        return None
    if not joins.issuperset(concl[3::4]):
        return None
    if not (keywords.isdisjoint(cond[0::2]) and keywords.isdisjoint(concl[0::2])):
        return None
    return weight, conn, len(concl)

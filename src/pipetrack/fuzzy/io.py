"""Reading and writing fuzzy systems: MATLAB ``.fis``, FCL, FuzzyLite ``.fll``.

===========  ==========  =====================================================
format       suffix      support
===========  ==========  =====================================================
``"fis"``    ``.fis``    read and write (MATLAB Fuzzy Logic Toolbox), lossless
``"fcl"``    ``.fcl``    read and write (IEC 61131-7 Fuzzy Control Language)
``"fll"``    ``.fll``    read and write (FuzzyLite language)
===========  ==========  =====================================================

No parser ever evaluates text as code. A malformed file raises
:class:`~pipetrack.errors.FisFormatError` with the file, the line and what
was expected there. Files are UTF-8, with or without a byte-order mark; a
binary or otherwise non-UTF-8 file is a :class:`~pipetrack.errors.SourceError`
naming the file, the line and the byte.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pipetrack.errors import ConfigError, SourceError
from pipetrack.fuzzy._text import read_text
from pipetrack.fuzzy.system import FuzzySystem

__all__ = ["FORMATS", "dumps", "format_of", "load", "loads", "save"]

Format = Literal["fis", "fcl", "fll"]

FORMATS: dict[str, str] = {".fis": "fis", ".fcl": "fcl", ".fll": "fll"}
"""File suffix -> format name."""


def format_of(path: str | Path) -> str:
    """The format a path's suffix names.

    Parameters
    ----------
    path
        A file path.

    Returns
    -------
    str
        ``"fis"``, ``"fcl"`` or ``"fll"``.

    Raises
    ------
    ConfigError
        Unknown suffix.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise ConfigError(
            f"{path}: unknown fuzzy-system file suffix {suffix!r}; expected .fis, .fcl or .fll"
        )
    return FORMATS[suffix]


def loads(text: str, *, format: Format = "fis", path: str | Path | None = None) -> FuzzySystem:
    """Parse a fuzzy system from text.

    Parameters
    ----------
    text
        The text (a leading byte-order mark is ignored).
    format
        ``"fis"``, ``"fcl"`` or ``"fll"``.
    path
        Where the text came from, for error messages.

    Returns
    -------
    FuzzySystem
        The system.

    Raises
    ------
    FisFormatError
        Malformed text.
    ConfigError
        Unknown format.
    """
    text = text.removeprefix("\ufeff")
    if format == "fis":
        from pipetrack.fuzzy.io_fis import loads_fis

        return loads_fis(text, path=path)
    if format == "fcl":
        from pipetrack.fuzzy.io_fcl import loads_fcl

        return loads_fcl(text, path=path)
    if format == "fll":
        from pipetrack.fuzzy.io_fll import loads_fll

        return loads_fll(text, path=path)
    raise ConfigError(f"format {format!r} is unknown; expected 'fis', 'fcl' or 'fll'")


def load(path: str | Path) -> FuzzySystem:
    """Read a fuzzy system; the suffix (``.fis``, ``.fcl``, ``.fll``) picks the reader.

    Parameters
    ----------
    path
        The file.

    Returns
    -------
    FuzzySystem
        The system.

    Raises
    ------
    FisFormatError
        Malformed file (names the file and line).
    ConfigError
        Unknown suffix.
    SourceError
        The file cannot be read, or is binary or not UTF-8 (names the file,
        the line and the byte).
    """
    fmt = format_of(path)
    text = read_text(path, what="fuzzy-system file")
    return loads(text, format=fmt, path=path)  # type: ignore[arg-type]


def dumps(system: FuzzySystem, *, format: Literal["fis", "fcl", "fll"] = "fis") -> str:
    """Write a fuzzy system as text.

    Parameters
    ----------
    system
        The system.
    format
        ``"fis"`` (MATLAB), ``"fcl"`` (IEC 61131-7) or ``"fll"`` (FuzzyLite).

    Returns
    -------
    str
        The text.

    Raises
    ------
    ConfigError
        Unknown or read-only format; FCL cannot hold the system (a
        :class:`~pipetrack.errors.FuzzyError` names what).
    """
    if format == "fis":
        from pipetrack.fuzzy.io_fis import dumps_fis

        return dumps_fis(system)
    if format == "fcl":
        from pipetrack.fuzzy.io_fcl import dumps_fcl

        return dumps_fcl(system)
    if format == "fll":
        from pipetrack.fuzzy.io_fll import dumps_fll

        return dumps_fll(system)
    raise ConfigError(f"format {format!r} cannot be written; expected 'fis', 'fcl' or 'fll'")


def save(system: FuzzySystem, path: str | Path) -> Path:
    """Write a fuzzy system to a file; the suffix picks the format.

    Parameters
    ----------
    system
        The system.
    path
        ``.fis`` or ``.fcl`` file.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    ConfigError
        Unknown or read-only suffix.
    SourceError
        The file cannot be written.
    """
    fmt = format_of(path)
    text = dumps(system, format=fmt)  # type: ignore[arg-type]
    p = Path(path)
    try:
        p.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise SourceError(f"{path}: cannot write fuzzy-system file: {exc}") from exc
    return p

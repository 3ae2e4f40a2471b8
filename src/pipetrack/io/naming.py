"""Natural ordering of file names and the image / video extensions pipetrack knows."""

from __future__ import annotations

import re
from collections.abc import Iterable
from pathlib import Path

__all__ = [
    "IMAGE_EXTENSIONS",
    "TEXT_EXTENSIONS",
    "VIDEO_EXTENSIONS",
    "natural_key",
    "natural_sorted",
]

#: Extensions read as still images (lower case, with the dot).
IMAGE_EXTENSIONS: frozenset[str] = frozenset(
    {
        ".png",
        ".jpg",
        ".jpeg",
        ".jpe",
        ".bmp",
        ".dib",
        ".tif",
        ".tiff",
        ".webp",
        ".jp2",
        ".pbm",
        ".pgm",
        ".ppm",
        ".pnm",
        ".pxm",
        ".sr",
        ".ras",
    }
)

#: Extensions read as video files; anything else that is not an image is tried as a video too.
VIDEO_EXTENSIONS: frozenset[str] = frozenset(
    {
        ".mp4",
        ".m4v",
        ".mov",
        ".avi",
        ".mkv",
        ".webm",
        ".mpg",
        ".mpeg",
        ".ts",
        ".mts",
        ".m2ts",
        ".wmv",
        ".flv",
        ".3gp",
        ".ogv",
        ".mjpeg",
        ".mjpg",
        ".h264",
        ".264",
        ".hevc",
        ".h265",
    }
)

#: Text files FFmpeg's "tty" demuxer would happily render as a video: refused as sources.
TEXT_EXTENSIONS: frozenset[str] = frozenset(
    {".txt", ".ans", ".art", ".asc", ".diz", ".ice", ".nfo", ".vt", ".md", ".json", ".csv"}
)

_DIGITS = re.compile(r"(\d+)")


def natural_key(name: str) -> tuple[tuple[tuple[str, int], ...], str]:
    """A sort key that orders embedded numbers by value: ``f2`` before ``f10``.

    Parameters
    ----------
    name
        A file name (or any string).

    Returns
    -------
    tuple
        Pairs of (case-folded text run, the number that follows it, -1 if
        none), then the name itself as the final tie-breaker, so the order
        is total and deterministic.

    Examples
    --------
    >>> sorted(["f10.png", "f2.png", "F1.png"], key=natural_key)
    ['F1.png', 'f2.png', 'f10.png']
    """
    # re.split with one group alternates text, digits, text, ...: even = text, odd = digits.
    parts = _DIGITS.split(name)
    pairs = tuple(
        (parts[i].casefold(), int(parts[i + 1]) if i + 1 < len(parts) else -1)
        for i in range(0, len(parts), 2)
    )
    return pairs, name


def natural_sorted(paths: Iterable[Path]) -> list[Path]:
    """Paths sorted naturally by their full path (folders first, then names).

    Parameters
    ----------
    paths
        Any paths.

    Returns
    -------
    list of pathlib.Path
        ``frame2.png`` comes before ``frame10.png``; ties broken by the exact name.
    """
    return sorted(paths, key=lambda p: tuple(natural_key(part) for part in p.parts))

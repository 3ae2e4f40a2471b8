"""Data shipped with pipetrack: the steering fuzzy systems and a sample clip.

>>> from pipetrack.data import sample_clip
>>> sample_clip().name
'sample_clip.mp4'

From the shell, ``python -m pipetrack.data`` prints the sample clip's path
(``python -m pipetrack.data NAME`` the path of another shipped file), so
``cp "$(python -m pipetrack.data)" survey.mp4`` gets a clip to try
``pipetrack analyze`` on.

This module imports the standard library only.
"""

from __future__ import annotations

from pathlib import Path

from pipetrack.errors import ConfigError

__all__ = ["DATA_DIR", "SAMPLE_CLIP", "data_path", "sample_clip"]

#: The folder of the shipped files.
DATA_DIR = Path(__file__).resolve().parent

#: File name of the sample clip (``benchmarks/make_sample_clip.py`` makes it).
SAMPLE_CLIP = "sample_clip.mp4"


def data_path(name: str) -> Path:
    """The path of a shipped data file.

    Parameters
    ----------
    name
        Its file name: ``"sample_clip.mp4"``, ``"paper.fis"``, ...

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ConfigError
        If pipetrack ships no file of that name.
    """
    shipped = sorted(
        p.name for p in DATA_DIR.iterdir() if p.is_file() and not p.name.startswith(("_", "."))
    )
    if name not in shipped:
        raise ConfigError(f"data file: expected one of {', '.join(shipped)}, got {name!r}")
    return DATA_DIR / name


def sample_clip() -> Path:
    """The sample clip: 4 s of simulated ROV footage along a pipeline.

    100 frames, 320 x 240, 25 fps, MPEG-4 part 2 (``mp4v``) in an ``.mp4``,
    about 200 kB: a pale pipe that bends gently on rippled sand, weaving
    across the picture as the vehicle yaws, partly buried under a sand mound
    for about half a second. Rendered by ``pipetrack.sim`` from a fixed seed
    (``benchmarks/make_sample_clip.py`` remakes it).

    Returns
    -------
    pathlib.Path
        The file, inside the installed package (copy it before changing it).

    Examples
    --------
    >>> import pipetrack
    >>> from pipetrack.data import sample_clip
    >>> run = pipetrack.analyze(sample_clip(), max_frames=5)  # doctest: +SKIP
    """
    return data_path(SAMPLE_CLIP)
